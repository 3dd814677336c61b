"""Benchmark: moving active region (track_fe.dynamics.active_region) vs the full-length Newmark solution.

1. Track step time (load assembly, step, rail state under the wheels, region moves amortized) against length (0.2, 0.5,
   1.5, 5 km windows of the case-study line repeated 4 times;
   same vehicle, EN 1991-2 loads, same stretch of straight): goal flat within 10 %.
2. Case-study line (scenarios/suburban.toml, 1.46 km): full-length step vs active-region step measured in the
   same run per step at dt = 1e-4 s, and the extrapolated wall time of the paper's 84 s run at that step. (The
   issue's >= 20x goal is for the whole track-only realistic-loading run at its own step: bench_recorded_run.py.)
3. Memory of the 5 km model (matrix bytes, peak RSS), and the trapezoidal frequency errors of multi-rate steps.

Run: ``nice .venv/bin/python benchmarks/bench_active_region.py [--steps N] [--dt DT]``. Prints; asserts nothing.

Measured 2026-12-17 with the shipped margins (10/10 m, region 4680 DOFs), dt 1e-4 s, ``--steps 3000``, load ~0.5:
total per step 738 / 766 / 837 / 771 us for 0.2 / 0.5 / 1.5 / 5 km (1.00 / 1.04 / 1.13 / 1.04; with 600 steps
single cases scatter by up to 25 % on the shared machine, not with the length); case-study line: full-length step
14.1 ms, active 1.0 ms (x13.9 per step, Newmark part x22.8); 5 km model 499 968 DOFs, M + C + K 308 MB, peak RSS
1.76 GB.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _config(length_m: float | None):
    from track_fe.config import load_track_config

    cfg = load_track_config(ROOT / "scenarios" / "suburban.toml")
    if length_m is None:
        return cfg
    segs = list(cfg.geometry.segments)
    rep = [dataclasses.replace(s, start=None) for _ in range(4) for s in segs]
    geo = dataclasses.replace(cfg.geometry, segments=tuple(rep), s_start=500.0, s_end=500.0 + length_m)
    return dataclasses.replace(cfg, geometry=geo)


def _build(cfg):
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import build_model

    geometry = cfg.build_geometry()
    return geometry, build_model(build_mesh(cfg.structure, geometry))


def _matrix_bytes(model) -> int:
    return sum(A.data.nbytes + A.indices.nbytes + A.indptr.nbytes for A in (model.M, model.C, model.K))


class Loads:
    """EN 1991-2 wheel loads of the project's car at 60 km/h as sparse equation-22 loads."""

    def __init__(self, geometry, model, car0: float, dt: float, n: int):
        from track_fe.analyses.simplified import SimplifiedConfig, wheel_loads

        sc = SimplifiedConfig()
        self.W = wheel_loads(geometry, sc, car0 + sc.speed * dt * np.arange(n + 1))
        self.model = model
        self.sides = np.tile([0, 1], 4)

    def sparse(self, k):
        from track_fe.dynamics.region_io import sparse_rail_loads

        return sparse_rail_loads(self.model, self.sides, self.W["s_rail"][k].ravel(), self.W["f_W"][k].reshape(8, 3),
                                 np.zeros((8, 3)))

    def full(self, k):
        L = self.sparse(k)
        f = np.zeros(self.model.n_dofs)
        np.add.at(f, L.dofs, L.values)
        return f


class ActiveRunner:
    """Active-region stepping with per-step timings (load assembly, integrator step, rail state under the wheels)."""

    def __init__(self, geometry, model, dt, steps, car0, **kw):
        from track_fe.dynamics.active_region import ActiveRegionIntegrator

        self.model = model
        self.loads = Loads(geometry, model, car0, dt, steps)
        self.ar = ActiveRegionIntegrator(model, dt, **kw)
        self.st = self.ar.initial_state(self.loads.sparse(0))
        self.k = 0
        self.t = ([], [], [])

    def run(self, n: int) -> None:
        from track_fe.dynamics.region_io import rail_displacement

        for _ in range(n):
            self.k += 1
            k = self.k
            t0 = time.perf_counter()
            f = self.loads.sparse(k)
            t1 = time.perf_counter()
            self.st = self.ar.step(self.st, f)
            t2 = time.perf_counter()
            for sd in (0, 1):
                rail_displacement(self.model, sd, self.loads.W["s_rail"][k, :, sd], self.st)
            t3 = time.perf_counter()
            self.t[0].append(t1 - t0), self.t[1].append(t2 - t1), self.t[2].append(t3 - t2)


def time_active(geometry, model, dt, steps, car0, **kw):
    """Robust per-step times (s): load assembly, integrator step, rail state under the wheels."""
    r = ActiveRunner(geometry, model, dt, steps, car0, **kw)
    r.run(steps)
    return _robust(r.t[0]), _robust(r.t[1]), _robust(r.t[2]), r.ar


def _robust(x, chunks: int = 6) -> float:
    """Smallest chunk median of per-step times: the machine is shared, so load spikes inflate plain medians."""
    x = np.asarray(x)
    return float(min(np.median(c) for c in np.array_split(x, min(chunks, max(1, x.size // 20)))))


def time_move(ar, repeats: int = 3) -> float:
    """Median wall time (s) of re-building the region one jump ahead (submatrices, condensation, cache lookup)."""
    r = ar.region
    dk = max(1, int(round(ar.jump / ar.spacing)))
    ts = []
    for i in range(repeats):
        t0 = time.perf_counter()
        ar._build(r.k + dk * (i + 1), r.N)
        ts.append(time.perf_counter() - t0)
    return float(np.min(ts))


def time_full(geometry, model, dt, steps, car0, solver="auto"):
    from track_fe.dynamics.newmark import Newmark, NewmarkState
    from track_fe.loads.transfer import rail_section_state

    loads = Loads(geometry, model, car0, dt, steps)
    t0 = time.perf_counter()
    integ = Newmark(model, dt, solver=solver)
    t_fact = time.perf_counter() - t0
    st = NewmarkState.zeros(model.n_dofs)
    tl, ts, tr = [], [], []
    for k in range(1, steps + 1):
        t0 = time.perf_counter()
        f = loads.full(k)
        t1 = time.perf_counter()
        st = integ.step(st, f)
        t2 = time.perf_counter()
        for sd in (0, 1):
            rail_section_state(model, sd, loads.W["s_rail"][k, :, sd], st.u)
        t3 = time.perf_counter()
        tl.append(t1 - t0), ts.append(t2 - t1), tr.append(t3 - t2)
    return _robust(tl, 2), _robust(ts, 2), _robust(tr, 2), t_fact, integ.factor.name


def accuracy_study(T: float = 0.3) -> None:
    """Multi-rate accuracy: active-region runs with track steps 1e-4 (reference) ... 2e-3 s under EN loads with a
    dynamic part (+-20 % at 40 Hz, +-10 % at 70 Hz per wheel); rail displacement under the wheels compared at
    common times (max over time and wheels of |du| / max |u|)."""
    from track_fe.analyses.simplified import SimplifiedConfig, wheel_loads
    from track_fe.dynamics.active_region import ActiveRegionIntegrator
    from track_fe.dynamics.region_io import rail_displacement, sparse_rail_loads

    geometry, model = _build(_config(200.0))
    sc = SimplifiedConfig()
    sides = np.tile([0, 1], 4)
    ph = np.random.default_rng(0).uniform(0, 2 * np.pi, size=(2, 4, 2))
    out = {}
    for dt in (1e-4, 2e-4, 5e-4, 1e-3, 2e-3):
        n = int(round(T / dt))
        t = dt * np.arange(n + 1)
        W = wheel_loads(geometry, sc, 602.0 + sc.speed * t)
        mod = 1 + 0.2 * np.sin(2 * np.pi * 40 * t[:, None, None] + ph[0]) + 0.1 * np.sin(
            2 * np.pi * 70 * t[:, None, None] + ph[1])
        fW = W["f_W"] * mod[..., None]

        def load(k, W=W, fW=fW):  # bound now: the closure is used within this iteration only
            return sparse_rail_loads(model, sides, W["s_rail"][k].ravel(), fW[k].reshape(8, 3), np.zeros((8, 3)))

        ar = ActiveRegionIntegrator(model, dt)
        st = ar.initial_state(load(0))
        every = int(round(2e-3 / dt))
        rec = []
        for k in range(1, n + 1):
            st = ar.step(st, load(k))
            if k % every == 0:
                rec.append(np.stack([rail_displacement(model, sd, W["s_rail"][k, :, sd], st)[0] for sd in (0, 1)]))
        out[dt] = np.array(rec)
    ref = out[1e-4]
    peak = np.linalg.norm(ref, axis=-1).max()
    print()
    print(f"multi-rate accuracy study ({T} s, EN loads +-20 % at 40 Hz, +-10 % at 70 Hz; reference dt 1e-4 s):")
    for dt, u in out.items():
        if dt == 1e-4:
            continue
        e = np.linalg.norm(u - ref, axis=-1).max() / peak
        print(f"  track dt {dt:g} s: max |u - u_ref| under the wheels = {e * 100:.3f} % of the peak")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="timed steps per active-region case")
    ap.add_argument("--full-steps", type=int, default=40, help="timed steps of the full-length solution")
    ap.add_argument("--dt", type=float, default=1e-4, help="time step (s)")
    from track_fe.dynamics.integration import IntegrationConfig

    ap.add_argument("--ahead", type=float, default=IntegrationConfig().ahead, help="m (default: the shipped one)")
    ap.add_argument("--behind", type=float, default=IntegrationConfig().behind, help="m (default: the shipped one)")
    args = ap.parse_args(argv)
    kw = dict(ahead=args.ahead, behind=args.behind)

    print(f"active region: ahead {args.ahead} m, behind {args.behind} m, dt {args.dt} s, {args.steps} steps")
    print(f"{'length km':>9s} {'DOFs':>8s} {'build s':>8s} {'region DOFs':>11s} {'load us':>8s} {'step us':>8s} "
          f"{'rail us':>8s} {'move ms':>8s} {'move/step us':>12s} {'total us':>9s} {'vs 0.2 km':>9s}")
    mem = {}
    runners = {}
    for L in (200.0, 500.0, 1500.0, 5000.0):
        t0 = time.perf_counter()
        geometry, model = _build(_config(L))
        # car at 602 m: region + 60 m condensation buffers fit inside the 0.2 km window [500, 700] m
        runners[L] = (ActiveRunner(geometry, model, args.dt, args.steps, car0=602.0, **kw), time.perf_counter() - t0)
        if L == 5000.0:
            mem = {"n_dofs": model.n_dofs, "matrix_MB": _matrix_bytes(model) / 1e6}
    # interleaved rounds: every length sees the same (shared, fluctuating) machine load
    rounds = 6
    chunk = max(1, args.steps // rounds)
    for _ in range(rounds):
        for r, _tb in runners.values():
            r.run(chunk)
    base = None
    for L, (r, tb) in runners.items():
        ar = r.ar
        tl, ts, tr = (_robust(x, rounds) for x in r.t)
        tm = time_move(ar)
        tma = tm * 60 / 3.6 * args.dt / ar.jump  # amortized: one move per `jump` metres at 60 km/h
        tot = tl + ts + tr + tma
        base = tot if base is None else base
        print(f"{L / 1000:9.1f} {r.model.n_dofs:8d} {tb:8.2f} {ar.region.hi - ar.region.lo:11d} {tl * 1e6:8.1f} "
              f"{ts * 1e6:8.1f} {tr * 1e6:8.1f} {tm * 1e3:8.1f} {tma * 1e6:12.1f} {tot * 1e6:9.1f} {tot / base:9.3f}")
    del runners

    print()
    geometry, model = _build(_config(None))
    car0 = 675.3
    tl, ts, tr, ar = time_active(geometry, model, args.dt, args.steps, car0=car0, **kw)
    from track_fe.model.solvers import available_backends

    # the baseline is the fastest full-length backend of this run (fair to the full solution)
    fulls = [time_full(geometry, model, args.dt, args.full_steps, car0=car0, solver=b)
             for b in available_backends() if b != "splu"] or [time_full(geometry, model, args.dt, args.full_steps,
                                                                          car0=car0, solver="splu")]
    for fl_, fs_, fr_, tf_, b_ in fulls:
        print(f"  full-length {b_:8s} factorization {tf_:.2f} s, step {(fl_ + fs_ + fr_) * 1e3:.2f} ms")
    fl, fs, fr, t_fact, backend = min(fulls, key=lambda r: r[0] + r[1] + r[2])
    tma = time_move(ar) * 60 / 3.6 * args.dt / ar.jump
    act, full = tl + ts + tr + tma, fl + fs + fr
    n_run = int(round(84.0 / args.dt))
    print(f"case-study line, {model.n_dofs} DOFs, backend {backend} (full factorization {t_fact:.2f} s)")
    print(f"  full-length step  {full * 1e3:8.3f} ms  (load {fl * 1e3:.3f}, Newmark {fs * 1e3:.3f}, "
          f"rail {fr * 1e3:.3f})")
    print(f"  active step       {act * 1e3:8.3f} ms  (load {tl * 1e3:.3f}, Newmark {ts * 1e3:.3f}, "
          f"rail {tr * 1e3:.3f}, "
          f"moves {tma * 1e3:.3f}),"
          f" region {ar.region.hi - ar.region.lo} DOFs, {ar.info}")
    print(f"  speed-up          x{full / act:.1f} per step at dt = {args.dt:g} s, Newmark part alone x{fs / ts:.1f} "
          "(the run-level goal >= 20x: benchmarks/bench_recorded_run.py)")
    print(f"  84 s run at dt {args.dt:g} s ({n_run} steps): full {n_run * full / 3600:.2f} h, "
          f"active {n_run * act / 60:.1f} min")
    print()
    print(f"5 km model: {mem.get('n_dofs')} DOFs, M + C + K {mem.get('matrix_MB', 0):.0f} MB; "
          f"peak RSS of this run {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    accuracy_study()
    from track_fe.dynamics.newmark import multirate_report

    print()
    print("trapezoidal frequency error (omega_num dt = 2 atan(omega dt / 2)), relative, vehicle dt = 1e-4 s:")
    for dt_track in (1e-4, 2e-4, 5e-4, 1e-3):
        rep = multirate_report(1e-4, dt_track, (20.0, 50.0, 100.0, 200.0, 500.0))
        errs = "  ".join(f"{f:g} Hz {e * 100:+.3f} %" for f, e in zip(rep["f_hz"], rep["err_track"]))
        print(f"  track dt {dt_track:g} s (x{rep['ratio']:.0f}): {errs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
