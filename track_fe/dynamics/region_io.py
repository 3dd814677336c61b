"""Plain data and readers shared by the full-length and the active-region track integration.

* :class:`SparseLoad`: a load vector by its nonzeros (O(nnz) instead of O(n_free));
* :class:`ActiveState`: the Newmark state of a moving active region (region arrays, full views on demand);
* :func:`sparse_rail_loads` (equation 22), :func:`rail_displacement` (equation 10) for either state type,
  and :func:`interpolate_rail` (vehicle sub-steps inside a track step).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from track_fe.elements.shape import point_loads, point_state

__all__ = ["SparseLoad", "ActiveState", "sparse_rail_loads", "rail_displacement", "rail_states", "interpolate_rail",
           "locate_points", "gather_state", "outside_field"]


@dataclass(frozen=True)
class SparseLoad:
    """Load vector given by its nonzeros: global free-DOF indices ``dofs (m,)`` and values ``values (m,)`` (N, N m);
    repeated indices add up."""

    dofs: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class ActiveState:
    """Newmark state restricted to the region ``[lo, hi)`` of the free-DOF numbering, at time ``t`` (s).

    ``u_r, v_r, a_r (hi - lo,)`` m, m/s, m/s^2 (rad, rad/s, rad/s^2 for rotations); ``f_r`` the load at t on
    the region (N, N m). Outside the region the state is rest (or the quasi-static buffer field, not stored).
    """

    t: float
    lo: int
    hi: int
    n: int
    u_r: np.ndarray
    v_r: np.ndarray
    a_r: np.ndarray
    f_r: np.ndarray | None = None  # region load at t (the velocity form of the step needs f_n)
    load: object = field(default=None, repr=False, compare=False)  # the load object given at t
    #: quasi-static buffers next to the region (track_fe.dynamics.condensation.Condensed): their field u_o = -X u_b is
    #: part of the state's view, so observers just outside the region see the condensed response, not zero
    buffers: tuple = field(default=(), repr=False, compare=False)

    def _x(self, which: str) -> np.ndarray:
        if which == "u":
            return self.u_r
        if which == "v":
            return self.v_r
        if which == "a":
            return self.a_r
        raise ValueError(f"ActiveState: which must be 'u', 'v' or 'a', got {which!r}")

    def _full(self, which: str) -> np.ndarray:
        out = np.zeros(self.n)
        x = self._x(which)
        for b in self.buffers:
            out[b.o_lo : b.o_hi] = outside_field(b, x)
        out[self.lo : self.hi] = x
        return out

    @property
    def u(self) -> np.ndarray:
        """Full-length displacements (n,) (O(n) copy; buffers' quasi-static field included, zero beyond)."""
        return self._full("u")

    @property
    def v(self) -> np.ndarray:
        return self._full("v")

    @property
    def a(self) -> np.ndarray:
        return self._full("a")

    def gather(self, dofs: np.ndarray, which: str = "u") -> np.ndarray:
        """Values of ``u``/``v``/``a`` at global free-DOF indices ``dofs`` (any shape): the region's own values,
        the quasi-static buffer field next to it, 0 beyond and for -1 (fixed). O(len(dofs) x boundary DOFs)."""
        x = self._x(which)
        d = np.asarray(dofs)
        inside = (d >= self.lo) & (d < self.hi)
        if inside.all():
            # the per-step case (wheels and observers inside the region): one gather, no buffer search
            return x[d - self.lo]
        out = np.where(inside, x[np.clip(d - self.lo, 0, x.size - 1)], 0.0)
        for b in self.buffers:
            sel = (d >= b.o_lo) & (d < b.o_hi)
            if sel.any() and b.cols.size:
                out[sel] = -np.einsum("ij,j->i", b.X[d[sel] - b.o_lo], x[b.cols])
        return out


def outside_field(cond, x_region: np.ndarray) -> np.ndarray:
    """:meth:`track_fe.dynamics.condensation.Condensed.outside` (``u_o = -X u_b``, (n_o,)) without BLAS: its (n_o, nb)
    matrix-vector product wakes OpenBLAS's threads, which then spin for ~0.1 s on the shared 2-core machine and
    slowed every following step of a region by 25 %; einsum's C loop gives the same sums to round-off."""
    if cond.cols.size == 0:
        return np.zeros(cond.o_hi - cond.o_lo)
    return -np.einsum("ij,j->i", cond.X, x_region[cond.cols])


def gather_state(state, dofs: np.ndarray, which: str = "u") -> np.ndarray:
    """Values of ``u``/``v``/``a`` (m, rad, or their rates) at global free-DOF indices ``dofs`` (any shape; -1 =
    fixed reads 0) of an :class:`ActiveState` (O(len(dofs)), see :meth:`ActiveState.gather`) or of any state with
    full (n,) arrays (e.g. :class:`track_fe.dynamics.newmark.NewmarkState`)."""
    if isinstance(state, ActiveState):
        return state.gather(dofs, which)
    x = np.asarray(getattr(state, which))
    d = np.asarray(dofs)
    return np.where(d >= 0, x[np.maximum(d, 0)], 0.0)


def locate_points(model, side, s_rail) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rail element ``e (m,)``, natural coordinate ``xi (m,)`` (-) and on-rail flag ``(m,)`` of points on rail
    ``side`` (int or (m,) int) at rail arc lengths ``s_rail (m,)`` (m): :meth:`TrackModel.locate` and
    :meth:`TrackModel.on_rail` for both rails in one vectorized pass (same element choice, same xi)."""
    _, e, xi, on = _locate_flat(model, side, s_rail)
    return e, xi, on


def _locate_flat(model, side, s_rail):
    """:func:`locate_points` plus the flat element index ``side * ne + e`` into the (2 * ne, ...) views of the rail
    tables (one-axis gathers: a few points cost per numpy call, and 2-axis fancy indexing costs 3x more)."""
    s = s_rail if isinstance(s_rail, np.ndarray) and s_rail.ndim == 1 and s_rail.dtype == np.float64 else (
        np.atleast_1d(np.asarray(s_rail, dtype=float)))
    sd = np.asarray(side)
    if sd.shape != s.shape:
        sd = np.broadcast_to(sd, s.shape)
    mesh = model.mesh
    si, sj = mesh.rail_s_i, mesh.rail_s_j  # (2, ne) m
    ne = si.shape[1]
    # the binary search of locate() against each rail's table, then the one of the point's side
    e = np.where(sd == 0, np.searchsorted(si[0], s, side="right"), np.searchsorted(si[1], s, side="right")) - 1
    e = np.minimum(np.maximum(e, 0), ne - 1)
    fe = sd * ne + e
    s_i = si.ravel()[fe]
    xi = (s - s_i) / (sj.ravel()[fe] - s_i)
    on = (s >= si[:, 0][sd]) & (s <= sj[:, ne - 1][sd])
    return fe, e, xi, on


def _rail_tables(model):
    """Flat (2 * ne, ...) views of the rail element tables: L (m), A_e_W, rail DOFs (see :func:`_locate_flat`)."""
    mesh = model.mesh
    return mesh.rail_L.ravel(), mesh.rail_A_e_W.reshape(-1, 3, 3), model.rail_dofs.reshape(-1, 12)


def sparse_rail_loads(model, side, s_rail, f_e_W, n_e_W) -> SparseLoad:
    """Equation 22 as a :class:`SparseLoad`: equivalent forces ``f_e_W (m,3)`` N and moments ``n_e_W (m,3)`` N m at
    the rail centroid of rail ``side`` (int or (m,)) at rail arc lengths ``s_rail (m,)`` m. Off-rail points ignored.

    Entries in point order (12 per point, fixed DOFs left out); repeated DOFs add up in that order."""
    f_e = np.asarray(f_e_W, dtype=float)
    n_e = np.asarray(n_e_W, dtype=float)
    if f_e.ndim != 2 or n_e.ndim != 2:
        f_e, n_e = np.atleast_2d(f_e), np.atleast_2d(n_e)
    fe, _, xi, on = _locate_flat(model, side, s_rail)
    if not on.all():
        if not on.any():
            return SparseLoad(np.zeros(0, np.int64), np.zeros(0))
        fe, xi, f_e, n_e = fe[on], xi[on], f_e[on], n_e[on]
    L, A, dofs = _rail_tables(model)
    q = point_loads(xi, L[fe], A[fe], f_e, n_e)
    d = dofs[fe]
    keep = d >= 0
    if keep.all():
        return SparseLoad(d.ravel(), q.ravel())
    return SparseLoad(d[keep], q[keep])


def rail_displacement(model, side: int, s_rail, state, which: str = "u") -> tuple[np.ndarray, np.ndarray]:
    """Equation 10 for a :class:`ActiveState` (O(m), no full-length vector) or any state with full arrays:
    rail centroid displacement (m,3) m and rotation (m,3) rad (or their rates, ``which="v"``) at ``s_rail (m,)``."""
    s = np.atleast_1d(np.asarray(s_rail, dtype=float))
    e, xi = model.locate(side, s)
    q = gather_state(state, model.rail_dofs[side, e], which)
    mesh = model.mesh
    st = point_state(xi, mesh.rail_L[side, e], mesh.rail_A_e_W[side, e], q)
    return st[:, :3], st[:, 3:]


def _state_vector(state, which: str):
    """(x, lo): the vector of ``u``/``v``/``a`` and the global DOF index of its first entry (a region's own array,
    or a full state's array at 0)."""
    if isinstance(state, ActiveState):
        return state._x(which), state.lo
    if which not in ("u", "v", "a"):
        raise ValueError(f"rail state: which must be 'u', 'v' or 'a', got {which!r}")
    return np.asarray(getattr(state, which), dtype=np.float64), 0


def rail_states(model, side, s_rail, state, which: tuple[str, ...] = ("u",), fast: bool | None = None) -> np.ndarray:
    """Equation 10 at points on both rails in one pass: ``(len(which), m, 6)`` = ``[u_W, theta_W]`` (m, rad; or
    their rates) of the rail centroid for each of ``which`` (1 or 2 of "u", "v", "a") at rail ``side`` (int or
    (m,) int, 0 or 1) and rail arc lengths ``s_rail (m,)`` m; zero off the meshed rail (the track beyond the model
    is rigid). Works with :class:`ActiveState` (DOFs outside the region read the buffers' field, as
    :func:`gather_state`) and full states.

    Replaces one :func:`rail_displacement` call per side and state vector (the reply of a coupled track step made
    6, ~140 us each in numpy small-array overhead). ``fast``: the compiled kernel of :mod:`track_fe.dynamics._shape_nb`
    (default when numba is available; gathers, rotates and applies the shape functions for all points and vectors
    in one call) or the numpy path (:func:`track_fe.elements.shape.point_state` on the gathered values, one call per
    vector); they agree to round-off (tests/test_rail_states.py).

    Measured 2026-12-17, benchmarks/bench_rail_states.py (alternating blocks in one process, shared 2-core machine
    at load ~3.4; rail_state at 88 stations with u and v plus observe at 2 x 2 points): per-side calls 736 us,
    this numpy path 351 us (0.48), compiled 78 us (0.11). In the coupled run (suburban-short, 0.05 s, 500 macro
    steps, cProfile of the track thread, HEAD and this change run alternately) the reply's readers (_by_side)
    went from 2.3 to 0.4 ms per macro step; without the profiler (0.1 s, 1000 macro steps, in-process, three
    alternating pairs, load ~1) the track participant went from 5.1-5.8 to 3.95-3.99 ms per macro step (this and
    the compiled contact-damper W of contact_damping.point_dampers)."""
    from track_fe.dynamics import _shape_nb  # numba: imported only when the rails are read

    if len(which) not in (1, 2):
        raise ValueError(f"rail_states: 1 or 2 state vectors, got {which!r}")
    fe, _, xi, on = _locate_flat(model, side, s_rail)
    k, m = len(which), fe.shape[0]
    out = np.empty((k, m, 6))
    if m == 0:
        return out
    Lt, At, Dt = _rail_tables(model)
    if fast is None:
        fast = _shape_nb.AVAILABLE
    if fast and not _shape_nb.AVAILABLE:
        raise RuntimeError("rail_states(fast=True) needs numba (pip install railcosim[fast])")
    xs = [_state_vector(state, w) for w in which]
    if fast:
        (x0, lo), x1 = xs[0], xs[-1][0]
        if not _shape_nb.rail_states_gather(fe, xi, Lt, At, Dt, lo, x0, x1, k, out):
            # a point outside the region: gather with the buffers' quasi-static field, then the same kernel
            d = Dt[fe]
            q = np.stack([gather_state(state, d, w) for w in which])
            _shape_nb.rail_states_q(fe, xi, Lt, At, q, out)
    else:
        d = Dt[fe]
        L, A = Lt[fe], At[fe]
        for i, w in enumerate(which):
            out[i] = point_state(xi, L, A, gather_state(state, d, w))
    if not on.all():
        out[:, ~on] = 0.0
    return out


def interpolate_rail(model, side: int, s_rail, state0, state1, t: float):
    """Rail centroid state at a time t in [state0.t, state1.t] (multi-rate coupling: the vehicle's sub-steps
    inside one track step), consistent with the trapezoidal rule, whose acceleration over a step is the constant
    (a0 + a1)/2: ``u(tau) = u0 + v0 tau + (a0 + a1) tau^2 / 4``, ``v(tau) = v0 + (a0 + a1) tau / 2``.

    Returns ``(u_W, theta_W, v_W, omega_W)``, each (m,3), at rail arc lengths ``s_rail (m,)`` (m); works with
    :class:`ActiveState` and full Newmark states.
    """
    tau = float(t) - state0.t
    h = state1.t - state0.t
    if not (-1e-12 <= tau <= h + 1e-12):
        raise ValueError(f"interpolate_rail: t = {t} outside [{state0.t}, {state1.t}]")
    u0, th0 = rail_displacement(model, side, s_rail, state0, "u")
    v0, om0 = rail_displacement(model, side, s_rail, state0, "v")
    a0, al0 = rail_displacement(model, side, s_rail, state0, "a")
    a1, al1 = rail_displacement(model, side, s_rail, state1, "a")
    abar, albar = 0.5 * (a0 + a1), 0.5 * (al0 + al1)
    return (u0 + v0 * tau + 0.5 * abar * tau**2, th0 + om0 * tau + 0.5 * albar * tau**2,
            v0 + abar * tau, om0 + albar * tau)

