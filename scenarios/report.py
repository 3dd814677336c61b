"""Figures and tables of a finished run, regenerated from its files alone (MCAP logs first, CSV/NPZ otherwise).

Layout read (one sub-folder per analysis, as :func:`scenarios.runner.run_scenario` writes them)::

    RUN_DIR/simplified/   displacements.csv.gz (track_fe.analyses.simplified)         [and/or *.mcap]
    RUN_DIR/realistic/    *.mcap, or results.npz (vehicle_mbs.run) + displacements.csv.gz (track_fe.analyses.recorded)
    RUN_DIR/coupled/      *.mcap (cosim.log)

Per analysis: the wheel forces from the first ``*.mcap`` (topic ``/cosim/loads``), else from ``results.npz`` (the
vehicle's contact forces), else - for ``simplified`` - from equations 12-13 at the car positions of its
``displacements.csv.gz``; the rail displacements from the log's ``/track/observation``, else from
``displacements.csv.gz`` (a plain ``.csv`` of earlier runs too). Folders or files that are missing are skipped.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from scenarios.records import (
    RailDisplacementHistory,
    WheelForceHistory,
    rail_displacements_from_csv,
    records_from_mcap,
    simplified_records,
    wheel_forces_from_vehicle_npz,
)

__all__ = ["collect_records", "write_report", "report_for_scenario", "MODES"]

MODES = ("simplified", "realistic", "coupled")


def _first(folder: Path, pattern: str) -> Path | None:
    from railcore.safe_files import PRIVATE_PREFIX

    # not a file of a write that was killed before it finished (left in its private folder)
    hits = sorted(p for p in folder.rglob(pattern)
                  if not any(part.startswith(PRIVATE_PREFIX) for part in p.relative_to(folder).parts))
    return hits[0] if hits else None


def log_metadata(path: Path) -> dict[str, dict]:
    """The metadata records of an MCAP log (name -> dict), from its summary when it has one (fast), else by
    reading the whole file (:func:`cosim.logread.read_log`)."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            if reader.get_summary() is not None:
                return {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception:  # damaged file: the full reader below says where
        pass
    from cosim.logread import read_log

    return read_log(path, topics=set()).metadata


def check_log(path: Path, scenario_sha256: str) -> str | None:
    """Why the log ``path`` must not enter the report of a run of the scenario with this sha256 (None: fine): it
    belongs to another scenario (or has no ``run`` record), or it did not end as finished (a derailment, which
    keeps the data up to it, is accepted)."""
    from cosim.logread import LogFormatError

    try:
        meta = log_metadata(path)
    except LogFormatError as exc:
        return f"unreadable ({exc})"
    got = meta.get("run", {}).get("scenario_sha256")
    if got != scenario_sha256:
        return ("written by a run of another scenario" if got else "has no scenario hash (not written by "
                "railcosim run)") + f" (sha256 {str(got)[:12]}..., this scenario {scenario_sha256[:12]}...)"
    end = meta.get("end")
    if end is None:
        return "not closed (its run was killed?)"
    if end.get("status") != "finished" and not str(end.get("reason", "")).startswith("derailment"):
        return f"{end.get('status')}: {end.get('reason', '')}"
    return None


def collect_records(run_dir, geometry, simplified_cfg=None, modes: Sequence[str] = MODES,
                    scenario_sha256: str | None = None
                    ) -> tuple[list[WheelForceHistory], list[RailDisplacementHistory]]:
    """Records of every analysis found in ``run_dir`` (see the module docstring), in the order of ``modes``.

    ``geometry``: the run's ``TrackGeometry``; ``simplified_cfg``: its ``SimplifiedConfig`` (needed only to
    re-evaluate the simplified wheel forces when there is no log of them). ``scenario_sha256``: take an analysis
    only from its own MCAP log, and only if :func:`check_log` accepts it (no CSV/NPZ fallbacks); the analyses left
    out are reported on stderr.
    """
    import sys

    forces: list[WheelForceHistory] = []
    disps: list[RailDisplacementHistory] = []
    for mode in modes:
        d = Path(run_dir) / mode
        if not d.is_dir():
            continue
        f = r = None
        # the analysis' own log (loads and rail displacements) first; any other log below it otherwise
        own = [d / f"{mode}.mcap", d / "cosim.mcap"]
        log = next((p for p in own if p.is_file()), None)
        if scenario_sha256 is not None:
            why = "no log" if log is None else check_log(log, scenario_sha256)
            if why:
                print(f"report: {mode} left out: {log or d}: {why}", file=sys.stderr)
                continue
            f, r = records_from_mcap(log, geometry, label=mode)
            if f is not None:
                forces.append(f)
            if r is not None:
                disps.append(r)
            continue
        log = log or _first(d, "*.mcap")
        if log is not None:
            f, r = records_from_mcap(log, geometry, label=mode)
        from railcore.tables import find_table

        csv = find_table(d, "displacements") or d / "displacements.csv.gz"
        if f is None and mode == "simplified" and simplified_cfg is not None and csv.is_file():
            f, r2 = simplified_records(d, geometry, simplified_cfg, label=mode)
            r = r if r is not None else r2
        if f is None:
            npz = _first(d, "results.npz")
            if npz is not None:
                f = wheel_forces_from_vehicle_npz(npz, geometry, label=mode)
        if r is None and csv.is_file():
            r = rail_displacements_from_csv(csv, label=mode)
        if f is not None:
            forces.append(f)
        if r is not None:
            disps.append(r)
    return forces, disps


def write_report(run_dir, geometry, simplified_cfg=None, out_dir=None, scenario_sha256: str | None = None
                 ) -> dict[str, Path]:
    """Collect the records of ``run_dir`` and write all figures (:func:`scenarios.figures.write_figures`) and the
    summary tables (:func:`scenarios.summary.write_summary`) into ``out_dir`` (default ``run_dir``).
    Returns ``{name: path}``; empty if nothing was found."""
    from scenarios.figures import write_figures
    from scenarios.summary import write_summary

    out = Path(run_dir) if out_dir is None else Path(out_dir)
    forces, disps = collect_records(run_dir, geometry, simplified_cfg, scenario_sha256=scenario_sha256)
    paths: dict[str, Path] = {}
    if forces or disps:
        out.mkdir(parents=True, exist_ok=True)
        paths.update(write_figures(forces, disps, geometry, out))
    if forces:
        paths.update({f"summary_{k}": v for k, v in write_summary(forces, geometry, out).items()})
    return paths


def report_for_scenario(scenario_path, run_dir, out_dir=None, scenario_sha256: str | None = None
                        ) -> dict[str, Path]:
    """:func:`write_report` for the run ``run_dir`` of the scenario file ``scenario_path`` (its ``[track]``
    geometry, irregularities included, and its ``[simplified]`` table, defaults if absent); ``scenario_sha256``
    (of the scenario file): only logs of that scenario that ended well enter the report."""
    from scenarios.config import load_scenario
    from track_fe.analyses.simplified import SimplifiedConfig

    scn = load_scenario(scenario_path)
    geometry = scn.section("track").build_geometry()
    return write_report(run_dir, geometry, scn.sections.get("simplified", SimplifiedConfig()), out_dir,
                        scenario_sha256)
