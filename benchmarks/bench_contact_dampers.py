"""Cost and effect of the contact dampers in the coupled run (``[cosim.coupling] contact_dampers``), same run.

The real car on the FE track of ``scenarios/suburban-short.toml`` in the R = 300 m curve (car centre at 330 m), Gauss-
Seidel, vehicle, track and macro step 0.1 ms, in-process transport (one process: the split is the vehicle's and the
track's own wall time), ``--duration`` s simulated, once with and once without the dampers. Printed per run: the wall
split (vehicle, track, exchange, total per macro step) and, per wheel, the standard deviation of the step-to-step
change of the lateral force (the 3.3 kHz limit cycle of the zero-order-hold creep forces shows up there), and the
ratio of the two runs' costs.

Measured 2026-12-17 (machine shared with two other jobs, load average ~2.5-3, 0.05 s, 499 macro steps): without
the dampers the wheels' lateral force changes from step to step with a std of 17-27 kN; with them 0.03-0.06 kN.
Per macro step: vehicle 7.87 -> 8.49 ms, track 7.53 -> 10.80 ms (the Woodbury update, its influence columns and
the point operators), loop total 22.5 -> 26.8 ms: ratio on/off 1.08 (vehicle), 1.43 (track), 1.19 (total).

Run: ``nice .venv/bin/python benchmarks/bench_contact_dampers.py [--duration 0.05]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def run(damp: bool, duration: float) -> dict:
    from cosim.adapters import RealCase
    from cosim.config import cosim_section_from_mapping
    from cosim.logread import loads_history, read_log
    from cosim.modes import run_coupled
    from railcore.strict import load_toml

    doc = load_toml(ROOT / "scenarios" / "suburban-short.toml")
    doc["vehicle"]["run"] = {"s_start": 330.0, "s_end": 585.0}
    doc["vehicle"].setdefault("solver", {})["dt"] = 1e-4
    doc["cosim"]["track_dt"] = 1e-4
    doc["cosim"]["coupling"]["macro_step"] = 1e-4
    doc["cosim"]["coupling"]["contact_dampers"] = damp
    doc["cosim"]["observation_points"] = [350.0]
    case = RealCase(doc, str(ROOT / "scenarios"), cosim_section_from_mapping(doc["cosim"]))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_coupled(case, tmp, transport="inprocess", duration=duration, progress=False, log_process=False)
        wall = time.perf_counter() - t0
        L = loads_history(read_log(Path(tmp) / "cosim.mcap", topics={"/cosim/loads"}))
    f = np.where(L.active[..., None], L.f_W, 0.0)
    Fy = np.zeros((L.m, 8))
    for j in range(L.n):
        Fy[:, L.wheel[j]] += f[:, j, 1]
    return {"wall": res.wall, "total": wall, "steps": L.m - 1, "dfy_std": np.diff(Fy[50:], axis=0).std(axis=0)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.05, help="simulated time of each coupled run (s)")
    args = ap.parse_args()
    out = {d: run(d, args.duration) for d in (False, True)}
    for d, r in out.items():
        n = r["steps"]
        w = r["wall"]
        print(f"contact dampers {'on ' if d else 'off'}: {n} macro steps; per step vehicle "
              f"{1e3 * w['vehicle'] / n:.2f} ms (contact {1e3 * w['contact'] / n:.2f}), track "
              f"{1e3 * w['track'] / n:.2f} ms, exchange {1e3 * w['exchange'] / n:.2f} ms, loop total "
              f"{1e3 * w['total'] / n:.2f} ms (setup and settling {w.get('setup', 0.0):.1f} s)")
        print("   step-to-step lateral force change per wheel, std (kN):", np.round(r["dfy_std"] / 1e3, 3))
    a, b = out[False]["wall"], out[True]["wall"]
    print(f"ratio on/off: vehicle {b['vehicle'] / a['vehicle']:.2f}, track {b['track'] / a['track']:.2f}, "
          f"loop total {b['total'] / a['total']:.2f}")


if __name__ == "__main__":
    main()
