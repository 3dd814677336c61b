"""``railcosim run``: the main job. Runs the analyses a scenario's ``[run]`` table asks for.
``railcosim sweep``: a parameter study of a scenario on Dask distributed (scenarios.sweep)."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run",
        help="run a scenario (simplified loading, realistic loading, coupled co-simulation) and make its figures",
        description="Run the analyses of a scenario file: 'simplified' (EN 1991-2 moving loads on the FE track), "
        "'realistic' (vehicle on a rigid track, extracted contact loads applied to the FE track) and 'coupled' "
        "(vehicle and FE track co-simulated). Outputs go to one folder per run: MCAP logs, CSV tables, PNG figures, "
        "VTK files. Every input file is read and checked before anything is written. Exit status: 0 done, 2 bad input "
        "(nothing written), 3 a vehicle run derailed (outputs up to then kept), 130 interrupted (Ctrl-C; logs "
        "closed as aborted).",
    )
    p.add_argument("scenario", help="scenario TOML file, e.g. scenarios/suburban-short.toml")
    p.add_argument("--out", default=None, help="output folder (default: runs/<scenario name>): new, empty, or the "
                   "folder of an earlier run of the same scenario file (the analyses run again are moved to "
                   "<analysis>.previous); another scenario's folder, foreign files or symbolic links are refused")
    p.add_argument("--only", default=None,
                   help="comma-separated subset of the scenario's [run].modes, e.g. --only simplified")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=_run)

    p = subparsers.add_parser(
        "sweep",
        help="parameter study: a base scenario over swept keys, on Dask distributed, with the EN 14363 assessment",
        description="Run a sweep file (scenarios/sweep_config.py: base scenario, parameters by dotted scenario key "
        "as a list, a range or a Latin-hypercube sample, irregularity seeds, analyses among realistic, coupled, "
        "simplified, vehicle, the quantities to report) on a local Dask cluster (one process per core) or on the "
        "Dask cluster of --scheduler. Every point runs as one task in its own folder DIR/points/<id>; a point "
        "already done (same scenario hash) is not rerun, a failed one is reported and the others go on. Writes "
        "DIR/results.csv and results.parquet (one row per point and analysis: Y/Q, track shift force, Q, dQ/Q0, "
        "rail displacements, pad and ballast forces; docs/assessment.md) and DIR/plots/. Exit status: 0 every "
        "point done (ok or derailed), 1 some point failed (run the same command again to retry it), 2 bad input.",
    )
    p.add_argument("sweep", help="sweep TOML file, e.g. scenarios/sweep-speed-curve.toml")
    p.add_argument("--out", required=True, help="output folder (reused: done points are skipped)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler, e.g. tcp://HOST:8786, instead of a local cluster")
    p.set_defaults(func=_sweep)


def _run(args: argparse.Namespace) -> int:
    import sys

    from scenarios.runner import Derailed, run_scenario

    only = tuple(m.strip() for m in args.only.split(",")) if args.only else None
    try:
        run_scenario(args.scenario, out_dir=args.out, only=only, progress=not args.no_progress)
    except Derailed as exc:
        print(f"railcosim run: {exc}", file=sys.stderr)
        return 3
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from scenarios.sweep import run_sweep

    summary = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler)
    return 1 if summary["failed"] else 0
