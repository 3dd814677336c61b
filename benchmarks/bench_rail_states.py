"""Cost of the coupled track reply's rail readers (equation 10), same run: the per-side, per-vector
``region_io.rail_displacement`` calls of the earlier ``TrackSimulation._by_side`` (baseline) against the one-pass
``region_io.rail_states`` on its numpy path and its compiled kernel (track_fe/dynamics/_shape_nb.py).

Workload per "reply": rail_state at 88 stations on both rails (u and v) and observe at 2 points per rail (u), on an
ActiveState of the suburban-short model (R = 300 m curve, region with condensed buffers) with random values. Also
``contact_damping.point_dampers`` for 8 wheels: the numpy path (baseline) and the compiled equation-22 kernel.
Blocks of the three variants alternate in one process (the machine is shared and noisy); printed: the median per
reply of each variant and the ratios to the baseline measured in the same run.

Measured 2026-12-17 (shared 2-core machine, load average ~3.4), medians of 12 alternating blocks:
readers baseline 736 us, one-pass numpy 351 us (0.48), compiled 78 us (0.11); point_dampers numpy 295 us,
compiled 50 us (0.17). In the coupled run (suburban-short, 0.1 s, in-process, alternating runs of the previous
commit and this one, load ~1) the track participant went from 5.1-5.8 to 3.95-3.99 ms per macro step.

Run: ``nice .venv/bin/python benchmarks/bench_rail_states.py [--blocks 12 --reps 200]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def setup():
    from track_fe.config import load_track_config
    from track_fe.dynamics.active_region import ActiveRegionIntegrator
    from track_fe.dynamics.region_io import ActiveState, sparse_rail_loads
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import build_model

    cfg = load_track_config(ROOT / "scenarios" / "suburban-short.toml")
    cfg = dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=300.0, s_end=380.0))
    model = build_model(build_mesh(cfg.structure, cfg.build_geometry()))
    rng = np.random.default_rng(0)
    ar = ActiveRegionIntegrator(model, 1e-4, ahead=10.0, behind=10.0)
    load = sparse_rail_loads(model, np.array([0, 1]), np.array([335.0, 335.3]), np.array([[0, 1e3, -5e4]] * 2),
                             np.zeros((2, 3)))
    st = ar.initial_state(load, static=False)
    m = st.hi - st.lo
    st = ActiveState(0.0, st.lo, st.hi, st.n, rng.normal(size=m) * 1e-6, rng.normal(size=m) * 1e-3, np.zeros(m),
                     st.f_r, load, st.buffers)
    side = np.repeat([0, 1], 44)
    s = np.tile(np.sort(rng.uniform(329.0, 342.0, 44)), 2)
    obs_side, obs_s = np.repeat([0, 1], 2), np.array([333.0, 337.0, 333.1, 337.1])
    return model, st, (side, s), (obs_side, obs_s)


def baseline(model, state, side, s, which):
    """The earlier TrackSimulation._by_side: one rail_displacement call per side and state vector."""
    from track_fe.dynamics.region_io import rail_displacement

    out = np.zeros((2 * len(which), s.size, 3))
    for k in (0, 1):
        m = (side == k) & model.on_rail(k, s)
        if not m.any():
            continue
        sel = np.flatnonzero(m) if not m.all() else slice(None)
        for i, w in enumerate(which):
            out[2 * i, sel], out[2 * i + 1, sel] = rail_displacement(model, k, s[sel], state, w)
    return out


def main() -> None:
    from track_fe.dynamics import _shape_nb
    from track_fe.dynamics.region_io import rail_states

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=12)
    ap.add_argument("--reps", type=int, default=200)
    args = ap.parse_args()
    model, st, (side, s), (os_, oss) = setup()
    variants = {"baseline": lambda: (baseline(model, st, side, s, ("u", "v")), baseline(model, st, os_, oss, ("u",))),
                "numpy": lambda: (rail_states(model, side, s, st, ("u", "v"), fast=False),
                                  rail_states(model, os_, oss, st, ("u",), fast=False))}
    if _shape_nb.AVAILABLE:
        variants["compiled"] = lambda: (rail_states(model, side, s, st, ("u", "v"), fast=True),
                                        rail_states(model, os_, oss, st, ("u",), fast=True))
    from track_fe.dynamics.contact_damping import point_dampers

    rng = np.random.default_rng(1)
    dside, ds = np.repeat([0, 1], 4), np.tile(np.array([331.2, 333.7, 338.4, 340.9]), 2)  # 8 wheels
    arm, C = rng.normal(size=(8, 3)) * 0.05, rng.normal(size=(8, 3, 3)) * 1e5
    variants["dampers numpy"] = lambda: point_dampers(model, dside, ds, arm, C, fast=False)
    if _shape_nb.AVAILABLE:
        variants["dampers compiled"] = lambda: point_dampers(model, dside, ds, arm, C, fast=True)
    for f in variants.values():
        f()
    times = {k: [] for k in variants}
    for _ in range(args.blocks):
        for k, f in variants.items():
            t0 = time.perf_counter()
            for _ in range(args.reps):
                f()
            times[k].append((time.perf_counter() - t0) / args.reps)
    for k, v in times.items():
        base = float(np.median(times["dampers numpy" if k.startswith("dampers") else "baseline"]))
        med = float(np.median(v))
        print(f"{k:16s} median {med * 1e6:7.1f} us/call (blocks {min(v) * 1e6:.1f}-{max(v) * 1e6:.1f}), "
              f"ratio to baseline {med / base:.3f}")


if __name__ == "__main__":
    main()
