"""Benchmark of the half-space normal-contact reference (tests/halfspace_reference.py, test support).

Solves an elliptic Hertz case (A = 25 /m, B = 10 /m, delta = 20 um, steel) on n x n grids under approach and load
control and prints the solve time, the iterations, the load / maximum-pressure error against Hertz, and the time
per iteration divided by the time of one FFT convolution measured in the same run (baseline ratio: an iteration
costs two convolutions plus the projections, so about 2-3).
"""

from __future__ import annotations

import sys
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from halfspace_reference import HalfSpaceOperator, centred_axis, solve_normal_contact

from contact.hertz import hertz_from_penetration

E, NU = 2.1e11, 0.3
E_STAR = 1.0 / (2.0 * (1.0 - NU**2) / E)


def main() -> int:
    A, B, delta = 25.0, 10.0, 20e-6
    hc = hertz_from_penetration(np.array([delta]), np.array([A]), np.array([B]), E, NU, E, NU, backend="numpy")
    a, b, N_h, p0 = hc.a[0], hc.b[0], hc.K[0] * delta**1.5, hc.p0[0]
    for n in (64, 128, 200, 256):
        x, y = centred_axis(4 / 3 * a, n), centred_axis(4 / 3 * b, n)
        h = A * x[:, None] ** 2 + B * y[None, :] ** 2
        op = HalfSpaceOperator(n, n, x[1] - x[0], y[1] - y[0], E_STAR)
        p = np.ones((n, n))
        t_conv = min(timeit.repeat(lambda op=op, p=p: op(p), number=20, repeat=3)) / 20
        for mode, kw in (("approach", {"delta": delta}), ("load", {"load": N_h})):
            t = timeit.default_timer()
            r = solve_normal_contact(h, x, y, E_STAR, operator=op, **kw)
            dt = timeit.default_timer() - t
            print(f"{n:4d}x{n:<4d} {mode:8s}: {dt:6.2f} s, {r.iterations:4d} it, {dt / r.iterations * 1e3:6.1f} ms/it "
                  f"= {dt / r.iterations / t_conv:4.1f} convolutions; N err {r.N / N_h - 1:+.2e}, "
                  f"delta err {r.delta / delta - 1:+.2e}, p_max err {r.p_max / p0 - 1:+.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
