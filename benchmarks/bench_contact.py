"""Benchmark of the wheel-rail contact pipeline (issue 3 target: <= 20 us per wheel-rail pair, warm-started, for
the 8 wheels of a car evaluated together). Times are process CPU time (time.process_time), so that other jobs on
the shared machine inflate them less than wall-clock time would.

A car = 4 wheelsets (8 wheel-rail pairs) running at 20 m/s on a straight UIC60 1:40 track with S1002 wheels,
small lateral offsets, yaw and a hunting-like lateral motion (3 mm, 15 m wavelength), time steps 0.1 ms and 1 ms
(the cached rail expansions are renewed every 5 cm, tread points re-verified by a scan every 0.2 mm of relative
motion, so the 1 ms case scans every step). One call of ``evaluate_many`` = search (eq 14-15, both sets of all 8 wheels)
+ creepages +
Hertz/eq 16 + Polach. Printed: us per pair for the full pipeline and for the search alone, the pure-Python kernel
path (RAILCOSIM_NUMBA=0, in a subprocess, fewer steps), and the ratio to a same-run baseline: one numpy 3x3
matrix-vector product (np.dot) in a Python loop, i.e. the cost of the simplest possible per-pair Python step.

Run: .venv/bin/python benchmarks/bench_contact.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np


def _setup(normal_model: str = "hertz"):
    from contact.geometry_table import straight_track
    from contact.wheelset import ContactConfig, WheelsetContactModel

    model = WheelsetContactModel.from_config(ContactConfig(normal_model=normal_model))
    geo = straight_track(model, 1.435, "1/40", length=400.0)
    zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
    return model, geo, zc


def _kins(model, zc, t):
    from contact.wheelset import WheelsetKinematics

    V = 20.0
    out = []
    for i, x0 in enumerate((10.0, 12.5, 25.0, 27.5)):
        x = x0 + V * t
        y = 0.003 * np.sin(2 * np.pi * (x / 15.0) + i)
        psi = 0.002 * np.cos(2 * np.pi * (x / 15.0) + i)
        c, s = np.cos(psi), np.sin(psi)
        A = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        out.append(WheelsetKinematics(np.array([x, y, zc + model.r0 - 1e-4]), A, np.array([V, 0.0, 0.0]),
                                      np.array([0.0, V / model.r0, 0.0]), x))
    return out


def _full_pipeline(normal_model: str, steps: int, dt: float, reps: int):
    """Best-of-reps time per wheel (s) of evaluate_arrays over `steps` steps of the motion, and what it needs to time
    the search alone: (time, model, geometry, stacked states, warm state after the first call)."""
    from contact.wheelset import _stack_kin, evaluate_arrays

    model, geo, zc = _setup(normal_model)
    arrs = [_stack_kin(_kins(model, zc, k * dt)) for k in range(steps + 1)]
    _, warm0 = evaluate_arrays(model, geo, *arrs[0])   # compile + cold start
    full = float("inf")
    for _ in range(reps):
        warm = warm0
        t0 = time.process_time()
        for k in range(1, steps + 1):
            _, warm = evaluate_arrays(model, geo, *arrs[k], warm=warm)
        full = min(full, (time.process_time() - t0) / steps / 8)
    return full, model, geo, arrs, warm0


def bench_pipeline(steps: int, dt: float, reps: int = 3) -> tuple[float, float]:
    """Best-of-reps time per wheel-rail pair (s) of evaluate_arrays and of the search alone over `steps` steps."""
    from contact.wheelset import ContactWarm, geometry_search

    full, model, geo, arrs, warm0 = _full_pipeline("hertz", steps, dt, reps)
    search = float("inf")
    for _ in range(reps):
        warm = warm0
        t0 = time.process_time()
        for k in range(1, steps + 1):
            p, A, v, w, s = arrs[k]
            out, q, _, rigid, sref = geometry_search(model, geo, p, A, s, None, warm, v, w)
            warm = ContactWarm(q=q, valid=(out[..., 0] > 0.5).astype(np.int64), active=warm.active,
                               v_impact=warm.v_impact, rigid=rigid, sref=sref, geometry_id=id(geo))
        search = min(search, (time.process_time() - t0) / steps / 8)
    return full, search


def bench_conformal(steps: int, dt: float, reps: int = 3) -> float:
    """Best-of-reps time per wheel (s) of evaluate_arrays with the conformal model (strips over the whole wheel,
    all its patches, normal and tangential forces, resultants) over the same motion as bench_pipeline."""
    return _full_pipeline("conformal", steps, dt, reps)[0]


def bench_baseline(n: int = 20000) -> float:
    a = np.random.default_rng(0).normal(size=(3, 3))
    b = np.ones(3)
    t0 = time.process_time()
    for _ in range(n):
        np.dot(a, b)
    return (time.process_time() - t0) / n


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        full, search = bench_pipeline(int(sys.argv[2]), 1e-4, reps=1)
        print(f"{full} {search}")
        return 0
    from contact import _kernels

    base = min(bench_baseline() for _ in range(3))
    rows = [(dt, *bench_pipeline(1000, dt)) for dt in (1e-4, 1e-3)]
    conf = [(dt, bench_conformal(500, dt)) for dt in (1e-4, 5e-4)]
    base = min(base, bench_baseline())
    env = dict(os.environ, RAILCOSIM_NUMBA="0")
    res = subprocess.run([sys.executable, __file__, "--child", "20"], capture_output=True, text=True, env=env)
    pure = [float(v) for v in res.stdout.split()] if res.returncode == 0 else [float("nan")] * 2
    print(f"contact pipeline: 4 wheelsets = 8 wheel-rail pairs per call at 20 m/s, warm-started, "
          f"numba={_kernels.NUMBA} (best of 3)")
    print(f"  baseline: np.dot(3x3, 3) in a Python loop      : {base * 1e6:8.2f} us")
    for dt, full, search in rows:
        print(f"  dt = {dt:g} s: full (search+normal+tangential) : {full * 1e6:8.2f} us/pair "
              f"({full / base:6.1f} x baseline), search only {search * 1e6:6.2f} us/pair   [target <= 20 us/pair]")
    print(f"  pure-Python kernels (RAILCOSIM_NUMBA=0), dt=1e-4: {pure[0] * 1e6:8.1f} us/pair full, "
          f"{pure[1] * 1e6:8.1f} us/pair search")
    for dt, t in conf:
        print(f"  conformal model (contact.conformal), dt = {dt:g} s: {t * 1e6:8.2f} us/wheel (all patches, normal "
              f"and tangential; {t / rows[0][1]:.2f} x the Hertz model's full pipeline at 1e-4 s, "
              f"{t / base:6.1f} x baseline)   [issue 14 target <= 30 us/wheel]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
