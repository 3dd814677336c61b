"""Benchmark of the track geometry (track_fe.geometry.track_geometry) on the full case-study line (1460.8 m).

Prints: the build time of TrackGeometry (1 m table), the cost of one rail evaluation through the three paths
(``rail_point`` plain floats, ``rail`` with a few points, ``rail_vectorized``), the per-point cost of large
batches, and, as the same-run baseline, the same rail point computed the naive way: integrating the centreline
from the line start to s with scipy.integrate.quad on every call (ratio = naive / fast). The vehicle asks for
~8 rail poses per 1e-4 s step, so the per-call figure times 8 is the geometry cost per vehicle step.

Run: ``.venv/bin/python benchmarks/bench_track_geometry.py``
"""

from __future__ import annotations

import math
import time
import timeit

import numpy as np
from scipy.integrate import quad

from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml


def best(fn, number: int, repeat: int = 5) -> float:
    """Best per-call time (s) of ``fn`` over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def naive_rail_head(geo: TrackGeometry, side: int, s: float) -> np.ndarray:
    """Reference without tables: quad of the tangent from the line start, then the rail offsets."""
    theta = lambda x: geo.heading(x)[0]  # noqa: E731
    pts = [b for b in geo.pieces.s0 if geo.s_begin < b < s]
    kw = dict(limit=400, points=pts or None, epsabs=1e-12, epsrel=1e-13)
    x = quad(lambda t: math.cos(theta(t)), geo.s_begin, s, **kw)[0]
    y = quad(lambda t: math.sin(theta(t)), geo.s_begin, s, **kw)[0]
    _, A = geo.centreline(s)
    sigma = 1.0 if side == 0 else -1.0
    a = sigma * geo.inclination
    zeta_r = -math.sin(a) * A[0, :, 1] + math.cos(a) * A[0, :, 2]
    return np.array([x, y, 0.0]) + sigma * 0.5 * geo.D * A[0, :, 1] + geo.centroid_depth * zeta_r


def main() -> int:
    cfg = load_geometry_toml(DATA_DIR / "geometry_suburban.toml")
    t0 = time.perf_counter()
    geo = TrackGeometry.from_config(cfg)
    t_build = time.perf_counter() - t0
    t_build = min(t_build, best(lambda: TrackGeometry.from_config(cfg), 3, 3))
    print(f"case-study line {geo.length:.1f} m, {len(geo.node_s) - 1} table intervals")
    print(f"build TrackGeometry                : {t_build * 1e3:8.2f} ms")
    s = 1055.7
    t_point = best(lambda: geo.rail_point(0, s), 5000)
    t_rail1 = best(lambda: geo.rail(0, s), 3000)
    s8 = np.linspace(1000.0, 1020.0, 8)
    t_rail8 = best(lambda: geo.rail(0, s8), 1000)
    t_vec1 = best(lambda: geo.rail_vectorized(0, s), 1000)
    s_big = np.linspace(geo.s_begin, geo.s_end, 100_000)
    t_big = best(lambda: geo.rail(0, s_big), 1, 3)
    t_inv = best(lambda: geo.s_from_rail(0, 1000.0), 2000)
    s_inv = np.linspace(geo.s_begin + 1, geo.s_end - 1, 100_000)
    t_inv_big = best(lambda: geo.s_from_rail(0, s_inv), 1, 3)
    t_naive = best(lambda: naive_rail_head(geo, 0, s), 3, 3)
    err = np.abs(naive_rail_head(geo, 0, s) - geo.rail_point(0, s).r_head_W).max()
    print(f"rail_point (1 point, floats)       : {t_point * 1e6:8.2f} us  -> x8 per vehicle step "
          f"{8 * t_point * 1e6:.1f} us")
    print(f"rail(side, s) scalar               : {t_rail1 * 1e6:8.2f} us")
    print(f"rail(side, 8 points)               : {t_rail8 * 1e6:8.2f} us ({t_rail8 / 8 * 1e6:.2f} us/point)")
    print(f"rail_vectorized (1 point, numpy)   : {t_vec1 * 1e6:8.2f} us")
    print(f"rail(side, 100000 points)          : {t_big * 1e3:8.2f} ms ({t_big / 1e5 * 1e9:.0f} ns/point)")
    print(f"s_from_rail (1 point)              : {t_inv * 1e6:8.2f} us")
    print(f"s_from_rail (100000 points)        : {t_inv_big * 1e3:8.2f} ms")
    print(f"baseline: quad from the line start : {t_naive * 1e6:8.1f} us (agrees to {err:.1e} m)")
    print(f"ratio baseline / rail_point        : {t_naive / t_point:8.0f} x")
    print(f"ratio rail_vectorized / rail_point : {t_vec1 / t_point:8.1f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
