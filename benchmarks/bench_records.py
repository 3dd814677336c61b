"""Cost of the anti-aliased vehicle records (issue 14): one record as the mean over its N steps against the
sampled record of one step (the rule before), per record and per step, with a same-run baseline ratio.

    PYTHONPATH=. python benchmarks/bench_records.py [--steps 10] [--reps 300]

The inputs are random contact batches in the patch-slot layout (4 wheelsets x NSLOT, about half active); what is
timed is exactly what VehicleSimulation does at the end of a recording interval
(:func:`vehicle_mbs.outputs.interval_means`) and what it did before at a recorded step
(``wheel_loads(points_to_records(batch))``). Figures are best-of-5 medians on the machine as it is (the load
average is printed).
"""

from __future__ import annotations

import argparse
import os
import time
from types import SimpleNamespace

import numpy as np

from contact.slots import NSLOT
from vehicle_mbs.outputs import interval_means, points_to_records, wheel_loads


def _batch(rng):
    act = rng.random((4, NSLOT)) < 0.5

    def z(*s):
        return np.where(act.reshape(act.shape + (1,) * len(s)), rng.random((4, NSLOT) + s), 0.0)

    return SimpleNamespace(active=act, s_rail=z(), p_wheel_W=z(3), p_rail_W=z(3), penetration=z(), a=z(), b=z(),
                           nu_x=z(), nu_y=z(), phi=z(), u_wheel=z(), u_rail=z(), contact_angle=z(),
                           rolling_radius=z(), f_normal_W=z(3), f_tangent_W=z(3))


def _best(f, reps: int) -> float:
    out = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(reps):
            f()
        out.append((time.perf_counter() - t0) / reps)
    return float(np.median(sorted(out)[:3]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=10, help="steps per record (solver.record_every)")
    ap.add_argument("--reps", type=int, default=300)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    batches = [_batch(rng) for _ in range(args.steps)]
    frames = np.stack([np.tile(np.eye(3), (4, 1, 1))] * args.steps)
    s_ws = np.zeros((4, 2))
    t_mean = _best(lambda: interval_means(batches, frames, s_ws), args.reps)
    t_samp = _best(lambda: wheel_loads(points_to_records(batches[0]), frames[0], s_ws), args.reps)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {args.steps} steps per record")
    print(f"  mean record (interval_means)          {t_mean * 1e6:8.1f} us per record, "
          f"{t_mean / args.steps * 1e6:6.1f} us per step")
    print(f"  sampled record (one step, the old rule) {t_samp * 1e6:8.1f} us per record, "
          f"{t_samp / args.steps * 1e6:6.1f} us per step")
    print(f"  ratio mean / sampled: {t_mean / t_samp:.2f}")


if __name__ == "__main__":
    main()
