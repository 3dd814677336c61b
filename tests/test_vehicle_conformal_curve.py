"""The car in the R = 300 m curve of the case study with the conformal contact (issue 14, "What it must show").

The leading outer wheel flanges on the S1002 root / UIC60 gauge corner, the near-conformal pair where the rigid
single-point model chattered between root and flank (Q percentiles 1/50/99 24/72/76 kN at 0.1 ms, README history).
Oracles:

* steady curving: the outer wheel's Q and Y percentiles 1 and 99 lie within 10 % of their medians (a chattering
  contact breaks this; the rigid-point model did by a factor 3 below the median);
* the curving force balance: the lateral wheel forces of the whole car balance the unbalanced centrifugal force
  m (V^2/R - g h / e) (m the car's mass, h the cant, e the distance of the rail axes; a wrong lever, sign or frame
  in the patch resultants breaks it); measured against the every-step mean;
* the shipped vehicle step against a 4x shorter one: the percentiles 1/50/99 of Q and Y within 3 %, and the
  balance above within 3 % at both (benchmarks/bench_vehicle.py has the study against 0.05 ms).
"""

from __future__ import annotations

import numpy as np
import pytest

G = 9.81


def _run(dt: float, t_end: float = 4.5):
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.simulation import VehicleSimulation

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    cfg = load_vehicle_config("manchester_passenger_iberian", {
        # 1 ms records (interval means) at every step: records of N steps are N-step means, so comparing steps
        # needs the same record interval
        "run": {"s_start": 300.0}, "solver": {"dt": dt, "settle_time": 1.0, "record_every": max(1, round(1e-3 / dt))},
        "contact": {"normal_model": "conformal"}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(t_end)
    return sim, geo, sim.results()


# the car is released at s = 300 m in the curve: its lateral equilibrium settles in ~3 s (the net lateral force
# goes 0.96 -> 0.99 -> 1.02 of the closed form over 1-2.5, 3-4.5, 4.5-6 s at 0.25 ms); the window is 3-4.5 s
T0 = 3.0


@pytest.fixture(scope="module")
def shipped():
    from vehicle_mbs.config import load_vehicle_config

    dt = load_vehicle_config("manchester_passenger_iberian").solver.dt
    return dt, _run(dt)


def _pct(x):
    return np.percentile(x, [1, 50, 99])


pytestmark = pytest.mark.slow   # ~4.5 s simulated per run (9000 and 36000 steps): minutes on the shared machine


def test_outer_wheel_forces_are_steady(shipped):
    dt, (sim, geo, r) = shipped
    late = r["t"] > T0
    for name in ("Q", "Y"):
        p1, p50, p99 = _pct(r["wheels"][name][late, 0])
        assert p50 > 2e4, name        # the outer (left) wheel of the leading wheelset carries flange loads
        assert p1 > 0.9 * p50 and p99 < 1.1 * p50, (name, p1, p50, p99)


def test_curving_force_balance(shipped):
    dt, (sim, geo, r) = shipped
    late = r["t"] > T0
    V = float(np.mean(r["speed"][late]))
    R, h = 300.0, 0.100        # track_fe/geometry/data/geometry_suburban.toml, first curve
    expected = sim.vehicle.total_mass * (V**2 / R - G * h / geo.D)
    Y_net = r["wheels"]["Y_eta"][late].sum(axis=1).mean()
    # the right-hand curve pushes the car outwards to the left (+eta): the rails push the wheels to the right
    assert abs(abs(Y_net) / abs(expected) - 1.0) < 0.03, (Y_net, expected)


def _balance(sim, geo, r):
    late = r["t"] > T0
    V = float(np.mean(r["speed"][late]))
    expected = sim.vehicle.total_mass * (V**2 / 300.0 - G * 0.100 / geo.D)
    return abs(r["wheels"]["Y_eta"][late].sum(axis=1).mean()) / expected


def test_shipped_step_is_converged(shipped):
    dt, (_, _, r) = shipped
    sim4, geo4, ref = _run(dt / 4)
    for name in ("Q", "Y"):
        a = _pct(r["wheels"][name][r["t"] > T0, 0])
        b = _pct(ref["wheels"][name][ref["t"] > T0, 0])
        np.testing.assert_allclose(a, b, rtol=0.03, err_msg=name)
    assert abs(_balance(sim4, geo4, ref) - 1.0) < 0.03
