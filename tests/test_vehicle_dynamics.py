"""The car on rigid track with the real contact package, against closed-form oracles (issue 4 "Verification").

* static wheel loads: sum Q = M g (level straight, at speed), every wheel M g / 8 (symmetric layout), L = R;
* wheels spin at V / r (r: the contact's rolling radius), speed held within 0.5 %;
* steady curve: net lateral force on the wheels = M (V^2 / R - g h / D) (quasi-static Newton's law in the track
  plane, small angles), averaged over the steady part;
* macro stepping and checkpoint/restore reproduce the single-call run exactly.
"""

import math

import numpy as np
import pytest

from track_fe.geometry import TrackGeometry
from track_fe.segments import GeometryConfig
from track_fe.strict import from_mapping
from vehicle_mbs.config import load_vehicle_config
from vehicle_mbs.simulation import VehicleSimulation

G = 9.81


def geometry(segments, gauge=1.435, inclination="1/40"):
    return TrackGeometry.from_config(from_mapping(GeometryConfig, {
        "gauge": gauge, "inclination": inclination, "centroid_depth": 0.09105,
        "segments": segments}))


@pytest.fixture(scope="module")
def straight():
    return geometry([{"kind": "straight", "start": 0.0, "length": 300.0}])


@pytest.fixture(scope="module")
def straight_run(straight):
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 30.0}, "solver": {"dt": 1e-3}})
    sim = VehicleSimulation(cfg, straight)
    sim.settle()
    sim.advance(1.0)
    return sim


def test_static_wheel_loads_sum_to_weight_and_split_evenly(straight_run):
    sim = straight_run
    r = sim.results()
    Q = r["wheels"]["Q"][r["t"] > 0.5]
    W = sim.vehicle.total_mass * G
    assert Q.sum(axis=1).mean() == pytest.approx(W, rel=2e-3)
    # symmetric layout on level straight track: every wheel carries W / 8, left = right
    np.testing.assert_allclose(Q.mean(axis=0), W / 8, rtol=5e-3)
    np.testing.assert_allclose(Q[:, 0::2].mean(axis=0), Q[:, 1::2].mean(axis=0), rtol=2e-3)
    assert np.all(r["wheels"]["flange"] == 0)


def test_wheels_spin_at_v_over_r_and_speed_is_held(straight_run):
    sim = straight_run
    r = sim.results()
    late = r["t"] > 0.5
    B = r["bodies"][late]
    spin = np.einsum("nki,nki->nk", B["omega_W"][:, 3:], B["A_W"][:, 3:, :, 1])
    v = np.einsum("nki,nki->nk", B["v_W"][:, 3:], B["A_W"][:, [1, 1, 2, 2]][..., 0])  # along the bogie axis
    P = r["points"][late]
    r_roll = P["rolling_radius"][:, :, [0, 2]].mean(axis=2)  # tread points, per wheelset
    assert np.all(P["active"][:, :, [0, 2]]) and np.all(np.abs(r_roll - 0.46) < 1e-3)
    np.testing.assert_allclose(spin * r_roll / v, 1.0, atol=1e-3)
    speed = r["speed"]
    assert np.all(np.abs(speed / sim.speed_ref - 1) < 5e-3)


def test_macro_steps_and_checkpoint_restore_reproduce(straight):
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 30.0}, "solver": {"dt": 1e-3,
                                                                                            "settle_time": 0.3,
                                                                                            "record_every": 2}})
    a = VehicleSimulation(cfg, straight)
    a.settle()
    a.advance(0.1)
    cp = a.checkpoint()
    a.advance(0.2)
    pa = a.read_states()[0].copy()
    ra = a.results()
    a.restore(cp)
    assert len(a.recorder) == 50 and a.t == pytest.approx(0.1)  # record_every = 2
    for k in range(10):  # the co-simulation's macro steps
        a.advance(0.1 + 0.01 * (k + 1))
    np.testing.assert_allclose(a.read_states()[0], pa, rtol=0, atol=1e-9)
    rb = a.results()
    np.testing.assert_allclose(rb["wheels"]["Q"], ra["wheels"]["Q"], rtol=0, atol=1e-6)
    loads = a.current_rail_loads()
    assert len(loads) == 8 and all(l.f_W[2] < 0 for l in loads)  # the wheels press the rails down


def test_steady_curve_lateral_force_balances_unbalanced_centrifugal_force():
    R, h, V = 1200.0, 0.06, 25.0
    geo = geometry([{"kind": "straight", "start": 0.0, "length": 20.0},
                    {"kind": "transition", "start": 20.0, "length": 30.0},
                    {"kind": "curve", "start": 50.0, "length": 600.0, "radius": R, "direction": "left",
                     "cant": h}])
    # dt = 0.25 ms (tread contact only, R = 1200 m): the frozen per-step loads leave an O(h^3) bias in the net
    # lateral force (a small difference of the wheels' large ones). With the default mid-step sampling it is
    # 0.3 % at 0.25 ms and 9 % at 0.5 ms here; sampled at the step start 1 % at 0.5 ms, 12 % at 1 ms
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 80.0, "speed": V},
                                                       "solver": {"dt": 2.5e-4, "settle_time": 1.5}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(5.0)
    r = sim.results()
    steady = r["t"] > 1.0
    Y_net = r["wheels"]["Y_eta"][steady].sum(axis=1).mean()
    expected = sim.vehicle.total_mass * (V**2 / R - G * h / geo.D)
    assert Y_net == pytest.approx(expected, rel=0.05)
    assert np.all(np.abs(r["speed"] / V - 1) < 5e-3)
    assert r["wheels"]["Q"][steady].sum(axis=1).mean() == pytest.approx(
        sim.vehicle.total_mass * G * math.cos(math.asin(h / geo.D)), rel=5e-3)
