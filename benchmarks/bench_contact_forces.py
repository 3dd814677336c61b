"""Benchmark of the wheel-rail force laws (contact.forces.contact_forces) for the 8 wheels of a car.

16 contact points (tread + flange candidates of 8 wheels, about half in contact) evaluated together: Hertz ellipse
and constant, normal force (eq. 16), creepages, Polach with spin. Prints the time per call and per wheel-rail pair
for the fused numba kernel and for the pure numpy reference measured in the same run (ratio = numpy / numba).
The issue's budget is 20 us per pair for search + normal + tangential force together.
"""

from __future__ import annotations

import timeit

import numpy as np

from contact import _polach_numba
from contact.forces import contact_forces
from contact.normal import NormalContactParams
from contact.polach import PolachParams


def main() -> int:
    rng = np.random.default_rng(0)
    n = 16
    kw = dict(
        delta=rng.uniform(-5e-5, 1.2e-4, n),
        A=rng.uniform(0.9, 1.3, n),
        B=rng.uniform(0.5, 60.0, n),
        v_rel_C=rng.normal(0.0, 0.03, (n, 3)),
        omega_rel_n=rng.normal(0.0, 0.5, n),
        V=np.full(n, 30.0),
        v_impact=rng.uniform(0.0, 0.2, n),
        normal=NormalContactParams(),
        polach=PolachParams(mu0=0.55, A=0.4, B=0.6, k_A=1.0, k_S=0.4),
    )
    backends = ["numpy"] + (["numba"] if _polach_numba.AVAILABLE else [])
    times = {}
    for be in backends:
        contact_forces(**kw, backend=be)  # warm-up (numba compile / cache load)
        number = 200 if be == "numpy" else 5000
        t = min(timeit.repeat(lambda be=be: contact_forces(**kw, backend=be), number=number, repeat=5)) / number
        times[be] = t
        print(f"{be:6s}: {t * 1e6:8.2f} us per call of {n} points = {t * 1e6 / 8:7.2f} us per wheel-rail pair")
    if "numba" in times:
        print(f"ratio numpy/numba: {times['numpy'] / times['numba']:.1f}")
    else:
        print("numba not installed: only the numpy path was measured")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
