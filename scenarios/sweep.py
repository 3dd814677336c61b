"""``railcosim sweep``: a parameter study on Dask distributed, with the EN 14363 assessment of every point.

Layout of the output folder::

    sweep.json                 the sweep: file, base scenario, analyses, the points (id, hash, parameter values)
    points/<id>/scenario.toml  the point's whole scenario (run it alone: railcosim run points/<id>/scenario.toml)
    points/<id>/<analysis>/    what railcosim run writes (simplified, realistic, coupled) or vehicle/ (railcosim
                               vehicle's files and wheel_signals.npz)
    points/<id>/point.json     written last: status (ok, derailed, failed), error, wall times, hash
    results.csv, results.parquet   one row per point and analysis: parameters, status, the quantities
    plots/                     each quantity against each swept parameter with its limit; heat maps for two

Each point runs as one Dask task (:func:`run_point`, a plain function of plain data, so any Dask cluster can run
it): its own folder, and for the coupled analysis its own zenoh key prefix (``[cosim.zenoh] key_prefix``, set by
:mod:`scenarios.sweep_config`) and a free loopback port picked by the point's coupled run
(:func:`cosim.runner.run_two_process`), so coupled points run side by side. A point whose ``point.json`` says ok or
derailed with the same hash is not run again; a failed point is reported with its error, the others go on, and the
next invocation runs it again. The assessment (:func:`assess_point`) reads only the point's files, so it is
recomputed for every point at the end of every invocation.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
import uuid
from pathlib import Path

import numpy as np

from railcore.safe_files import replacing, save_figure, write_new_text
from railcore.strict import ConfigError

from .assessment import LIMITS, QUANTITIES, AssessmentSettings, assess, assess_track
from .sweep_config import TRACK_ANALYSES, Sweep, load_sweep
from .sweep_points import point_toml

__all__ = ["assess_point", "plot_results", "point_spec", "run_point", "run_sweep", "write_table"]

DONE = ("ok", "derailed")


def point_spec(sweep: Sweep, point, out: Path) -> dict:
    """The plain-data description of one point that :func:`run_point` needs (sent to the worker)."""
    return {"id": point.id, "hash": point.hash, "index": point.index, "params": point.params,
            "toml": point_toml(point.doc), "analyses": list(sweep.analyses),
            "out": str((out / "points" / point.id).resolve())}


def _write_json(path: Path, data: dict) -> None:
    write_new_text(path, json.dumps(data, indent=2, default=str))  # atomic: never a half-written marker


def run_point(spec: dict) -> dict:
    """Run one point's analyses into ``spec["out"]`` (in a Dask worker). Never raises: a failure is returned
    (and written to ``point.json``) with its error and traceback."""
    out = Path(spec["out"])
    res = {"id": spec["id"], "hash": spec["hash"], "index": spec["index"], "params": spec["params"],
           "status": "ok", "error": None, "wall_time_s": {}, "host": os.uname().nodename, "pid": os.getpid()}
    t_all, cpu_all = time.perf_counter(), time.process_time()
    try:
        out.mkdir(parents=True, exist_ok=True)
        scen = out / "scenario.toml"
        write_new_text(scen, spec["toml"])
        if (out / "point.json").exists():
            (out / "point.json").unlink()  # a rerun of a failed point: its old marker goes first
        if "coupled" in spec["analyses"]:
            import multiprocessing as mp

            if mp.current_process().daemon:
                raise RuntimeError(
                    "this Dask worker runs as a daemonic process, which cannot start the coupled run's track and "
                    "log-writer processes: start the workers with DASK_DISTRIBUTED__WORKER__DAEMON=False in their "
                    "environment (railcosim sweep's local cluster does this itself)")
        if "vehicle" in spec["analyses"]:
            from scenarios.point_signals import (
                save_wheel_signals,
                wheel_signals_from_results,
            )
            from vehicle_mbs.run import load_case, run_rigid

            t0 = time.perf_counter()
            cfg, geo = load_case(scen)
            r = run_rigid(cfg, geo, out=out / "vehicle", progress=False)
            save_wheel_signals(out / "vehicle" / "wheel_signals.npz", wheel_signals_from_results(r.sim.results()))
            res["wall_time_s"]["vehicle"] = time.perf_counter() - t0
            if r.derailment:
                res["status"], res["derailment"] = "derailed", r.derailment
        modes = [a for a in spec["analyses"] if a in TRACK_ANALYSES]
        if modes:
            from scenarios.runner import Derailed, run_scenario

            try:
                summary = run_scenario(scen, out_dir=out, only=tuple(modes), progress=False, report=False)
            except Derailed as exc:
                res["status"], res["derailment"] = "derailed", str(exc)
                summary = json.loads((out / "run_summary.json").read_text())
            for m, e in summary["modes"].items():
                res["wall_time_s"][m] = e["wall_time_s"]
    except Exception as exc:  # noqa: BLE001 - the point failed: reported, the sweep goes on
        res.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=12))
    res["wall_time_s"]["total"] = time.perf_counter() - t_all
    # CPU time of this worker process (all its threads; not the coupled run's track process): on a loaded machine
    # cpu / wall says how much of a core the point had
    res["cpu_time_s"] = time.process_time() - cpu_all
    try:
        _write_json(out / "point.json", res)
    except Exception as exc:  # noqa: BLE001 - the folder itself is unusable: the result still goes back to the client
        res.setdefault("error", f"{type(exc).__name__}: {exc}")
    return res


def _vehicle_constants(scenario: Path) -> tuple[float, float, np.ndarray]:
    """(largest flange angle of the wheel profile (rad), friction coefficient (-), static wheel loads Q0 (8,) N).

    Q0 = M g / 8: the car's weight shared equally by its 8 wheels (the car is symmetric)."""
    from contact.profiles import load_wheel_profile
    from vehicle_mbs.model import GRAVITY
    from vehicle_mbs.run import load_case

    from .assessment import max_flange_angle

    cfg, _ = load_case(scenario)
    v = cfg.vehicle
    prof = load_wheel_profile(v.wheelset.wheel_profile)
    return max_flange_angle(prof.y, prof.z), float(v.friction), np.full(8, v.total_mass * GRAVITY / 8.0)


def assess_point(point_dir, analyses, settings: AssessmentSettings) -> dict[str, dict]:
    """Quantities per analysis of a finished point (reads only its files): analysis -> {quantity: value}."""
    from scenarios.point_signals import (
        load_wheel_signals,
        track_displacements,
        wheel_signals_from_log,
    )

    d = Path(point_dir)
    out: dict[str, dict] = {}
    consts = None
    for a in analyses:
        q = {k: math.nan for k in QUANTITIES}
        sig = None
        if a == "vehicle" and (d / "vehicle" / "wheel_signals.npz").is_file():
            sig = load_wheel_signals(d / "vehicle" / "wheel_signals.npz")
        elif a == "realistic" and (d / "realistic" / "extract" / "wheel_signals.npz").is_file():
            sig = load_wheel_signals(d / "realistic" / "extract" / "wheel_signals.npz")
        elif a == "coupled" and (d / "coupled" / "cosim.mcap").is_file():
            sig = wheel_signals_from_log(d / "coupled" / "cosim.mcap")
        if sig is not None and sig.t.size:
            if consts is None:
                consts = _vehicle_constants(d / "scenario.toml")
            g, mu, Q0 = consts
            q.update(assess(sig.s_ws, sig.Q, sig.Y, sig.YQ, Q0, flange_angle=g, mu=mu, settings=settings))
        if a in TRACK_ANALYSES and (d / a).is_dir():
            tr = track_displacements(d / a)
            q.update(assess_track(tr["wheel_vertical"], tr["wheel_lateral"], tr["obs_vertical"], tr["obs_lateral"],
                                  tr["spring_peaks"]))
        out[a] = q
    return out


def _client(workers: int | None, scheduler: str | None):
    """(client, cluster or None). The local cluster speaks TLS with a certificate made for this run
    (``Security.temporary()``, held in memory only): Dask runs whatever pickled function a client submits, so a
    plain TCP scheduler on loopback would run the code of any local process that connects; without the
    certificate the TLS handshake fails. Scheduler and dashboard listen on loopback only."""
    import dask
    from dask.distributed import Client, LocalCluster
    from distributed.security import Security

    if scheduler:
        return Client(scheduler), None
    # not daemonic: a coupled point starts the track process and the MCAP writer process (cosim.logproc)
    dask.config.set({"distributed.worker.daemon": False})
    n = workers or os.cpu_count() or 1
    security = Security.temporary()
    # one single-threaded process per core: a point is one Python process (its coupled run adds the track's)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1", protocol="tls://",
                           security=security, dashboard_address="127.0.0.1:0")
    return Client(cluster, security=security), cluster


def _done(out: Path, p) -> dict | None:
    f = out / "points" / p.id / "point.json"
    if not f.is_file():
        return None
    try:
        r = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    return r if r.get("hash") == p.hash and r.get("status") in DONE else None


def run_sweep(path, out_dir, workers: int | None = None, scheduler: str | None = None,
              log=print) -> dict:
    """Run sweep file ``path`` into ``out_dir`` on a local Dask cluster (``workers`` processes, default one per
    core) or on the cluster of ``scheduler`` (``tcp://HOST:PORT``); then the table and the plots. Returns
    ``{"points": {id: point result}, "rows": [...], "files": {...}, "ran": n, "skipped": n, "failed": n}``."""
    if workers is not None and scheduler:
        raise ConfigError("--workers and --scheduler exclude each other: the scheduler's cluster has its workers.")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers = {workers}: give at least 1.")
    sweep = load_sweep(path)  # every point validated: nothing is written for a bad sweep
    out = Path(out_dir)
    (out / "points").mkdir(parents=True, exist_ok=True)
    _write_json(out / "sweep.json", {
        "sweep": str(sweep.path.resolve()), "name": sweep.name, "base": str(sweep.base),
        "analyses": list(sweep.analyses), "swept": list(sweep.swept_keys),
        "points": [{"id": p.id, "index": p.index, "hash": p.hash, "params": p.params} for p in sweep.points]})
    results: dict[str, dict] = {}
    todo = []
    for p in sweep.points:
        r = _done(out, p)
        if r is None:
            todo.append(p)
        else:
            results[p.id] = dict(r, skipped=True)
    log(f"railcosim sweep: {sweep.name}: {len(sweep.points)} points x {', '.join(sweep.analyses)}; "
        f"{len(results)} already done, {len(todo)} to run")
    t0 = time.perf_counter()
    if todo:
        from dask.distributed import as_completed

        client, cluster = _client(workers, scheduler)
        try:
            log(f"railcosim sweep: Dask dashboard {client.dashboard_link} "
                f"({len(client.scheduler_info().get('workers', {}))} workers)")
            specs = [point_spec(sweep, p, out) for p in todo]
            tag = uuid.uuid4().hex[:6]
            futs = client.map(run_point, specs, key=[f"railcosim-point-{s['id']}-{tag}" for s in specs],
                              pure=False)
            by_key = {f.key: s for f, s in zip(futs, specs)}
            for k, fut in enumerate(as_completed(futs), 1):
                spec = by_key[fut.key]
                try:
                    r = fut.result()
                except Exception as exc:  # noqa: BLE001 - the worker itself died (e.g. killed): the point failed
                    r = {"id": spec["id"], "hash": spec["hash"], "index": spec["index"], "params": spec["params"],
                         "status": "failed", "error": f"{type(exc).__name__}: {exc}", "wall_time_s": {}}
                results[r["id"]] = r
                wall = r.get("wall_time_s", {}).get("total")
                pv = ", ".join(f"{key} = {v:.6g}" if isinstance(v, float) else f"{key} = {v}"
                               for key, v in r["params"].items())
                log(f"  [{k}/{len(todo)}] point {r['id']} ({pv}): {r['status']}"
                    + (f" in {wall:.1f} s" if wall is not None else "")
                    + (f": {r['error']}" if r.get("error") else ""))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.perf_counter() - t0
    rows = []
    for p in sweep.points:
        r = results[p.id]
        quantities = {}
        if r["status"] in DONE:
            try:
                quantities = assess_point(out / "points" / p.id, sweep.analyses, sweep.assessment)
            except Exception as exc:  # noqa: BLE001 - done, but not assessable: say so
                r = dict(r, status="failed", error=f"assessment: {type(exc).__name__}: {exc}")
                results[p.id] = r
        for a in sweep.analyses:
            row = {"point": p.id, "index": p.index, "analysis": a}
            for key in sweep.swept_keys:
                row[key] = p.params.get(key)
            row["status"] = r["status"]
            row["error"] = r.get("error")
            row["wall_time_s"] = r.get("wall_time_s", {}).get(a)
            row["point_cpu_time_s"] = r.get("cpu_time_s")
            q = quantities.get(a, {})
            for name in _columns(sweep.quantities):
                row[name] = q.get(name, math.nan)
            rows.append(row)
    files = write_table(rows, out)
    files.update(plot_results(sweep, rows, out / "plots"))
    failed = [r for r in results.values() if r["status"] == "failed"]
    ran = sum(1 for r in results.values() if not r.get("skipped"))
    this_run = [r for r in results.values() if not r.get("skipped")]
    sum_point = sum(r.get("wall_time_s", {}).get("total", 0.0) for r in this_run)
    sum_cpu = sum(r.get("cpu_time_s", 0.0) for r in this_run)
    log(f"railcosim sweep: {ran} run, {len(sweep.points) - len(todo)} skipped, {len(failed)} failed; wall time "
        f"{wall:.1f} s for {sum_point:.1f} s of point run time ({sum_cpu:.1f} s CPU); table {files['csv']}")
    for r in failed:
        log(f"  failed point {r['id']} ({r['params']}): {r['error']}")
    summary = {"points": results, "rows": rows, "files": files, "ran": ran, "skipped": len(sweep.points) - len(todo),
               "failed": len(failed), "wall_time_s": wall, "sum_point_wall_time_s": sum_point,
               "sum_point_cpu_time_s": sum_cpu}
    _write_json(out / "sweep_summary.json", {k: v for k, v in summary.items() if k != "rows"})
    return summary


def _columns(quantities) -> list[str]:
    """Table columns of the chosen quantities, the per-wheel / per-wheelset ones after each, and its limit."""
    cols = []
    for q in quantities:
        cols.append(q)
        if q in ("YQ_max", "YQ_q"):
            cols += [f"{q}_w{w}" for w in range(8)]
        if q in ("sumY_max", "sumY_q"):
            cols += [f"{q}_ws{k}" for k in range(4)]
        lim = LIMITS.get(q)
        if lim and lim not in cols and lim not in quantities:
            cols.append(lim)
    return cols


def write_table(rows: list[dict], out: Path) -> dict[str, Path]:
    """``results.csv`` and ``results.parquet`` (pyarrow) of the rows (one per point and analysis)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(rows)
    files = {"csv": out / "results.csv", "parquet": out / "results.parquet"}
    for name, write in (("csv", pacsv.write_csv), ("parquet", pq.write_table)):
        with replacing(files[name]) as tmp:  # never through a symbolic link, never half-written
            write(table, str(tmp))
    return files


_DISPLAY = {"N": (1e-3, "kN"), "m": (1e3, "mm"), "-": (1.0, "-")}


def plot_results(sweep: Sweep, rows: list[dict], folder: Path) -> dict[str, Path]:
    """Each quantity against each swept parameter (one series per analysis, its limit dashed) and, for two
    swept parameters, a heat map of each quantity per analysis. Returns name -> file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    labels = {p.key: (p.label or p.key, p.scale) for p in sweep.parameters}
    labels.setdefault("track.irregularities.seed", ("irregularity seed", 1.0))
    plotted = [q for q in sweep.quantities if not q.endswith(("_limit", "_wheel", "_wheelset"))]
    ok = [r for r in rows if r["status"] in DONE]
    for q in plotted:
        unit = QUANTITIES[q][0]
        f, u = _DISPLAY[unit]
        for key in sweep.swept_keys:
            label, scale = labels[key]
            fig, ax = plt.subplots(figsize=(6.4, 4.0))
            drawn = False
            for a in sweep.analyses:
                pts = sorted((float(r[key]) * scale, float(r[q]) * f, float(r.get(LIMITS.get(q), math.nan) or
                                                                           math.nan) * f)
                             for r in ok if r["analysis"] == a and isinstance(r[key], (int, float))
                             and math.isfinite(float(r[q])))
                if not pts:
                    continue
                x, y, lim = (np.array(v) for v in zip(*pts))
                ax.plot(x, y, "o-" if len(sweep.swept_keys) == 1 else "o", label=a)
                drawn = True
                if q in LIMITS and np.isfinite(lim).any():
                    ax.plot(x, lim, "--", color="tab:red", label=f"limit ({a})" if len(sweep.analyses) > 1
                            else "limit")
            if not drawn:
                plt.close(fig)
                continue
            ax.set_xlabel(label)
            ax.set_ylabel(f"{q} ({u})")
            ax.set_title(QUANTITIES[q][1], fontsize=8)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            name = f"{q}_vs_{key.replace('.', '_')}"
            files[name] = folder / f"{name}.png"
            save_figure(fig, files[name], dpi=110)
            plt.close(fig)
    keys = sweep.swept_keys
    if len(keys) == 2:
        (k1, k2) = keys
        for q in plotted:
            f, u = _DISPLAY[QUANTITIES[q][0]]
            for a in sweep.analyses:
                pts = [(r[k1], r[k2], float(r[q]) * f) for r in ok if r["analysis"] == a
                       and math.isfinite(float(r[q]))]
                if not pts:
                    continue
                xs, ys = sorted({p[0] for p in pts}), sorted({p[1] for p in pts})
                fig, ax = plt.subplots(figsize=(6.4, 4.8))
                if len(xs) * len(ys) == len(pts):  # a full grid
                    Z = np.full((len(ys), len(xs)), np.nan)
                    for x, y, z in pts:
                        Z[ys.index(y), xs.index(x)] = z
                    im = ax.pcolormesh(np.array(xs, float) * labels[k1][1], np.array(ys, float) * labels[k2][1], Z,
                                       shading="nearest")
                else:  # scattered samples (Latin hypercube)
                    im = ax.scatter([p[0] * labels[k1][1] for p in pts], [p[1] * labels[k2][1] for p in pts],
                                    c=[p[2] for p in pts], s=60)
                fig.colorbar(im, ax=ax, label=f"{q} ({u})")
                ax.set_xlabel(labels[k1][0])
                ax.set_ylabel(labels[k2][0])
                ax.set_title(f"{q} ({a})")
                fig.tight_layout()
                name = f"{q}_heatmap_{a}"
                files[name] = folder / f"{name}.png"
                save_figure(fig, files[name], dpi=110)
                plt.close(fig)
    return files
