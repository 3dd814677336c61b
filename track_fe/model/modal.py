"""Modal analysis: the lowest eigenpairs of ``K phi = omega^2 M phi`` by shift-invert Lanczos (scipy eigsh).

The shift ``sigma`` (rad^2/s^2) is slightly negative by default so that ``K - sigma M`` stays SPD (and
factorizable by :mod:`track_fe.model.solvers`) even for free structures whose K is singular (rigid-body modes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from track_fe.model.solvers import factorize

__all__ = ["Modes", "lowest_modes"]


@dataclass(frozen=True)
class Modes:
    """``f_hz`` (N,) natural frequencies (Hz), ``omega2`` (N,) eigenvalues omega^2 (rad^2/s^2, rigid-body modes
    ~0), ``phi`` (n, N) mass-normalized shapes (``phi^T M phi = I``), ascending order."""

    f_hz: np.ndarray
    omega2: np.ndarray
    phi: np.ndarray


def lowest_modes(M, K, n_modes: int, sigma: float | None = None, solver: str = "auto", tol: float = 0.0) -> Modes:
    """Lowest ``n_modes`` modes of (K, M) (sparse or dense, n x n, SPD M).

    sigma (rad^2/s^2): shift; default ``-1e-6 * mean(diag K) / mean(diag M)``, tiny against the stiffness
    scale, so K - sigma M is SPD even for singular K (free structures) while modes near 0 converge fastest.
    tol: eigsh relative tolerance (0 = machine precision).
    """
    M = sp.csc_matrix(M)
    K = sp.csc_matrix(K)
    n = M.shape[0]
    if not 0 < n_modes < n:
        raise ValueError(f"lowest_modes: need 0 < n_modes < n = {n}, got {n_modes}")
    if sigma is None:
        scale = float(np.mean(K.diagonal()) / np.mean(M.diagonal()))
        sigma = -1e-6 * scale
    lu = factorize((K - sigma * M).tocsr(), solver)
    op = spla.LinearOperator((n, n), matvec=lu, dtype=float)
    v0 = np.random.default_rng(12345).standard_normal(n)  # deterministic Lanczos start: reproducible runs
    w, v = spla.eigsh(K, k=n_modes, M=M, sigma=sigma, which="LM", OPinv=op, tol=tol, v0=v0)
    order = np.argsort(w)
    w, v = w[order], v[:, order]
    # eigsh returns M-orthonormal vectors; renormalize against round-off
    v = v / np.sqrt(np.einsum("ij,ij->j", v, M @ v))
    return Modes(np.sqrt(np.clip(w, 0.0, None)) / (2.0 * np.pi), w, v)
