"""Wheel-force records from a real rigid-track vehicle run (vehicle_mbs.run.run_rigid): slow verification.

Oracles: the car's weight (net vertical force on the rails = -M g on the straight, within 1 %), Newton III
against the vehicle's own wheel loads (Q, Y_eta in the canted track frame), and the direction of the leading
outer wheel's lateral force entering the right curve (outwards = to the left, larger than the EN 1991-2 value).
"""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from vehicle_mbs.run import load_case, run_rigid

    cfg, geo = load_case("scenarios/suburban-short.toml", overrides={"run": {"s_start": 180.0}})
    out = tmp_path_factory.mktemp("veh")
    res = run_rigid(cfg, geo, t_end=2.0, out=out, progress=False)
    assert res.derailment is None
    return cfg, geo, out


def test_vehicle_records(run):
    from scenarios.records import wheel_forces_from_vehicle_npz
    from track_fe.analyses.simplified import SimplifiedConfig

    cfg, geo, out = run
    f = wheel_forces_from_vehicle_npz(out / "results.npz", geo)
    M = SimplifiedConfig().vehicle_mass
    straight = f.s_wheel.max(axis=1) < 200.0
    assert straight.sum() > 100
    np.testing.assert_allclose(f.net_vertical[straight], -M * 9.81, rtol=1e-2)
    # Newton III in the canted track frame: Q = -(f_rail . zeta_c), Y_eta = -(f_rail . eta_c)
    z = np.load(out / "results.npz")
    k = -1
    _, A_T = geo.centreline(f.s_wheel[k])
    phi = np.arcsin(geo.cross_level(f.s_wheel[k]) / geo.D)
    Q, Ye = z["wheels"]["Q"][k], z["wheels"]["Y_eta"][k]
    # horizontal lateral and vertical from the canted components (roll phi about the tangent)
    lat = -(Ye * np.cos(phi) - Q * np.sin(phi))
    vert = -(Ye * np.sin(phi) + Q * np.cos(phi))
    np.testing.assert_allclose(f.f_lateral[k], lat, rtol=2e-2, atol=200.0)
    np.testing.assert_allclose(f.f_vertical[k], vert, rtol=2e-2, atol=200.0)
    # entering the right curve: the leading left (outer) wheel pushes its rail outwards, more than eq 12 says
    kap = geo.kappa(f.s_wheel[k, :1])[0]
    assert kap < 0 and f.f_lateral[k, 0] > (M / 8) * cfg.run.speed**2 * (-kap)
