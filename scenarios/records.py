"""Plain records of a case-study run, independent of how they were stored (CSV, vehicle arrays, MCAP logs).

The figures (:mod:`scenarios.figures`) and tables (:mod:`scenarios.summary`) read only these two frozen
dataclasses, so they can be regenerated from any source that a converter below turns into them.

Wheel index ``w = 2 * wheelset + side``: wheelset 0 is the leading wheelset of the front bogie, side 0 the left
and 1 the right wheel. Directions (paper section 4.2): vertical = world ``[0, 0, 1]``; lateral = the unit vector
``z x xi_r`` (xi_r the rail tangent), i.e. horizontal and positive to the LEFT of the running direction. Forces are
those ON THE RAIL (N): a wheel pressing the rail down gives ``f_vertical < 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "WheelForceHistory", "RailDisplacementHistory", "N_WHEELS", "wheel_index", "vertical_lateral",
    "wheel_forces_from_simplified", "rail_displacements_from_csv", "simplified_records",
    "wheel_forces_from_vehicle", "wheel_forces_from_vehicle_npz", "wheel_forces_from_contact_loads",
    "rail_displacements_from_recorded", "rail_displacements_from_observations", "records_from_mcap",
]

#: wheels of the car: 4 wheelsets x 2 sides
N_WHEELS = 8


def wheel_index(wheelset: int, side: int) -> int:
    """Wheel index ``2 * wheelset + side`` (wheelset 0 = front bogie leading, side 0 = left, 1 = right)."""
    return 2 * int(wheelset) + int(side)


def _check_array(name: str, a, shape: tuple) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} has shape {a.shape}, expected {shape}")
    return a


@dataclass(frozen=True)
class WheelForceHistory:
    """Wheel-rail forces of the 8 wheels over time.

    ``t (n,)`` s; ``s_wheel (n, 8)`` m centreline arc length of each wheel's contact; ``f_vertical (n, 8)`` N and
    ``f_lateral (n, 8)`` N force ON THE RAIL along world z and along ``z x xi_r`` (left positive); ``label`` the
    analysis name (``simplified``, ``realistic``, ``coupled``).
    """

    t: np.ndarray
    s_wheel: np.ndarray
    f_vertical: np.ndarray
    f_lateral: np.ndarray
    label: str

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"t must be 1-D, got shape {t.shape}")
        object.__setattr__(self, "t", t)
        for name in ("s_wheel", "f_vertical", "f_lateral"):
            object.__setattr__(self, name, _check_array(name, getattr(self, name), (t.size, N_WHEELS)))

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def s_car(self) -> np.ndarray:
        """(n,) m position of the car: mean arc length of the 8 wheels (the car centre for a symmetric layout)."""
        return self.s_wheel.mean(axis=1)

    @property
    def net_vertical(self) -> np.ndarray:
        """(n,) N sum of the vertical forces of the 8 wheels on the rails (-M g for a car in equilibrium)."""
        return self.f_vertical.sum(axis=1)

    @property
    def net_lateral(self) -> np.ndarray:
        """(n,) N sum of the lateral forces of the 8 wheels on the rails (left positive)."""
        return self.f_lateral.sum(axis=1)


@dataclass(frozen=True)
class RailDisplacementHistory:
    """Rail displacement at observation points over time.

    ``t (n,)`` s; ``s_obs (k,)`` m centreline arc lengths of the points; ``vertical (n, k, 2)`` m along world z
    and ``lateral (n, k, 2)`` m along ``z x xi_r`` (left positive), last index the rail side (0 left, 1 right);
    ``label`` the analysis name.
    """

    t: np.ndarray
    s_obs: np.ndarray
    vertical: np.ndarray
    lateral: np.ndarray
    label: str

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t, dtype=float)
        s = np.atleast_1d(np.ascontiguousarray(self.s_obs, dtype=float))
        if t.ndim != 1 or s.ndim != 1:
            raise ValueError(f"t {t.shape} and s_obs {s.shape} must be 1-D")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "s_obs", s)
        for name in ("vertical", "lateral"):
            object.__setattr__(self, name, _check_array(name, getattr(self, name), (t.size, s.size, 2)))

    @classmethod
    def from_components(cls, t, s_obs, disp, label: str) -> RailDisplacementHistory:
        """From ``disp (n, k, 2, 2)`` m indexed (time, point, side, [vertical, lateral]) - the layout of
        ``track_fe.analyses.simplified.run_simplified``'s internal array."""
        disp = np.asarray(disp, dtype=float)
        return cls(t=t, s_obs=s_obs, vertical=disp[..., 0], lateral=disp[..., 1], label=label)


def vertical_lateral(vec_W: np.ndarray, xi_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Section 4.2 components of ``vec_W (..., 3)``: ``vec . z`` and ``vec . (z x xi)/|z x xi|`` for rail
    tangents ``xi_W (..., 3)``; returns two arrays of shape ``(...)`` in the unit of ``vec``."""
    vec_W = np.asarray(vec_W, dtype=float)
    xi_W = np.asarray(xi_W, dtype=float)
    lat = np.stack([-xi_W[..., 1], xi_W[..., 0], np.zeros(xi_W.shape[:-1])], axis=-1)  # z x xi
    lat = lat / np.linalg.norm(lat, axis=-1, keepdims=True)
    return vec_W[..., 2], np.sum(vec_W * lat, axis=-1)


def _rail_tangents(geometry, side: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(..., 3) design rail tangents xi_r at centreline ``s`` for rail ``side`` (same shapes)."""
    side, s = np.broadcast_arrays(np.asarray(side), np.asarray(s, dtype=float))
    xi = np.zeros(s.shape + (3,))
    for sd in (0, 1):
        m = side == sd
        if m.any():
            pose = geometry.rail_vectorized(sd, np.clip(s[m], geometry.s_begin, geometry.s_end), irregular=False)
            xi[m] = np.asarray(pose.A_rail_W)[:, :, 0]
    return xi


# ---------------------------------------------------------------------------------------------- simplified
def wheel_forces_from_simplified(geometry, cfg, t, s_car, label: str = "simplified") -> WheelForceHistory:
    """EN 1991-2 loads (equations 12-13, ``track_fe.analyses.simplified.wheel_loads``) for the car centre at ``s_car
    (n,)`` m at times ``t (n,)`` s, as a :class:`WheelForceHistory` (``cfg``:
    ``track_fe.analyses.simplified.SimplifiedConfig``)."""
    from track_fe.analyses.simplified import wheel_loads

    t = np.asarray(t, dtype=float)
    W = wheel_loads(geometry, cfg, np.asarray(s_car, dtype=float))  # (n, 4 axles, 2 sides)
    vert, lat = vertical_lateral(W["f_W"], W["xi_W"])
    n = t.size
    s_wheel = np.repeat(W["s"][:, :, None], 2, axis=2)
    return WheelForceHistory(t=t, s_wheel=s_wheel.reshape(n, N_WHEELS), f_vertical=vert.reshape(n, N_WHEELS),
                             f_lateral=lat.reshape(n, N_WHEELS), label=label)


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    from railcore.tables import read_table

    return read_table(path)


def rail_displacements_from_csv(path, label: str = "simplified") -> RailDisplacementHistory:
    """Read a ``displacements.csv.gz`` (or ``.csv``) of ``track_fe.analyses.simplified.run_simplified`` (columns ``t``,
    ``s_car``, then ``{left,right}_{vertical,lateral}_{s}`` in m) into a :class:`RailDisplacementHistory`."""
    header, data = _read_csv(path)
    col = {name: i for i, name in enumerate(header)}
    s_names: list[str] = []
    for name in header:
        if name.startswith("left_vertical_"):
            s_names.append(name.removeprefix("left_vertical_"))
    n, k = data.shape[0], len(s_names)
    vert, lat = np.zeros((n, k, 2)), np.zeros((n, k, 2))
    for i, sn in enumerate(s_names):
        for sd, side in ((0, "left"), (1, "right")):
            vert[:, i, sd] = data[:, col[f"{side}_vertical_{sn}"]]
            lat[:, i, sd] = data[:, col[f"{side}_lateral_{sn}"]]
    return RailDisplacementHistory(t=data[:, col["t"]], s_obs=np.array([float(x) for x in s_names]),
                                   vertical=vert, lateral=lat, label=label)


def simplified_records(run_dir, geometry, cfg, label: str = "simplified"
                       ) -> tuple[WheelForceHistory, RailDisplacementHistory]:
    """Both records of a finished simplified run in ``run_dir`` (its ``displacements.csv.gz`` gives t and the car
    position; the wheel forces are re-evaluated from equations 12-13, which is exactly what was applied)."""
    from railcore.tables import find_table

    path = find_table(run_dir, "displacements")
    if path is None:
        raise FileNotFoundError(f"{run_dir}: no displacements.csv.gz (or .csv)")
    disp = rail_displacements_from_csv(path, label=label)
    header, data = _read_csv(path)
    s_car = data[:, header.index("s_car")]
    return wheel_forces_from_simplified(geometry, cfg, disp.t, s_car, label=label), disp


# ---------------------------------------------------------------------------------------------- vehicle
def wheel_forces_from_vehicle(results: dict[str, Any], geometry, label: str = "realistic") -> WheelForceHistory:
    """From ``vehicle_mbs.simulation.VehicleSimulation.results()`` (``vehicle_mbs.outputs.Recorder.arrays()``):
    ``t (n,)`` s, ``wheels (n, 8)`` WHEEL_DTYPE (field ``s_rail`` m), ``points (n, 4, NSLOT)`` POINT_DTYPE (the
    patch slots of ``contact.slots`` per wheelset: side ``k // NPATCH``, patch ``k % NPATCH``; ``f_normal_W +
    f_tangent_W`` N ON THE WHEEL).

    Force on the rail of wheel ``2 ws + side`` = ``-(f_n + f_t)`` summed over its active patches (Newton III);
    its arc length = ``geometry.s_from_rail(side, wheels.s_rail)`` (the load-weighted mean of its patches).
    """
    from contact.slots import NPATCH

    t = np.asarray(results["t"], dtype=float)
    pts = results["points"]
    n = t.size
    act = np.asarray(pts["active"], dtype=bool).reshape(n, 4, 2, NPATCH)
    f_wheel = (np.asarray(pts["f_normal_W"]) + np.asarray(pts["f_tangent_W"])).reshape(n, 4, 2, NPATCH, 3)
    f_rail = -np.where(act[..., None], f_wheel, 0.0).sum(axis=3).reshape(n, N_WHEELS, 3)
    s_rail = np.asarray(results["wheels"]["s_rail"], dtype=float).reshape(n, N_WHEELS)
    side = np.tile([0, 1], 4)[None, :].repeat(n, axis=0)
    s_wheel = _centreline_s(geometry, side, s_rail)
    vert, lat = vertical_lateral(f_rail, _rail_tangents(geometry, side, s_wheel))
    return WheelForceHistory(t=t, s_wheel=s_wheel, f_vertical=vert, f_lateral=lat, label=label)


def wheel_forces_from_vehicle_npz(path, geometry, label: str = "realistic") -> WheelForceHistory:
    """:func:`wheel_forces_from_vehicle` on the ``results.npz`` that ``vehicle_mbs.run.run_rigid`` writes."""
    with np.load(Path(path), allow_pickle=False) as z:
        results = {k: z[k] for k in ("t", "wheels", "points")}
    return wheel_forces_from_vehicle(results, geometry, label=label)


def _centreline_s(geometry, side: np.ndarray, s_rail: np.ndarray) -> np.ndarray:
    """Centreline arc length (m) of rail arc lengths ``s_rail`` on ``side`` (same shapes), clipped to the rail."""
    out = np.zeros(s_rail.shape)
    for sd in (0, 1):
        m = side == sd
        if m.any():
            tab = geometry.srail[sd]
            out[m] = geometry.s_from_rail(sd, np.clip(s_rail[m], tab[0], tab[-1]))
    return out


def wheel_forces_from_contact_loads(loads, geometry, label: str = "coupled") -> WheelForceHistory:
    """From a ``cosim.signals.ContactLoads`` (or ``track_fe.analyses.recorded.LoadHistory``) history (``t (m,)``, per
    point ``side``, ``wheel`` index, ``s_rail (m, p)``, ``f_W (m, p, 3)`` ON THE RAIL, ``active (m, p)``): per wheel the
    sum over its active points.

    A wheel's arc length is that of its active point (patch) carrying the largest force (the tread patch in normal
    running), else of its first point (inactive points keep their candidate position).
    """
    t = np.asarray(loads.t, dtype=float)
    pside = np.asarray(loads.side, dtype=int)
    if pside.ndim == 2:  # track_fe.analyses.recorded.LoadHistory: side (m, k), constant per slot
        pside = pside[0]
    wheel = np.asarray(loads.wheel if loads.wheel is not None else np.arange(pside.size), dtype=int)
    act = np.asarray(loads.active, dtype=bool)
    f = np.where(act[..., None], np.asarray(loads.f_W, dtype=float), 0.0)
    n = t.size
    f_rail = np.zeros((n, N_WHEELS, 3))
    s_rail = np.zeros((n, N_WHEELS))
    side = np.tile([0, 1], 4)[None, :].repeat(n, axis=0)
    for w in range(N_WHEELS):
        idx = np.flatnonzero(wheel == w)
        if idx.size == 0:
            raise ValueError(f"ContactLoads has no contact point for wheel {w}")
        if np.any(pside[idx] != w % 2):
            raise ValueError(f"ContactLoads: points of wheel {w} must be on rail side {w % 2}")
        f_rail[:, w] = f[:, idx].sum(axis=1)
        mag = np.linalg.norm(f[:, idx], axis=2)
        pick = np.where(act[:, idx].any(axis=1), idx[np.argmax(mag, axis=1)], idx[0])
        s_rail[:, w] = np.asarray(loads.s_rail)[np.arange(n), pick]
    s_wheel = _centreline_s(geometry, side, s_rail)
    vert, lat = vertical_lateral(f_rail, _rail_tangents(geometry, side, s_wheel))
    return WheelForceHistory(t=t, s_wheel=s_wheel, f_vertical=vert, f_lateral=lat, label=label)


def rail_displacements_from_recorded(result, label: str = "realistic") -> RailDisplacementHistory:
    """From a ``track_fe.analyses.recorded.RecordedResult`` (``t``, ``observation_points``, ``obs_vertical``,
    ``obs_lateral`` (r, p, 2) m)."""
    return RailDisplacementHistory(t=result.t, s_obs=result.observation_points, vertical=result.obs_vertical,
                                   lateral=result.obs_lateral, label=label)


def rail_displacements_from_observations(messages, geometry=None, label: str = "coupled"
                                         ) -> RailDisplacementHistory | None:
    """From a sequence of track ``observe()`` dicts, e.g. the ``/track/observation`` topic of a log, in either
    layout:

    * ``track_fe.loads.simulation.TrackSimulation.observe``: ``t`` s, ``s (p,)`` m, ``vertical``/``lateral (p, 2)`` m;
    * ``cosim.adapters.TrackAdapter.observe`` (+ ``t`` from the recorder): ``s_obs (p,)`` m, ``u_W_left``,
      ``u_W_right (p, 3)`` m world displacements, projected here on world z and on ``z x xi_r`` of the design rail
      at ``s_obs`` (needs ``geometry``).

    A time logged twice (a repeated step) keeps its first message. None if no message has either layout.
    """
    rows = []
    for m in messages:
        if "t" not in m:
            continue
        if all(k in m for k in ("s", "vertical", "lateral")):
            s_obs = np.asarray(m["s"], dtype=float).reshape(-1)
            k = s_obs.size
            rows.append((float(np.ravel(m["t"])[0]), s_obs, np.asarray(m["vertical"], dtype=float).reshape(k, 2),
                         np.asarray(m["lateral"], dtype=float).reshape(k, 2)))
        elif all(k in m for k in ("s_obs", "u_W_left", "u_W_right")):
            if geometry is None:
                raise ValueError("observations in world displacements (u_W_left/u_W_right) need the geometry")
            s_obs = np.asarray(m["s_obs"], dtype=float).reshape(-1)
            k = s_obs.size
            u = np.stack([np.asarray(m["u_W_left"], dtype=float).reshape(k, 3),
                          np.asarray(m["u_W_right"], dtype=float).reshape(k, 3)], axis=1)  # (k, 2, 3)
            xi = _rail_tangents(geometry, np.array([[0, 1]] * k), np.repeat(s_obs[:, None], 2, axis=1))
            v, lat = vertical_lateral(u, xi)
            rows.append((float(m["t"]), s_obs, v, lat))
    if not rows:
        return None
    s_obs = rows[0][1]
    rows = [r for r in rows if r[1].shape == s_obs.shape and np.array_equal(r[1], s_obs)]
    t = np.array([r[0] for r in rows])
    prev = np.concatenate([[-np.inf], np.maximum.accumulate(t)[:-1]])
    keep = t > prev  # strictly increasing times: a repeated (restored) step keeps its first message
    return RailDisplacementHistory(t=t[keep], s_obs=s_obs, vertical=np.array([r[2] for r in rows])[keep],
                                   lateral=np.array([r[3] for r in rows])[keep], label=label)


def records_from_mcap(path, geometry, label: str = "coupled"
                      ) -> tuple[WheelForceHistory | None, RailDisplacementHistory | None]:
    """``(WheelForceHistory | None, RailDisplacementHistory | None)`` from a railcosim MCAP log (``cosim.log``).

    Forces from the ``/cosim/loads`` topic (``cosim.logread.loads_history``, forces ON THE RAIL, through
    :func:`wheel_forces_from_contact_loads` on ``geometry``), rail displacements from ``/track/observation``
    (:func:`rail_displacements_from_observations`); None for a record whose topic is absent. A log cut short by a
    killed run is read up to the damage (``cosim.logread.read_log(strict=False)``).
    """
    from cosim.logread import loads_history, read_log

    log = read_log(path, strict=False, topics={"/cosim/loads", "/track/observation"})
    forces = None
    if log.topic("/cosim/loads"):
        forces = wheel_forces_from_contact_loads(loads_history(log), geometry, label=label)
    return forces, rail_displacements_from_observations(log.topic("/track/observation"), geometry, label=label)
