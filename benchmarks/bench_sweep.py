"""Benchmark: parallel efficiency of ``railcosim sweep`` on the local Dask cluster.

Runs one sweep twice into fresh folders: with ``--workers 1`` (the points one after the other: the sum of the
points' single-run times, the same-run baseline) and with ``--workers N`` (default: one per core); prints both wall
times, their ratio (issue 18's goal for the shipped speed sweep on 2 cores: parallel wall <= 0.6 x the sum of the
single-run times), the CPU time the points got, and whether every point's results (wheel signals, rail
displacements) are bit for bit the same in both runs.

Run: ``nice .venv/bin/python benchmarks/bench_sweep.py [SWEEP.toml] [--workers N] [--t-end T]``. ``--t-end``
(s) shortens every point's vehicle run (a reduced sweep for a busy machine; 0: the sweep as it is). Default: the
shipped speed sweep ``scenarios/sweep-speed-curve.toml`` reduced to 0.3 s per point. Prints; asserts nothing.

Measured 2026-12-21 23:39-23:56 UTC at 596ac62 on the otherwise idle 2-core machine (load average 1.0-2.3),
the shipped speed sweep in full (``--t-end 0``): ``--workers 1`` 646.4 s wall (points 634.1 s), ``--workers 2``
371.7 s: ratio 0.59 (goal <= 0.6), per-point results bit for bit the same. The default reduced sweep (0.3 s per
point) gives 0.91 on the idle machine (its fixed costs per point dominate); on a loaded machine (load average
9-18, earlier) two workers got no more CPU than one (ratio 1.18), so measure on an idle one.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _reduced(sweep: Path, t_end: float, folder: Path) -> Path:
    """A copy of ``sweep`` whose points run ``t_end`` s (vehicle.run.t_end set, base made absolute)."""
    import tomli_w

    from railcore.strict import load_toml

    doc = load_toml(sweep)
    doc["base"] = str((sweep.parent / doc["base"]).resolve())
    doc.setdefault("set", {})["vehicle.run.t_end"] = float(t_end)
    doc["set"].pop("vehicle.run.s_end", None)
    doc.pop("assessment", None)  # the short run does not reach the assessed range
    out = folder / f"reduced-{sweep.name}"
    out.write_text(tomli_w.dumps(doc))
    return out


def _same(a: Path, b: Path) -> bool:
    for fa in sorted(a.rglob("*")):
        if fa.suffix not in (".npz", ".csv") or fa.name.startswith("results"):
            continue
        fb = b / fa.relative_to(a)
        if fa.suffix == ".csv":
            if fa.read_bytes() != fb.read_bytes():
                return False
        else:
            with np.load(fa) as x, np.load(fb) as y:
                if set(x.files) != set(y.files) or not all(x[k].tobytes() == y[k].tobytes() for k in x.files):
                    return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("sweep", nargs="?", default=str(ROOT / "scenarios" / "sweep-speed-curve.toml"))
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--t-end", type=float, default=0.3)
    args = ap.parse_args()
    from scenarios.sweep import run_sweep

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        sweep = Path(args.sweep)
        if args.t_end > 0:
            sweep = _reduced(sweep, args.t_end, tmp)
        res = {}
        for n in (1, args.workers):
            t0 = time.perf_counter()
            s = run_sweep(sweep, tmp / f"w{n}", workers=n, log=lambda *a: None)
            res[n] = (time.perf_counter() - t0, s)
            print(f"--workers {n}: wall {res[n][0]:.1f} s, points {s['sum_point_wall_time_s']:.1f} s wall "
                  f"({s['sum_point_cpu_time_s']:.1f} s CPU), failed {s['failed']}, load average {os.getloadavg()}")
        base = res[1][1]["sum_point_wall_time_s"]
        print(f"parallel wall / sum of single-run times = {res[args.workers][0]:.1f} / {base:.1f} = "
              f"{res[args.workers][0] / base:.2f} (goal <= 0.6 on {args.workers} idle cores)")
        same = _same(tmp / 'w1' / 'points', tmp / f'w{args.workers}' / 'points')
        print(f"per-point results bit for bit the same: {same}")


if __name__ == "__main__":
    main()
