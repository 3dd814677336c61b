"""Orchestration of a scenario run: one output folder, one sub-folder per analysis, then the report.

Layout of ``out_dir``::

    simplified/   EN 1991-2 moving loads on the FE track (section 3.1): simplified.mcap, CSV, PNG, VTK series
    realistic/    extract/loads.mcap (vehicle on the rigid track, section 3.2; extract/wheel_signals.npz its Q, Y,
                  Y/Q per wheel at every recorded step) and the FE track under those loads (section 3.3):
                  realistic.mcap, CSV, PNG, VTK series
    coupled/      the co-simulation of vehicle and FE track: cosim.mcap
    report/       figures 10-13 and the summary tables, regenerated from the MCAP logs alone
    run_summary.json   wall time of every analysis next to its simulated time; for the coupled run also its
                       stretch, real-time factor and macro-step cost split (:func:`coupled_cost`)

Every analysis writes one MCAP log holding the contact loads on the rails (``/cosim/loads``) and the rail
displacements at the observation points (``/track/observation``); :mod:`scenarios.report` reads only those logs.
``realistic.mcap`` holds its loads by reference: a ``loads_link`` record naming ``extract/loads.mcap`` and its
sha256 (:data:`cosim.logread.LOADS_LINK`; the reader takes the loads from there), not a second copy of them.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
import traceback
from pathlib import Path

import numpy as np

from railcore.safe_files import check_output_tree, write_new_text
from railcore.strict import ConfigError
from scenarios.config import Scenario, load_scenario

__all__ = ["run_scenario", "MODE_RUNNERS"]

log = logging.getLogger(__name__)

#: recorded sample interval of the rail displacements (s): resolves the 28 Hz sleeper passing at 60 km/h
OUTPUT_INTERVAL = 2.0e-3


def _observation_points(scn: Scenario) -> tuple[float, ...]:
    from track_fe.analyses.simplified import SimplifiedConfig

    return scn.sections.get("simplified", SimplifiedConfig()).observation_points


def _write_log(path: Path, scn: Scenario, mode: str, loads, result, log_meta: dict,
               loads_log: Path | None = None) -> Path:
    """One MCAP log of a track run: the applied contact loads and the observed rail displacements. ``loads_log``:
    the finished log that already holds these loads (the realistic run's extract log): the log links to it
    (``cosim.logread.LOADS_LINK``) instead of writing them twice."""
    from cosim.log import CosimRecorder, LogWriter
    from cosim.logread import LOADS_LINK, loads_link
    from cosim.signals import ContactLoads

    if not isinstance(loads, ContactLoads):  # a track_fe LoadHistory
        loads = ContactLoads(loads.t, loads.side[0], loads.wheel, loads.s_rail, loads.p_contact_W, loads.f_W,
                             loads.active)
    meta = {"mode": {"mode": mode}, "run": log_meta}
    if loads_log is not None:
        meta[LOADS_LINK] = loads_link(path, loads_log)
    # written in one go after the run: one chunk per 10 s of simulated time (larger chunks compress the
    # repetitive simplified loads 1.5x better than the 0.5 s chunks a live run flushes)
    with LogWriter(path, {"doc": scn.raw, "base_dir": str(scn.path.parent.resolve())}, extra_metadata=meta,
                   flush_sim=10.0, flush_wall=60.0) as w:
        rec = CosimRecorder(w)
        if loads_log is None:
            rec.record_loads(loads)
        s_obs = np.asarray(result.observation_points, dtype=float)
        for k, t in enumerate(result.t):
            rec.record_obs("/track/observation", float(t), {"t": float(t), "s": s_obs,
                                                            "vertical": result.obs_vertical[k],
                                                            "lateral": result.obs_lateral[k]}, k)
    return path


def _track_run(scn: Scenario, history, out: Path, progress: bool, dt: float | None, mode: str, log_meta: dict,
               loads_log: Path | None = None) -> dict:
    from track_fe.analyses.recorded import run_recorded
    from track_fe.analyses.simplified import SimplifiedConfig

    track = scn.section("track")
    integration = track.integration if dt is None else dataclasses.replace(track.integration, dt=dt)
    simp = scn.sections.get("simplified", SimplifiedConfig())
    res = run_recorded(track, history, out, observation_points=_observation_points(scn), progress=progress,
                       integration=integration, output_interval=OUTPUT_INTERVAL,
                       vtk_interval=simp.output_interval if simp.vtk else None, vtk_window=simp.vtk_window)
    files = dict(res.paths)
    files["mcap"] = _write_log(out / f"{mode}.mcap", scn, mode, history, res, log_meta, loads_log)
    return {"files": files, "simulated_time": float(history.t[-1] - history.t[0])}


def _run_simplified(scn: Scenario, out: Path, progress: bool, log_meta: dict) -> dict:
    """EN 1991-2 loading (eqs 12-13, 21) as a load history on the FE track at the [simplified] time step."""
    from track_fe.analyses.recorded import history_from_simplified
    from track_fe.analyses.simplified import SimplifiedConfig

    cfg = scn.sections.get("simplified", SimplifiedConfig())
    history = history_from_simplified(scn.section("track"), cfg)
    return _track_run(scn, history, out, progress, cfg.dt, "simplified", log_meta)


def _vehicle_run_time(scn: Scenario) -> float:
    """Simulated time (s) of the vehicle's run on its track: [vehicle.run] t_end, else (s_end - s_start) / speed."""
    from vehicle_mbs.config import track_end_for_car

    cfg = scn.section("vehicle")
    run = cfg.run
    if run.t_end is not None:
        return float(run.t_end)
    s_end = run.s_end if run.s_end is not None else track_end_for_car(cfg, scn.section("track").build_geometry())
    return (float(s_end) - float(run.s_start)) / float(run.speed)


def _run_realistic(scn: Scenario, out: Path, progress: bool, log_meta: dict) -> dict:
    """The vehicle on the rigid track (cosim.extract), then the FE track under the extracted loads."""
    from cosim.adapters import case_from_scenario, make_vehicle
    from cosim.modes import extract
    from scenarios.point_signals import save_wheel_signals, wheel_signals_from_results
    from track_fe.loads.load_history import LoadHistory

    t0 = time.perf_counter()
    veh = make_vehicle(case_from_scenario(scn.path))  # the vehicle extract would build, kept for its records
    # the whole vehicle run ([cosim] duration is the length of the coupled run only)
    ex = extract(scn.path, out / "extract", duration=_vehicle_run_time(scn), progress=progress, vehicle=veh,
                 log_meta=log_meta)
    wall_vehicle = time.perf_counter() - t0
    # Q, Y, Y/Q per wheel at every recorded vehicle step, for the assessment (scenarios.assessment)
    wheel_npz = save_wheel_signals(out / "extract" / "wheel_signals.npz", wheel_signals_from_results(
        veh.sim.results()))
    cl = ex.loads
    history = LoadHistory(cl.t, cl.side, cl.s_rail, cl.p_contact_W, cl.f_W, cl.active, cl.wheel)
    # the track log links to the extract log's loads (exactly these, bit for bit) instead of repeating them
    r = _track_run(scn, history, out, progress, None, "realistic", log_meta, loads_log=ex.files["loads_mcap"])
    r["files"]["extract_mcap"] = ex.files["loads_mcap"]
    r["files"]["wheel_signals"] = wheel_npz
    r["wall_vehicle"] = wall_vehicle
    if "derailment" in ex.info:  # the vehicle run stopped: the track is loaded by what was computed
        r["derailment"] = ex.info["derailment"]
    return r


def coupled_range(scn: Scenario) -> tuple[float, float]:
    """(s_start (m), duration (s)) of the scenario's coupled run: from ``[run] coupled_s_start`` (default: the
    vehicle run's ``[vehicle.run] s_start``) for ``[cosim] duration`` s, or, when that is 0 (the default), to the
    end of the vehicle run (``[vehicle.run] t_end``, else ``s_end``, else the front axle 5 m before the end of the
    line): by default the coupled run covers the realistic loading's whole vehicle run. ConfigError (naming the
    fields) if that range is empty or leaves the track."""
    from vehicle_mbs.config import car_half_length, track_end_for_car

    cfg = scn.section("vehicle")
    run = cfg.run
    s0 = float(run.s_start if scn.run.coupled_s_start is None else scn.run.coupled_s_start)
    geometry = scn.section("track").build_geometry()
    # the vehicle file's own bound for run.s_end (the leading axle on the track), and a default run's end
    s_max = float(getattr(geometry, "s_end", geometry.length)) - car_half_length(cfg.vehicle)
    s_default = track_end_for_car(cfg, geometry)
    duration = float(scn.section("cosim").duration) if "cosim" in scn.sections else 0.0
    if duration <= 0.0:
        if run.t_end is not None and scn.run.coupled_s_start is None:
            duration = float(run.t_end)
        else:
            s1 = float(run.s_end) if run.s_end is not None else s_default
            duration = (s1 - s0) / float(run.speed)
    if duration <= 0.0:
        raise ConfigError(f"{scn.path}: the coupled run from run.coupled_s_start = {s0:g} m has no length (the "
                          f"vehicle run ends at {s0 + duration * float(run.speed):g} m): start it before the end "
                          "of the vehicle run, or set cosim.duration (s) > 0.")
    s_end = s0 + duration * float(run.speed)
    if s_end > s_max + 1e-6:
        raise ConfigError(f"{scn.path}: the coupled run from {s0:g} m for {duration:g} s at {float(run.speed):g} m/s "
                          f"ends at {s_end:g} m, beyond the last car position on the track ({s_max:g} m, the leading "
                          "axle at the end): shorten cosim.duration or move run.coupled_s_start back.")
    return s0, duration


def coupled_case(scn: Scenario, s_start: float | None = None):
    """The :class:`cosim.adapters.RealCase` of the scenario's coupled run: its vehicle from ``s_start`` (m, default
    :func:`coupled_range`'s) with the ``[run] coupled_vehicle_dt`` step. Returns (case, s_start (m), duration (s)
    of :func:`coupled_range`)."""
    import copy

    from cosim.adapters import case_from_scenario

    case = case_from_scenario(scn.path)
    s0, duration = coupled_range(scn)
    if s_start is not None:
        s0 = float(s_start)
    if s0 != float(scn.section("vehicle").run.s_start) or scn.run.coupled_vehicle_dt is not None:
        # the coupled run may cover a chosen stretch (e.g. around an observation point) and use its own vehicle
        # step (one vehicle step per macro step with the interface Jacobians)
        doc = copy.deepcopy(case.doc)
        veh = doc.setdefault("vehicle", {})
        if s0 != float(scn.section("vehicle").run.s_start):
            veh.setdefault("run", {})["s_start"] = s0
            veh["run"].pop("s_end", None)  # the length is the run's duration (coupled_range)
            veh["run"].pop("t_end", None)
        if scn.run.coupled_vehicle_dt is not None:
            veh.setdefault("solver", {})["dt"] = scn.run.coupled_vehicle_dt
        case = dataclasses.replace(case, doc=doc)
    return case, s0, duration


def _run_coupled(scn: Scenario, out: Path, progress: bool, log_meta: dict) -> dict:
    from cosim.modes import run_coupled

    case, s0, duration = coupled_case(scn)
    res = run_coupled(case, out, progress=progress, log_meta=log_meta, duration=duration)
    return {"files": dict(res.files), "simulated_time": duration, "s_start": s0,
            "s_end": s0 + duration * float(scn.section("vehicle").run.speed), "wall_split": dict(res.wall),
            **coupled_cost(res, duration)}


def coupled_cost(res, duration: float) -> dict:
    """The cost figures of a coupled run (``cosim.modes.run_coupled``'s :class:`~cosim.modes.ModeResult`) for
    ``run_summary.json``: ``real_time_factor`` (wall of the coupled loop / simulated time, -), ``macro_steps``,
    ``macro_step_s`` (s) and ``macro_step_cost_ms``, the mean wall time per macro step (ms) split into vehicle
    (its dynamics without the contact), contact (the wheel-rail contact evaluation), track (the FE track's
    compute, as it reports it), exchange (transport and codec of both messages, waiting), logging (the records
    handed to the log process) and other (the rest of the loop: progress, stations, bookkeeping), and
    ``setup_s`` (settling, the track's start, process start-up: wall outside the loop)."""
    w = res.wall
    r = res.info.get("result")
    n = max(int(getattr(r, "steps", 0) or 0), 1)
    loop = float(w.get("total", 0.0)) - float(w.get("startup", 0.0))
    contact = float(w.get("contact", 0.0))
    parts = {"vehicle": float(w.get("vehicle", 0.0)) - contact, "contact": contact,
             "track": float(w.get("track", 0.0)), "exchange": float(w.get("exchange", 0.0)),
             "logging": float(w.get("logging", 0.0))}
    parts["other"] = max(0.0, loop - sum(parts.values()))
    return {"real_time_factor": loop / duration if duration > 0 else None, "macro_steps": n,
            "macro_step_s": duration / n, "loop_wall_s": loop,
            "macro_step_cost_ms": {k: 1e3 * v / n for k, v in parts.items()},
            "setup_s": float(w.get("setup", 0.0)) + float(w.get("startup", 0.0))}


MODE_RUNNERS = {"simplified": _run_simplified, "realistic": _run_realistic, "coupled": _run_coupled}


#: written into the output folder when a run starts: which scenario (file sha256) the folder's results belong to
STAMP = "run_scenario.json"


def prepare_output(out: Path, scn: Scenario, modes) -> str:
    """Check the output folder before anything is written, stamp it, and move the earlier results of the modes
    about to run aside (``<mode>.previous``, as is ``report``): returns the new run id.

    Refused (ConfigError, nothing written or moved): ``out`` is not a folder; it contains a symbolic link; it is
    not empty and holds no railcosim run (no :data:`STAMP`) or the results of another scenario (the stamp's
    sha256 differs from the scenario file's). A folder that contains the scenario file itself is that scenario's
    own (a sweep point's folder: ``points/<id>/scenario.toml``)."""
    import shutil
    import uuid

    if out.exists() or out.is_symlink():
        if out.is_symlink() or not out.is_dir():
            raise ConfigError(f"--out {out}: exists and is not a folder (or is a symbolic link); choose a new or "
                              "empty folder")
        check_output_tree(out)
        entries = sorted(p.name for p in out.iterdir())
        # a folder that holds the scenario file itself (e.g. a sweep point's folder) belongs to that scenario
        own = Path(scn.path).resolve().parent == out.resolve()
        if entries and not own:
            stamp = out / STAMP
            if not stamp.exists() and (out / "run_summary.json").is_file():
                stamp = out / "run_summary.json"  # a run of a railcosim version before the stamp: same field
            try:
                old = json.loads(stamp.read_text())
                old_sha = old["sha256"]
            except FileNotFoundError:
                raise ConfigError(f"--out {out}: the folder is not empty ({', '.join(entries[:5])}"
                                  f"{', ...' if len(entries) > 5 else ''}) and holds no railcosim run ({STAMP} "
                                  "missing); choose a new or empty folder") from None
            except (ValueError, KeyError, TypeError):
                raise ConfigError(f"{stamp}: unreadable; remove the folder or choose another --out") from None
            if old_sha != scn.sha256:
                raise ConfigError(f"--out {out}: holds the results of another scenario ({old.get('scenario', '?')},"
                                  f" sha256 {str(old_sha)[:12]}...; this is {scn.path}, sha256 {scn.sha256[:12]}...)."
                                  " Choose another --out, or remove the folder")
    out.mkdir(parents=True, exist_ok=True)
    for name in (*modes, "report"):
        d = out / name
        if d.exists():
            prev = out / f"{name}.previous"
            if prev.exists():
                shutil.rmtree(prev)
            d.rename(prev)
    run_id = uuid.uuid4().hex
    write_new_text(out / STAMP, json.dumps({"scenario": str(scn.path), "sha256": scn.sha256, "run_id": run_id,
                                            "modes": list(modes), "started": time.strftime("%Y-%m-%dT%H:%M:%S")},
                                           indent=2))
    return run_id


def run_scenario(path, out_dir=None, only=None, progress=True, report=True) -> dict:
    """Run the analyses of scenario ``path`` into ``out_dir`` (default ``runs/<name>``), then the report
    (``report=False``: no report, e.g. for the points of a sweep).

    Everything is validated before the first file is written: the whole scenario with every file it names
    (profiles, tables) and the requested modes, then the output folder (:func:`prepare_output`: never another
    scenario's results, never through a symbolic link). An analysis that fails (e.g. a derailment) is recorded in
    ``run_summary.json`` with its message, the other analyses and the report still run, and the error is raised
    at the end. The report is built only from logs of this scenario (sha256 in each log's ``run`` metadata) that
    ended as finished (or stopped by a derailment). Ctrl-C stops the run: the logs are closed as ``aborted``.
    Returns the summary dict.
    """
    scn = load_scenario(path)
    modes = scn.run.modes if only is None else tuple(only)
    for m in modes:
        if m not in MODE_RUNNERS:
            raise ConfigError(f"analysis {m!r} is unknown; choose from {', '.join(MODE_RUNNERS)}.")
    if "coupled" in modes:
        coupled_range(scn)  # the coupled stretch lies on the track (ConfigError otherwise, before any output)
    preflight(scn, modes)
    out = Path(out_dir) if out_dir is not None else Path("runs") / scn.name
    run_id = prepare_output(out, scn, modes)
    log_meta = {"scenario_sha256": scn.sha256, "run_id": run_id}
    summary = {"scenario": str(scn.path), "sha256": scn.sha256, "run_id": run_id, "modes": {}}
    failures, derailed = [], []
    for m in modes:
        t0 = time.perf_counter()
        try:
            r = MODE_RUNNERS[m](scn, out / m, progress, log_meta)
            entry = {"status": "derailed" if "derailment" in r else "ok", **r}
            if "derailment" in r:
                derailed.append((m, r["derailment"]))
        except KeyboardInterrupt:
            summary["modes"][m] = {"status": "interrupted", "wall_time_s": time.perf_counter() - t0}
            write_new_text(out / "run_summary.json", json.dumps(summary, indent=2, default=str))
            raise
        except Exception as exc:  # keep going: the other analyses and the report are still useful
            from cosim.log import is_interrupt

            if is_interrupt(exc):  # Ctrl-C inside exudyn arrives wrapped in its own exception
                summary["modes"][m] = {"status": "interrupted", "wall_time_s": time.perf_counter() - t0}
                write_new_text(out / "run_summary.json", json.dumps(summary, indent=2, default=str))
                raise KeyboardInterrupt from None
            failures.append((m, exc))
            entry = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
                     "traceback": traceback.format_exc(limit=8)}
        entry["wall_time_s"] = time.perf_counter() - t0
        if entry.get("simulated_time"):  # the whole analysis (set-up included) against its simulated time
            entry["wall_per_simulated"] = entry["wall_time_s"] / entry["simulated_time"]
        summary["modes"][m] = entry
    if report:
        t0 = time.perf_counter()
        from scenarios.report import report_for_scenario

        summary["report"] = {k: str(v) for k, v in report_for_scenario(scn.path, out, out / "report",
                                                                        scenario_sha256=scn.sha256).items()}
        summary["report_wall_time_s"] = time.perf_counter() - t0
    write_new_text(out / "run_summary.json", json.dumps(summary, indent=2, default=str))
    _log_table(summary)
    if failures:
        m, exc = failures[0]
        raise RuntimeError(f"analysis {m!r} failed: {exc} (details in {out / 'run_summary.json'})") from exc
    if derailed:
        m, msg = derailed[0]
        raise Derailed(f"analysis {m!r}: the vehicle derailed ({msg}); the outputs up to that point are in {out}")
    return summary


def preflight(scn: Scenario, modes) -> None:
    """Read and check every input the modes will need before any output exists (ConfigError naming the file,
    line or field): the vehicle's wheel and rail profiles, and the observation points on the meshed track."""
    needs_vehicle = any(m in ("realistic", "coupled") for m in modes)
    if needs_vehicle and "vehicle" in scn.sections:
        from contact.profiles import load_rail_profile, load_wheel_profile
        from vehicle_mbs.contact_setup import contact_config

        cfg = scn.section("vehicle")
        cc = contact_config(cfg.vehicle, cfg.contact)
        try:
            load_wheel_profile(cc.wheel_profile, back_offset=cc.wheel_back_offset)
            load_rail_profile(cc.rail_profile, file_cant=cc.rail_file_cant)
        except ConfigError as exc:
            raise ConfigError(f"{scn.path} [vehicle]: {exc}") from None
    track = scn.sections.get("track")
    if track is None:
        return
    pts = [("simplified.observation_points", p) for p in _observation_points(scn)]
    if "cosim" in scn.sections:
        pts += [("cosim.observation_points", p) for p in scn.section("cosim").observation_points]
    if not pts:
        return
    s0, s1 = track_extent(track)
    for where, p in pts:
        if not s0 <= p <= s1:
            raise ConfigError(f"{scn.path}: {where} contains {p:g} m, outside the meshed track [{s0:g}, {s1:g}] m; "
                              "move the observation point onto the track.")


def track_extent(track) -> tuple[float, float]:
    """Centreline arc-length range (m) of the scenario's meshed track (first and last sleeper)."""
    from track_fe.mesh.track_mesh import sleeper_stations

    geometry = track.build_geometry()
    s0 = float(getattr(geometry, "s_begin", 0.0))
    s = sleeper_stations(track.structure, s0, s0 + float(geometry.length))
    return float(s[0]), float(s[-1])


class Derailed(RuntimeError):
    """A vehicle run of the scenario stopped at a derailment (its outputs up to then are kept)."""


def _log_table(summary: dict) -> None:
    """The run's summary table, one INFO record per line (the command line prints them on stdout)."""
    log.info(f"{'analysis':<12} {'status':<8} {'simulated (s)':>14} {'wall (s)':>10} {'wall/simulated':>15}")
    for m, e in summary["modes"].items():
        sim = e.get("simulated_time")
        ratio = e.get("wall_per_simulated")
        log.info(f"{m:<12} {e['status']:<8} {sim if sim is None else round(sim, 2)!s:>14} {e['wall_time_s']:>10.1f} "
                 f"{'' if ratio is None else f'{ratio:.1f}':>15}")
    c = summary["modes"].get("coupled", {})
    if c.get("macro_step_cost_ms"):
        split = ", ".join(f"{k} {v:.2f}" for k, v in c["macro_step_cost_ms"].items())
        log.info(f"coupled: {c['macro_steps']} macro steps of {1e3 * c['macro_step_s']:.3g} ms, real-time factor "
                 f"{c['real_time_factor']:.1f} (the loop; set-up {c['setup_s']:.0f} s); per macro step (ms): {split}")
