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

from contact.slots import slot_index
from railcore.strict import from_mapping
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import TrackGeometry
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
    tread = [slot_index(0, 0), slot_index(1, 0)]  # the Hertz model's tread-set points (patch 0 of each wheel)
    r_roll = P["rolling_radius"][:, :, tread].mean(axis=2)  # per wheelset
    assert np.all(P["active"][:, :, tread]) and np.all(np.abs(r_roll - 0.46) < 1e-3)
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


R_CURVE, H_CANT, V_CURVE = 1200.0, 0.06, 25.0


@pytest.fixture(scope="module")
def steady_curve():
    R, h, V = R_CURVE, H_CANT, V_CURVE
    geo = geometry([{"kind": "straight", "start": 0.0, "length": 20.0},
                    {"kind": "transition", "start": 20.0, "length": 30.0},
                    {"kind": "curve", "start": 50.0, "length": 600.0, "radius": R, "direction": "left",
                     "cant": h}])
    # dt = 0.5 ms (the shipped step). The net lateral force is a small difference of the wheels' large ones: the
    # linearization springs' mean force over a step, which the records lacked, biased it by O(h^3) (+1.9 % at
    # 0.25 ms, +15 % at 0.5 ms with the conformal contact) until the springs lost their stiffness along the track
    # and were centred at the step's predicted mean position (tests/test_vehicle_momentum.py): -0.9 % at 0.5 ms
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 80.0, "speed": V},
                                                       "solver": {"dt": 5e-4, "settle_time": 1.5}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(5.0)
    return sim, geo


def test_steady_curve_lateral_force_balances_unbalanced_centrifugal_force(steady_curve):
    sim, geo = steady_curve
    R, h, V = R_CURVE, H_CANT, V_CURVE
    r = sim.results()
    steady = r["t"] > 1.0
    Y_net = r["wheels"]["Y_eta"][steady].sum(axis=1).mean()
    expected = sim.vehicle.total_mass * (V**2 / R - G * h / geo.D)
    # measured -0.9 % (conformal contact, 0.5 ms; the step's bias above); 3 % (the curving-balance goal of
    # issue 14) catches a 10 % wrong mass or speed (4.6 % / 40 % of Y_net)
    assert Y_net == pytest.approx(expected, rel=0.03)
    assert np.all(np.abs(r["speed"] / V - 1) < 5e-3)
    assert r["wheels"]["Q"][steady].sum(axis=1).mean() == pytest.approx(
        sim.vehicle.total_mass * G * math.cos(math.asin(h / geo.D)), rel=5e-3)


def _steady_value(t, y, t0=1.5):
    """Steady value of a decaying sway: least-squares fit of c + exp(-sigma (t - t0)) (a cos wt + b sin wt) to
    y(t) for t > t0 (the car body's lower sway, ~0.55 Hz, zeta ~0.23, started by the run's start; after 5 s its
    amplitude is still ~7 % of the offset, so a plain mean is off by several %). Returns c."""
    from scipy.optimize import curve_fit

    m = t > t0

    def f(tt, c, a, b, sig, om):
        return c + np.exp(-sig * (tt - t0)) * (a * np.cos(om * tt) + b * np.sin(om * tt))

    popt, _ = curve_fit(f, t[m], y[m], p0=[y[m].mean(), 1e-3, 1e-3, 1.0, 2 * np.pi * 0.55])
    return popt[0]


def test_steady_curve_suspension_deflections(steady_curve):
    """The secondary and primary lateral springs carry the unbalanced centrifugal load of what they support.

    Oracle (Newton in the spring's own frame, steady curving): the four secondary springs push the car body with
    ky sum d_y = m_body (a_c - g) . y_J, a_c = V^2 / R towards the curve centre, y_J the lateral axis of the springs'
    joint frame (mid frame of car body and bogie, rolled by the cant phi and the body's roll psi); to first order
    that is the closed form m_body (V^2 / R - g h / D) / sum ky turned by psi: m_body (a_c cos(phi + psi) -
    g sin(phi + psi)) / sum ky. The eight primary springs carry the car body and the bogie frames,
    ky_p sum d_y = sum_bogies (m_body / 2 + m_bogie) (a_c - g) . y_bogie. Deflections d from the recorded body
    poses (tests/suspension_oracle.py), steady values from a fit of the decaying sway.

    Measured (2026-12-21, R = 1200 m, 60 mm cant, 25 m/s): secondary 7.2735 mm against 7.2741 mm (0.007 %),
    primary mean 0.16434 mm against 0.16438 mm (0.03 %; front/rear bogie +-0.8 %, the body's load split); the
    closed form without the roll gives 6.56 / 0.157 mm (the roll psi of ~1.7 mrad is 11 % of the secondary's
    load), and the linear suspension model (roll included, wheelsets fixed) 7.41 / 0.168 mm (+1.9 %, +2.0 %).
    A secondary lateral stiffness 10 % off in the model (vehicle_mbs/model.py Ks[1, 1] = 1.1 ky), run once
    (2026-12-21): secondary deflection 6.593 mm against the oracle's 7.254 mm (-9.1 %, tol 0.5 %), the test fails
    (the linear model predicts -9.3 %). The former tests passed with the spring 20 % off or removed."""
    from suspension_oracle import spring_deflections

    sim, geo = steady_curve
    v = sim.vehicle
    r = sim.results()
    B = r["bodies"][::10]
    t = r["t"][::10]
    sec, prim, mids = spring_deflections(v, B["p_W"], B["A_W"])
    _, A_T = geo.centreline(B["s"][:, 0])
    n_in = np.cross([0.0, 0.0, 1.0], A_T[:, :, 0])  # horizontal, towards the centre of the (left) curve
    n_in /= np.linalg.norm(n_in, axis=1)[:, None]
    a_minus_g = V_CURVE**2 / R_CURVE * n_in + np.array([0.0, 0.0, G])  # N/kg the springs must supply
    y_J = mids[:, :, :, 1].mean(axis=1)
    d_sec = _steady_value(t, sec[:, :, 1].mean(axis=1))
    want_sec = _steady_value(t, v.car_body.mass * (a_minus_g * y_J).sum(axis=1) / (4 * v.secondary.ky))
    assert d_sec == pytest.approx(want_sec, rel=5e-3)
    share = v.car_body.mass / 2 + v.bogie.mass
    want_p = sum(share * (a_minus_g * B["A_W"][:, ib, :, 1]).sum(axis=1) for ib in (1, 2)) / (8 * v.primary.ky)
    d_prim = _steady_value(t, prim[:, :, 1].mean(axis=1))
    assert d_prim == pytest.approx(_steady_value(t, want_p), rel=5e-3)
    # the body's roll (psi ~1.7 mrad) separates the deflection from the closed form by 11 %; the linear
    # suspension model, which predicts that roll from the parameter file (wheelsets fixed), is within 2 %
    closed = v.car_body.mass * (V_CURVE**2 / R_CURVE - G * H_CANT / geo.D) / (4 * v.secondary.ky)
    assert 1.05 < d_sec / closed < 1.15
    from suspension_oracle import steady_curve_deflections

    phi = math.asin(H_CANT / geo.D)
    a_c = V_CURVE**2 / R_CURVE
    s_lin, p_lin, _ = steady_curve_deflections(v, -(a_c * math.cos(phi) - G * math.sin(phi)),
                                               -(a_c * math.sin(phi) + G * math.cos(phi) - G))
    assert s_lin[:, 1].mean() == pytest.approx(d_sec, rel=0.04)
    assert p_lin[:, 1].mean() == pytest.approx(d_prim, rel=0.04)
