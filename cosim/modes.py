"""The run modes of the cosim package (each also a ``railcosim`` subcommand, :mod:`cosim.cli`).

* :func:`extract`: the vehicle alone on the rigid track; the contact-load history of every vehicle step (or every
  ``[cosim] extract_interval``) to MCAP (the paper's section 3.2 realistic loading).
* :func:`run_track`: the FE track alone under a load history (:func:`track_from_log`: recorded in an MCAP file;
  :func:`track_simplified`: the EN 1991-2 loading of ``track_fe.analyses.simplified``, equations 12, 13 and 21,
  expressed as contact loads applied at the rail centroid so that equation 20 gives n_e = 0); writes its own MCAP.
* :func:`run_coupled`: the co-simulation of a scenario (in-process or two processes over zenoh), one MCAP log.
* :func:`replay`, :func:`inspect`, :func:`plot` live in :mod:`cosim.tools`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from railcore.strict import ConfigError

from .adapters import RealCase, build_track, case_from_scenario, make_vehicle
from .fields import LoadField
from .log import CosimRecorder, LogWriter
from .logproc import ProcessLogWriter
from .signals import ContactLoads

__all__ = ["extract", "run_track", "track_from_log", "track_simplified", "run_coupled", "ModeResult",
           "simplified_loads", "vehicle_duration"]


@dataclass
class ModeResult:
    """Files written (name -> path), in-memory results and the wall-clock split (s)."""

    files: dict[str, Path] = field(default_factory=dict)
    loads: ContactLoads | None = None
    observations: dict[str, np.ndarray] = field(default_factory=dict)
    wall: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)


def _scenario_meta(case: RealCase) -> dict:
    return {"doc": case.doc, "base_dir": case.base_dir, "cosim": dataclasses.asdict(case.cosim)}


def vehicle_duration(case: RealCase, sim) -> float:
    """Run length (s): ``cosim.duration``, else the vehicle's ``run.t_end``, else (run.s_end - s_start) / speed."""
    if case.cosim.duration > 0:
        return case.cosim.duration
    run = sim.config.run
    if getattr(run, "t_end", None):
        return float(run.t_end)
    if getattr(run, "s_end", None):
        return (float(run.s_end) - float(run.s_start)) / float(run.speed)
    raise ConfigError("the coupled/extract run length is unknown: set cosim.duration, vehicle.run.t_end or "
                      "vehicle.run.s_end in the scenario.")


def _bar(progress: bool, total: float, desc: str):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=round(total, 6), desc=desc, unit="s sim",
                bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s sim [{elapsed}<{remaining}, {rate_fmt}]")


def extract(scenario, out_dir, *, duration: float | None = None, chunk: float = 0.01, progress: bool = True,
            vehicle=None, log_meta: dict | None = None) -> ModeResult:
    """Vehicle alone on the rigid track (section 3.2): the contact loads of every vehicle step (every
    ``[cosim] extract_interval`` s if set, point samples) -> ``loads.mcap``.

    ``vehicle``: an already built :class:`~cosim.adapters.VehicleAdapter` (else built from the scenario);
    ``log_meta``: the log's ``run`` metadata record (e.g. the scenario file's sha256 and the run id)."""
    case = case_from_scenario(scenario)
    out = _out_folder(out_dir)
    t0 = time.perf_counter()
    veh = vehicle if vehicle is not None else make_vehicle(case)  # reads and checks every input file first
    out.mkdir(parents=True, exist_ok=True)
    T = duration if duration is not None else vehicle_duration(case, veh.sim)
    iv = case.cosim.extract_interval
    if iv > 0:
        every = int(round(iv / veh.dt))
        if every < 1 or abs(every * veh.dt - iv) > 1e-9 * iv:
            raise ConfigError(f"cosim.extract_interval = {iv:g} s is not a multiple of the vehicle step "
                              f"{veh.dt:g} s: set it to k x {veh.dt:g} s (or 0 for every step).")
        veh.sample_every = every
    res = ModeResult(wall={"build": time.perf_counter() - t0, "vehicle": 0.0, "logging": 0.0})
    path = out / "loads.mcap"
    parts = []
    from vehicle_mbs.simulation import Derailment

    bar = _bar(progress, T, "extract (rigid track)")
    with LogWriter(path, _scenario_meta(case), flush_sim=case.cosim.log_flush_sim,
                   extra_metadata=_log_meta({"mode": {"mode": "extract"}}, log_meta), scene=case.cosim.scene) as w:
        rec = CosimRecorder(w)
        first = veh.initial_loads()
        t_start = veh.t
        n_chunks = int(np.ceil(T / chunk - 1e-9))
        for k in range(n_chunks):
            t_end = t_start + min(T, (k + 1) * chunk)
            c = time.perf_counter()
            try:
                loads = veh.advance(t_end, None)
            except Derailment as exc:
                # a derailment stops the run; what was computed is kept and logged (issue 4)
                loads = getattr(exc, "partial_loads", None)
                if loads is None and not parts:
                    raise  # derailed at the first step: no load history to keep
                if loads is not None:
                    parts.append(loads)
                    rec.record_loads(loads, k + 1)
                res.info["derailment"] = str(exc)
                w.write("/vehicle/derailment", veh.t, {"t": veh.t, "message": str(exc)})
                w.mark_aborted(f"derailment: {exc}")
                break
            res.wall["vehicle"] += time.perf_counter() - c
            parts.append(loads)
            w0 = w.wall
            rec.record_loads(loads, k + 1)
            rec.record_obs("/vehicle/state", veh.t, veh.observe(), k + 1)
            res.wall["logging"] += w.wall - w0
            if bar is not None:
                bar.update(round(t_end - t_start - bar.n, 6))
        res.wall["scene"] = w.scene_wall  # [cosim] scene: the Foxglove scene's share of "logging"
    if bar is not None:
        bar.close()
    res.loads = ContactLoads.concat(parts)
    res.info["initial_loads"] = first
    res.files["loads_mcap"] = path
    return res


def run_track(scenario, loads: ContactLoads, out_dir, *, t_end: float | None = None, dt: float | None = None,
              name: str = "track.mcap", output_interval: float = 0.0, progress: bool = True, track=None,
              mode: str = "track") -> ModeResult:
    """The FE track alone under the piecewise-linear load history ``loads`` from its first sample time to
    ``t_end`` (default: the last sample). Logs the rail displacements at ``cosim.observation_points``
    (``/track/observation``) every ``output_interval`` s (0: every track step) and the applied load samples."""
    case = case_from_scenario(scenario)
    out = _out_folder(out_dir)
    t0w = time.perf_counter()
    tr = track if track is not None else build_track(case, dt)
    out.mkdir(parents=True, exist_ok=True)
    res = ModeResult(wall={"build": time.perf_counter() - t0w, "track": 0.0, "logging": 0.0})
    field_ = LoadField(loads, "constant")
    t0 = float(loads.t[0])
    t_end = float(loads.t[-1]) if t_end is None else float(t_end)
    n = int(np.floor((t_end - t0) / tr.dt + 1e-6))  # never past the last sample (no extrapolated loads)
    every = max(1, int(round(output_interval / tr.dt))) if output_interval > 0 else 1
    path = out / name
    obs_t, obs = [], {}
    bar = _bar(progress, n * tr.dt, f"FE track ({mode})")
    with LogWriter(path, _scenario_meta(case), flush_sim=case.cosim.log_flush_sim,
                   extra_metadata={"mode": {"mode": mode}}) as w:
        rec = CosimRecorder(w)
        rec.record_loads(loads)
        tr.start(loads.sample(0))
        for k in range(1, n + 1):
            c = time.perf_counter()
            tr.advance(t0 + k * tr.dt, field_)
            res.wall["track"] += time.perf_counter() - c
            if k % every == 0 or k == n:
                ob = tr.observe()
                w0 = w.wall
                rec.record_obs("/track/observation", tr.t, ob, k)
                res.wall["logging"] += w.wall - w0
                obs_t.append(tr.t)
                for key, v in ob.items():
                    obs.setdefault(key, []).append(v)
            if bar is not None and k % 100 == 0:
                bar.update(round(100 * tr.dt, 6))
    if bar is not None:
        bar.close()
    res.observations = {"t": np.array(obs_t), **{k: np.stack(v) for k, v in obs.items()}}
    res.loads = loads
    res.files["track_mcap"] = path
    return res


def track_from_log(scenario, log_path, out_dir, **kw) -> ModeResult:
    """:func:`run_track` under the contact loads recorded in the MCAP file ``log_path`` (bit-exact values)."""
    from .logread import loads_history, read_log

    log = read_log(log_path)
    return run_track(scenario, loads_history(log), out_dir, mode="realistic", **kw)


def simplified_loads(scenario, geometry, s_range: tuple[float, float], t_end: float | None = None,
                     dt: float | None = None) -> ContactLoads:
    """EN 1991-2 simplified loading (equations 12, 13, 21) as ContactLoads: 8 points (wheel = 2 axle + side) at
    the rail centroid (so equation 20 gives n_e = 0, i.e. equation 21), every ``dt`` (default [simplified] dt).

    The car starts with its first axle 1 m inside ``s_range`` (the meshed track, m) unless
    ``simplified.s_vehicle_start`` is set; it runs to ``t_end`` (s) or to ``s_vehicle_end`` / the end of s_range."""
    from railcore.strict import from_mapping
    from track_fe.analyses.simplified import SimplifiedConfig, wheel_loads

    case = case_from_scenario(scenario)
    cfg = from_mapping(SimplifiedConfig, case.doc.get("simplified", {}), "simplified")
    dt = dt or cfg.dt
    off = cfg.axle_offsets
    s0 = cfg.s_vehicle_start if cfg.s_vehicle_start is not None else s_range[0] + 1.0 - off.min()
    s1 = cfg.s_vehicle_end if cfg.s_vehicle_end is not None else s_range[1] - 1.0 - off.max()
    if t_end is None:
        t_end = (s1 - s0) / cfg.speed
    if not (s_range[0] <= s0 + off.min() and s0 + cfg.speed * t_end + off.max() <= s_range[1]):
        raise ConfigError(f"simplified loading: the car (centre {s0:g} m, {cfg.speed:g} m/s for {t_end:g} s) leaves "
                          f"the meshed track [{s_range[0]:g}, {s_range[1]:g}] m; shorten the run.")
    t = dt * np.arange(int(round(t_end / dt)) + 1)
    W = wheel_loads(geometry, cfg, s0 + cfg.speed * t)  # (k, 4 axles, 2 sides)
    k = t.size
    side = np.tile([0, 1], 4)
    s_c = np.repeat(W["s"], 2, axis=1)  # (k, 8) centreline arc length of each wheel
    p = np.zeros((k, 8, 3))
    for sd in (0, 1):
        sel = side == sd
        p[:, sel] = np.asarray(geometry.rail(sd, s_c[:, sel].ravel(), irregular=False).r_centroid_W).reshape(k, -1, 3)
    return ContactLoads(t, side, np.arange(8), W["s_rail"].reshape(k, 8), p, W["f_W"].reshape(k, 8, 3),
                        np.ones((k, 8), bool))


def track_simplified(scenario, out_dir, *, t_end: float | None = None, dt: float | None = None, **kw) -> ModeResult:
    """:func:`run_track` under the EN 1991-2 simplified loading (:func:`simplified_loads`)."""
    case = case_from_scenario(scenario)
    if not case.cosim.observation_points and "simplified" in case.doc:
        # observe where the [simplified] table asks (the same points as track_fe's own simplified run)
        obs = tuple(case.doc["simplified"].get("observation_points", ()))
        case = dataclasses.replace(case, cosim=dataclasses.replace(case.cosim, observation_points=obs))
    tr = build_track(case, dt)
    sl = tr.model.mesh.sleeper_s
    loads = simplified_loads(case, tr.geometry, (float(sl[0]), float(sl[-1])), t_end, tr.dt)
    return run_track(case, loads, out_dir, mode="simplified", track=tr, **kw)


def run_coupled(scenario, out_dir, *, transport: str | None = None, scheme: str | None = None,
                duration: float | None = None, progress: bool = True, log_process: bool = True,
                log_meta: dict | None = None, **coupling_overrides) -> ModeResult:
    """Coupled vehicle-track co-simulation of a scenario (``[cosim]`` table) into ``out_dir/cosim.mcap``.

    ``transport`` ("zenoh": the track in a second OS process, the default; "inprocess": a thread), ``scheme``,
    ``duration`` (s) and any :class:`~cosim.schemes.CouplingSettings` field override the scenario. Returns a
    :class:`ModeResult` with ``wall`` = {vehicle, track, exchange, logging, total} and ``info["result"]`` the
    :class:`~cosim.schemes.CouplingResult`. ``log_process``: write the MCAP file from a separate process
    (:mod:`cosim.logproc`), which keeps the logging cost of the run near zero on a multi-core machine.
    ``log_meta``: the log's ``run`` metadata record (e.g. the scenario file's sha256 and the run id)."""
    from .runner import run_inprocess, run_two_process

    case = case_from_scenario(scenario)
    cs = case.cosim.coupling
    if scheme is not None:
        coupling_overrides["scheme"] = scheme
    transport = transport or case.cosim.transport
    if transport not in ("zenoh", "inprocess"):
        raise ConfigError(f"transport = {transport!r}: use 'zenoh' or 'inprocess'.")
    out = _out_folder(out_dir)
    t0 = time.perf_counter()
    veh = make_vehicle(case, coupled=True)  # settled on the FE track's static deflection (inputs checked first)
    out.mkdir(parents=True, exist_ok=True)
    contact0 = float(veh.sim.timing.get("contact", 0.0))  # settling is not part of the coupled run
    T = duration if duration is not None else vehicle_duration(case, veh.sim)
    settings = dataclasses.replace(cs, duration=T, **coupling_overrides)
    case = dataclasses.replace(case, cosim=dataclasses.replace(case.cosim, coupling=settings, duration=T))
    res = ModeResult()
    path = out / "cosim.mcap"
    writer = ProcessLogWriter if log_process else LogWriter
    with writer(path, _scenario_meta(case), flush_sim=case.cosim.log_flush_sim,
                extra_metadata=_log_meta({"mode": {"mode": "coupled", "transport": transport}}, log_meta),
                scene=case.cosim.scene) as w:
        rec = CosimRecorder(w, every=case.cosim.log_every, exact_loads=False)  # a record, not a track input
        if transport == "inprocess":
            r = run_inprocess(veh, build_track(case), settings, _hash(case), rec, progress)
        else:
            r = run_two_process("cosim.adapters:make_coupled_vehicle", "cosim.adapters:make_track", case, settings, out,
                                case.cosim.zenoh, recorder=rec, progress=progress, vehicle=veh)
    res.wall = dict(r.wall)
    res.wall["log_close"] = getattr(w, "close_wall", 0.0)
    res.wall["setup"] = time.perf_counter() - t0 - r.wall["total"]
    res.wall["contact"] = float(veh.sim.timing.get("contact", 0.0)) - contact0
    res.info["result"] = r
    res.files["cosim_mcap"] = path
    return res


def _out_folder(out_dir) -> Path:
    """``out_dir`` as a Path; ConfigError at once (before anything is built) if it names something that is not a
    folder."""
    out = Path(out_dir)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise ConfigError(f"{out}: exists and is not a folder; choose another output folder")
    return out


def _log_meta(extra: dict, log_meta: dict | None) -> dict:
    return {**extra, "run": dict(log_meta)} if log_meta else extra


def _hash(case: RealCase) -> str:
    from .protocol import scenario_hash

    return scenario_hash(case)
