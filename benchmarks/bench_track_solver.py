"""Benchmark: full case-study track (scenarios/suburban.toml, ~1.5 km): DOFs, mesh + assembly time,
factorization time per backend, and the Newmark step time against the memory-bandwidth floor of the two
triangular solves (bytes read of the factor / bandwidth measured by a large numpy copy in the same run).

Run: ``nice .venv/bin/python benchmarks/bench_track_solver.py [--scenario PATH] [--steps N] [--backends a,b]``.
Prints figures and ratios; asserts nothing. Last, the step/floor ratio that perfect streaming would give
(:func:`step_bound`): the step also reads M and C once, so even a solve at the floor leaves the step above it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def copy_bandwidth(n_bytes: int = 400_000_000, repeats: int = 5) -> float:
    """Sustained memory bandwidth (B/s) of ``np.copyto`` on arrays far larger than cache, counting read + write."""
    a = np.ones(n_bytes // 8)
    b = np.empty_like(a)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2.0 * a.nbytes / best


def timeit(fn, n: int) -> tuple[float, float]:
    """(min, median) wall time (s) of n calls; the machine is shared, the minimum is the least disturbed."""
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.min(ts)), float(np.median(ts))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "suburban.toml"))
    ap.add_argument("--steps", type=int, default=30, help="timed Newmark steps per backend")
    ap.add_argument("--dt", type=float, default=1e-4, help="time step (s)")
    ap.add_argument("--backends", default="", help="comma list (default: all installed)")
    args = ap.parse_args(argv)

    from track_fe.config import load_track_config
    from track_fe.dynamics.newmark import Newmark, NewmarkState
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import build_model
    from track_fe.model.solvers import available_backends

    cfg = load_track_config(args.scenario)
    t0 = time.perf_counter()
    geometry = cfg.build_geometry()
    t1 = time.perf_counter()
    mesh = build_mesh(cfg.structure, geometry)
    t2 = time.perf_counter()
    model = build_model(mesh)
    t3 = time.perf_counter()
    n = model.n_dofs
    print(f"scenario            {args.scenario}")
    print(f"track length        {geometry.length:.1f} m, nodes {mesh.n_nodes}, free DOFs {n}, nnz(K) {model.K.nnz}, "
          f"half bandwidth {model.bandwidth}")
    print(f"geometry            {t1 - t0:8.3f} s")
    print(f"mesh generation     {t2 - t1:8.3f} s")
    print(f"assembly            {t3 - t2:8.3f} s   (mesh + assembly {t3 - t1:.3f} s, goal < 10 s)")

    bw = copy_bandwidth()
    print(f"memory bandwidth    {bw / 1e9:8.2f} GB/s (numpy copy, read + write)")

    backends = [b for b in args.backends.split(",") if b] or available_backends()
    rng = np.random.default_rng(0)
    f = rng.standard_normal(n) * 1e3
    rows = []
    ref = None
    for name in backends:
        t = time.perf_counter()
        integ = Newmark(model, args.dt, solver=name)
        t_fact = time.perf_counter() - t
        fac = integ.factor
        b = integ.rhs(NewmarkState.zeros(n), f)
        t_solve, t_solve_med = timeit(lambda fac=fac, b=b: fac(b), args.steps)
        state = NewmarkState(0.0, rng.standard_normal(n) * 1e-6, np.zeros(n), np.zeros(n))
        t_step, t_step_med = timeit(lambda integ=integ, state=state: integ.step(state, f), args.steps)
        x = fac(b)
        res = np.linalg.norm(integ.K_eff @ x - b) / np.linalg.norm(b)
        if ref is None:
            ref = x
        floor = fac.solve_traffic_bytes / bw
        rows.append((name, t_fact, fac.factor_nnz, fac.solve_traffic_bytes, floor, t_solve, t_step, res,
                     t_solve_med, t_step_med))
        del integ, fac

    print()
    print(f"{'backend':9s} {'factorize s':>11s} {'nnz(factor)':>12s} {'traffic MB':>10s} {'floor ms':>9s} "
          f"{'solve ms':>9s} {'step ms':>8s} {'solve/floor':>11s} {'step/floor':>10s} {'residual':>9s} "
          f"{'median solve/step ms':>20s}")
    for name, tf, nnz, tb, fl, ts, tst, res, tsm, tstm in rows:
        print(f"{name:9s} {tf:11.3f} {nnz:12d} {tb / 1e6:10.1f} {fl * 1e3:9.2f} {ts * 1e3:9.2f} {tst * 1e3:8.2f} "
              f"{ts / fl:11.2f} {tst / fl:10.2f} {res:9.1e} {tsm * 1e3:9.2f} / {tstm * 1e3:8.2f}")
    print("(solve and step: minimum over the timed calls; floor = triangular-solve bytes / copy bandwidth)")
    base = next(r for r in rows if r[0] == "splu") if any(r[0] == "splu" for r in rows) else rows[-1]
    print()
    for r in rows:
        print(f"speed-up vs {base[0]}: {r[0]:9s} factorize x{base[1] / r[1]:.2f}, step x{base[6] / r[6]:.2f}")
    print()
    step_bound(model, rows)
    return 0


def step_bound(model, rows) -> None:
    """Print the step/floor ratio that perfect streaming would give: besides the two triangular sweeps a Newmark
    step must apply M and C to the state (the effective load; with non-proportional damping no rewriting of the
    trapezoidal recurrence avoids two matrices, e.g. ``M x`` and ``C y`` or ``M x`` and ``K y``), read at least once:
    one pass over the upper triangle of their union pattern with a shared int32 index and two float64 values per
    entry, and the state vectors (u, v, a, f read, u, v, a written)."""
    import scipy.sparse as sp

    U = sp.triu(abs(model.M) + abs(model.C) + abs(model.K)).tocsr()
    mat = U.nnz * (4 + 2 * 8)
    vec = 7 * model.n_dofs * 8
    for name, _tf, _nnz, tb, *_ in rows:
        print(f"{name:9s} bound at perfect streaming: (solve {tb / 1e6:.1f} + M, C {mat / 1e6:.1f} + vectors "
              f"{vec / 1e6:.1f} MB) / solve = {(tb + mat + vec) / tb:.2f} x the floor (goal 1.3)")


if __name__ == "__main__":
    raise SystemExit(main())
