"""Macro-step cost of the coupled real run with the interface Jacobians (issue 17): Gauss-Seidel (vehicle, then
track; with and without the vehicle's interface model) against the pipelined scheme and Jacobi (vehicle and track
at the same time, one OS process each = both cores), next to today's explicit Gauss-Seidel at 0.1 ms measured in
the same run as the baseline.

Each case is one coupled run of suburban-short from s = 330 m (every axle in the R = 300 m curve), vehicle step
0.1 ms, track step 0.1 ms, two processes over zenoh (the track in a child process), log written from a third
process; the car's settling and the track's build are not timed. Printed per macro step: wall time of the coupled
loop, the vehicle's compute, the track's compute (its ``wall_track``), the exchange (Gauss-Seidel: transport and
codec; Jacobi: the wait for the peer beyond the vehicle's own compute, i.e. max(vehicle, track) - vehicle +
transport), the real-time factor (wall / simulated) and the ratio of the real-time factor to the baseline's.

    PYTHONPATH=. python benchmarks/bench_cosim_jacobians.py [--duration 0.05] [--macro 5e-4]

Figures: see cosim/README.md ("Interface Jacobians").
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from cosim.adapters import RealCase
from cosim.config import cosim_section_from_mapping
from cosim.modes import run_coupled
from railcore.strict import load_toml

ROOT = Path(__file__).resolve().parents[1]


def _case(H: float, scheme: str, jac: bool, model: bool = False) -> RealCase:
    doc = load_toml(ROOT / "scenarios" / "suburban-short.toml")
    doc["vehicle"]["run"] = {"s_start": 330.0, "s_end": 585.0}
    doc["vehicle"].setdefault("solver", {})["dt"] = 1e-4
    doc["cosim"]["observation_points"] = []
    doc["cosim"]["coupling"].update({"macro_step": H, "scheme": scheme, "interface_jacobians": jac})
    if model:  # the vehicle's interface model (cosim.interface_model), with the loads timed as at 0.1 ms
        doc["cosim"]["coupling"].update({"interface_model": True, "load_timing": "end", "extrapolation": "constant"})
    return RealCase(doc, str(ROOT / "scenarios"), cosim_section_from_mapping(doc["cosim"]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.05, help="simulated time per case (s)")
    ap.add_argument("--macro", type=float, default=5e-4, help="macro step of the Jacobian cases (s)")
    ap.add_argument("--transport", default="zenoh", choices=("zenoh", "inprocess"))
    a = ap.parse_args()
    cases = [("baseline: gauss-seidel, explicit", 1e-4, "gauss-seidel", False, False),
             ("gauss-seidel + jacobians", a.macro, "gauss-seidel", True, False),
             ("gauss-seidel + jacobians + model", a.macro, "gauss-seidel", True, True),
             ("pipelined + jacobians + model (both)", a.macro, "pipelined", True, True),
             ("jacobi + jacobians (both cores)", a.macro, "jacobi", True, False)]
    rows = []
    for name, H, scheme, jac, model in cases:
        with tempfile.TemporaryDirectory() as tmp:
            res = run_coupled(_case(H, scheme, jac, model), tmp, transport=a.transport, duration=a.duration,
                              progress=False)
        r = res.info["result"]
        n = max(r.steps, 1)
        w = res.wall
        # the coupled loop only: drive_vehicle's total less its start (handshake: the track process builds its
        # model meanwhile, and the static solve)
        loop = w["total"] - w.get("startup", 0.0)
        rows.append((name, H, n, loop / n, w["vehicle"] / n, w["track"] / n, w["exchange"] / n, loop / a.duration))
    base_rtf = rows[0][7]
    print(f"{'case':36s} {'H ms':>5s} {'steps':>6s} {'loop/step ms':>12s} {'vehicle':>8s} {'track':>8s} "
          f"{'exchange':>9s} {'v+t+x':>7s} {'RTF':>7s} {'RTF/base':>9s}")
    for name, H, n, tot, veh, trk, exc, rtf in rows:
        print(f"{name:36s} {H * 1e3:5.2f} {n:6d} {tot * 1e3:12.2f} {veh * 1e3:8.2f} {trk * 1e3:8.2f} "
              f"{exc * 1e3:9.2f} {(veh + trk + exc) * 1e3:7.2f} {rtf:7.1f} {rtf / base_rtf:9.3f}")


if __name__ == "__main__":
    main()
