"""Rail displacement prescribed from outside (FlexibleTrack) changes the wheel loads the way physics says.

* Both rails lowered uniformly by 2 mm under the whole car: a rigid translation, so every wheel load is unchanged
  and every body goes down by the same 2 mm.
* The left rail lowered by 1 mm under the leading wheelset only (the dip travels with it): the load changes of the
  8 wheels match a linear static oracle of the vehicle's vertical/roll/pitch suspension (21 DOF: heave, roll,
  pitch of car body and bogies, heave and roll of the wheelsets; primary and secondary vertical springs at their
  lateral positions, anti-roll bars, linearized Hertz springs 1.5 Q / delta at the wheels). The lowered wheel is
  unloaded, its diagonal partner too, the other two wheels of that bogie gain (twist), and the rear bogie barely
  notices. The bogie's twist load matches within 10 %; single wheels within 30 % of the largest change (the oracle
  has no roll-lateral coupling through the lateral springs, which moves load between the two wheelsets).
"""

import numpy as np
import pytest

from contact.slots import slot_index
from railcore.strict import from_mapping
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import TrackGeometry
from vehicle_mbs.config import load_vehicle_config
from vehicle_mbs.model import nominal_layout
from vehicle_mbs.simulation import VehicleSimulation
from vehicle_mbs.track import FlexibleTrack, PrescribedRailMotion

V = 10.0
T_RAMP = 0.5


@pytest.fixture(scope="module")
def geo():
    return TrackGeometry.from_config(from_mapping(GeometryConfig, {
        "gauge": 1.435, "inclination": "1/20", "centroid_depth": 0.09105,
        "segments": [{"kind": "straight", "start": 0.0, "length": 200.0}]}))


def ramp(t):
    """Smooth 0 -> 1 over T_RAMP (s) and its rate (1/s)."""
    if t >= T_RAMP:
        return 1.0, 0.0
    x = np.pi * max(t, 0.0) / T_RAMP
    return 0.5 * (1 - np.cos(x)), 0.5 * np.pi / T_RAMP * np.sin(x)


def run(geo, func, t_end=1.6):
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 30.0, "speed": V},
                                                       "solver": {"dt": 5e-4, "settle_time": 1.0}})
    sim = VehicleSimulation(cfg, geo, FlexibleTrack(geo, PrescribedRailMotion(func)))
    sim.settle()
    sim.advance(t_end)
    return sim


def static_oracle(v, k_hertz, e, dz_rail):
    """Wheel load changes (8,) N for rail height changes dz_rail (8,) m (wheel order 2 * wheelset + side)."""
    x, _ = nominal_layout(v)
    n = 3 * 3 + 2 * 4
    K = np.zeros((n, n))

    def dof_point(i, xl, y):
        """Row vector mapping the DOFs to the vertical displacement of body i's point (xl, y) (local, m)."""
        r = np.zeros(n)
        if i < 3:
            r[3 * i] = 1.0
            r[3 * i + 1] = y
            r[3 * i + 2] = -xl
        else:
            j = 9 + 2 * (i - 3)
            r[j] = 1.0
            r[j + 1] = y
        return r

    def spring(ra, rb, k):
        d = ra - rb
        K[:] += k * np.outer(d, d)

    bp, bs = v.layout.primary_lateral_semi_spacing, v.layout.secondary_lateral_semi_spacing
    for w in range(4):
        iw, ib = 3 + w, 1 + w // 2
        for y in (bp, -bp):
            spring(dof_point(ib, x[iw] - x[ib], y), dof_point(iw, 0.0, y), v.primary.kz)
    for ib in (1, 2):
        for y in (bs, -bs):
            spring(dof_point(0, x[ib], y), dof_point(ib, 0.0, y), v.secondary.kz)
        r = np.zeros(n)
        r[1], r[3 * ib + 1] = 1.0, -1.0
        K[:] += v.secondary.anti_roll * np.outer(r, r)
    f = np.zeros(n)
    rows = []
    for w in range(4):
        for side, y in ((0, e), (1, -e)):
            r = dof_point(3 + w, 0.0, y)
            K[:] += k_hertz * np.outer(r, r)
            f += k_hertz * r * dz_rail[2 * w + side]
            rows.append(r)
    u = np.linalg.solve(K, f)
    return np.array([k_hertz * (dz_rail[i] - rows[i] @ u) for i in range(8)])


@pytest.fixture(scope="module")
def ref(geo):
    return run(geo, lambda side, s, t: None)


def test_uniform_rail_drop_is_a_rigid_translation(geo, ref):
    d = 0.002
    sim = run(geo, lambda side, s, t: (np.array([0.0, 0.0, -d * ramp(t)[0]]),
                                        np.array([0.0, 0.0, -d * ramp(t)[1]])))
    late = ref.results()["t"] > 1.0
    Qr, Q = ref.results()["wheels"]["Q"][late].mean(axis=0), sim.results()["wheels"]["Q"][late].mean(axis=0)
    np.testing.assert_allclose(Q, Qr, rtol=0, atol=2e-3 * Qr.mean())
    # averaged over ~one car-body bounce period (~1 s) after the ramp
    cyc = ref.results()["t"] > 0.6
    dz = (sim.results()["bodies"]["p_W"][cyc][:, :, 2] - ref.results()["bodies"]["p_W"][cyc][:, :, 2]).mean(0)
    np.testing.assert_allclose(dz[1:], -d, atol=0.03 * d)  # bogies and wheelsets
    assert dz[0] == pytest.approx(-d, abs=0.1 * d)  # the car body still rings at its ~1 Hz bounce


def test_one_rail_lowered_under_one_wheel_matches_static_oracle(geo, ref):
    d = 0.001
    s_w1 = float(ref.results()["wheels"]["s_rail"][0, 0])  # left rail arc length under wheel 1L at t = 0

    def dip(side, s, t):
        if side != 0 or abs(s - (s_w1 + V * t)) > 0.6:
            return None
        a, da = ramp(t)
        return np.array([0.0, 0.0, -d * a]), np.array([0.0, 0.0, -d * da])

    sim = run(geo, dip)
    late = ref.results()["t"] > 1.0
    dQ = sim.results()["wheels"]["Q"][late].mean(axis=0) - ref.results()["wheels"]["Q"][late].mean(axis=0)
    b = ref._last_batch
    tread = [slot_index(0, 0), slot_index(1, 0)]  # patch 0 of each wheel: the Hertz tread-set points
    N, pen = np.asarray(b.N)[:, tread], np.asarray(b.penetration)[:, tread]
    k_h = float(np.mean(1.5 * N / pen))
    p_w = np.asarray(b.p_wheel_W)
    e = 0.5 * float(np.mean(np.linalg.norm(p_w[:, tread[0]] - p_w[:, tread[1]], axis=1)))
    dz = np.zeros(8)
    dz[0] = -d
    oracle = static_oracle(sim.vehicle, k_h, e, dz)
    assert oracle[0] < 0 and oracle[3] < 0 and oracle[1] > 0 and oracle[2] > 0  # twist pattern
    sign = np.array([-1, 1, 1, -1])
    assert np.all(np.sign(dQ[:4]) == sign)
    # the twist load of the front bogie, (dQ_1l - dQ_1r - dQ_2l + dQ_2r) / 4, is what the vertical oracle pins
    twist = lambda q: (q[0] - q[1] - q[2] + q[3]) / 4  # noqa: E731
    assert twist(dQ) == pytest.approx(twist(oracle), rel=0.10)
    # each wheel of the front bogie within 30 % of the largest change: the vertical oracle leaves out the
    # roll-lateral coupling of the primary and secondary lateral springs, which shifts load between wheelsets
    np.testing.assert_allclose(dQ[:4], oracle[:4], rtol=0, atol=0.3 * np.abs(oracle).max())
    assert np.abs(dQ[4:]).max() < 0.25 * np.abs(dQ[:4]).max()  # the rear bogie barely notices
    assert abs(dQ.sum()) < 0.02 * np.abs(dQ).max() * 8  # vertical equilibrium: no net load change
