"""The FE track under a recorded contact-load history: the paper's realistic loading (sections 3.2-3.3).

A :class:`LoadHistory` holds the wheel-rail contact loads at ``m`` sample times for ``k`` contact-point slots
(padded: e.g. the contact-patch slots of every wheel, ``contact.slots``, with an ``active`` flag; equations
20-22 take any number of points per rail and wheel). :func:`run_recorded` integrates the
FE track (:class:`track_fe.loads.simulation.TrackSimulation`, the ``[track.integration]`` method and step) loaded by it,
starting from the static equilibrium under the first sample, and records the rail displacements at observation
points and under every wheel, and the peak forces of the pads and ballast springs near the wheels
(:class:`track_fe.analyses.spring_forces.SpringForcePeaks`, in ``summary["peak_spring_force_N"]``).

Loads between samples (track step != sample step): **linear interpolation in time of each slot's quantities**
(``s_rail``, ``p_contact_W``, ``f_W``; ``x0 + w (x1 - x0)``, w = (t - t_j) / (t_j+1 - t_j)), i.e. a contact point
moves linearly along the rail between samples (the same rule and arithmetic as ``cosim.fields.LoadField``, so a
replay through the co-simulation's track participant gives the same bits when inactive slots carry zero force).
A slot active at only one of the two samples keeps that sample's position and its force ramps linearly from/to
zero. At a sample time the sample is used exactly (bit for bit). ``interpolation="hold"`` instead keeps sample j
over [t_j, t_j+1) (zero-order hold, for a vehicle that evaluates contact once per step at the step start).
Track times are ``t[0] + n dt``, up to the last one not beyond ``t[-1]``.

:func:`history_from_simplified` expresses the EN 1991-2 moving loads of :mod:`track_fe.analyses.simplified` as a
LoadHistory (each wheel one point at the rail centroid, so n_e = 0 as in equation 21): ``run_recorded`` on it
reproduces ``run_simplified`` to round-off, an independent cross-check of both load paths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from railcore.strict import ConfigError
from track_fe.analyses.recorded_outputs import write_recorded_outputs
from track_fe.analyses.simplified import vehicle_range, wheel_loads
from track_fe.analyses.spring_forces import SpringForcePeaks
from track_fe.dynamics.region_io import SparseLoad, _locate_flat, _rail_tables, gather_state, locate_points
from track_fe.elements.shape import _local_N, point_state, shape_matrix_W
from track_fe.geometry.centroid_table import CentroidTable
from track_fe.loads.load_history import LoadHistory
from track_fe.loads.rail_loads import RailLoads
from track_fe.loads.simulation import TrackSimulation, vertical_lateral
from track_fe.mesh.track_mesh import build_mesh

#: SpringForcePeaks is re-exported (run_recorded records it; it lives in track_fe.analyses.spring_forces)
__all__ = ["PAPER_OBSERVATION_POINTS", "RecordedResult", "SpringForcePeaks", "history_from_simplified",
           "run_recorded"]

#: the paper's observation points (m, centreline), section 4.2 (Figure 13)
PAPER_OBSERVATION_POINTS = (675.3, 1055.7)
#: track steps whose loads run_recorded forms at once (memory ~ _CHUNK x slots x 12 x 16 bytes)
_CHUNK = 256
_EZ = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class RecordedResult:
    """What :func:`run_recorded` recorded at ``t (r,)`` s.

    ``observation_points (p,)`` m centreline; ``obs_vertical, obs_lateral (r,p,2)`` m rail displacement
    (index 2: left, right rail; vertical = world z, lateral = z x xi_r). ``wheel (w,)`` wheel indices,
    ``wheel_side (w,)``, ``wheel_s_rail (r,w)`` m (force-weighted mean of the wheel's loaded points; NaN when
    the wheel carries no load), ``wheel_vertical, wheel_lateral (r,w)`` m the rail displacement under the wheel.
    ``paths`` the written files (empty without ``out_dir``), ``summary`` run facts (JSON-able).
    """

    t: np.ndarray
    observation_points: np.ndarray
    obs_vertical: np.ndarray
    obs_lateral: np.ndarray
    wheel: np.ndarray
    wheel_side: np.ndarray
    wheel_s_rail: np.ndarray
    wheel_vertical: np.ndarray
    wheel_lateral: np.ndarray
    paths: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def _check_history(sim: TrackSimulation, history: LoadHistory) -> tuple[np.ndarray, np.ndarray]:
    """ConfigError unless every active point lies on the meshed rail and each wheel stays on one rail.
    Returns the wheel ids (w,) and their sides (w,)."""
    for sd in (0, 1):
        sel = history.active & (history.side == sd)
        off = sel & ~sim.model.on_rail(sd, history.s_rail)
        if off.any():
            i, j = np.argwhere(off)[0]
            lo, hi = sim.rail_range(sd)
            raise ConfigError(f"load history sample {i} (t = {history.t[i]:g} s), slot {j}: s_rail = "
                              f"{history.s_rail[i, j]:g} m lies off the meshed {('left', 'right')[sd]} rail "
                              f"[{lo:g}, {hi:g}] m; widen [track.geometry] s_start/s_end or cut the history.")
    wheels = np.unique(history.wheel)
    sides = np.zeros(wheels.size, np.int64)
    for i, w in enumerate(wheels):
        s = np.unique(history.side[:, history.wheel == w])
        if s.size != 1:
            raise ConfigError(f"load history: the slots of wheel {w} lie on both rails; give each wheel its own "
                              f"index in LoadHistory.wheel")
        sides[i] = s[0]
    return wheels, sides


class _RailReader:
    """Vertical and lateral rail displacement (m; section 4.2 directions: world z and z x xi_r normalized) at fixed
    observation points and at moving wheel points, equation 10 in one pass per step.

    The observation points ``(obs_side (q,), obs_s_rail (q,) m, obs_xi (q,3) rail tangents)`` never move, so
    their rows ``[e_z; lat] N_W[:3]`` (q,2,12) of equation 10 are formed once (zero off the meshed rail); per step
    only the wheels' elements are located and their shape functions evaluated
    (:func:`track_fe.elements.shape.point_state`), their lateral direction from the rail element axis (a per-element
    table). One gather reads the nodal values of both (:func:`track_fe.dynamics.region_io.gather_state`). Same values as
    ``TrackSimulation.rail_displacement`` + ``vertical_lateral`` to round-off (tests)."""

    def __init__(self, model, obs_side, obs_s_rail, obs_xi):
        self.model = model
        mesh = model.mesh
        e, xi, on = locate_points(model, obs_side, obs_s_rail)
        Nw = shape_matrix_W(xi, mesh.rail_L[obs_side, e], mesh.rail_A_e_W[obs_side, e])[:, :3]  # (q,3,12)
        _, lat = vertical_lateral(np.eye(3)[None], obs_xi[:, None, :])  # (q,3): lateral unit vector . e_k
        self._obs_coef = np.stack([Nw[:, 2], np.einsum("qk,qkj->qj", lat, Nw)], axis=1) * on[:, None, None]
        self._obs_dofs = model.rail_dofs[obs_side, e]  # (q,12)
        self._q = self._obs_dofs.shape[0]
        # lateral direction z x xi_r / |z x xi_r| of every rail element (xi_r: element axis), (2, ne, 3)
        ax = mesh.rail_A_e_W[..., 0]
        lat_e = np.stack([-ax[..., 1], ax[..., 0], np.zeros(ax.shape[:-1])], axis=-1)
        self._lat_e = (lat_e / np.linalg.norm(lat_e, axis=-1, keepdims=True)).reshape(-1, 3)  # flat (2 ne, 3)
        # a position on each rail for wheels without load (their rows are zeroed): the middle of the rail
        self._s_dummy = 0.5 * (mesh.rail_s_i[:, 0] + mesh.rail_s_j[:, -1])

    def prepare(self, side, s_rail, loaded) -> tuple[np.ndarray, np.ndarray]:
        """Equation-10 rows of many steps at once for the wheel points ``(side (n,w), s_rail (n,w) m)``:
        ``coef (n, q + w, 2, 12)`` (observation rows first; a wheel that is not ``loaded (n,w)`` or off the
        meshed rail gets zero rows) and the DOFs ``(n, q + w, 12)``; per step :meth:`read` then is one gather
        and one small product."""
        n, w = s_rail.shape
        s = np.where(loaded, s_rail, self._s_dummy[side]).ravel()
        sd = np.broadcast_to(side, (n, w)).ravel()
        fe, _, xi, on = _locate_flat(self.model, sd, s)
        L, A, dofs = _rail_tables(self.model)
        A = A[fe]
        # rows c^T N_W[:3] of the directions c = e_z, lat (equation 10 with N_W = diag(A, A) N diag(A x 4)^T):
        # (A^T c)^T N_local[:3], then each 3-block rotated by A
        c = np.stack([np.broadcast_to(_EZ, (fe.size, 3)), self._lat_e[fe]], axis=1)  # (n w, 2, 3)
        r_loc = (c @ A) @ _local_N(xi, L[fe])[:, :3]  # (n w, 2, 12)
        cw = (r_loc.reshape(-1, 2, 4, 3) @ A.transpose(0, 2, 1)[:, None]).reshape(-1, 2, 12)
        cw *= (on & loaded.ravel())[:, None, None]
        coef = np.concatenate([np.broadcast_to(self._obs_coef, (n,) + self._obs_coef.shape),
                               cw.reshape(n, w, 2, 12)], axis=1)
        d = np.concatenate([np.broadcast_to(self._obs_dofs, (n,) + self._obs_dofs.shape),
                            dofs[fe].reshape(n, w, 12)], axis=1)
        return coef, d

    def read(self, state, coef, dofs) -> np.ndarray:
        """(q + w, 2) vertical, lateral (m) of one step's rows from :meth:`prepare` in the state."""
        return (coef @ gather_state(state, dofs)[:, :, None])[:, :, 0]

    def __call__(self, state, side, s_rail):
        """``((vertical, lateral) (q,) at the observation points, (vertical, lateral) (m,) at the points
        (side (m,), s_rail (m,) m))``, m; points off the meshed rail read zero."""
        fe, _, xi, on = _locate_flat(self.model, side, s_rail)
        L, A, dofs = _rail_tables(self.model)
        qv = gather_state(state, np.concatenate([self._obs_dofs, dofs[fe]]))
        obs = (self._obs_coef @ qv[: self._q, :, None])[:, :, 0]  # (q,2)
        u = point_state(xi, L[fe], A[fe], qv[self._q:])[:, :3] * on[:, None]
        return (obs[:, 0], obs[:, 1]), (u[:, 2], np.sum(u * self._lat_e[fe], axis=1))


def run_recorded(track_cfg, history: LoadHistory, out_dir=None, observation_points: Sequence[float] | None = None,
                 progress: bool = True, *, integration=None, output_interval: float | None = None,
                 vtk_interval: float | None = None, sim: TrackSimulation | None = None,
                 interpolation: str = "linear", vtk_window: float | None = None) -> RecordedResult:
    """Integrate the FE track loaded by ``history`` (realistic loading, section 3.3) and record its rails.

    Args:
        track_cfg: ``[track]`` configuration; ``integration`` overrides its ``[track.integration]`` (method, dt).
        history: the contact loads; ``interpolation`` between samples "linear" (module docstring) or "hold".
        out_dir: folder for ``displacements.csv.gz`` (gzip CSV, railcore.tables; t, then per observation point
            and rail the vertical and lateral displacement, m; the columns of ``run_simplified``),
            ``wheel_displacements.csv.gz``,
            ``forces.csv.gz`` (net vertical/lateral force on each rail at the history samples, N),
            ``displacements.png``, ``forces.png``, ``summary.json`` and, with ``vtk_interval`` (s),
            ``rail_displacement.pvd`` + ``vtk/``. None: nothing is written.
        observation_points: centreline arc lengths (m); default the paper's 675.3 and 1055.7 m where they lie on
            the meshed track, else the middle of the track.
        output_interval: time between recorded samples (s, rounded to whole steps); default every step.
        vtk_window: the VTK frames hold the rail nodes from this far (m) behind the rearmost to this far ahead of
            the foremost loaded point (as ``[simplified] vtk_window``; the rest of the rails is at rest and would
            only bloat the files; None: the whole rails). The nodes are selected by their centreline arc length
            against the loads' rail arc lengths, which differ by less than 0.3 % of the distance into a curve of
            R >= 300 m (immaterial against a window of tens of metres).
        sim: an existing TrackSimulation of the same configuration (reused, restarted).
    All input is checked before anything is written.
    """
    if interpolation not in ("linear", "hold"):
        raise ConfigError(f"interpolation = {interpolation!r}: choose 'linear' or 'hold'.")
    if sim is None:
        sim = TrackSimulation(track_cfg, integration)
    lo, hi = float(sim.mesh.sleeper_s[0]), float(sim.mesh.sleeper_s[-1])
    if observation_points is None:
        obs = [s for s in PAPER_OBSERVATION_POINTS if lo <= s <= hi] or [0.5 * (lo + hi)]
    else:
        obs = [float(s) for s in observation_points]
        bad = [s for s in obs if not (math.isfinite(s) and lo <= s <= hi)]
        if bad:
            raise ConfigError(f"observation_points {bad} lie outside the meshed track [{lo:g}, {hi:g}] m.")
    wheels, wheel_sides = _check_history(sim, history)
    dt = sim.dt
    n_steps = int(math.floor((history.t[-1] - history.t[0]) / dt + 1e-6))
    if n_steps < 1:
        raise ConfigError(f"load history spans {history.t[-1] - history.t[0]:g} s, less than one track step "
                          f"dt = {dt:g} s.")
    for name, val in (("output_interval", output_interval), ("vtk_interval", vtk_interval),
                      ("vtk_window", vtk_window)):
        if val is not None and not (math.isfinite(val) and val > 0):
            raise ConfigError(f"{name} = {val!r} must be a positive time in s (or None).")
    every = 1 if output_interval is None else max(1, int(round(output_interval / dt)))
    vtk_every = None if vtk_interval is None else max(1, int(round(vtk_interval / dt)))

    obs_arr = np.array(obs)
    rec = list(range(0, n_steps + 1, every))
    r = len(rec)
    out = {name: np.full(shape, np.nan) for name, shape in (
        ("obs_v", (r, len(obs), 2)), ("obs_l", (r, len(obs), 2)), ("w_s", (r, wheels.size)),
        ("w_v", (r, wheels.size)), ("w_l", (r, wheels.size)))}
    slot_wheel = np.searchsorted(wheels, history.wheel)
    frames, frame_t, frame_ranges = [], [], []
    rail_nodes = [sim.mesh.rail_nodes(sd) for sd in (0, 1)]
    rail_node_s = sim.mesh.node_s[rail_nodes[0]]  # both rails share the stations
    obs_srail, obs_xi = sim._observation_setup(obs_arr)  # (2,p) m, (2,p,3)
    reader = _RailReader(sim.model, np.repeat([0, 1], obs_arr.size), obs_srail.ravel(), obs_xi.reshape(-1, 3))
    p = obs_arr.size

    def wheel_points(side, s_rail, f_W, active):
        """Force-weighted mean rail position (n, w) m of each wheel's loaded points and its loaded flag (n, w)."""
        wgt = np.linalg.norm(f_W, axis=-1) * active  # (n,k)
        W = np.zeros(wgt.shape[:1] + (wheels.size,))
        WS = np.zeros_like(W)
        for iw in range(wheels.size):
            m = slot_wheel == iw
            W[:, iw], WS[:, iw] = wgt[:, m].sum(axis=1), (wgt * s_rail)[:, m].sum(axis=1)
        has = W > 0
        return np.where(has, WS / np.where(has, W, 1.0), np.nan), has

    VL = np.zeros((r, 2 * p + wheels.size, 2))  # per record: vertical, lateral (m) of every point
    HAS = np.zeros((r, wheels.size), bool)

    springs = SpringForcePeaks(sim.model)

    def record(i: int, coef, dofs, S, has) -> None:
        # one equation-10 evaluation for the observation points and the wheels (sorted into out after the run)
        VL[i] = reader.read(sim.state, coef, dofs)
        out["w_s"][i] = S
        HAS[i] = has
        springs.record(sim.state, S)

    def frame(k: int) -> None:
        a, b = 0, rail_node_s.size
        ld = sim.loads
        if vtk_window is not None and np.any(ld.active):
            s_on = np.asarray(ld.s_rail)[np.asarray(ld.active, bool)]
            a = int(np.searchsorted(rail_node_s, s_on.min() - vtk_window))
            b = max(a + 2, int(np.searchsorted(rail_node_s, s_on.max() + vtk_window, side="right")))
            a, b = min(a, rail_node_s.size - 2), min(b, rail_node_s.size)
        full = sim.model.full_vector(sim.state.u)
        frames.append(np.stack([full[rail_nodes[0][a:b], :3], full[rail_nodes[1][a:b], :3]]))
        frame_t.append(sim.t)
        frame_ranges.append((a, b))

    t0 = float(history.t[0])
    sim.start(history.sample(0), t0=t0)
    ld0 = sim.loads
    S0, has0 = wheel_points(ld0.side[None], ld0.s_rail[None], ld0.f_W[None], ld0.active[None])
    coef0, dofs0 = reader.prepare(wheel_sides[None], np.nan_to_num(S0), has0)
    record(0, coef0[0], dofs0[0], S0[0], has0[0])
    if vtk_every is not None:
        frame(0)
    bar = None
    if progress:
        bar = tqdm(total=round(n_steps * dt, 6), unit="sim s", desc="recorded loading", mininterval=0.5,
                   bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}, {rate_fmt}]")
    i_rec = 1
    # the loads, their equation-20/22 nodal loads and the wheels' equation-10 rows of _CHUNK steps at once
    # (element-wise arithmetic: each step's values are those TrackSimulation.step would form itself, bit for bit);
    # per step only the integrator step and one gather remain
    k12 = history.k * 12
    for c0 in range(1, n_steps + 1, _CHUNK):
        ks = np.arange(c0, min(c0 + _CHUNK, n_steps + 1))
        side_c, s_c, p_c, f_c, act_c = history.at_many(t0 + ks * dt, interpolation)
        d_c = np.full((ks.size, history.k, 12), -1, np.int64)
        q_c = np.zeros((ks.size, history.k, 12))
        if act_c.any():
            d_a, q_a, on_a = sim.point_nodal_loads(side_c[act_c], s_c[act_c], p_c[act_c], f_c[act_c])
            d_a[~on_a] = -1
            d_c[act_c], q_c[act_c] = d_a, q_a
        d_c, q_c = d_c.reshape(ks.size, k12), q_c.reshape(ks.size, k12)
        keep_c = d_c >= 0
        rec_c = ks % every == 0
        if rec_c.any():
            S_c, has_c = wheel_points(side_c[rec_c], s_c[rec_c], f_c[rec_c], act_c[rec_c])
            coef_c, dofs_c = reader.prepare(wheel_sides[None], np.nan_to_num(S_c), has_c)
        i_c = 0
        for i, k in enumerate(ks):
            keep = keep_c[i]
            f = (SparseLoad(d_c[i], q_c[i]) if keep.all() else
                 SparseLoad(d_c[i][keep], q_c[i][keep]))
            sim.step(RailLoads.trusted(side_c[i], s_c[i], p_c[i], f_c[i], act_c[i]), nodal=f)
            if rec_c[i]:
                record(i_rec, coef_c[i_c], dofs_c[i_c], S_c[i_c], has_c[i_c])
                i_rec += 1
                i_c += 1
            if vtk_every is not None and k % vtk_every == 0:
                frame(k)
            if bar is not None:
                bar.update(dt)
    if bar is not None:
        bar.close()

    out["obs_v"] = VL[:, : 2 * p, 0].reshape(r, 2, p).transpose(0, 2, 1).copy()
    out["obs_l"] = VL[:, : 2 * p, 1].reshape(r, 2, p).transpose(0, 2, 1).copy()
    out["w_v"] = np.where(HAS, VL[:, 2 * p:, 0], np.nan)
    out["w_l"] = np.where(HAS, VL[:, 2 * p:, 1], np.nan)
    t_rec = t0 + dt * np.array(rec, dtype=float)
    summary = {
        "n_dofs": sim.model.n_dofs, "n_steps": n_steps, "dt": dt, "method": sim.integration.method,
        "history_samples": history.m, "history_slots": history.k, "track_range_m": [lo, hi],
        "interpolation": ("linear in time of s_rail, p_contact_W, f_W per slot between samples"
                          if interpolation == "linear" else "zero-order hold of the last sample"),
        "integrator_info": {k: v for k, v in sim.info.items() if isinstance(v, (int, float, str))},
        "peak_vertical_m": {f"{s:g}": float(np.nanmax(np.abs(out["obs_v"][:, i]))) for i, s in enumerate(obs)},
        "peak_lateral_m": {f"{s:g}": float(np.nanmax(np.abs(out["obs_l"][:, i]))) for i, s in enumerate(obs)},
        "peak_spring_force_N": springs.summary(),
    }
    result = RecordedResult(t_rec, obs_arr, out["obs_v"], out["obs_l"], wheels, wheel_sides, out["w_s"],
                            out["w_v"], out["w_l"], {}, summary)
    if out_dir is not None:
        paths = write_recorded_outputs(Path(out_dir), sim, history, result, frames, frame_t, frame_ranges)
        result.paths.update(paths)
    return result


def history_from_simplified(track_cfg, simplified_cfg, *, geometry=None, mesh=None) -> LoadHistory:
    """The EN 1991-2 moving loads of :func:`track_fe.analyses.simplified.run_simplified` (equations 12, 13, 21) as a
    LoadHistory: samples ``t = dt k`` of ``[simplified] dt``, the car from ``s_vehicle_start`` to
    ``s_vehicle_end`` (defaults as in run_simplified: the outer axles 1 m inside the meshed track), 8 slots
    (axle-major: leading axle left, right, ...), each a point at the rail centroid (n_e = 0)."""
    cfg = simplified_cfg
    geometry = track_cfg.build_geometry() if geometry is None else geometry
    mesh = build_mesh(track_cfg.structure, geometry) if mesh is None else mesh
    s_lo, s_hi = float(mesh.sleeper_s[0]), float(mesh.sleeper_s[-1])
    # the vehicle range of run_simplified, so that both runs load the same track
    s0, s1 = vehicle_range(cfg, s_lo, s_hi)
    n_steps = int(math.ceil((s1 - s0) / cfg.speed / cfg.dt))
    t = cfg.dt * np.arange(n_steps + 1)
    W = wheel_loads(geometry, cfg, s0 + cfg.speed * t)
    m = t.size
    side = np.tile([0, 1], 4)
    s_rail = W["s_rail"].reshape(m, 8)
    # each wheel's point at its rail centroid, from the table TrackSimulation uses for the lever arms (so that
    # n_e = (p - r_c) x f is exactly zero, as in equation 21)

    ranges = [(float(mesh.rail_s_i[sd, 0]), float(mesh.rail_s_j[sd, -1])) for sd in (0, 1)]
    table = CentroidTable(geometry, ranges)
    p = np.zeros((m, 8, 3))
    for j in range(8):
        p[:, j] = table(side[j], s_rail[:, j])
    return LoadHistory(t=t, side=side, s_rail=s_rail, p_contact_W=p,
                       f_W=W["f_W"].reshape(m, 8, 3), active=np.ones((m, 8), bool))
