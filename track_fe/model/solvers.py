"""Sparse factorization backends for symmetric positive definite matrices: ``factorize(A, method) -> solve``.

A :class:`Factorization` is a callable ``solve(b) -> x`` for ``A x = b`` (b of shape (n,) or (n, k)) that also
reports the size of its factor, so benchmarks can compute the memory-bandwidth floor of the two triangular
solves. Backends, by name:

* ``"splu"``  - scipy.sparse.linalg.splu (SuperLU) with the fill-reducing ``MMD_AT_PLUS_A`` column ordering,
  no pivoting (diag_pivot_thresh = 0, SymmetricMode), always available: the fallback.
* ``"pardiso"`` - Intel MKL PARDISO (pip: ``pypardiso``, which brings ``mkl``), real SPD (mtype 2), minimum
  degree ordering (38 % smaller factor than METIS on the case-study track), no iterative refinement. Called
  through ctypes directly with the triangle stored once: pypardiso's own ``spsolve`` hashes or compares the
  whole matrix and re-copies its index arrays on every call.
* ``"qdldl"`` - QDLDL LDL^T with AMD ordering (pip: ``qdldl``).
* ``"cholmod"`` - CHOLMOD supernodal Cholesky (pip: ``scikit-sparse``; needs SuiteSparse, rarely installable).

``"auto"`` picks the first installed of :data:`AUTO_ORDER`. Optional packages missing -> clean fallback to splu.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["Factorization", "factorize", "available_backends", "AUTO_ORDER", "BACKENDS"]

BACKENDS = ("pardiso", "cholmod", "qdldl", "splu")
# qdldl before pardiso: on the project's shared 2-core machines MKL's threads wait for a core (the default test
# run takes 26 s with pardiso vs 15 s without); on an idle multi-core machine choose "pardiso" by name
# (case-study full-track solve 4.2 ms vs qdldl 5.3 ms on 2 idle cores).
AUTO_ORDER = ("cholmod", "qdldl", "pardiso", "splu")

_IDX_BYTES = 4
_VAL_BYTES = 8


@dataclass
class Factorization:
    """A factorized SPD matrix. Call it to solve; the fields describe the factor.

    name: backend name; n: matrix size; factor_nnz: stored nonzeros of the factor(s);
    solve_traffic_bytes: bytes read by one forward + backward triangular solve (factor values and indices
    read once per sweep: ``2 x nnz(L) x 12`` for Cholesky/LDL^T, ``(nnz(L) + nnz(U)) x 12`` for LU).
    """

    name: str
    n: int
    factor_nnz: int
    solve_traffic_bytes: int
    _solve: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    _keep: object = field(default=None, repr=False)

    def __call__(self, b: np.ndarray) -> np.ndarray:
        return self._solve(b)

    solve = __call__


def _splu(A: sp.spmatrix) -> Factorization:
    lu = spla.splu(
        sp.csc_matrix(A),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options=dict(SymmetricMode=True),
    )
    nnz = lu.L.nnz + lu.U.nnz
    return Factorization("splu", A.shape[0], nnz, nnz * (_IDX_BYTES + _VAL_BYTES), lu.solve, lu)


def _qdldl(A: sp.spmatrix) -> Factorization:
    import qdldl  # noqa: PLC0415 (optional)

    U = sp.triu(sp.csc_matrix(A), format="csc")
    s = qdldl.Solver(U, upper=True)
    L, _d, _p = s.factors()
    nnz = L.nnz + A.shape[0]

    def solve(b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        if b.ndim == 1:
            return s.solve(b)
        return np.column_stack([s.solve(np.ascontiguousarray(b[:, c])) for c in range(b.shape[1])])

    return Factorization("qdldl", A.shape[0], nnz, 2 * nnz * (_IDX_BYTES + _VAL_BYTES), solve, s)


def _cholmod(A: sp.spmatrix) -> Factorization:
    from sksparse.cholmod import cholesky  # noqa: PLC0415 (optional)

    f = cholesky(sp.csc_matrix(A))
    nnz = f.L().nnz
    return Factorization("cholmod", A.shape[0], nnz, 2 * nnz * (_IDX_BYTES + _VAL_BYTES), f, f)


class _Pardiso:
    """Minimal direct ctypes driver of MKL PARDISO for one SPD matrix (upper triangle, 0-based CSR)."""

    _entry = None  # (PyPardisoSolver, pardiso function): locating mkl_rt globs the venv, so do it once

    @classmethod
    def _pardiso_entry(cls):
        if cls._entry is None:
            from pypardiso.pardiso_wrapper import PyPardisoSolver  # noqa: PLC0415 (optional; loads mkl_rt)

            lib = PyPardisoSolver(mtype=2)  # only used to locate and type the mkl_rt entry point
            cls._entry = (lib, lib._mkl_pardiso)
        return cls._entry

    def __init__(self, A: sp.spmatrix, threads: int | None = None):
        self._lib, self._f = self._pardiso_entry()
        if threads is not None:
            # MKL_DOMAIN_PARDISO = 4: thread count of PARDISO only
            self._lib.libmkl.MKL_Domain_Set_Num_Threads(ctypes.c_int(int(threads)), ctypes.c_int(4))
        U = sp.triu(sp.csr_matrix(A, dtype=float), format="csr")
        U.sort_indices()
        self.n = U.shape[0]
        self.data = np.ascontiguousarray(U.data, dtype=np.float64)
        self.ia = np.ascontiguousarray(U.indptr, dtype=np.int32)
        self.ja = np.ascontiguousarray(U.indices, dtype=np.int32)
        self.pt = np.zeros(64, dtype=np.int64)
        self.iparm = np.zeros(64, dtype=np.int32)
        ip = self.iparm
        ip[0] = 1  # user-supplied iparm
        ip[1] = 0  # minimum degree: the track matrices are banded (a 1D chain); factor 2.9M vs METIS 4.7M nnz
        ip[7] = 0  # no iterative refinement
        ip[9] = 13  # pivot perturbation 1e-13 (unused for SPD)
        ip[17] = -1  # report nnz(factor)
        ip[34] = 1  # zero-based indices: no per-call index copies
        self._call(12, np.zeros(self.n), np.zeros(self.n))
        self.factor_nnz = int(ip[17])

    def _call(self, phase: int, b: np.ndarray, x: np.ndarray) -> None:
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        f64 = ctypes.POINTER(ctypes.c_double)
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        self._f(
            self.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
            ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(2)),
            ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(self.n)),
            self.data.ctypes.data_as(f64),
            self.ia.ctypes.data_as(i32),
            self.ja.ctypes.data_as(i32),
            None,
            ctypes.byref(ctypes.c_int32(nrhs)),
            self.iparm.ctypes.data_as(i32),
            ctypes.byref(ctypes.c_int32(0)),
            b.ctypes.data_as(f64),
            x.ctypes.data_as(f64),
            ctypes.byref(err),
        )
        if err.value != 0:
            raise RuntimeError(f"MKL PARDISO phase {phase} failed with error {err.value} (matrix not SPD?)")

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asfortranarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        self._call(33, b, x)
        return np.ascontiguousarray(x)

    def __del__(self):  # release MKL's internal memory
        try:
            self._call(-1, np.zeros(1), np.zeros(1))
        except Exception:  # noqa: BLE001 (interpreter shutdown)
            pass


def _pardiso(A: sp.spmatrix, threads: int | None = None) -> Factorization:
    p = _Pardiso(A, threads)
    return Factorization("pardiso", p.n, p.factor_nnz, 2 * p.factor_nnz * (_IDX_BYTES + _VAL_BYTES), p.solve, p)


_MAKERS = {"splu": _splu, "qdldl": _qdldl, "cholmod": _cholmod, "pardiso": _pardiso}


def _importable(name: str) -> bool:
    try:
        if name == "qdldl":
            import qdldl  # noqa: F401, PLC0415
        elif name == "cholmod":
            import sksparse.cholmod  # noqa: F401, PLC0415
        elif name == "pardiso":
            from pypardiso.pardiso_wrapper import PyPardisoSolver  # noqa: PLC0415

            PyPardisoSolver()
        return True
    except Exception:  # noqa: BLE001 (ImportError, missing mkl_rt, ...)
        return False


_AVAILABLE: dict[str, bool] = {}


def available_backends() -> list[str]:
    """Installed backends, in :data:`AUTO_ORDER` preference order ("splu" always last and always present)."""
    for name in BACKENDS:
        if name not in _AVAILABLE:
            _AVAILABLE[name] = name == "splu" or _importable(name)
    return [n for n in AUTO_ORDER if _AVAILABLE[n]]


def factorize(A: sp.spmatrix, method: str = "auto", threads: int | None = None) -> Factorization:
    """Factorize a sparse SPD matrix ``A`` (n, n) with the backend ``method`` (one of :data:`BACKENDS` or "auto").

    ``threads``: PARDISO thread count (process-wide MKL setting; None leaves MKL's default). One thread is faster
    for small systems solved between other work (no thread wake-up latency); the other backends are serial.

    Raises ValueError for an unknown name, ImportError when a named optional backend is not installed.
    """
    if method == "auto":
        method = available_backends()[0]
    if method not in _MAKERS:
        raise ValueError(f"unknown solver backend {method!r}; choose one of {BACKENDS + ('auto',)}")
    if method != "splu" and method not in available_backends():
        raise ImportError(f"solver backend {method!r} is not installed; use 'auto' or 'splu'")
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"factorize: matrix must be square, got {A.shape}")
    if method == "pardiso":
        return _pardiso(A, threads)
    return _MAKERS[method](A)
