"""Moving active region: integrate only the part of the full-length track model around the loads.

The region is a window of whole sleeper bays ``[sleeper_s[k], sleeper_s[k + N])`` (centreline arc length, m)
of the full :class:`track_fe.model.assembly.TrackModel`: its DOFs are a contiguous range of the arc-length DOF
numbering, its matrices are the full model's submatrices (same mesh, numbering, geometry, curves, cant and
property changes). Edges: the quiescent track on both sides (``condense`` m long buffers, default 60 m) is
statically condensed onto the region (:mod:`track_fe.dynamics.condensation`: exact for its quasi-static response, which
in curves reaches far along the track), and optionally (``edge_dashpots``) the paper's Lysmer rail dashpots of the
absorbing boundaries (equations 8-9) are added on the rail nodes of the two edge cross-sections for outgoing waves.
Track damping plus the ``ahead``/``behind`` margins keep the reflected part small; the tests measure it against the
full-length solution.

Moving: the region keeps its length (N sleepers) and jumps forward by whole sleepers when the front load comes
closer than ``ahead`` to its front edge; it is then re-placed so that the rear load is ``behind`` from its rear
edge. DOFs entering the region start from the condensed quasi-static field of the old front buffer (from rest
when ``condense = 0``); DOFs leaving it are dropped only if ``max |u - u_qs|`` over them (u_qs: the new rear
buffer's quasi-static field, 0 without condensation) is at most ``tol`` times ``max |u|`` over the region (else
the rear edge is held back and the region grows; the count is in ``info["rear_holds"]``). The step uses the
velocity form of the trapezoidal rule (never a_n), so a re-mapped state cannot carry an inconsistent
acceleration.

Factorizations are reused: the effective matrix is rotated into a frame attached to the region's first rail
element (``K_c = Q^T K_eff Q``); on straights and constant curves (constant cant) regions shifted by whole
sleepers have equal K_c to round-off, so one factorization serves a whole straight or curve; an LRU cache
(``cache_size``) keeps the last few. Transitions need new ones (amortized over hundreds of steps;
``benchmarks/bench_active_region.py`` prints the costs).

State: :class:`ActiveState` holds the region arrays; its ``u, v, a`` properties return full-length vectors
(O(n), for compatibility with the full integrator's consumers), ``gather(dofs)`` is the O(m) fast path.
Loads: a full vector (n,) as for :class:`track_fe.dynamics.newmark.Newmark` or a :class:`SparseLoad` (O(nnz)), e.g.
from :func:`sparse_rail_loads` (equation 22).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from track_fe.dynamics.condensation import CondensationCache
from track_fe.dynamics.contact_damping import InfluenceCache, damper_matvec, woodbury_solve
from track_fe.dynamics.region_io import (
    ActiveState,
    SparseLoad,
    outside_field,
)
from track_fe.mesh.track_mesh import BEAM_PROP_COLUMNS, rail_end_impedance
from track_fe.model.solvers import available_backends, factorize

__all__ = ["ActiveRegionIntegrator"]


@dataclass
class _Region:
    k: int
    N: int
    lo: int
    hi: int
    M: sp.csr_matrix
    C: sp.csr_matrix
    R: np.ndarray
    solve: object
    K: sp.csr_matrix | None = None  # region stiffness including the condensation (world frame)
    left: object = None  # track_fe.dynamics.condensation.Condensed of the rear buffer (or None)
    right: object = None
    info: dict = field(default_factory=dict)


try:  # the CSR matrix-vector kernel scipy's own csr_matrix @ vector calls
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:  # pragma: no cover (private scipy module moved: keep the public path)
    _csr_matvec = None


class _FastCSR(sp.csr_matrix):
    """csr_matrix whose product with a 1-D float64 vector calls the CSR kernel directly, as scipy's
    ``_matmul_vector`` does after its generic dispatch (which costs 30-50 us per call, about half the kernel of a
    5k-DOF region's M or K): the same kernel on the same arrays, the same bits. Everything else is csr_matrix."""

    def __matmul__(self, other):
        if (isinstance(other, np.ndarray) and other.ndim == 1 and other.dtype == np.float64
                and self.data.dtype == np.float64 and other.shape[0] == self.shape[1]):
            y = np.zeros(self.shape[0])
            _csr_matvec(self.shape[0], self.shape[1], self.indptr, self.indices, self.data, other, y)
            return y
        return super().__matmul__(other)


def _fast_csr(A: sp.csr_matrix) -> sp.csr_matrix:
    """A as :class:`_FastCSR` (sharing its arrays), or A itself without the private kernel."""
    return A if _csr_matvec is None else _FastCSR(A)


class ActiveRegionIntegrator:
    """Newmark trapezoidal integration of a moving window of the full model (see the module docstring).

    Args:
        model: ``TrackModel`` (M, C, K over the free DOFs in arc-length numbering, ``mesh``, ``dof_map``).
        dt: time step (s). ahead, behind: margins (m) between the extreme loads and the region edges (defaults
            10 m: errors against the full solution in :mod:`track_fe.dynamics.integration`).
        tol: relative displacement below which leaving state may be dropped (-).
        jump: minimum forward move (m) when the region must move (rounded to whole sleepers).
        edge_dashpots: add Lysmer rail dashpots (equations 8-9 impedances) at the region edges.
        reference_frequency: frequency (Hz) of the bending impedance of those dashpots.
        cache_size: LRU size of the factorization cache. reuse_rtol: max |K_c - K_c'| / max |K_c| for reuse.
        condense: length (m) of the quasi-static buffers statically condensed onto each region edge
            (:mod:`track_fe.dynamics.condensation`); 0 = outside held at rest. On the R = 50 m sharp curves with 10 m
            margins the condensation lowers the error from 1.3 % to 0.18 % (30 m) or 0.05 % (60 m, the default)
            of the peak (long-range quasi-static lateral/axial rail response in curves).
        solver: :func:`track_fe.model.solvers.factorize` backend; "auto" prefers, for these small systems solved between
        other work, qdldl > cholmod > pardiso > splu (measured: qdldl 0.55 ms vs pardiso 0.75 ms per region
        step of 7.6k DOFs, MKL's thread wake-up latency). threads: PARDISO threads (process-wide MKL setting).
    """

    def __init__(self, model, dt: float, ahead: float = 10.0, behind: float = 10.0, tol: float = 1e-3, *,
                 jump: float = 3.0, edge_dashpots: bool = True, reference_frequency: float = 50.0,
                 cache_size: int = 8, reuse_rtol: float = 1e-9, solver: str = "auto", threads: int | None = None,
                 condense: float = 60.0):
        for name, val in (("dt", dt), ("ahead", ahead), ("behind", behind), ("tol", tol), ("jump", jump)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"ActiveRegionIntegrator: {name} must be a finite positive number, got {val!r}")
        self.model = model
        self.dt = float(dt)
        self.ahead, self.behind, self.tol, self.jump = float(ahead), float(behind), float(tol), float(jump)
        self.edge_dashpots = edge_dashpots
        if not (np.isfinite(condense) and condense >= 0):
            raise ValueError(f"ActiveRegionIntegrator: condense must be a finite length >= 0 m, got {condense!r}")
        self.condense = float(condense)
        self.reference_frequency = reference_frequency
        if solver == "auto":
            avail = available_backends()
            solver = next(b for b in ("qdldl", "cholmod", "pardiso", "splu") if b in avail)
        self.solver = solver
        self.threads = threads
        self.cache_size = cache_size
        self.reuse_rtol = reuse_rtol
        self.c0, self.c1, self.c2 = 4.0 / dt**2, 2.0 / dt, 4.0 / dt
        mesh = model.mesh
        self.n = int(model.K.shape[0])
        self.s_dof = mesh.node_s[np.asarray(model.free_dofs) // 6]
        if np.any(np.diff(self.s_dof) < 0):
            raise ValueError("ActiveRegionIntegrator needs the arc-length DOF numbering (build_model(numbering='arc'))")
        self.sleeper_s = np.asarray(mesh.sleeper_s, float)
        self.spacing = float(np.median(np.diff(self.sleeper_s)))
        # centreline s of node i of each rail element, per side (rail element table order)
        self._rail_elem_s = [mesh.node_s[mesh.beam_nodes[mesh.rail_elem[sd], 0]] for sd in (0, 1)]
        self._N_nominal = 0
        self._cache: OrderedDict = OrderedDict()
        #: condensations of the buffers, reused for rigidly moved copies (straights, constant curves)
        self.condensations = CondensationCache(reuse_rtol, 2 * cache_size)
        self.region: _Region | None = None
        self.info = {"factorizations": 0, "reused": 0, "moves": 0, "rear_holds": 0, "dropped_max_rel": 0.0}

    # ----------------------------------------------------------------------------------------- region handling
    def _dof_range(self, k: int, N: int) -> tuple[int, int]:
        s0 = self.sleeper_s[k] - 1e-9
        lo = int(np.searchsorted(self.s_dof, s0, side="left"))
        if k + N >= self.sleeper_s.size:
            return lo, self.n
        hi = int(np.searchsorted(self.s_dof, self.sleeper_s[k + N] - 1e-9, side="left"))
        return lo, hi

    def _edge_damping(self, k: int, N: int, lo: int, hi: int) -> sp.csr_matrix:
        """Lysmer dashpots on the rail nodes of the first and last cross-section of the region (C, world frame)."""
        mesh = self.model.mesh
        P = mesh.beam_props[mesh.beam_prop[mesh.rail_elem[0][0]]]
        rail = SimpleNamespace(**{c: P[i] for i, c in enumerate(BEAM_PROP_COLUMNS)})
        _, c6 = rail_end_impedance(rail, self.reference_frequency)
        rows, cols, vals = [], [], []
        k_last = min(k + N, self.sleeper_s.size) - 1
        for kk, at_start in ((k, True), (k_last, False)):
            if (at_start and kk == 0) or (not at_start and kk == self.sleeper_s.size - 1):
                continue  # a true track end: the model's own absorbing boundary is there
            nodes = np.flatnonzero(np.isclose(mesh.node_s, self.sleeper_s[kk]) & np.isin(mesh.node_kind, (1, 2)))
            for nd in nodes:
                sd = int(mesh.node_kind[nd]) - 1
                e = min(int(np.searchsorted(self._rail_elem_s[sd], self.sleeper_s[kk] - 1e-9)),
                        self._rail_elem_s[sd].size - 1)
                A = mesh.rail_A_e_W[sd, e]
                Cn = A @ np.diag(c6[:3]) @ A.T
                d = self.model.dof_map[nd, :3] - lo
                if np.any(d < 0) or np.any(d >= hi - lo):
                    continue
                rows.append(np.repeat(d, 3))
                cols.append(np.tile(d, 3))
                vals.append(Cn.ravel())
        n = hi - lo
        if not rows:
            return sp.csr_matrix((n, n))
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))

    def _build(self, k: int, N: int) -> _Region:
        lo, hi = self._dof_range(k, N)
        M = self.model.M[lo:hi, lo:hi].tocsr()
        C = self.model.C[lo:hi, lo:hi].tocsr()
        K = self.model.K[lo:hi, lo:hi].tocsr()
        left = right = None
        if self.condense > 0.0:
            b_lo = int(np.searchsorted(self.s_dof, self.s_dof[lo] - self.condense, side="left"))
            b_hi = int(np.searchsorted(self.s_dof, self.s_dof[hi - 1] + self.condense, side="right"))
            e0 = min(int(np.searchsorted(self._rail_elem_s[0], self.sleeper_s[k] - 1e-9)),
                     self._rail_elem_s[0].size - 1)
            R0 = np.asarray(self.model.mesh.rail_A_e_W[0, e0])  # the region frame (R below)
            left = self._condensed(b_lo, lo, lo, hi, R0)
            right = self._condensed(hi, b_hi, lo, hi, R0)
            for c in (left, right):
                if c.cols.size:
                    r_, c_ = np.meshgrid(c.cols, c.cols, indexing="ij")
                    K = (K - sp.csr_matrix((c.S.ravel(), (r_.ravel(), c_.ravel())), shape=K.shape)).tocsr()
        Keff = (K + self.c1 * C + self.c0 * M).tocsr()
        if self.edge_dashpots:
            Ce = self._edge_damping(k, N, lo, hi)
            C = (C + Ce).tocsr()
            Keff = (Keff + self.c1 * Ce).tocsr()
        e = min(int(np.searchsorted(self._rail_elem_s[0], self.sleeper_s[k] - 1e-9)), self._rail_elem_s[0].size - 1)
        R = np.asarray(self.model.mesh.rail_A_e_W[0, e])
        Q = sp.kron(sp.identity((hi - lo) // 3, format="csr"), sp.csr_matrix(R), format="csr")
        Kc = (Q.T @ Keff @ Q).tocsr()
        Kc.sort_indices()
        solve = self._lookup(Kc)
        return _Region(k, N, lo, hi, _fast_csr(M), C, R, solve, _fast_csr(K), left, right)

    def _condensed(self, o_lo: int, o_hi: int, lo: int, hi: int, R: np.ndarray):
        """Condensation of the buffer ``[o_lo, o_hi)`` onto the region ``[lo, hi)`` in the region frame R, reused
        from :attr:`condensations` when the buffer is a rigidly moved copy of a cached one."""
        return self.condensations.get(self.model.K, o_lo, o_hi, lo, hi, R, self.solver, self.info)

    def _lookup(self, Kc: sp.csr_matrix):
        scale = np.abs(Kc.data).max()
        for key, (Kref, solve) in self._cache.items():
            # compare values on the union pattern (rotation round-off leaves ~1e-20 entries in one and not the other)
            if Kref.shape == Kc.shape and abs(Kref - Kc).max() <= self.reuse_rtol * scale:
                self._cache.move_to_end(key)
                self.info["reused"] += 1
                return solve
        solve = factorize(Kc, self.solver, threads=self.threads)
        self.info["factorizations"] += 1
        self._cache[id(solve)] = (Kc, solve)
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return solve

    def _place(self, s_min: float, s_max: float, N_min: int = 0) -> tuple[int, int]:
        """Sleeper index k and count N of a region covering [s_min - behind, s_max + ahead + jump]."""
        n_sl = self.sleeper_s.size
        k = int(np.searchsorted(self.sleeper_s, s_min - self.behind, side="right")) - 1
        k = max(k, 0)
        s_end = s_max + self.ahead + self.jump
        kN = int(np.searchsorted(self.sleeper_s, s_end, side="left")) + 1
        # one sleeper of slack on the first placement: the load extent seen through element DOFs jitters by one
        # rail element, and a constant N keeps the region matrices (and their factorization) the same
        N = max(N_min, kN - k + (1 if N_min == 0 else 0), 2)
        if k + N > n_sl:
            k = max(0, n_sl - N)
            N = min(N, n_sl - k)
        return k, N

    def covers(self, s_min: float, s_max: float) -> bool:
        """True if the current region has the required margins around loads spanning [s_min, s_max] (m)."""
        r = self.region
        if r is None:
            return False
        s_lo = self.sleeper_s[r.k]
        s_hi = self.sleeper_s[r.k + r.N] if r.k + r.N < self.sleeper_s.size else np.inf
        rear_ok = s_min - self.behind >= s_lo - 1e-9 or r.k == 0
        front_ok = s_max + self.ahead <= s_hi + 1e-9
        return rear_ok and front_ok

    # --------------------------------------------------------------------------------------------- stepping
    def _load_range(self, f) -> tuple[float, float]:
        if isinstance(f, SparseLoad):
            v = f.values
            dofs = f.dofs if np.count_nonzero(v) == v.size else f.dofs[v != 0]
        else:
            dofs = np.flatnonzero(np.asarray(f))
        if dofs.size == 0:
            r = self.region
            if r is None:
                raise ValueError("ActiveRegionIntegrator: the first load is zero; pass s_range=(s_min, s_max)")
            return float(self.s_dof[r.lo]) + self.behind, float(self.s_dof[r.lo]) + self.behind
        # s_dof is nondecreasing in the DOF index (arc-length numbering, checked in __init__): the extreme DOFs
        # give the extreme arc lengths, without gathering them all
        return float(self.s_dof[dofs.min()]), float(self.s_dof[dofs.max()])

    def _move(self, state: ActiveState | None, s_min: float, s_max: float) -> ActiveState | None:
        old = self.region
        k, N = self._place(s_min, s_max, self._N_nominal)
        self._N_nominal = max(self._N_nominal, N)
        new = self._build(k, N)
        if old is not None and state is not None and new.lo > old.lo:
            u_new = self._transfer(state, new)[0]
            drop = state.u_r[: new.lo - old.lo]
            if new.left is not None and new.left.o_hi - new.left.o_lo >= drop.size:
                # only the part not represented by the new quasi-static rear buffer is dropped
                drop = drop - outside_field(new.left, u_new)[new.left.X.shape[0] - drop.size:]
            peak = np.abs(state.u_r).max()
            rel = np.abs(drop).max() / peak if peak > 0 and drop.size else 0.0
            if rel > self.tol:
                # hold the rear edge: keep the old start, extend to the new front
                self.info["rear_holds"] += 1
                N = (k + N) - old.k
                k = old.k
                new = self._build(k, N)
            else:
                self.info["dropped_max_rel"] = max(self.info["dropped_max_rel"], rel)
        if state is None:
            self.region = new
            self.info["moves"] += 1
            return None
        u, v, a = self._transfer(state, new)  # before replacing self.region: it reads the old region's buffers
        self.region = new
        self.info["moves"] += 1
        # the load applied at t_n (the next step's f_n) moves with the state: the old region's vector, not the
        # load recomputed from ``state.load``, which lacks the implicit contact terms -D_c v_n - K_c u_n of a step
        # with dampers (with the interface stiffness that is ~k_n u, some 500 kN per wheel: recomputing it kicked
        # the rail at every move, 0.9 m/s). Without dampers the two are the same numbers (bitwise).
        f_r = np.zeros(new.hi - new.lo)
        if state.f_r is not None:
            a0, a1 = max(state.lo, new.lo), min(state.hi, new.hi)
            if a1 > a0:
                f_r[a0 - new.lo : a1 - new.lo] = state.f_r[a0 - state.lo : a1 - state.lo]
            if state.load is not None:
                self._region_load(state.load, new.lo, new.hi)  # a load the new region does not hold is an error
        elif state.load is not None:
            f_r = self._region_load(state.load, new.lo, new.hi)
        return ActiveState(state.t, new.lo, new.hi, self.n, u, v, a, f_r, state.load, self._buffers(new))

    def _transfer(self, state: ActiveState, new: _Region) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State arrays of the new region: the overlap copied; entering DOFs from the old region's quasi-static
        buffers when condensing (u, v, a = -X (u, v, a)_b), else from rest."""
        old = self.region
        out = []
        for src in (state.u_r, state.v_r, state.a_r):
            dst = np.zeros(new.hi - new.lo)
            for cond in ((old.left, old.right) if old is not None else ()):
                if cond is None or cond.o_hi <= cond.o_lo:
                    continue
                a0, a1 = max(cond.o_lo, new.lo), min(cond.o_hi, new.hi)
                if a1 > a0:
                    dst[a0 - new.lo : a1 - new.lo] = outside_field(cond, src)[a0 - cond.o_lo : a1 - cond.o_lo]
            a0, a1 = max(state.lo, new.lo), min(state.hi, new.hi)
            if a1 > a0:
                dst[a0 - new.lo : a1 - new.lo] = src[a0 - state.lo : a1 - state.lo]
            out.append(dst)
        return out[0], out[1], out[2]

    @staticmethod
    def _buffers(r: _Region) -> tuple:
        return tuple(b for b in (r.left, r.right) if b is not None and b.o_hi > b.o_lo)

    def _region_load(self, f, lo: int, hi: int) -> np.ndarray:
        if isinstance(f, SparseLoad):
            d = np.asarray(f.dofs)
            # bincount adds the values in entry order onto zeros: the bits of np.add.at, without its slow path; a
            # DOF below the region makes it raise, one beyond makes its result longer (no min/max pass needed)
            try:
                out = np.bincount(d - lo, f.values, hi - lo)
            except ValueError:
                out = None
            if out is None or out.size != hi - lo:
                raise ValueError("ActiveRegionIntegrator: a load lies outside the active region")
            return out
        return np.asarray(f, float)[lo:hi]

    def _solve(self, r: _Region, b: np.ndarray) -> np.ndarray:
        bc = (b.reshape(-1, 3) @ r.R).ravel()  # Q^T b
        return (r.solve(bc).reshape(-1, 3) @ r.R.T).ravel()  # Q x_c

    def initial_state(self, f0=None, t0: float = 0.0, s_range: tuple[float, float] | None = None,
                      static: bool = True) -> ActiveState:
        """Region placed around the loads f0 (or s_range, m) and the state at rest, or (``static``) the static
        equilibrium ``K_r u = f_r`` of the region (velocities and accelerations zero)."""
        s_min, s_max = s_range if s_range is not None else self._load_range(f0)
        self.region = None
        self._move(None, s_min, s_max)
        r = self.region
        n_r = r.hi - r.lo
        u = np.zeros(n_r)
        if static and f0 is not None:
            u = factorize(r.K, self.solver)(self._region_load(f0, r.lo, r.hi))
        f_r = self._region_load(f0, r.lo, r.hi) if f0 is not None else np.zeros(n_r)
        return ActiveState(t0, r.lo, r.hi, self.n, u, np.zeros(n_r), np.zeros(n_r), f_r, f0, self._buffers(r))

    def step(self, state: ActiveState, f_next, s_range: tuple[float, float] | None = None,
             damper=None) -> ActiveState:
        """Advance by dt under the load ``f_next`` (full (n,) vector or :class:`SparseLoad`) at t + dt.

        The load extent (or ``s_range = (s_min, s_max)``, m, centreline) decides whether the region moves first.
        ``damper``: :class:`track_fe.dynamics.contact_damping.PointDampers` integrated implicitly (the applied load at
        t + dt is then ``f_next - D_c v_{n+1}``, with the interface stiffness ``damper.K`` also ``- K_c u_{n+1}``,
        stored as the next step's f_n).
        """
        s_min, s_max = s_range if s_range is not None else self._load_range(f_next)
        if not self.covers(s_min, s_max):
            state = self._move(state, s_min, s_max)
        r = self.region
        f = self._region_load(f_next, r.lo, r.hi)
        u, v, a = state.u_r, state.v_r, state.a_r
        f_n = state.f_r if state.f_r is not None else np.zeros_like(f)
        # velocity form of the trapezoidal rule, K_eff du = f_n + f_{n+1} + (4/dt) M v_n - 2 K u_n: identical to
        # the Newmark update for a consistent state, and it never uses a_n, so the state re-mapped at a region
        # move cannot carry an inconsistent acceleration (which the trapezoidal rule would never damp)
        b = f + f_n + self.c2 * (r.M @ v) - 2.0 * (r.K @ u)
        if damper is None or damper.c == 0:
            du = self._solve(r, b)
        else:
            # f_{n+1} = f - D_c v_{n+1}, v_{n+1} = c1 du - v_n: (K_eff + c1 D_c) du = b + D_c v_n

            cache = r.info.get("influence")
            if cache is None:
                cache = r.info["influence"] = InfluenceCache(lambda x, r=r: self._solve(r, x), r.hi - r.lo, r.lo)
            # with the stiffness: f_{n+1} = f - D_c v_{n+1} - K_c (u_n + du): (K_eff + c1 D_c + K_c) du = b + D_c v_n
            # - K_c u_n
            b = b + damper_matvec(damper, cache, v)
            kd = damper.stiffness()
            if kd is not None:
                b = b - damper_matvec(kd, cache, u)
            du = woodbury_solve(b, damper.implicit(self.c1), cache, self.c1)
        u1 = u + du
        v1 = self.c1 * du - v
        a1 = self.c0 * du - self.c2 * v - a
        if damper is not None and damper.c:
            f = f - damper_matvec(damper, cache, v1)
            if kd is not None:
                f = f - damper_matvec(kd, cache, u1)
        return ActiveState(state.t + self.dt, r.lo, r.hi, self.n, u1, v1, a1, f, f_next, state.buffers)
