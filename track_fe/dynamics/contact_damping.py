"""Implicit contact dampers on the rails: the velocity-dependent part of the wheel-rail forces inside the track step.

Why: the creep forces (Polach) and the normal hysteresis damping depend on the velocity of the rail material point
under the wheel. When the vehicle evaluates them at the start of its step (zero-order hold) and the track applies
them as given forces, they act on the rail as an *explicit* damper. At the rail head the mass a point force sees in
one trapezoidal step of h = 0.1 ms is a few kg (the effective matrix ``4 M / h^2 + K`` localizes a point load to
~0.1 m of rail; the rail's roll makes the head lighter still), while the linear creep coefficient is
``G a b c22 / V ~ 5e5 N s/m``: ``c h / m`` is far above the explicit stability limit 2, and the coupled run showed
a 3 kHz limit cycle of the lateral forces bounded only by friction saturation (std ~14 kN vs 0.3 kN on rigid rails).

What: the vehicle sends, per contact point, besides the force ``f_W`` (N, on the rail) the linearization
``C_W = -d f_W / d v_rail (3,3)`` (N s/m, world frame) and the rail point velocity ``v_ref_W`` (m/s) it used.
The track applies

    f(t) = f_W + C_W (v_ref_W - v_p(t)),        v_p = v_c + omega x (p - r_c) = W^T q_dot_e           (D1)

with ``v_p`` the rail material point velocity of its own, implicit state (equation 10 at the point) and ``W (12,3)``
the nodal loads of a unit force at the point (equations 20-22: ``W = N_W^T [I; [a]x]``, ``a = p - r_c``; the same
matrix maps the element DOF rates to v_p, virtual work). At the vehicle's own rail velocity (D1) is the vehicle's
force; only the step's increment of the rail velocity is damped implicitly. Summed over the points the damper is
the low-rank matrix ``D_c = sum_i E_i W_i C_i W_i^T E_i^T`` (E_i: the element's 12 DOFs), so the trapezoidal step
solves ``(K_eff + (2/h) D_c) x = b`` with the factorization of K_eff kept, by the Sherman-Morrison-Woodbury identity

    x = y - Z s,  y = K_eff^{-1} b,  Z = K_eff^{-1} U,  s = (I + D U^T Z)^{-1} D U^T y,  U = [E_i W_i], D = (2/h)
    diag(C_i)

where ``K_eff^{-1} E_k`` (the influence columns of a rail node's 6 DOFs, 6 solves) is computed once per node and
factorization and cached; a wheel enters a new 0.3 m element (one new node) every ~20 ms at 60 km/h.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from track_fe.dynamics.region_io import _locate_flat, _rail_tables
from track_fe.elements.shape import shape_matrix_W

__all__ = ["PointDampers", "point_dampers", "InfluenceCache", "woodbury_solve"]


@dataclass(frozen=True)
class PointDampers:
    """Implicit dampers of ``c`` contact points for one step (see the module docstring).

    ``key (c,)`` int: side * 2^32 + rail element index (identifies the element for the influence cache);
    ``dofs (c,12)`` int: global free-DOF indices of the element's two rail nodes (-1 = fixed);
    ``W (c,12,3)``: nodal loads (N, N m) of a unit force (N) at the point = the map of element DOF rates to the
    point velocity (transposed); ``C (c,3,3)`` N s/m: the damper matrices in W. Optional ``K (c,3,3)`` N/m: the
    interface stiffness Jacobians ``-d f / d u_p`` (``[cosim.coupling] interface_jacobians``), integrated
    implicitly with the dampers: the step matrix becomes ``K_eff + c1 D_c + K_c``, the same low-rank update with
    ``C + K / c1`` (:meth:`implicit`).
    """

    key: np.ndarray
    dofs: np.ndarray
    W: np.ndarray
    C: np.ndarray
    K: np.ndarray | None = None

    @property
    def c(self) -> int:
        return int(self.key.shape[0])

    def implicit(self, c1: float) -> PointDampers:
        """The points with ``C + K / c1`` (N s/m): ``c1 D_c + K_c`` is then one low-rank term of the step matrix
        ``K_eff + c1 (D_c + K_c / c1)`` (itself without stiffness)."""
        if self.K is None:
            return self
        return PointDampers(self.key, self.dofs, self.W, self.C + self.K / c1)

    def stiffness(self) -> PointDampers | None:
        """The points with the stiffness K as their matrices (for :func:`damper_matvec`), or None."""
        if self.K is None:
            return None
        return PointDampers(self.key, self.dofs, self.W, self.K)

    def point_velocity(self, x_at: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Point velocities ``W^T q_dot (c,3)`` (m/s) with ``x_at(dofs) -> values`` of the DOF rates (0 at -1)."""
        q = x_at(self.dofs)  # (c,12)
        return np.einsum("cjk,cj->ck", self.W, q)

    def nodal(self, f_point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nodal loads ``(dofs (c*12,), values (c*12,))`` of point forces ``f_point (c,3)`` N (fixed DOFs dropped)."""
        vals = np.einsum("cjk,ck->cj", self.W, f_point).ravel()
        d = self.dofs.ravel()
        keep = d >= 0
        return d[keep], vals[keep]


def point_dampers(model, side, s_rail, arm_W, C_W, fast: bool | None = None, K_W=None) -> PointDampers:
    """:class:`PointDampers` of points on rail ``side (c,)`` at rail arc lengths ``s_rail (c,)`` m with lever arms
    ``arm_W = p - r_c (c,3)`` m (contact point minus the section centroid, equation 20), dampers ``C_W (c,3,3)``
    N s/m and optional stiffness Jacobians ``K_W (c,3,3)`` N/m. Points off the meshed rail must be removed by
    the caller.

    ``fast``: both rails in one pass and W by the compiled equation-22 kernel
    :func:`track_fe.dynamics._shape_nb.damper_W` (default when numba is available), or the numpy path (world shape
    matrices per rail); they agree to round-off (tests/test_rail_states.py). Measured 2026-12-17 in one process
    (benchmarks/bench_rail_states.py, 8 wheels, alternating blocks): numpy 295 us, compiled 50 us; in the coupled run's
    profile 0.87 -> 0.25 ms per step."""
    from track_fe.dynamics import _shape_nb  # numba: imported only when the dampers are built

    side = np.atleast_1d(np.asarray(side, np.int64))
    s = np.atleast_1d(np.asarray(s_rail, float))
    a = np.asarray(arm_W, float).reshape(-1, 3)
    C = np.asarray(C_W, float).reshape(-1, 3, 3)
    Kc = None if K_W is None else np.asarray(K_W, float).reshape(-1, 3, 3)
    c = s.shape[0]
    if fast is None:
        fast = _shape_nb.AVAILABLE
    if fast:
        if not _shape_nb.AVAILABLE:
            raise RuntimeError("point_dampers(fast=True) needs numba (pip install railcosim[fast])")
        if np.any((side != 0) & (side != 1)):
            raise ValueError(f"point_dampers: side must be 0 or 1, got {np.unique(side)}")

        fe, e, xi, _ = _locate_flat(model, side, s)  # the elements and xi of model.locate, both rails at once
        Lt, At, Dt = _rail_tables(model)
        W = np.empty((c, 12, 3))
        _shape_nb.damper_W(fe, xi, Lt, At, np.ascontiguousarray(a), W)
        return PointDampers(side * (1 << 32) + e, Dt[fe], W, C, Kc)
    mesh = model.mesh
    W = np.zeros((c, 12, 3))
    dofs = np.full((c, 12), -1, np.int64)
    key = np.zeros(c, np.int64)
    for sd in (0, 1):
        sel = np.flatnonzero(side == sd)
        if sel.size == 0:
            continue
        e, xi = model.locate(sd, s[sel])
        Nw = shape_matrix_W(xi, mesh.rail_L[sd, e], mesh.rail_A_e_W[sd, e])  # (m,6,12)
        ax = np.zeros((sel.size, 3, 3))  # [a]x: the moment a x f of the unit forces
        ai = a[sel]
        ax[:, 0, 1], ax[:, 0, 2] = -ai[:, 2], ai[:, 1]
        ax[:, 1, 0], ax[:, 1, 2] = ai[:, 2], -ai[:, 0]
        ax[:, 2, 0], ax[:, 2, 1] = -ai[:, 1], ai[:, 0]
        W[sel] = Nw[:, :3, :].transpose(0, 2, 1) + Nw[:, 3:, :].transpose(0, 2, 1) @ ax
        dofs[sel] = model.rail_dofs[sd, e]
        key[sel] = sd * (1 << 32) + e
    return PointDampers(key, dofs, W, C, Kc)


class InfluenceCache:
    """LRU cache of influence columns ``K_eff^{-1} E_k`` per rail node k (its 6 DOFs) for one factorization,
    stored transposed as rows in a pool ``(size, 6, n)`` (a (6,) @ (6, n) product is several times faster than
    (n, 6) @ (6,), and the compiled kernel reads the pool in place).

    ``solve(b) -> x`` solves with K_eff in the caller's (local) numbering; ``offset`` is subtracted from global
    DOF indices to get local ones (the active region's first DOF; 0 for the full model); ``n`` local size.
    Columns of DOFs outside [0, n) (fixed, or outside a region) are zero and their rows of U are dropped.
    Per node rather than per element: a wheel entering the next element needs only its new node (6 solves).
    ``size``: pool slots (default 64, fewer for large n: ~150 MB at most); it grows when one step needs more.
    """

    def __init__(self, solve: Callable[[np.ndarray], np.ndarray], n: int, offset: int = 0, size: int | None = None):
        self.solve, self.n, self.offset = solve, int(n), int(offset)
        self.size = int(size) if size is not None else int(min(64, max(24, 1.5e8 // (48 * max(self.n, 1)))))
        self.pool: np.ndarray | None = None
        self._slot: OrderedDict = OrderedDict()  # node key -> pool slot, least recently used first
        self._free: list[int] = []
        self.solves = 0

    def slots(self, keys: np.ndarray, dofs6: np.ndarray) -> np.ndarray:
        """Pool slots (k,) of the nodes ``keys (k,)`` (distinct; the largest DOF index of each node, unique among
        nodes with a free DOF) with global DOFs ``dofs6 (k,6)``; missing ones are solved for (6 solves each)."""
        k = keys.shape[0]
        if self.pool is None:
            self.size = max(self.size, k)
            self.pool = np.zeros((self.size, 6, self.n))
            self._free = list(range(self.size))
        elif k > self.size:  # one step needs more nodes than the pool holds: grow it
            grow = k - self.size
            self.pool = np.concatenate([self.pool, np.zeros((grow, 6, self.n))])
            self._free += list(range(self.size, k))
            self.size = k
        need = set(keys.tolist())
        out = np.empty(k, np.int64)
        for i, key in enumerate(keys.tolist()):
            sl = self._slot.get(key)
            if sl is not None:
                self._slot.move_to_end(key)
                out[i] = sl
                continue
            if self._free:
                sl = self._free.pop()
            else:  # evict the least recently used node that this step does not need
                old = next(kk for kk in self._slot if kk not in need)
                sl = self._slot.pop(old)
            G = self.pool[sl]
            G[:] = 0.0
            for j, dof in enumerate(dofs6[i].tolist()):
                loc = dof - self.offset
                if dof >= 0 and 0 <= loc < self.n:
                    e = np.zeros(self.n)
                    e[loc] = 1.0
                    G[j] = self.solve(e)
                    self.solves += 1
            self._slot[key] = sl
            out[i] = sl
        return out

    def local(self, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(local indices clipped to [0, n), mask of valid ones) of global ``dofs``."""
        loc = dofs - self.offset
        ok = (dofs >= 0) & (loc >= 0) & (loc < self.n)
        return np.where(ok, loc, 0), ok


def damper_matvec(d: PointDampers, cache: InfluenceCache, x: np.ndarray) -> np.ndarray:
    """``D_c x`` (local numbering, (n,)): the dampers' nodal forces for DOF rates x, sum_i E_i W_i C_i W_i^T E_i^T x."""
    loc, ok = cache.local(d.dofs)
    q = np.where(ok, x[loc], 0.0)  # (c,12)
    vp = np.einsum("cjk,cj->ck", d.W, q)
    g = np.einsum("cjk,ckl,cl->cj", d.W, d.C, vp)
    return np.bincount(loc[ok], g[ok], x.shape[0])


def woodbury_solve(b: np.ndarray, d: PointDampers, cache: InfluenceCache, c1: float,
                   fused: bool | None = None) -> np.ndarray:
    """Solve ``(K_eff + c1 D_c) x = b`` (local numbering) with ``cache.solve`` for K_eff (module docstring).

    With the node columns G_k = K_eff^{-1} E_k: ``U^T Z`` has the blocks ``W_i^T G_k[dofs_i] W_jk`` (k the two
    nodes of point j, W_jk its 6 rows of W_j) and the correction ``Z s = sum_k G_k (sum W_jk s_j)`` is one
    (6,) @ (6, n) product per distinct node. ``fused``: the compiled kernel (:mod:`track_fe.dynamics._damping_nb`;
    default when numba is available) or the numpy path; they agree to round-off."""
    from track_fe.dynamics import _damping_nb  # numba: imported only when a damped step is solved

    y = cache.solve(b)
    c = d.c
    if c == 0:
        return y
    loc, ok = cache.local(d.dofs)
    nd = d.dofs.reshape(c, 2, 6)
    keys, first, inv = np.unique(nd.max(axis=2).ravel(), return_index=True, return_inverse=True)
    slots = cache.slots(keys, nd.reshape(2 * c, 6)[first])
    slot = slots[inv.reshape(c, 2)]
    if fused is None:
        fused = _damping_nb.AVAILABLE
    if fused:
        if not _damping_nb.AVAILABLE:
            raise RuntimeError("woodbury_solve(fused=True) needs numba (pip install railcosim[fast])")
        return _damping_nb.woodbury_correct(y, cache.pool, slot, loc, ok, d.W, d.C, float(c1))
    Wm = np.where(ok[:, :, None], d.W, 0.0)  # rows of DOFs outside the system carry nothing
    pool = cache.pool
    # rows of every used node block at the DOFs of every point: R[k, i] = G_k[loc_i] (12,6)
    R = np.stack([pool[sl][:, loc] for sl in slots.tolist()]).transpose(0, 2, 3, 1)  # (nb, c, 12, 6)
    idx = inv.reshape(c, 2)
    Wj = Wm.reshape(c, 2, 6, 3)
    WmT = Wm.transpose(0, 2, 1)[None]  # (1, c_i, 3, 12)
    # UtZ[i, :, j, :] = sum_h W_i^T R[idx[j,h], i] W_j[h]
    blk = np.zeros((c, c, 3, 3))  # [j, i]
    for h in (0, 1):
        blk += WmT @ (R[idx[:, h]] @ Wj[:, h][:, None])  # (c_j, c_i, 3, 3)
    UtZ = blk.transpose(1, 2, 0, 3).reshape(3 * c, 3 * c)
    Dm = np.zeros((3 * c, 3 * c))
    for i in range(c):
        Dm[3 * i:3 * i + 3, 3 * i:3 * i + 3] = c1 * d.C[i]
    Uty = np.einsum("ial,ia->il", Wm, np.where(ok, y[loc], 0.0)).ravel()
    sv = np.linalg.solve(np.eye(3 * c) + Dm @ UtZ, Dm @ Uty).reshape(c, 3)
    zc = (Wj @ sv[:, None, :, None])[..., 0]  # (c, 2, 6): W_jh s_j
    z = np.zeros((keys.size, 6))
    np.add.at(z, idx.ravel(), zc.reshape(2 * c, 6))
    x = y.copy()
    for k in range(keys.size):
        x -= z[k] @ pool[slots[k]]
    return x
