"""Cost of the TrackSimulation layer (loads -> equations 20 + 22, interpolation, recording) over the bare integrator.

Run: ``nice .venv/bin/python benchmarks/bench_track_simulation.py [--length 100] [--steps 600]``.
Baseline (same run): ``TrackIntegrator.step`` with precomputed ``SparseLoad`` vectors of the same EN 1991-2
history. Printed: ms per step of the baseline, of ``TrackSimulation.step(history.at(t))`` and of the whole
``run_recorded`` (with its recording), and their ratios to the baseline. Timings depend on the machine's load.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--length", type=float, default=100.0, help="track window length (m)")
    ap.add_argument("--steps", type=int, default=600, help="number of track steps per measurement")
    ap.add_argument("--method", default="active", choices=("active", "full"))
    args = ap.parse_args()

    from track_fe.analyses.recorded import history_from_simplified, run_recorded
    from track_fe.analyses.simplified import SimplifiedConfig
    from track_fe.config import track_config_from_mapping
    from track_fe.dynamics.integration import IntegrationConfig, make_integrator
    from track_fe.loads.simulation import TrackSimulation

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 100.0,
                                                    "s_end": 100.0 + args.length}})
    dt = 1e-3
    track = dataclasses.replace(track, integration=IntegrationConfig(method=args.method, dt=dt))
    hist = history_from_simplified(track, SimplifiedConfig(dt=dt))
    n = min(args.steps, hist.m - 1)
    hist = dataclasses.replace(hist, t=hist.t[: n + 1], side=hist.side[: n + 1], s_rail=hist.s_rail[: n + 1],
                               p_contact_W=hist.p_contact_W[: n + 1], f_W=hist.f_W[: n + 1],
                               active=hist.active[: n + 1])
    sim = TrackSimulation(track)
    loads = [sim.nodal_load(hist.sample(k)) for k in range(n + 1)]

    integ = make_integrator(sim.model, sim.integration)
    state = integ.initial_state(loads[0])
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        state = integ.step(state, loads[k])
    base = (time.perf_counter() - t0) / n

    sim.start(hist.sample(0))
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        sim.step(hist.at(k * dt))
    stepped = (time.perf_counter() - t0) / n

    t0 = time.perf_counter()
    run_recorded(track, hist, None, observation_points=(100.0 + 0.5 * args.length,), progress=False, sim=sim)
    recorded = (time.perf_counter() - t0) / n

    print(f"track window {args.length:g} m, {sim.model.n_dofs} DOFs, method {args.method}, {n} steps of {dt:g} s")
    print(f"  baseline integrator.step (precomputed loads) : {1e3 * base:8.3f} ms/step")
    print(f"  TrackSimulation.step(history.at(t))          : {1e3 * stepped:8.3f} ms/step  ratio {stepped / base:5.2f}")
    print(f"  run_recorded (steps + recording)             : {1e3 * recorded:8.3f} ms/step  "
          f"ratio {recorded / base:5.2f}")


if __name__ == "__main__":
    np.seterr(all="raise")
    main()
