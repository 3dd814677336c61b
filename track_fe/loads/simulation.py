"""The FE track as a steppable simulation object (paper sections 2-3.3): built once, stepped under contact loads.

:class:`TrackSimulation` builds the geometry, mesh, model and the ``[track.integration]`` integrator (full-length
Newmark or the moving active region, :mod:`track_fe.dynamics.integration`) once and keeps the state:

* ``start(loads, t0)``: static equilibrium ``K u = f(loads)`` (velocities, accelerations zero: no start-up
  transient; with the active region: the region's equilibrium with its condensed buffers).
* ``step_to(t_end, loads_at)``: trapezoidal steps of the integrator's ``dt`` to ``t_end``; step n uses the loads
  ``loads_at(t0 + n dt)`` at its end time (the rule also uses the loads at its start, kept from the step before).
  Time is ``t0 + n dt`` with an integer step counter (no accumulated round-off).
* Loads (:class:`RailLoads`): per contact point the rail side, rail arc length, point on the rail surface and
  force ON the rail. Equation 20 per point: ``f_e = f``, ``n_e = (p - r_c) x f`` with ``r_c`` the rail centroid
  of that point's own section (including irregularities, equation 11; without the elastic displacement: linear
  theory), so the points of one wheel add up to equation 20 of the wheel; equation 22 turns them into nodal loads
  (:func:`track_fe.dynamics.active_region.sparse_rail_loads`). Inactive points and points off the meshed rail carry no
  load.
* The active region is moved by the loads themselves (the integrator reads the arc-length extent of the nodal
  loads); when every force is zero it follows the contact points' arc lengths instead.
* Readers: ``rail_state`` (equation 10 with rates), ``rail_position`` (equation 11), ``observe`` (vertical =
  world z and lateral = z x xi_r rail displacements, the paper's section 4.2 directions).
* ``checkpoint()``/``restore(cp)``: the integrator state, the step counter, the last loads and the active region
  (region, factorization cache and counters); a step repeated after ``restore`` is bit-for-bit the same.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from track_fe.dynamics.active_region import ActiveRegionIntegrator
from track_fe.dynamics.contact_damping import point_dampers
from track_fe.dynamics.integration import IntegrationConfig, make_integrator
from track_fe.dynamics.region_io import SparseLoad, _locate_flat, _rail_tables, rail_states
from track_fe.elements.shape import point_loads
from track_fe.geometry.centroid_table import CentroidTable
from track_fe.loads.rail_loads import RailLoads
from track_fe.loads.transfer import RailSectionState, deformed_rail
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model

__all__ = ["TrackSimulation", "TrackCheckpoint", "vertical_lateral", "replace_window"]

_Z = np.array([0.0, 0.0, 1.0])
_C1, _C2 = np.array([1, 2, 0]), np.array([2, 0, 1])  # cyclic index shifts of the cross product


def lateral_directions(xi_W: np.ndarray) -> np.ndarray:
    """Paper section 4.2 lateral direction z x xi_r (...,3), normalized, to the left of the running direction, of
    the rail tangents ``xi_W (...,3)``."""
    lat = np.cross(_Z, xi_W)
    return lat / np.linalg.norm(lat, axis=-1, keepdims=True)


def vertical_lateral(vec_W: np.ndarray, xi_W: np.ndarray, lat_W: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Paper section 4.2 directions: vertical = world z, lateral = z x xi_r (normalized, to the left of the
    running direction). ``vec_W (...,3)``, ``xi_W (...,3)`` rail tangents (or their ``lat_W`` =
    :func:`lateral_directions`, when already known); returns the two components (...)."""
    lat = lateral_directions(xi_W) if lat_W is None else lat_W
    return vec_W[..., 2], np.sum(vec_W * lat, axis=-1)


@dataclass(frozen=True)
class TrackCheckpoint:
    """Everything :meth:`TrackSimulation.restore` needs (opaque to users; references to immutable arrays)."""

    n_steps: int
    t0: float
    state: Any
    loads: RailLoads | None
    s_range: tuple[float, float] | None
    integrator: dict


def _snapshot(impl) -> dict:
    """Shallow copy of an integrator's attributes (the containers it mutates in place are copied)."""
    out = {}
    for name, val in vars(impl).items():
        if isinstance(val, OrderedDict):
            out[name] = OrderedDict(val)
        elif isinstance(val, dict):
            out[name] = dict(val)
        elif isinstance(val, list):
            out[name] = list(val)
        else:
            out[name] = val
    return out


class TrackSimulation:
    """The FE track of a :class:`track_fe.config.TrackConfig`, steppable under contact loads (module docstring).

    Args:
        track_cfg: the ``[track]`` configuration (geometry, structure, irregularities, integration).
        integration: overrides ``track_cfg.integration`` (:class:`track_fe.dynamics.integration.IntegrationConfig`).
        observation_points: centreline arc lengths (m) read by :meth:`observe` without arguments.
        geometry, mesh, model: already built parts of the same configuration (to share them between runs).
    """

    def __init__(self, track_cfg, integration=None, *, observation_points: Sequence[float] = (),
                 geometry=None, mesh=None, model=None):
        self.cfg = track_cfg
        icfg = integration if integration is not None else getattr(track_cfg, "integration", None)
        self.integration = IntegrationConfig() if icfg is None else icfg
        self.geometry = track_cfg.build_geometry() if geometry is None else geometry
        self.mesh = build_mesh(track_cfg.structure, self.geometry) if mesh is None else mesh
        self.model = build_model(self.mesh) if model is None else model
        self.integrator = make_integrator(self.model, self.integration)
        # the integrator as built: start() returns to it, so that a run does not depend on earlier runs
        # (active region length, factorization cache)
        self._pristine = _snapshot(self.integrator.impl)
        self.dt = float(self.integrator.dt)
        self._centroids = None  # CentroidTable, built on first use
        self.observation_points = np.asarray(observation_points, dtype=float).reshape(-1)
        self._obs_cache: dict[tuple, tuple] = {}  # points -> (s_rail, xi, sides, lateral directions)
        if self.observation_points.size:
            self._observation_setup(self.observation_points)
        self._t0 = 0.0
        self._n = 0
        self._state = None
        self._loads: RailLoads | None = None
        self._s_range: tuple[float, float] | None = None

    # ------------------------------------------------------------------------------------------------ basics
    @property
    def t(self) -> float:
        """Current simulated time (s): ``t0 + n dt``."""
        return self._t0 + self._n * self.dt

    @property
    def n_steps(self) -> int:
        """Steps taken since :meth:`start`."""
        return self._n

    @property
    def state(self):
        """The integrator state (``NewmarkState`` or ``ActiveState``) at :attr:`t`."""
        if self._state is None:
            raise RuntimeError("TrackSimulation: call start(loads) first")
        return self._state

    @property
    def loads(self) -> RailLoads | None:
        """The loads at :attr:`t` (the last ones applied)."""
        return self._loads

    @property
    def info(self) -> dict:
        """Model size and the integrator's counters (active region moves, factorizations ...)."""
        out = {"n_dofs": self.model.n_dofs, "method": self.integration.method, "dt": self.dt, "n_steps": self._n}
        out.update(getattr(self.integrator.impl, "info", {}) or {})
        return out

    def rail_range(self, side: int) -> tuple[float, float]:
        """Rail arc-length range (m) of the meshed rail ``side``."""
        return float(self.mesh.rail_s_i[side, 0]), float(self.mesh.rail_s_j[side, -1])

    # ------------------------------------------------------------------------------------------------- loads
    def centroid(self, side, s_rail) -> np.ndarray:
        """(n,3) rail centroid (m) of the rail section at ``s_rail (n,)`` m (side int or (n,)), irregularities
        included (equation 11, design + irregularity, no elastic displacement): the reference of equation 20.
        From a :class:`track_fe.geometry.centroid_table.CentroidTable` (cubic, error < 5e-6 m); extrapolated off the
        meshed rail (where no load acts)."""
        if self._centroids is None:
            self._centroids = CentroidTable(self.geometry, [self.rail_range(0), self.rail_range(1)])
        return self._centroids(side, s_rail)

    def nodal_load(self, loads: RailLoads) -> SparseLoad:
        """Equations 20 (per point, about its own section's centroid) and 22: the load as a ``SparseLoad``."""
        act = loads.active
        if not act.any():
            return SparseLoad(np.zeros(0, np.int64), np.zeros(0))
        if act.all():
            side, s, p, f = loads.side, loads.s_rail, loads.p_contact_W, loads.f_W
        else:
            side, s, p, f = loads.side[act], loads.s_rail[act], loads.p_contact_W[act], loads.f_W[act]
        d, q, on = self.point_nodal_loads(side, s, p, f)
        keep = (d >= 0) & on[:, None]
        if keep.all():
            return SparseLoad(d.ravel(), q.ravel())
        return SparseLoad(d[keep], q[keep])

    def point_nodal_loads(self, side, s_rail, p_contact_W, f_W) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Equations 20 and 22 per contact point, for any number of points (e.g. many steps at once):
        free DOFs ``(m,12)`` (-1 fixed) of the rail element under each point, their nodal loads ``(m,12)`` N, N m,
        and the on-rail flag ``(m,)`` (off-rail points carry no load). Element-wise arithmetic throughout
        (:func:`track_fe.elements.shape.point_loads`), so each point's values do not depend on the batch:
        :meth:`nodal_load` is this for the active points of one step, entries of on-rail points with free DOFs."""
        a = p_contact_W - self.centroid(side, s_rail)
        # n_e = a x f, component k = a_(k+1) f_(k+2) - a_(k+2) f_(k+1) (np.cross costs more for a few points)
        n_e = a[:, _C1] * f_W[:, _C2] - a[:, _C2] * f_W[:, _C1]
        fe, _, xi, on = _locate_flat(self.model, side, s_rail)
        L, A, dofs = _rail_tables(self.model)
        return dofs[fe], point_loads(xi, L[fe], A[fe], f_W, n_e), on

    def _points_range(self, loads: RailLoads) -> tuple[float, float] | None:
        """Centreline arc-length extent (m) of the contact points on the mesh (active ones if any)."""
        sel = loads.active if loads.active.any() else np.ones(loads.n, bool)
        s_c = []
        for sd in (0, 1):
            m = sel & (loads.side == sd)
            m &= self.model.on_rail(sd, loads.s_rail)
            if m.any():
                s_c.append(np.atleast_1d(self.geometry.s_from_rail(sd, loads.s_rail[m])))
        if not s_c:
            return None
        s_c = np.concatenate(s_c)
        return float(s_c.min()), float(s_c.max())

    # --------------------------------------------------------------------------------------------- stepping
    def start(self, loads: RailLoads, t0: float = 0.0) -> None:
        """Static equilibrium under ``loads`` at time ``t0`` (s); velocities and accelerations zero. The
        integrator returns to its state as built (a restarted simulation repeats a fresh one bit for bit)."""
        if not math.isfinite(t0):
            raise ValueError(f"TrackSimulation.start: t0 = {t0!r} must be finite")
        f0 = self.nodal_load(loads)
        impl = self.integrator.impl
        for name, val in _snapshot_restore(self._pristine).items():
            setattr(impl, name, val)
        if isinstance(impl, ActiveRegionIntegrator) and not np.any(f0.values != 0.0):
            rng = self._points_range(loads)
            if rng is None:
                raise ValueError("TrackSimulation.start: no contact point on the meshed rail, so the active region "
                                 "cannot be placed; give at least one point (zero force is fine).")
            state = impl.initial_state(f0, t0=t0, s_range=rng)
            self._s_range = rng
        else:
            state = self.integrator.initial_state(f0, t0=t0, static=True)
        self._t0, self._n, self._state, self._loads = float(t0), 0, state, loads

    def _dampers(self, loads: RailLoads):
        """(loads with the explicit part ``f_W + c_W v_ref_W [+ k_W u_ref_W]``, PointDampers of the active points
        on the meshed rail with a nonzero c_W or k_W) or (loads, None) without dampers and stiffness
        (:mod:`track_fe.dynamics.contact_damping`)."""
        k_W = getattr(loads, "k_W", None)
        if loads.c_W is None and k_W is None:
            return loads, None

        c_W = loads.c_W if loads.c_W is not None else np.zeros((loads.n, 3, 3))
        nz = np.any(c_W != 0.0, axis=(1, 2))
        if k_W is not None:
            nz |= np.any(k_W != 0.0, axis=(1, 2))
        sel = loads.active & nz
        for sd in (0, 1):
            m = sel & (loads.side == sd)
            if m.any():
                sel[m] = self.model.on_rail(sd, loads.s_rail[m])
        if not sel.any():
            return loads, None
        f = loads.f_W.copy()
        if loads.c_W is not None:
            f[sel] += np.einsum("cij,cj->ci", c_W[sel], loads.v_ref_W[sel])
        if k_W is not None:
            f[sel] += np.einsum("cij,cj->ci", k_W[sel], loads.u_ref_W[sel])
        side, s = loads.side[sel], loads.s_rail[sel]
        arm = loads.p_contact_W[sel] - self.centroid(side, s)
        eff = RailLoads.trusted(loads.side, loads.s_rail, loads.p_contact_W, f, loads.active)
        return eff, point_dampers(self.model, side, s, arm, c_W[sel], K_W=None if k_W is None else k_W[sel])

    def step(self, loads_next: RailLoads, nodal: SparseLoad | None = None) -> None:
        """One step of ``dt`` under ``loads_next`` at ``t + dt`` (with its implicit contact dampers, if any).

        ``nodal``: ``nodal_load(loads_next)`` when the caller has it already (run_recorded forms the loads of
        many steps at once, :meth:`point_nodal_loads`); ignored when the loads carry dampers."""
        state = self.state
        loads_eff, damper = self._dampers(loads_next)
        f = self.nodal_load(loads_eff) if nodal is None or damper is not None else nodal
        impl = self.integrator.impl
        if isinstance(impl, ActiveRegionIntegrator) and not np.any(f.values != 0.0):
            # no force: let the region follow the (unloaded) contact points, else keep it; a sample without any
            # active point (all wheels off the rails for a step: its slots' positions are not contact points) keeps it
            rng = (self._points_range(loads_next) if loads_next.active.any() else None) or self._s_range
            state = impl.step(state, f, s_range=rng, damper=damper)
            self._s_range = rng
        else:
            state = self.integrator.step(state, f, damper=damper)
        self._state, self._loads = state, loads_next
        self._n += 1

    def steps_until(self, t_end: float) -> int:
        """Number of steps from :attr:`t` to ``t_end`` (s); ValueError unless t_end - t is a whole number of
        steps (to 1e-6 dt)."""
        k = (float(t_end) - self._t0) / self.dt
        n_end = int(round(k))
        if not math.isfinite(k) or abs(k - n_end) > 1e-6 or n_end < self._n:
            raise ValueError(f"TrackSimulation: t_end = {t_end!r} s is not t0 + n dt with n >= {self._n} "
                             f"(t0 = {self._t0} s, dt = {self.dt} s)")
        return n_end - self._n

    def step_to(self, t_end: float, loads_at: Callable[[float], RailLoads]) -> int:
        """Advance to ``t_end`` (s) in steps of dt; step n uses ``loads_at(t0 + n dt)``. Returns the step count."""
        k = self.steps_until(t_end)
        for _ in range(k):
            self.step(loads_at(self._t0 + (self._n + 1) * self.dt))
        return k

    # ------------------------------------------------------------------------------------------ checkpoints
    def checkpoint(self) -> TrackCheckpoint:
        """The current state (cheap: references to immutable arrays, a shallow copy of the integrator)."""
        return TrackCheckpoint(self._n, self._t0, self._state, self._loads, self._s_range,
                               _snapshot(self.integrator.impl))

    def restore(self, cp: TrackCheckpoint) -> None:
        """Return exactly to ``cp``: the next steps repeat bit for bit."""
        self._n, self._t0, self._state, self._loads, self._s_range = cp.n_steps, cp.t0, cp.state, cp.loads, cp.s_range
        impl = self.integrator.impl
        for name, val in _snapshot_restore(cp.integrator).items():
            setattr(impl, name, val)

    def set_state(self, state) -> None:
        """Replace the integrator state (a ``NewmarkState`` for method "full", an ``ActiveState`` of the current
        region for "active"); for tests and hand-made initial conditions. The time stays :attr:`t`."""
        self._state = state

    # ----------------------------------------------------------------------------------------------- readers
    def _by_side(self, side, s_rail, which: tuple[str, ...]):
        # both rails and all requested state vectors in one pass (region_io.rail_states: one compiled call, or the
        # numpy path); it was one region_io.rail_displacement call per side and vector (6 per coupled reply)
        s = np.atleast_1d(np.asarray(s_rail, dtype=float))
        sd = np.broadcast_to(np.asarray(side), s.shape)
        if np.any((sd != 0) & (sd != 1)):
            raise ValueError(f"rail state: side must be 0 or 1, got {np.unique(sd)}")
        st = rail_states(self.model, sd, s, self.state, which)  # (k, m, 6), zero off the rail
        out = st.reshape(st.shape[0], s.size, 2, 3).transpose(0, 2, 1, 3).reshape(2 * st.shape[0], s.size, 3)
        return s, sd, out

    def rail_displacement(self, side, s_rail) -> tuple[np.ndarray, np.ndarray]:
        """Equation 10 without rates (cheaper): rail centroid displacement ``u_W (k,3)`` m and rotation
        ``theta_W (k,3)`` rad at stations ``(side, s_rail)`` (side int or (k,)); zero off the meshed rail."""
        _, _, out = self._by_side(side, s_rail, ("u",))
        return out[0], out[1]

    def rail_state(self, side, s_rail) -> RailSectionState:
        """Equation 10 at the current time: rail centroid ``u_W``, ``theta_W``, ``v_W``, ``omega_W`` at the
        stations ``(side, s_rail)`` (side int or (k,) int, s_rail float or (k,) m) -> (3,) or (k,3) each.

        Stations off the meshed rail read zero (the track beyond the model is taken as rigid)."""
        s, sd, out = self._by_side(side, s_rail, ("u", "v"))
        if np.ndim(s_rail) == 0:
            return RailSectionState(int(sd[0]), float(s[0]), out[0, 0], out[1, 0], out[2, 0], out[3, 0])
        side_out = int(side) if np.ndim(side) == 0 else np.asarray(sd).copy()
        return RailSectionState(side_out, s, out[0], out[1], out[2], out[3])

    def rail_position(self, side: int, s, *, irregular: bool = True):
        """Equation 11 at centreline arc lengths ``s`` (m) via :func:`track_fe.loads.transfer.deformed_rail`:
        ``(r_head_W (m,3) m, A_rail_W (m,3,3), RailPose, RailSectionState)``."""
        st = self.state
        return deformed_rail(self.geometry, self.model, side, s, st.u, st.v, irregular=irregular)

    def _observation_setup(self, points: np.ndarray) -> tuple:
        """(s_rail (2,p) m, xi (2,p,3)) of the rails at the centreline arc lengths ``points (p,)`` m."""
        return self._observation_terms(points)[:2]

    def _observation_terms(self, points: np.ndarray) -> tuple:
        """:meth:`_observation_setup` plus the sides (2p,) and lateral directions (2,p,3) of :meth:`observe`,
        computed once per point set."""
        key = tuple(float(x) for x in points)
        hit = self._obs_cache.get(key)
        if hit is not None:
            return hit
        lo, hi = float(self.mesh.sleeper_s[0]), float(self.mesh.sleeper_s[-1])
        bad = points[(points < lo) | (points > hi)]
        if bad.size:
            raise ValueError(f"observation points {bad.tolist()} m lie outside the meshed track [{lo:g}, {hi:g}] m")
        s_rail = np.stack([np.atleast_1d(self.geometry.s_rail(sd, points)) for sd in (0, 1)])  # (2,p)
        xi = np.stack([np.asarray(self.geometry.rail(sd, points, irregular=False).A_rail_W).reshape(-1, 3, 3)[:, :, 0]
                       for sd in (0, 1)])  # (2,p,3)
        hit = self._obs_cache[key] = (s_rail, xi, np.repeat([0, 1], points.size), lateral_directions(xi))
        return hit

    def observe(self, points: Sequence[float] | None = None) -> dict[str, np.ndarray]:
        """Rail displacements at centreline arc lengths ``points`` (m; default the constructor's
        ``observation_points``): ``{"t": () s, "s": (p,) m, "s_rail": (p,2) m, "u_W": (p,2,3) m,
        "vertical": (p,2) m, "lateral": (p,2) m}``, index 1 the side (0 left, 1 right); vertical = world z,
        lateral = z x xi_r (section 4.2)."""
        pts = self.observation_points if points is None else np.asarray(points, dtype=float).reshape(-1)
        s_rail, xi, sides, lat_W = self._observation_terms(pts)
        u = self.rail_displacement(sides, s_rail.ravel())[0].reshape(2, pts.size, 3)
        vert, lat = vertical_lateral(u, xi, lat_W)
        return {"t": np.array(self.t), "s": pts.copy(), "s_rail": s_rail.T.copy(), "u_W": u.transpose(1, 0, 2),
                "vertical": vert.T, "lateral": lat.T}


def _snapshot_restore(snap: dict) -> dict:
    # copy again so that the checkpoint stays valid for further restores
    return {k: (OrderedDict(v) if isinstance(v, OrderedDict) else dict(v) if isinstance(v, dict)
                else list(v) if isinstance(v, list) else v) for k, v in snap.items()}


def replace_window(track_cfg, s_start: float, s_end: float):
    """``track_cfg`` with the geometry window ``[s_start, s_end]`` (m, centreline)."""
    return dataclasses.replace(track_cfg, geometry=dataclasses.replace(track_cfg.geometry, s_start=s_start,
                                                                          s_end=s_end))
