"""Benchmark of the wheel-rail contact pipeline (issue 3 target: <= 20 us per wheel-rail pair, warm-started, for
the 8 wheels of a car evaluated together). Times are process CPU time (time.process_time), so that other jobs on
the shared machine inflate them less than wall-clock time would.

Hertz model: a car = 4 wheelsets (8 wheel-rail pairs) running at 20 m/s on a straight UIC60 1:40 track with
S1002 wheels, small lateral offsets, yaw and a hunting-like lateral motion (3 mm, 15 m wavelength), time steps
0.1 ms and 1 ms (the cached rail expansions are renewed every 5 cm, tread points re-verified by a scan every
0.2 mm of relative motion, so the 1 ms case scans every step). One call of ``evaluate_many`` = search (eq 14-15,
both sets of all 8 wheels) + creepages + Hertz/eq 16 + Polach. Printed: us per pair for the full pipeline and for
the search alone, the pure-Python kernel path (RAILCOSIM_NUMBA=0, in a subprocess, fewer steps), and the ratio to
a same-run baseline: one numpy 3x3
matrix-vector product (np.dot) in a Python loop, i.e. the cost of the simplest possible per-pair Python step.

The conformal model (issue 14 target: <= 30 us per wheel, all patches, normal and tangential) is timed on a
realistic curving motion: the car's own wheelset states recorded from a vehicle run (vehicle_mbs, Iberian
Manchester car on the suburban line, 60 km/h, the steady part of the R = 300 m curve from s = 330 m, settled 1 s,
0.3 s recorded at 0.1 ms after 0.1 s of run; the leading outer wheel on its flange root, ~0.65 rad, ~64 kN),
resampled at 0.1, 0.25 and
0.5 ms steps (linear between records, rotations re-orthonormalized). Printed per step: us per wheel of the full
call (``evaluate_arrays``: rail expansions, strips, patches, force laws, records), of its compiled part alone
(``_kernels.pipeline_patches`` + the fused force laws, inputs prepared beforehand: what a compiled vehicle step
would pay), the coarse passes per wheel-call and fine strips per wheel-call, and the same-run baseline of the
Hertz model's full pipeline on the same motion (us per wheel-rail pair, both sets). ``--accuracy`` adds the
comparison of the conformal search with an exhaustive one on that motion (every fine strip of the whole profile,
each converged with 8 passes x 40 Newton steps): per-wheel elastic load, load centre, resultant direction.

Run: .venv/bin/python benchmarks/bench_contact.py [--accuracy] [--skip-straight]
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


def bench_baseline(n: int = 20000) -> float:
    a = np.random.default_rng(0).normal(size=(3, 3))
    b = np.ones(3)
    t0 = time.process_time()
    for _ in range(n):
        np.dot(a, b)
    return (time.process_time() - t0) / n


CURVE_S_START = 330.0   # m: the car's centre; its leading wheelset at ~341 m, in the steady R = 300 m curve
REC_DT = 1e-4


def curving_motion(duration: float = 0.3, skip: float = 0.1):
    """The car's wheelset states (p, A, v, omega, s_hint per call, arrays (T, 4, ...)) recorded every REC_DT s
    over ``duration`` s after ``skip`` s of run in the R = 300 m curve (module docstring), and the track geometry."""
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.simulation import VehicleSimulation

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    cfg = load_vehicle_config("manchester_passenger_iberian", {
        "run": {"s_start": CURVE_S_START},
        "solver": {"dt": REC_DT, "settle_time": 1.0, "record_every": 10},
        "contact": {"normal_model": "conformal"}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(skip)
    rec = []
    wr = sim.wheel_rail
    inner = wr.evaluate_arrays

    def hook(p, A, v, w, s, rs, t):
        rec.append(tuple(np.array(x, float).copy() for x in (p, A, v, w, s)))
        return inner(p, A, v, w, s, rs, t)

    wr.evaluate_arrays = hook
    try:
        sim.advance(skip + duration)
    finally:
        wr.evaluate_arrays = inner
    return cfg, geo, [np.array([r[k] for r in rec]) for k in range(5)]


def resample(states, dt: float) -> list:
    """States at steps dt (s) from the records every REC_DT: list of (p, A, v, omega, s) per call."""
    P, A, V, W, S = states
    t = np.arange(0.0, (len(P) - 1) * REC_DT + 1e-12, dt) / REC_DT
    out = []
    for x in t:
        i = min(int(x), len(P) - 2)
        f = x - i
        Ai = (1 - f) * A[i] + f * A[i + 1]
        u, _, vt = np.linalg.svd(Ai)          # the nearest rotation (polar factor) of each interpolated matrix
        out.append(tuple(np.ascontiguousarray(y) for y in (
            (1 - f) * P[i] + f * P[i + 1], u @ vt, (1 - f) * V[i] + f * V[i + 1], (1 - f) * W[i] + f * W[i + 1],
            (1 - f) * S[i] + f * S[i + 1])))
    return out


def time_calls(model, geo, calls, reps: int = 3) -> float:
    """Best-of-reps CPU time per wheel (s) of evaluate_arrays along the calls (warm state carried)."""
    from contact.wheelset import evaluate_arrays

    best = float("inf")
    _, warm0 = evaluate_arrays(model, geo, *calls[0])
    for _ in range(reps):
        warm = warm0
        t0 = time.process_time()
        for c in calls[1:]:
            _, warm = evaluate_arrays(model, geo, *c, warm=warm)
        best = min(best, (time.process_time() - t0) / (len(calls) - 1) / (2 * len(calls[0][0])))
    return best


def time_conformal_kernel(model, geo, calls, reps: int = 5) -> tuple[float, float, float]:
    """The compiled part of the conformal call alone along the calls: best-of-reps CPU time per wheel (s) of
    pipeline_patches + the fused force laws (as contact.conformal.evaluate calls them) with the rail expansions
    prepared beforehand; coarse passes and fine strips per wheel-call (from the kernel's search memory and strip
    rows)."""
    from contact import _kernels as K
    from contact import _polach_numba
    from contact import conformal as C
    from contact.forces import _packed
    from contact.wheelset import _prepare_expansions, evaluate_arrays

    m = len(calls[0][0])
    n = 2 * K.NPATCH * m
    pk = model.pack
    cfg = model.config
    prm = C.packed_params(cfg.conformal)
    fprm = _packed(cfg.normal, cfg.polach, cfg.v_min)
    tabs = (C.hertz_extent_table(), C.hertz_floor_table())
    geo_f = np.array([model.L, model.r0])
    warm = None
    rows = []
    for c in calls:
        exps, _ = _prepare_expansions(model, geo, c[0], c[4], None, warm)
        _, warm = evaluate_arrays(model, geo, *c, warm=warm)
        rows.append((c[:4], [x for e in exps for x in (e.R, e.A, e.centroid, e.v_u, e.w_theta)]))

    def run(count=False):
        prev_act, prev_v, prev_u = np.zeros(n, np.bool_), np.zeros(n), np.zeros(n)
        smem = np.zeros((2 * m, K.NMEM))
        out, qd = np.empty((n, K.NO)), np.empty((n, 4))
        f1 = [np.empty(n) for _ in range(4)]
        vrel, wrel, Vv, v_imp = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n)
        tgs, ntgs = np.empty((n, K.NTG, K.NTC)), np.zeros(n, dtype=np.int64)
        fo = np.empty((10, n))
        t, scans = 0.0, 0
        for kin, e in rows:
            pose = smem[:, 2:8].copy() if count else None
            t0 = time.process_time()
            K.pipeline_patches(*kin, geo_f, pk.tread, pk.flange, pk.ranges, *e, pk.B, pk.CY, pk.CZ, prm, *tabs,
                               prev_act, prev_v, prev_u, smem, out, qd, *f1, vrel, wrel, Vv, v_imp, tgs, ntgs)
            _polach_numba.fused_strips(f1[0], f1[1], f1[2], f1[3], vrel, wrel, Vv, v_imp, fprm, fo, tgs, ntgs)
            t += time.process_time() - t0
            prev_act = out[:, K.O_ACT] > 0.5
            prev_v = v_imp.copy()
            if count:
                scans += int((np.abs(smem[:, 2:8] - pose).max(axis=1) > 0).sum())
        return t / len(rows) / (2 * m), scans / len(rows) / (2 * m)

    run()
    best = min(run()[0] for _ in range(reps))
    scans = run(count=True)[1]
    # fine strips per wheel-call: the strips of each wheel's search, along the same calls
    smem = np.zeros((2 * m, K.NMEM))
    Sb = np.empty((K.MAX_STRIPS, K.NSC))
    cf, ci = np.empty((4 * m, K.NF)), np.empty((4 * m, 4), dtype=np.int64)
    nfine = 0
    for kin, e in rows:
        K.pack(*kin, model.L, model.r0, pk.tread, pk.flange, pk.ranges, *e, cf, ci)
        for w in range(2 * m):
            j4, side = 2 * w, w % 2
            ns = K.wheel_strips(cf[j4], pk.B, pk.CY, pk.CZ, ci[j4, 0:2], ci[j4, 2:4], pk.flange[side, 0],
                                pk.tread[side, 1], prm, Sb, smem[w])
            nfine += int((Sb[:ns, K.S_OK] >= 0.0).sum())
    return best, scans, nfine / len(rows) / (2 * m)


def accuracy(model, geo, calls, every: int = 10) -> tuple[float, float, float]:
    """Largest deviation of the conformal search (search memory carried along the calls) from the exhaustive
    strips (every fine strip of the profile, converged, tests/test_contact_conformal_search.py) on every
    ``every``-th call, per wheel with more than 1 kN: (relative elastic load, load centre along the profile (m),
    resultant direction (rad))."""
    import math
    from dataclasses import replace

    from contact import _kernels as K
    from contact import conformal as C
    from contact.wheelset import _prepare_expansions, evaluate_arrays

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))
    from test_contact_conformal_search import E_STAR, exhaustive_strips

    pk = model.pack
    p = model.config.conformal
    prm = C.packed_params(p)
    m = len(calls[0][0])
    smem = np.zeros((2 * m, K.NMEM))
    Sb = np.empty((K.MAX_STRIPS, K.NSC))
    cf, ci = np.empty((4 * m, K.NF)), np.empty((4 * m, 4), dtype=np.int64)
    warm = None
    worst = np.zeros(3)

    pe = replace(p, load_law="equivalent")   # independent patches: the comparison is of strip sets

    def resultant(row, S):
        summ = C.patch_summaries(row, S, pe, E_STAR)
        _, prow = C.strip_patches(row, S, pe)
        N = np.array([q.N for q in summ])
        if N.sum() < 1e3:
            return 0.0, 0.0, np.zeros(3)
        f = (N[:, None] * prow[:, K.O_N:K.O_N + 3]).sum(axis=0)
        return N.sum(), (N * np.array([q.u_centre for q in summ])).sum() / N.sum(), f / np.linalg.norm(f)

    for k, c in enumerate(calls):
        exps, _ = _prepare_expansions(model, geo, c[0], c[4], None, warm)
        _, warm = evaluate_arrays(model, geo, *c, warm=warm)
        K.pack(*c[:4], model.L, model.r0, pk.tread, pk.flange, pk.ranges,
               *[x for e in exps for x in (e.R, e.A, e.centroid, e.v_u, e.w_theta)], cf, ci)
        for w in range(2 * m):
            j4, side = 2 * w, w % 2
            ns = K.wheel_strips(cf[j4], pk.B, pk.CY, pk.CZ, ci[j4, 0:2], ci[j4, 2:4], pk.flange[side, 0],
                                pk.tread[side, 1], prm, Sb, smem[w])
            if k % every:
                continue
            Nf, uf, nf = resultant(cf[j4], Sb[:ns][Sb[:ns, K.S_OK] >= 0.0].copy())
            Nr, ur, nr = resultant(cf[j4], exhaustive_strips(cf[j4], pk, side, p.strip_spacing))
            if Nr > 1e3:
                worst = np.maximum(worst, (abs(Nf / Nr - 1), abs(uf - ur), math.acos(min(1.0, float(nf @ nr)))))
    return tuple(worst)


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        full, search = bench_pipeline(int(sys.argv[2]), 1e-4, reps=1)
        print(f"{full} {search}")
        return 0
    from contact import _kernels
    from vehicle_mbs.contact_setup import build_contact_model

    base = min(bench_baseline() for _ in range(3))
    if "--skip-straight" not in sys.argv:
        rows = [(dt, *bench_pipeline(1000, dt)) for dt in (1e-4, 1e-3)]
        base = min(base, bench_baseline())
        env = dict(os.environ, RAILCOSIM_NUMBA="0")
        res = subprocess.run([sys.executable, __file__, "--child", "20"], capture_output=True, text=True, env=env)
        pure = [float(v) for v in res.stdout.split()] if res.returncode == 0 else [float("nan")] * 2
        print(f"contact pipeline: 4 wheelsets = 8 wheel-rail pairs per call at 20 m/s on a straight track, "
              f"warm-started, numba={_kernels.NUMBA} (best of 3)")
        print(f"  baseline: np.dot(3x3, 3) in a Python loop      : {base * 1e6:8.2f} us")
        for dt, full, search in rows:
            print(f"  dt = {dt:g} s: full (search+normal+tangential) : {full * 1e6:8.2f} us/pair "
                  f"({full / base:6.1f} x baseline), search only {search * 1e6:6.2f} us/pair   [target <= 20 us/pair]")
        print(f"  pure-Python kernels (RAILCOSIM_NUMBA=0), dt=1e-4: {pure[0] * 1e6:8.1f} us/pair full, "
              f"{pure[1] * 1e6:8.1f} us/pair search")
    t0 = time.perf_counter()
    cfg, geo, states = curving_motion()
    print(f"conformal model (contact.conformal) on the car's own motion in the R = 300 m curve "
          f"({len(states[0])} records of {REC_DT * 1e3:g} ms, recorded in {time.perf_counter() - t0:.0f} s; "
          f"best of 5 interleaved / 7, CPU time; target <= 30 us/wheel):")
    conf = build_contact_model(cfg.vehicle, {"normal_model": "conformal"})
    hertz = build_contact_model(cfg.vehicle, {"normal_model": "hertz"})
    for dt in (1e-4, 2.5e-4, 5e-4):
        calls = resample(states, dt)
        t_c = t_h = float("inf")
        for _ in range(5):  # interleaved, so that a burst of load on the shared machine hits both alike
            t_c = min(t_c, time_calls(conf, geo, calls, reps=1))
            t_h = min(t_h, time_calls(hertz, geo, calls, reps=1))
        t_k, scans, fine = time_conformal_kernel(conf, geo, calls, reps=7)
        print(f"  dt = {dt * 1e3:4.2f} ms: {t_c * 1e6:6.2f} us/wheel full call ({t_c / t_h:4.2f} x the Hertz "
              f"pipeline's {t_h * 1e6:5.2f} us/pair in this run), compiled part {t_k * 1e6:6.2f} us/wheel; "
              f"{scans:.3f} coarse passes and {fine:.1f} fine strips per wheel-call")
    if "--accuracy" in sys.argv:
        calls = resample(states, 5e-4)
        e = accuracy(conf, geo, calls)
        print(f"  search vs exhaustive strips (0.5 ms steps, every 10th call, all loaded wheels): load {e[0]:.1e} "
              f"(relative), centre {e[1] * 1e6:.2f} um, direction {e[2]:.1e} rad")
    return 0


if __name__ == "__main__":
    sys.exit(main())
