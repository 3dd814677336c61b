"""Rigid-track runs of the vehicle: :func:`run_rigid` and loading a case from a vehicle or scenario TOML.

``run_rigid(config, geometry, t_end=None, s_end=None, out=DIR, progress=True)`` settles the car, runs it at its
constant speed and writes into ``DIR``:

* ``wheel_loads.csv``: per record (the means over its ``record_every`` steps) ``t`` (s), ``s_car`` (m, car body centre),
  ``speed`` (m/s) and per wheel
  ``w{1..4}{l,r}_`` + ``Q`` (N), ``Y`` (N), ``YQ`` (-), ``s_rail`` (m), ``flange`` (0/1) (conventions of
  :mod:`vehicle_mbs.outputs`);
* ``bodies.csv``: per record the CG position (m) and velocity (m/s) of the 7 bodies in W;
* ``results.npz``: the full record arrays (bodies, wheels, contact patches (n, 4, NSLOT)) for post-processing;
* ``run_summary.json``: settings, wall time, real-time factor, exudyn/contact split, derailment message if any.

A derailment stops the run with a clear message; everything computed up to then is written.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from railcore.safe_files import replacing, write_new_text
from railcore.strict import ConfigError, load_toml, to_mapping

from .config import VehicleConfig, load_vehicle_config, track_end_for_car, validate_against_track

__all__ = ["RunResult", "run_rigid", "load_case", "write_outputs", "DEFAULT_GEOMETRY"]

#: the case-study line (Iberian gauge): the default track of ``railcosim vehicle VEHICLE.toml``
DEFAULT_GEOMETRY = "suburban"


@dataclass
class RunResult:
    """What a run produced: the simulation (records in ``sim.results()``), files written, timing, derailment."""

    sim: Any
    files: list = field(default_factory=list)
    wall_time: float = 0.0
    simulated_time: float = 0.0
    derailment: str | None = None

    @property
    def real_time_factor(self) -> float:
        """Wall time over simulated time (-); <= 1 is faster than real time."""
        return self.wall_time / self.simulated_time if self.simulated_time > 0 else float("nan")


def _geometry_from_name(name: str):
    from track_fe.interface import DATA_DIR, TrackGeometry, load_geometry_toml

    p = Path(name)
    if not p.is_file():
        p = DATA_DIR / f"geometry_{name}.toml"
    if not p.is_file():
        raise ConfigError(f"geometry {name!r}: neither a file nor a shipped geometry in {DATA_DIR}.")
    return TrackGeometry.from_config(load_geometry_toml(p))


def load_case(path: str | Path, overrides: dict | None = None, geometry: str | None = None):
    """(VehicleConfig, TrackGeometry) from a vehicle TOML or a scenario TOML.

    * vehicle TOML (``[vehicle.car_body]`` ...): the track is ``geometry`` (a geometry TOML path or a shipped name,
      default the case-study line ``suburban``);
    * scenario TOML (``[track.geometry]``): the track of the scenario; its optional ``[vehicle]`` table holds
      ``file`` (vehicle TOML path or shipped name, default ``manchester_passenger_iberian``), override tables
      ``run``, ``solver``, ``contact`` of the vehicle file and ``friction``
      (:func:`vehicle_mbs.config.scenario_vehicle_overrides`).
    """
    from .config import DATA_DIR, scenario_vehicle_overrides

    path = Path(path)
    if not path.suffix and not path.exists():
        path = DATA_DIR / f"{path.name}.toml"
    doc = load_toml(path)
    over = dict(overrides or {})
    if "track" in doc:
        from track_fe.interface import scenario_geometry

        veh = doc.get("vehicle", {})
        if not isinstance(veh, dict):
            raise ConfigError(f"{path}: [vehicle] must be a table.")
        try:
            vfile, veh = scenario_vehicle_overrides(veh)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        vpath = Path(vfile)
        if not vpath.is_absolute() and (path.parent / vpath).is_file():
            vpath = path.parent / vpath
        cfg = load_vehicle_config(vpath, _merge(veh, over))
        geo = scenario_geometry(path)
    else:
        cfg = load_vehicle_config(path, over)
        geo = _geometry_from_name(geometry or DEFAULT_GEOMETRY)
    if geometry is not None and "track" in doc:
        geo = _geometry_from_name(geometry)
    validate_against_track(cfg, geo)
    return cfg, geo


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def run_rigid(config: VehicleConfig, geometry: Any, t_end: float | None = None, s_end: float | None = None,
              out: str | Path | None = None, progress: bool = True, wheel_rail: Any = None,
              chunk: float = 0.05) -> RunResult:
    """Run the car on the rigid ``geometry`` until run time ``t_end`` (s) or car-body arc length ``s_end`` (m).

    Defaults: ``config.run.t_end``, else ``config.run.s_end``, else the end of the track. Writes the files of
    the module docstring into ``out`` (if given). Returns a :class:`RunResult`; a derailment is reported in
    ``RunResult.derailment`` (and printed), not raised."""
    from .simulation import Derailment, VehicleSimulation
    from .track import RigidTrack

    validate_against_track(config, geometry)
    V = config.run.speed
    if t_end is None and s_end is None:
        t_end, s_end = config.run.t_end, config.run.s_end
    if t_end is None:
        s_stop = track_end_for_car(config, geometry) if s_end is None else float(s_end)
        if not s_stop > config.run.s_start:
            raise ConfigError(f"s_end = {s_stop} m must be larger than run.s_start = {config.run.s_start} m.")
        t_end = (s_stop - config.run.s_start) / V
    if not t_end > 0:
        raise ConfigError(f"t_end = {t_end} s must be > 0.")
    if out is not None:
        Path(out).mkdir(parents=True, exist_ok=True)
    sim = VehicleSimulation(config, geometry, RigidTrack(geometry), wheel_rail=wheel_rail)
    res = RunResult(sim)
    t0 = time.perf_counter()
    sim.settle()
    t_settle = time.perf_counter() - t0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(t_end, 6), unit="s sim", desc="vehicle (rigid track)", bar_format=(
            "{l_bar}{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}, {rate_fmt}{postfix}]"))
    t_run0 = time.perf_counter()
    try:
        while sim.t < t_end - 0.5 * sim.dt:
            t_next = min(t_end, sim.t + chunk)
            before = sim.t
            sim.advance(t_next)
            if bar is not None:
                last = sim.last
                bar.set_postfix_str(f"v={last.speed * 3.6:.1f} km/h s={last.bodies['s'][0]:.1f} m"
                                    if last is not None else "")
                bar.update(round(sim.t - before, 6))
    except Derailment as exc:
        res.derailment = str(exc)
        if bar is not None:
            bar.write(f"railcosim vehicle: {exc}")
    finally:
        if bar is not None:
            bar.close()
    res.wall_time = time.perf_counter() - t_run0
    res.simulated_time = max(sim.t, 0.0)
    if out is not None:
        res.files = write_outputs(sim, Path(out), res, settle_wall=t_settle)
    return res


def write_outputs(sim: Any, out: Path, res: RunResult | None = None, settle_wall: float = 0.0) -> list[Path]:
    """Write wheel_loads.csv, bodies.csv, results.npz and run_summary.json into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    r = sim.results()
    n = len(r["t"])
    W = r["wheels"]
    cols = ["t", "s_car", "speed"]
    data = [r["t"], r["bodies"]["s"][:, 0] if n else np.zeros(0), r["speed"]]
    for k in range(8):
        name = f"w{k // 2 + 1}{'lr'[k % 2]}_"
        for f in ("Q", "Y", "YQ", "s_rail", "flange"):
            cols.append(name + f)
            data.append(W[f][:, k].astype(float) if n else np.zeros(0))
    files = []
    p = out / "wheel_loads.csv"
    with replacing(p) as tmp:  # every output: never through a symbolic link, never half-written
        np.savetxt(tmp, np.column_stack(data) if n else np.zeros((0, len(cols))), delimiter=",",
                   header=",".join(cols), comments="", fmt="%.8g")
    files.append(p)
    from .model import BODY_NAMES

    bcols = ["t"]
    bdata = [r["t"]]
    for i, bn in enumerate(BODY_NAMES):
        for j, ax in enumerate("xyz"):
            bcols.append(f"{bn}_{ax}")
            bdata.append(r["bodies"]["p_W"][:, i, j] if n else np.zeros(0))
        for j, ax in enumerate("xyz"):
            bcols.append(f"{bn}_v{ax}")
            bdata.append(r["bodies"]["v_W"][:, i, j] if n else np.zeros(0))
    p = out / "bodies.csv"
    with replacing(p) as tmp:
        np.savetxt(tmp, np.column_stack(bdata) if n else np.zeros((0, len(bcols))), delimiter=",",
                   header=",".join(bcols), comments="", fmt="%.10g")
    files.append(p)
    p = out / "results.npz"
    with replacing(p) as tmp:
        np.savez_compressed(tmp, **r)
    files.append(p)
    tm = sim.timing
    summary = {
        "vehicle": sim.vehicle.name, "config": to_mapping(sim.config), "dt_s": sim.dt,
        "simulated_time_s": res.simulated_time if res else sim.t, "wall_time_s": res.wall_time if res else None,
        "settle_wall_time_s": settle_wall,
        "real_time_factor": res.real_time_factor if res else None,
        "steps": tm["steps"], "contact_time_s": tm["contact"], "prestep_time_s": tm["prestep"],
        "derailment": res.derailment if res else None,
        "speed_min_max_m_s": [float(r["speed"].min()), float(r["speed"].max())] if n else None,
    }
    p = out / "run_summary.json"
    write_new_text(p, json.dumps(summary, indent=2, default=str))
    files.append(p)
    return files
