"""Simplified track loading (paper section 3.1, EN 1991-2, equations 12-13) integrated on the FE track.

Every wheel carries the same vertical load ``f_zeta' = M g / n_w`` (eq. 13) and the centrifugal load
``f_eta' = c1 kappa v^2 / g f_zeta'`` (eq. 12, c1 = 1: no reduction, as in the paper), moving at the constant
speed v along both rails at the vehicle's wheel positions. On the rail (equation 21) the force is
``A [0, f_eta', f_zeta']`` with f_zeta' = -M g / n_w (downwards) and the sign of kappa (> 0 left) making the
centrifugal push outwards; the moment is zero (the load acts at the rail centroid).

Time integration: the Newmark trapezoidal rule through ``track_fe.dynamics.integration.make_integrator`` with the
scenario's ``[track.integration]`` method (default the moving active region, ``method = "full"`` for
the full-length reference) and the ``[simplified]`` step ``dt`` (default 1 ms: 36 steps per sleeper bay at
60 km/h, i.e. the quasi-static moving-load response and the sleeper-passing frequency of 27.8 Hz are resolved;
trapezoidal frequency error 1 % at 56 Hz). The run starts from the static equilibrium under the initial wheel
positions, so there is no start-up transient.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from railcore.safe_files import write_new_text
from railcore.strict import ConfigError, from_mapping, load_toml, param, to_mapping
from track_fe.analyses.simplified_outputs import write_simplified_outputs
from track_fe.dynamics.integration import IntegrationConfig, make_integrator
from track_fe.dynamics.region_io import rail_displacement, sparse_rail_loads
from track_fe.loads.simulation import vertical_lateral
from track_fe.loads.transfer import simplified_force_W
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model

__all__ = ["SimplifiedConfig", "load_simplified_config", "wheel_loads", "run_simplified", "vehicle_range",
           "VEHICLE_MASS"]

#: default vehicle mass (kg): car body 32000 + 2 bogie frames x 2615 + 4 wheelsets x 1813 (the project's car)
VEHICLE_MASS = 32000.0 + 2 * 2615.0 + 4 * 1813.0


@dataclass(frozen=True)
class SimplifiedConfig:
    """``[simplified]``: EN 1991-2 moving loads (section 3.1)."""

    speed: float = param(60.0 / 3.6, "m/s", "constant vehicle speed (60 km/h in the case study)", gt=0.0, le=150.0)
    vehicle_mass: float = param(VEHICLE_MASS, "kg", "total vehicle mass M of equation 13", gt=0.0)
    n_wheels: int = param(8, "-", "number of wheels n_w of equation 13 (2 per axle)", ge=2)
    semi_wheelbase: float = param(1.28, "m", "half the distance between the axles of a bogie", gt=0.0)
    bogie_semi_spacing: float = param(9.5, "m", "half the distance between the bogie centres", gt=0.0)
    c1: float = param(1.0, "-", "EN 1991-2 reduction factor of the centrifugal load (1 = none)", ge=0.0, le=1.0)
    g: float = param(9.81, "m/s^2", "gravitational acceleration", gt=0.0)
    dt: float = param(1.0e-3, "s", "time step of the Newmark integration", gt=0.0, le=0.05)
    s_vehicle_start: float | None = param(None, "m", "car-centre arc length at t = 0; default: first axle 1 m "
                                                     "inside the meshed track")
    s_vehicle_end: float | None = param(None, "m", "car-centre arc length at the end; default: last axle 1 m "
                                                   "before the end of the meshed track")
    observation_points: tuple[float, ...] = param((675.3, 1055.7), "m", "centreline arc lengths of the rail "
                                                                          "displacement time histories")
    output_interval: float = param(0.05, "s", "time between VTK frames of the rail displacement", gt=0.0)
    vtk: bool = param(True, "-", "write the .pvd/.vtu time series of the rail displacement")
    vtk_window: float | None = param(50.0, "m", "VTK frames hold the rails from this far behind the last to this "
                                                "far ahead of the first axle (None: the whole rails)", gt=0.0)
    solver: str = param("auto", "-", "factorization backend (track_fe.model.solvers: auto, pardiso, qdldl, splu ...)")

    def __post_init__(self) -> None:
        if self.n_wheels != 2 * 4:
            # the axle layout (2 bogies x 2 axles) fixes the number of loaded wheels
            raise ConfigError(f"n_wheels = {self.n_wheels}: the axle layout has 4 axles, i.e. 8 wheels.")
        if not self.bogie_semi_spacing > self.semi_wheelbase:
            raise ConfigError(f"bogie_semi_spacing = {self.bogie_semi_spacing} m must exceed semi_wheelbase = "
                              f"{self.semi_wheelbase} m (the bogies would overlap).")
        if (self.s_vehicle_start is not None and self.s_vehicle_end is not None
                and not self.s_vehicle_end > self.s_vehicle_start):
            raise ConfigError("s_vehicle_end must be greater than s_vehicle_start.")
        for i, s in enumerate(self.observation_points):
            if not (math.isfinite(s) and s >= 0):
                raise ConfigError(f"observation_points[{i}] = {s!r} must be a finite arc length >= 0 m.")

    @property
    def axle_offsets(self) -> np.ndarray:
        """(4,) arc-length offsets (m) of the axles from the car centre, leading first."""
        b, a = self.bogie_semi_spacing, self.semi_wheelbase
        return np.array([b + a, b - a, -b + a, -b - a])

    @property
    def wheel_load(self) -> float:
        """Equation 13: ``M g / n_w`` (N), the magnitude of the vertical load per wheel."""
        return self.vehicle_mass * self.g / self.n_wheels


def load_simplified_config(path: str | Path) -> SimplifiedConfig:
    """Read only the ``[simplified]`` table of a scenario file (defaults if the table is absent)."""
    path = Path(path)
    doc = load_toml(path)
    try:
        return from_mapping(SimplifiedConfig, doc.get("simplified", {}), "simplified")
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def wheel_loads(geometry, cfg: SimplifiedConfig, s_car) -> dict[str, np.ndarray]:
    """Equations 12, 13 and 21 for the car centre at ``s_car`` (k,) (m): arrays over (k, 4 axles, 2 sides).

    Returns ``s`` centreline (m), ``s_rail`` (m), ``kappa`` (1/m), ``f_zeta``, ``f_eta`` (N, signed on the rail),
    ``f_W`` (k,4,2,3) force on the rail in W (N), ``xi_W`` (k,4,2,3) rail tangents.
    """
    s_car = np.atleast_1d(np.asarray(s_car, dtype=float))
    s = s_car[:, None] + cfg.axle_offsets[None, :]
    flat = s.ravel()
    kappa = np.asarray(geometry.kappa(flat)).reshape(s.shape)
    f_zeta = -cfg.wheel_load * np.ones_like(s)  # eq 13, downwards on the rail
    f_eta = cfg.c1 * kappa * cfg.speed**2 / cfg.g * f_zeta  # eq 12: outwards

    out_s_rail = np.zeros(s.shape + (2,))
    xi = np.zeros(s.shape + (2, 3))
    for side in (0, 1):
        pose = geometry.rail(side, flat, irregular=False)
        out_s_rail[..., side] = np.asarray(pose.s_rail).reshape(s.shape)
        xi[..., side, :] = np.asarray(pose.A_rail_W)[:, :, 0].reshape(s.shape + (3,))
    f_W = simplified_force_W(xi, f_eta[..., None], f_zeta[..., None])
    return {"s": s, "s_rail": out_s_rail, "kappa": kappa, "f_zeta": f_zeta, "f_eta": f_eta, "f_W": f_W, "xi_W": xi}


def vehicle_range(cfg: SimplifiedConfig, s_lo: float, s_hi: float) -> tuple[float, float]:
    """Car-centre arc lengths (m) where the simplified loading starts and ends on a track meshed over
    [s_lo, s_hi] (m, the first and last sleeper): ``s_vehicle_start`` / ``s_vehicle_end``, by default the outer
    axles 1 m inside the meshed track. Raises ConfigError (naming the field) if a wheel would leave the mesh or
    the mesh is shorter than the car."""
    off = cfg.axle_offsets
    s0 = s_lo + 1.0 - off.min() if cfg.s_vehicle_start is None else cfg.s_vehicle_start
    s1 = s_hi - 1.0 - off.max() if cfg.s_vehicle_end is None else cfg.s_vehicle_end
    for name, val in (("s_vehicle_start", s0), ("s_vehicle_end", s1)):
        if not (s_lo <= val + off.min() and val + off.max() <= s_hi):
            raise ConfigError(f"simplified.{name} = {val:g} m puts wheels outside the meshed track "
                              f"[{s_lo:g}, {s_hi:g}] m; choose a car-centre position inside it.")
    if not s1 > s0:
        raise ConfigError(f"the meshed track [{s_lo:g}, {s_hi:g}] m is too short for the vehicle "
                          f"({off.max() - off.min():g} m between the outer axles).")
    return float(s0), float(s1)


def run_simplified(track_cfg, simplified_cfg: SimplifiedConfig, out_dir, progress: bool = True) -> dict[str, Path]:
    """Run the simplified moving-load analysis and write its outputs into ``out_dir``.

    Outputs (tables gzip-compressed CSV, :mod:`railcore.tables`): ``displacements.csv.gz`` (t, car position,
    then per observation point and rail the vertical and lateral rail displacement, m), ``forces.csv.gz`` (net
    vertical/lateral force on each rail and in total vs the car position, N), ``displacements.png``,
    ``forces.png``, ``rail_displacement.pvd`` (+ ``vtk/*.vtu``) and ``summary.json``.
    All input is checked before anything is written.
    """
    cfg = simplified_cfg
    geometry = track_cfg.build_geometry()
    mesh = build_mesh(track_cfg.structure, geometry)
    s_lo, s_hi = float(mesh.sleeper_s[0]), float(mesh.sleeper_s[-1])
    s0, s1 = vehicle_range(cfg, s_lo, s_hi)
    obs = [s for s in cfg.observation_points if s_lo <= s <= s_hi]
    if len(obs) != len(cfg.observation_points):
        bad = [s for s in cfg.observation_points if s not in obs]
        raise ConfigError(f"simplified.observation_points {bad} lie outside the meshed track [{s_lo:g}, {s_hi:g}] m.")

    model = build_model(mesh)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n_steps = int(math.ceil((s1 - s0) / cfg.speed / cfg.dt))
    t = cfg.dt * np.arange(n_steps + 1)
    s_car = s0 + cfg.speed * t
    W = wheel_loads(geometry, cfg, s_car)  # (k,4,2)
    sides = np.tile([0, 1], 4)
    zeros = np.zeros((8, 3))

    def load_vector(k: int):
        # equation 21 (n_e = 0) and equation 22 as a sparse load (O(number of wheels))
        return sparse_rail_loads(model, sides, W["s_rail"][k].ravel(), W["f_W"][k].reshape(8, 3), zeros)

    obs_srail = [np.array([float(geometry.s_rail(sd, s)[0]) for s in obs]) for sd in (0, 1)]
    obs_xi = [np.asarray(geometry.rail(sd, np.array(obs), irregular=False).A_rail_W)[:, :, 0] for sd in (0, 1)]
    rail_nodes = [mesh.rail_nodes(sd) for sd in (0, 1)]
    frame_every = max(1, int(round(cfg.output_interval / cfg.dt)))

    icfg = track_cfg.integration if track_cfg.integration is not None else IntegrationConfig()
    icfg = dataclasses.replace(icfg, dt=cfg.dt, solver=cfg.solver)  # [track.integration] method, [simplified] dt
    integ = make_integrator(model, icfg)
    state = integ.initial_state(load_vector(0))  # static equilibrium: v = a = 0, no start-up transient
    disp = np.zeros((n_steps + 1, len(obs), 2, 2))  # (time, point, side, [vertical, lateral])
    frames, frame_t, ranges = [], [], []
    rail_s = mesh.node_s[rail_nodes[0]]  # both rails share the stations

    def record(k: int, state) -> None:
        for sd in (0, 1):
            u_W, _ = rail_displacement(model, sd, obs_srail[sd], state)
            v, l = vertical_lateral(u_W, obs_xi[sd])
            disp[k, :, sd, 0], disp[k, :, sd, 1] = v, l
        if cfg.vtk and k % frame_every == 0:
            if cfg.vtk_window is None:
                a, b = 0, rail_s.size
            else:  # only the rails around the car: the rest is at rest and would bloat the files
                a = int(np.searchsorted(rail_s, s_car[k] + cfg.axle_offsets.min() - cfg.vtk_window))
                b = int(np.searchsorted(rail_s, s_car[k] + cfg.axle_offsets.max() + cfg.vtk_window, side="right"))
            full = model.full_vector(state.u)
            frames.append(np.stack([full[rail_nodes[0][a:b], :3], full[rail_nodes[1][a:b], :3]]))
            frame_t.append(t[k])
            ranges.append((a, b))

    record(0, state)
    bar = None
    if progress:
        bar = tqdm(total=round(t[-1], 6), unit="sim s", desc="simplified loading", mininterval=0.5,
                   bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}, {rate_fmt}]")
    for k in range(1, n_steps + 1):
        state = integ.step(state, load_vector(k))
        record(k, state)
        if bar is not None:
            bar.update(cfg.dt)
    if bar is not None:
        bar.close()

    paths = write_simplified_outputs(out, cfg, model, t, s_car, obs, disp, W, frames, frame_t, ranges)
    summary = {
        "n_dofs": model.n_dofs, "bandwidth": model.bandwidth, "n_steps": n_steps, "dt": cfg.dt,
        "wheel_load_N": cfg.wheel_load, "track_range_m": [s_lo, s_hi], "vehicle_range_m": [s0, s1],
        "integration": to_mapping(icfg), "config": to_mapping(cfg),
        "peak_vertical_m": {f"{s:g}": float(np.abs(disp[:, i, :, 0]).max()) for i, s in enumerate(obs)},
        "peak_lateral_m": {f"{s:g}": float(np.abs(disp[:, i, :, 1]).max()) for i, s in enumerate(obs)},
    }
    paths["summary_json"] = out / "summary.json"
    write_new_text(paths["summary_json"], json.dumps(summary, indent=2))
    return paths
