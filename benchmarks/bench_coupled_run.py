"""Real-time factor and macro-step cost split of a scenario's coupled run (issue 17: the whole line), next to the
same car alone on the rigid track over the same stretch, measured in the same run as the baseline.

The coupled run is exactly what ``railcosim run SCENARIO --only coupled`` runs (``scenarios.runner.coupled_case``:
the scenario's ``[cosim]`` / ``[cosim.coupling]`` settings, the ``[run] coupled_vehicle_dt`` step, two processes
over zenoh by default, the MCAP log from a third), by default over the whole vehicle run (suburban.toml: 15-1445 m,
85.8 s simulated). ``--duration S`` (s) runs only the first S s (a piece, for a busy machine), ``--s-start M`` (m)
moves its start. Printed: the wall time of the coupled loop per simulated second (the real-time factor; set-up:
settling, process start, static solve apart), the mean cost per macro step split into vehicle (its dynamics),
contact (the wheel-rail contact evaluation), track (the FE track's compute as it reports it), exchange (transport
and codec), logging (records handed to the log process) and other; the log's size per simulated second; then the
baseline: the vehicle alone on the rigid track (``cosim.modes.extract``, same step, same stretch, its load history
logged) and the ratio of the two real-time factors; the peak resident memory of the vehicle's process and of its
largest child (the track process), to see that it does not grow with the length of the run; the load average
before and after.

    PYTHONPATH=. python benchmarks/bench_coupled_run.py [SCENARIO] [--duration 5] [--s-start 330] [--no-baseline]
        [--transport inprocess] [--out DIR]

Figures: benchmarks/README.md ("Coupled run over the whole line").
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from cosim.modes import extract, run_coupled
    from scenarios.config import load_scenario
    from scenarios.runner import coupled_case, coupled_cost

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "suburban.toml"))
    ap.add_argument("--duration", type=float, default=0.0, help="simulated time (s); 0: the whole coupled run")
    ap.add_argument("--s-start", type=float, default=None, help="car-body arc length (m) where the run starts")
    ap.add_argument("--transport", default=None, choices=("zenoh", "inprocess"), help="default: the scenario's")
    ap.add_argument("--no-baseline", action="store_true", help="skip the rigid-track vehicle run")
    ap.add_argument("--progress", action="store_true", help="show the progress bars")
    ap.add_argument("--out", default=None, help="keep the logs in this folder (default: a temporary one)")
    a = ap.parse_args()
    scn = load_scenario(a.scenario)
    case, s0, duration = coupled_case(scn, a.s_start)
    if a.duration > 0:
        duration = a.duration
    cs = case.cosim.coupling
    print(f"{scn.path.name}: coupled run from s = {s0:.1f} m for {duration:g} s simulated; {cs.scheme}, macro step "
          f"{cs.macro_step * 1e3:g} ms, interface_jacobians {cs.interface_jacobians}, extrapolation "
          f"{cs.extrapolation}, track step {case.cosim.track_dt * 1e3:g} ms, transport "
          f"{a.transport or case.cosim.transport}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out) if a.out else Path(tmp)
        t0 = time.perf_counter()
        res = run_coupled(case, out / "coupled", transport=a.transport, duration=duration, progress=a.progress)
        wall = time.perf_counter() - t0
        c = coupled_cost(res, duration)
        size = (out / "coupled" / "cosim.mcap").stat().st_size
        print(f"coupled: {c['macro_steps']} macro steps, loop {c['loop_wall_s']:.1f} s wall, real-time factor "
              f"{c['real_time_factor']:.2f} (set-up {c['setup_s']:.1f} s, whole {wall:.1f} s = "
              f"{wall / duration:.2f} x simulated); log {size / 1e6 / duration:.2f} MB per simulated s")
        import resource

        rss = [resource.getrusage(w).ru_maxrss / 1024 for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
        print(f"  peak resident memory: this process (vehicle) {rss[0]:.0f} MB, its largest child (the track or "
              f"the log writer) {rss[1]:.0f} MB")
        split = c["macro_step_cost_ms"]
        total = sum(split.values())
        print("  per macro step (ms): " + "  ".join(f"{k} {v:.3f} ({100 * v / total:.0f} %)"
                                                    for k, v in split.items()) + f"  = {total:.3f}")
        if not a.no_baseline:
            t0 = time.perf_counter()
            ex = extract(case, out / "extract", duration=duration, progress=a.progress)
            wall_b = time.perf_counter() - t0
            veh = ex.wall["vehicle"] + ex.wall["logging"]
            print(f"baseline, the same car alone on the rigid track (extract, same step and stretch): "
                  f"{veh:.1f} s wall, real-time factor {veh / duration:.2f} (whole {wall_b:.1f} s); coupled / "
                  f"baseline {c['loop_wall_s'] / veh:.2f}")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
