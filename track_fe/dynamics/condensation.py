"""Static condensation of the quiescent track next to an active region (the exact condensation of the quiescent
track's quasi-static part).

For a region R of the free DOFs and an outside buffer O (contiguous ranges of the arc-length numbering, the far
end of O held at rest) the outside, loaded only through R, is assumed quasi-static: ``K_oo u_o + K_or u_r = 0``,
so ``u_o = -X u_b`` with ``X = K_oo^{-1} K_ob`` on the region's boundary DOFs b (those coupled to O), and the
region's stiffness gains the Schur complement ``K_bb <- K_bb - K_bo K_oo^{-1} K_ob``. This removes the clamping
error of the long-range, low-frequency response (axial and lateral rail displacement in curves decays slowly
along the track) while the outside's inertia and damping are neglected (waves are damped inside the region).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from track_fe.model.solvers import factorize

__all__ = ["Condensed", "condense_side", "condense_sparse", "CondensationCache"]


@dataclass(frozen=True)
class Condensed:
    """Condensation of one outside buffer ``[o_lo, o_hi)``: boundary DOFs ``cols`` (indices local to the region),
    Schur complement ``S (nb, nb)`` (N/m ...) to subtract from K_bb, and ``X (n_o, nb)`` with ``u_o = -X u_b``."""

    o_lo: int
    o_hi: int
    cols: np.ndarray
    S: np.ndarray
    X: np.ndarray

    def outside(self, x_region: np.ndarray) -> np.ndarray:
        """Quasi-static outside values (n_o,) from the region vector (displacements, or their rates)."""
        if self.cols.size == 0:
            return np.zeros(self.o_hi - self.o_lo)
        return -self.X @ x_region[self.cols]


def condense_side(K: sp.csr_matrix, o_lo: int, o_hi: int, r_lo: int, r_hi: int, solver: str = "auto") -> Condensed:
    """Condense the outside block ``[o_lo, o_hi)`` of the SPD stiffness K onto the region ``[r_lo, r_hi)``."""
    if o_hi <= o_lo:
        return Condensed(o_lo, o_hi, np.zeros(0, np.int64), np.zeros((0, 0)), np.zeros((0, 0)))
    Kor = sp.csc_matrix(K[o_lo:o_hi, r_lo:r_hi])
    cols = np.flatnonzero(np.diff(Kor.indptr))
    if cols.size == 0:
        return Condensed(o_lo, o_hi, cols, np.zeros((0, 0)), np.zeros((o_hi - o_lo, 0)))
    B = Kor[:, cols].toarray()
    X = factorize(sp.csr_matrix(K[o_lo:o_hi, o_lo:o_hi]), solver)(B)
    X = X.reshape(B.shape)
    S = B.T @ X
    return Condensed(o_lo, o_hi, cols, 0.5 * (S + S.T), X)


def _rot_rows(V: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Every row triplet of V (3a, k) rotated: ``diag(R, R, ...) V`` (einsum: C loops, no BLAS threads)."""
    return np.einsum("ij,ajk->aik", R, V.reshape(-1, 3, V.shape[1])).reshape(V.shape)


def _rot_cols(V: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Every column triplet of V (m, 3b) rotated: ``V diag(R, R, ...)^T``."""
    return np.einsum("mbj,ij->mbi", V.reshape(V.shape[0], -1, 3), R).reshape(V.shape)


def condense_sparse(K: sp.csr_matrix, o_lo: int, o_hi: int, r_lo: int, r_hi: int, solver: str = "auto") -> Condensed:
    """:func:`condense_side` (``X = K_oo^-1 K_ob``, Schur complement ``S = K_bo X``) with
    ``S`` from the sparse ``K_bo`` (its nonzeros sit in the few rows next to the region) instead of the dense
    (n_o, nb) product: measured 0.3 ms against 200 ms for the dense BLAS product on the loaded 2-core machine
    (OpenBLAS threads waiting for a core; 0.5 ms when idle), which made a region move cost 0.4 s. Equal to it
    to round-off (test)."""
    if o_hi <= o_lo:
        return condense_side(K, o_lo, o_hi, r_lo, r_hi, solver)
    Kor = sp.csc_matrix(K[o_lo:o_hi, r_lo:r_hi])
    cols = np.flatnonzero(np.diff(Kor.indptr))
    if cols.size == 0:
        return condense_side(K, o_lo, o_hi, r_lo, r_hi, solver)
    Bs = Kor[:, cols]
    X = factorize(sp.csr_matrix(K[o_lo:o_hi, o_lo:o_hi]), solver)(Bs.toarray()).reshape(Bs.shape)
    S = np.asarray(Bs.T @ X)
    return Condensed(o_lo, o_hi, cols, 0.5 * (S + S.T), X)


class CondensationCache:
    """LRU cache of buffer condensations in frame-free form (the active region's moves along straights and
    constant curves meet the same buffer again, rigidly moved): ``reuse_rtol`` the relative tolerance of "the same
    buffer", ``size`` the number kept (see :meth:`get`)."""

    def __init__(self, reuse_rtol: float = 1e-9, size: int = 16):
        self.reuse_rtol = reuse_rtol
        self.size = size
        self._cond_cache: OrderedDict = OrderedDict()
        self._probes: dict = {}

    def clear(self) -> None:
        """Forget every cached condensation."""
        self._cond_cache.clear()

    def get(self, K: sp.csr_matrix, o_lo: int, o_hi: int, lo: int, hi: int, R: np.ndarray, solver: str = "auto",
            info: dict | None = None) -> Condensed:
        """Condensation of the buffer ``[o_lo, o_hi)`` of K onto the region ``[lo, hi)`` (:func:`condense_sparse`),
        reused when the buffer is a rigidly moved copy of a cached one (straights, constant curves). R (3,3): the
        region frame (rail frame to W at the region's first element). ``info`` counts "condensations" (new ones)
        and "condensations_reused".

        In the region frame R a buffer's ``K_oo`` and coupling ``B = K_ob`` are ``K_c = Q^T K_oo Q``,
        ``B_c = Q^T B Q_b`` (Q, Q_b: R on every DOF triplet); if they equal a cached buffer's, then
        ``X = K_oo^-1 B = Q X_c Q_b^T`` and ``S = B^T X = Q_b S_c Q_b^T`` with its frame-free ``X_c, S_c``.
        Equal means: same sizes and boundary DOFs, B_c (its nonzero rows) within ``reuse_rtol`` of its max, and
        K_c applied to two fixed Gaussian probe vectors within ``reuse_rtol`` of the max of the product (for a
        difference D, ``E |D z|^2 = |D|_F^2``: a difference above the tolerance passes both probes with
        probability ~1e-9; the probes cost one product instead of forming K_c). The cache keeps X, S in W with
        their frame R' and rotates by ``R R'^T`` (nothing to do on a straight). Measured (60 m buffer, 6000
        DOFs, loaded machine): a reuse ~4 ms (2 ms more on a curve) against ~25 ms for the factorization and the
        nb solves, a miss ~1 ms more (``info["condensations"]``, ``info["condensations_reused"]``)."""
        info = {} if info is None else info
        n_o = o_hi - o_lo
        Kor = sp.csc_matrix(K[o_lo:o_hi, lo:hi]) if n_o > 0 else None
        cols = np.flatnonzero(np.diff(Kor.indptr)) if Kor is not None else np.zeros(0, np.int64)
        trip = (cols.size > 0 and n_o % 3 == 0 and cols.size % 3 == 0 and not np.any(cols[::3] % 3)
                and np.array_equal(cols.reshape(-1, 3), cols[::3, None] + np.arange(3)))
        if not trip:
            return condense_sparse(K, o_lo, o_hi, lo, hi, solver)
        B = sp.csr_matrix(Kor[:, cols])
        rows = np.flatnonzero(np.diff(B.indptr))
        r0, r1 = 3 * (rows[0] // 3), 3 * (rows[-1] // 3 + 1)  # the nonzero rows, whole triplets
        Bc = _rot_cols(_rot_rows(B[r0:r1].toarray(), R.T), R.T)
        Z = self._probes.get(n_o)
        if Z is None:
            Z = self._probes[n_o] = np.random.default_rng(20261217).standard_normal((n_o, 2))
        Y = _rot_rows(K[o_lo:o_hi, o_lo:o_hi] @ _rot_rows(Z, R), R.T)  # K_c Z
        key = (o_lo < lo, n_o, hi - lo, cols.tobytes(), r0, r1)
        tol_y, tol_b = self.reuse_rtol * np.abs(Y).max(), self.reuse_rtol * np.abs(Bc).max()
        for cid in reversed(self._cond_cache):  # newest first: the last move's buffers are the likely match
            ckey, Y_c, B_c, c, R_c = self._cond_cache[cid]
            if ckey == key and np.abs(B_c - Bc).max() <= tol_b and np.abs(Y_c - Y).max() <= tol_y:
                self._cond_cache.move_to_end(cid)
                info["condensations_reused"] = info.get("condensations_reused", 0) + 1
                Rr = R @ R_c.T  # cached frame -> this frame (identity on a straight: the arrays are shared)
                if np.abs(Rr - np.eye(3)).max() <= 1e-14:
                    return Condensed(o_lo, o_hi, cols, c.S, c.X)
                return Condensed(o_lo, o_hi, cols, _rot_cols(_rot_rows(c.S, Rr), Rr),
                                 _rot_cols(_rot_rows(c.X, Rr), Rr))
        c = condense_sparse(K, o_lo, o_hi, lo, hi, solver)
        info["condensations"] = info.get("condensations", 0) + 1
        entry = (key, Y, Bc, c, R)  # the condensation in W with its frame R
        self._cond_cache[id(entry)] = entry
        while len(self._cond_cache) > self.size:
            self._cond_cache.popitem(last=False)
        return c
