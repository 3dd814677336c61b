"""Wheelset pipeline: pure rolling has zero creepage, resultants equal the sum of the point forces, symmetric
centred wheelset gives no lateral force, a rigidly displaced (flexible-track) rail equals moving the wheelset,
lift-off gives zeros and never NaN; pure-Python kernels agree with numba."""

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from contact.geometry_table import straight_track
from contact.wheelset import ContactConfig, WheelsetContactModel, WheelsetKinematics, evaluate_many, evaluate_wheelset


@pytest.fixture(scope="module")
def setup():
    model = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz"))
    geo = straight_track(model, 1.435, "1/40", length=60.0)
    zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
    return model, geo, zc


def _kin(setup, x=10.0, y=0.0, dz=-1e-4, V=20.0, omega=None, r_roll=None):
    model, geo, zc = setup
    w = V / (r_roll or model.r0) if omega is None else omega
    return WheelsetKinematics(np.array([x, y, zc + model.r0 + dz]), np.eye(3), np.array([V, 0.0, 0.0]),
                              np.array([0.0, w, 0.0]), x)


def test_centred_symmetric_and_resultants(setup):
    model = setup[0]
    wc, _ = evaluate_wheelset(model, setup[1], _kin(setup))
    pts = wc.active_points
    assert len(pts) == 2 and {p.side for p in pts} == {0, 1} and all(p.patch == 0 for p in pts)
    f = sum(p.f_normal_W + p.f_tangent_W for p in pts)
    assert np.allclose(wc.force_W, f)
    p_S = _kin(setup).p_S_W
    m = sum(np.cross(p.p_wheel_W - p_S, p.f_normal_W + p.f_tangent_W) for p in pts)
    assert np.allclose(wc.moment_W, m)
    assert abs(wc.force_W[1]) < 1e-6 * wc.force_W[2] and wc.force_W[2] > 0
    for p in pts:
        assert p.a > 0 and p.b > 0 and p.normal_force > 0
        assert np.allclose(p.A_contact_W.T @ p.A_contact_W, np.eye(3), atol=1e-12)
        assert np.allclose(p.f_normal_W, p.normal_force * p.A_contact_W[:, 2])


def test_pure_rolling_at_the_contact_radius_has_no_longitudinal_creepage(setup):
    model, geo, _ = setup
    wc, _ = evaluate_wheelset(model, geo, _kin(setup))
    rho = wc.points[0].rolling_radius
    wc2, _ = evaluate_wheelset(model, geo, _kin(setup, r_roll=rho))
    p = wc2.points[0]
    assert abs(p.nu_x) < 1e-6 and abs(p.f_tangent_C[0]) < 1e-3 * p.normal_force
    # spinning too slowly (braking): the contact point of the wheel slides forward, nu_x = 1 - 1/1.001 > 0, and the
    # creep force on the wheel points backwards
    wc3, _ = evaluate_wheelset(model, geo, _kin(setup, r_roll=rho * 1.001))
    assert abs(wc3.points[0].nu_x - (1 - 1 / 1.001)) < 1e-9 and wc3.points[0].f_tangent_C[0] < 0


def test_flexible_rail_displacement_equals_moving_the_wheelset(setup):
    model, geo, _ = setup
    from track_fe.loads.transfer import RailSectionState

    u = np.array([0.0, 0.0, -5e-5])
    state = RailSectionState(side=0, s_rail=np.array(10.0), u_W=u, theta_W=np.zeros(3), v_W=np.zeros(3),
                             omega_W=np.zeros(3))
    a, _ = evaluate_wheelset(model, geo, _kin(setup), rail_state=lambda side, s: state)
    b, _ = evaluate_wheelset(model, geo, _kin(setup, dz=-1e-4 + 5e-5))
    for pa, pb in zip(a.points, b.points):
        assert pa.active == pb.active
        assert abs(pa.penetration - pb.penetration) < 1e-10
        assert abs(pa.normal_force - pb.normal_force) < 1e-6 * max(pb.normal_force, 1.0)


def test_rail_velocity_enters_penetration_rate(setup):
    model, geo, _ = setup
    v_rail = np.array([0.0, 0.02, 0.05])
    st = SimpleNamespace(u_W=np.zeros(3), theta_W=np.zeros(3), v_W=v_rail, omega_W=np.zeros(3))
    a, _ = evaluate_wheelset(model, geo, _kin(setup), rail_state=lambda side, s: st)
    b, _ = evaluate_wheelset(model, geo, _kin(setup))
    # rail moving up = approaching -> damping adds to the normal force (eq 16)
    assert a.points[0].normal_force > b.points[0].normal_force
    # the rail's material velocity enters the relative velocity: nu_y shifts by -(v_rail . t2) / V
    for pa, pb in zip(a.points, b.points):
        if pa.active:
            t2 = pa.A_contact_W[:, 1]
            assert abs((pa.nu_y - pb.nu_y) + (v_rail @ t2) / 20.0) < 1e-9


def test_lift_off_zero_and_finite(setup):
    model, geo, _ = setup
    batch, warm = evaluate_many(model, geo, [_kin(setup, dz=0.02), _kin(setup, x=20.0)])
    assert not batch.active[0].any() and batch.active[1].any()
    for f in batch.__dataclass_fields__:
        assert np.all(np.isfinite(getattr(batch, f)))
    assert np.all(batch.force_W[0] == 0) and np.all(batch.moment_W[0] == 0)
    # warm-started repeat gives the same result
    batch2, _ = evaluate_many(model, geo, [_kin(setup, dz=0.02), _kin(setup, x=20.0)], warm=warm)
    assert np.allclose(batch2.force_W, batch.force_W, rtol=1e-9)


SCRIPT = r"""
import json, numpy as np
from contact.geometry_table import straight_track
from contact.wheelset import ContactConfig, WheelsetContactModel, geometry_search
from contact import _kernels as K
m = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz")); g = straight_track(m, 1.435, "1/40")
zc = g.rail(0, np.array([10.0])).r_head_W[0, 2]
c, s = np.cos(0.004), np.sin(0.004)
A = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
out, q, _, _, _ = geometry_search(m, g, np.array([[10.0, 0.0066, zc + m.r0 - 1e-4]]), A[None], np.array([10.0]))
from contact.wheelset import WheelsetKinematics, evaluate_many
kin = WheelsetKinematics(np.array([10.0, 0.0, zc + m.r0 - 1e-4]), A, np.array([20.0, 0.1, 0.0]),
                         np.array([0.0, 20.0 / m.r0, 0.01]), 10.0)
batch, _ = evaluate_many(m, g, [kin])
print(json.dumps({"numba": K.NUMBA, "out": out.tolist(), "q": q.tolist(), "force": batch.force_W.tolist(),
                  "moment": batch.moment_W.tolist(), "N": batch.N.tolist()}))
"""


def _run(numba_flag):
    env = dict(os.environ, RAILCOSIM_NUMBA=numba_flag)
    res = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_pure_python_kernels_agree_with_numba():
    pure = _run("0")
    assert pure["numba"] is False
    fast = _run("1")
    if not fast["numba"]:
        pytest.skip("numba not installed: only the pure path exists")
    assert np.allclose(pure["q"], fast["q"], atol=1e-11)
    assert np.allclose(pure["out"], fast["out"], atol=1e-11)
    # the whole pipeline (numpy force laws vs the fused numba path)
    assert np.sum(np.array(fast["N"]) > 0) >= 2
    for key in ("force", "moment", "N"):
        assert np.allclose(pure[key], fast[key], rtol=1e-8, atol=1e-6), key


def test_fused_pipeline_equals_python_composition(setup):
    """The one-call numba pipeline and the composition of the public functions give the same results over a
    warm-started sequence with flange contact, yaw and lift-off."""
    from contact import _pipeline_nb
    from contact.wheelset import _stack_kin, evaluate_arrays

    if not _pipeline_nb.AVAILABLE:
        pytest.skip("numba not installed")
    model, geo, zc = setup
    wf = wp = None
    for k in range(30):
        kins = [_kin(setup, x=10.0 + 0.004 * k, y=0.0003 * k, dz=-1e-4 + 4e-6 * k),
                _kin(setup, x=20.0 + 0.004 * k, y=-0.0002 * k, dz=-5e-5)]
        arrs = _stack_kin(kins)
        bf, wf = evaluate_arrays(model, geo, *arrs, warm=wf, fused=True)
        bp, wp = evaluate_arrays(model, geo, *arrs, warm=wp, fused=False)
        for name in bf.__dataclass_fields__:
            assert np.allclose(getattr(bf, name), getattr(bp, name), rtol=1e-9, atol=1e-9), (k, name)
        assert np.array_equal(wf.valid, wp.valid) and np.allclose(wf.v_impact, wp.v_impact)


@pytest.mark.parametrize("radius, cant", [(300.0, 0.10), (-150.0, 0.0)])
def test_centred_wheelset_on_a_canted_curve_matches_the_straight(setup, radius, cant):
    """A wheelset placed on the track frame of a canted curve (its axes = the track frame) sees the same contact
    as on a straight track: the rail frames, the second-order expansion along the curve and the cant roll are
    consistent (differences only from the curvature over the ~cm lead of the contact point)."""
    from contact.geometry_table import gauge_point_offset
    from track_fe.geometry.track_geometry import TrackGeometry

    model, geo_s, zc = setup
    k = 1.0 / radius
    s = np.array([0.0, 50.0, 400.0])
    h = -np.sign(k) * abs(cant)   # outer rail raised: h < 0 on a left curve (docs/interfaces.md)
    geo_c = TrackGeometry.from_table(s, np.full(3, k), np.full(3, h), np.zeros(3), gauge=1.435, inclination="1/40",
                                     gauge_point_offset=gauge_point_offset(model.rails[0], np.arctan(1 / 40)))
    results = []
    for geo in (geo_s, geo_c):
        s0 = 30.0
        r_c, A_T = geo.centreline(np.array([s0]))
        head = geo.rail(0, np.array([s0]))
        # height of the rail heads above the centreline along the track's zeta, then the wheel radius
        dz = (head.r_head_W[0] - r_c[0]) @ A_T[0][:, 2]
        p = r_c[0] + A_T[0][:, 2] * (dz + model.r0 - 1e-4)
        kin = WheelsetKinematics(p, A_T[0], 20.0 * A_T[0][:, 0], 20.0 / model.r0 * A_T[0][:, 1], s0)
        wc, _ = evaluate_wheelset(model, geo, kin)
        results.append(wc)
    a, b = results
    for pa, pb in zip(a.points, b.points):
        assert pa.active == pb.active
        if pa.active:
            assert abs(pa.penetration - pb.penetration) < 2e-7
            assert abs(pa.u_wheel - pb.u_wheel) < 2e-4 and abs(pa.u_rail - pb.u_rail) < 2e-4


def test_rail_arc_length_of_a_leading_flange_point_on_a_curve(setup):
    """s_rail of a point ahead of the axle (yawed wheelset in flange contact on a R = 300 m curve) names the rail
    section that contains the rail contact point (independent check with track_fe's s_from_rail and rail pose)."""
    from contact.geometry_table import gauge_point_offset
    from track_fe.geometry.track_geometry import TrackGeometry

    model = setup[0]
    k = 1.0 / 300.0
    geo = TrackGeometry.from_table(np.array([0.0, 60.0]), np.full(2, k), np.full(2, -0.1), np.zeros(2), gauge=1.435,
                                   inclination="1/40",
                                   gauge_point_offset=gauge_point_offset(model.rails[0], np.arctan(1 / 40)))
    s0 = 30.0
    r_c, A_T = geo.centreline(np.array([s0]))
    A_T = A_T[0]
    psi = -0.02             # nose turned towards the outer (right) rail
    c, s = np.cos(psi), np.sin(psi)
    A = A_T @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    head = geo.rail(1, np.array([s0]))
    dz = (head.r_head_W[0] - r_c[0]) @ A_T[:, 2]
    p = r_c[0] + A_T[:, 2] * (dz + model.r0 + 2e-4) - 0.0075 * A_T[:, 1]
    kin = WheelsetKinematics(p, A, 20.0 * A[:, 0], 20.0 / model.r0 * A[:, 1], s0)
    wc, _ = evaluate_wheelset(model, geo, kin)
    flange = [pt for pt in wc.points if pt.active and pt.patch == 1]
    assert flange and flange[0].side == 1 and flange[0].contact_angle > 0.8
    for pt in wc.active_points:
        s_c = geo.s_from_rail(pt.side, np.array([pt.s_rail]))
        pose = geo.rail(pt.side, s_c)
        assert abs((pt.p_rail_W - pose.r_head_W[0]) @ pose.A_rail_W[0][:, 0]) < 2e-4
    lead = (flange[0].p_wheel_W - p) @ A_T[:, 0]
    assert abs(lead) > 0.002           # the point really is ahead of/behind the axle


def test_far_off_s_hint_is_corrected(setup):
    """The wheelset's own position decides the rail section, not the caller's hint (here 8 m off on a curve)."""
    from contact.geometry_table import gauge_point_offset
    from track_fe.geometry.track_geometry import TrackGeometry

    model = setup[0]
    geo = TrackGeometry.from_table(np.array([0.0, 60.0]), np.full(2, 1 / 150.0), np.zeros(2), np.zeros(2),
                                   gauge=1.435, inclination="1/40",
                                   gauge_point_offset=gauge_point_offset(model.rails[0], np.arctan(1 / 40)))
    r_c, A_T = geo.centreline(np.array([30.0]))
    head = geo.rail(0, np.array([30.0]))
    dz = (head.r_head_W[0] - r_c[0]) @ A_T[0][:, 2]
    p = r_c[0] + A_T[0][:, 2] * (dz + model.r0 - 1e-4)
    res = [evaluate_wheelset(model, geo, WheelsetKinematics(p, A_T[0], 20 * A_T[0][:, 0], 20 / model.r0 * A_T[0][:, 1],
                                                            hint))[0] for hint in (30.0, 22.0)]
    for a, b in zip(res[0].points, res[1].points):
        assert a.active == b.active and abs(a.penetration - b.penetration) < 1e-9


def test_rail_state_is_asked_at_the_wheels_current_section(setup):
    """With a cached rail expansion (the wheelset moved 3 cm), the flexible-track state is requested at the
    wheelset's current rail arc length."""
    model, geo, _ = setup
    asked = []

    def state(side, s_rail):
        asked.append((side, s_rail))
        return None

    _, warm = evaluate_wheelset(model, geo, _kin(setup, x=10.0), rail_state=state)
    asked.clear()
    evaluate_wheelset(model, geo, _kin(setup, x=10.03), rail_state=state, warm=warm)
    s_rail_now = [geo.rail(side, np.array([10.03])).s_rail[0] for side in (0, 1)]
    assert sorted(asked) == [(0, pytest.approx(s_rail_now[0], abs=1e-6)), (1, pytest.approx(s_rail_now[1], abs=1e-6))]


def test_patch_slots_hold_the_tread_and_flange_sets(setup):
    """Hertz model in the patch layout: slot side NPATCH + j holds candidate set j of that side (0 tread, 1 flange;
    checked against the search's own output), the third patch of every wheel is empty (zeros, never NaN), the
    totals are the sums over the slots, and a flange-set point is classified as flange contact by its angle."""
    from contact import _kernels as K
    from contact.slots import NPATCH, NSLOT, slot_index
    from contact.wheelset import _stack_kin, evaluate_arrays, geometry_search

    model, geo, _ = setup
    kins = [_kin(setup, y=y) for y in (0.0, 0.0062, 0.007)]   # tread only, near the flange root, on the flange
    arrs = _stack_kin(kins)
    batch, _ = evaluate_arrays(model, geo, *arrs)
    out = geometry_search(model, geo, arrs[0], arrs[1], arrs[4])[0]   # (m, side, set, NO)
    act = out[..., K.O_ACT] > 0.5
    assert batch.active.shape == (3, NSLOT) and NSLOT == 2 * NPATCH
    for side in (0, 1):
        for j in (0, 1):
            k = slot_index(side, j)
            np.testing.assert_array_equal(batch.active[:, k], act[:, side, j])
            on = act[:, side, j]
            np.testing.assert_array_equal(batch.p_wheel_W[on, k], out[on, side, j, K.O_PW:K.O_PW + 3])
            np.testing.assert_array_equal(batch.contact_angle[on, k], out[on, side, j, K.O_ANGLE])
        e = slot_index(side, 2)
        assert not batch.active[:, e].any()
        for name in ("N", "s_rail", "penetration", "f_normal_W", "f_tangent_W", "A_contact_W", "p_rail_W"):
            assert np.all(np.asarray(getattr(batch, name))[:, e] == 0.0), name
    f = batch.f_normal_W + batch.f_tangent_W
    np.testing.assert_allclose(batch.force_W, f.sum(axis=1), rtol=1e-12, atol=1e-6)
    assert batch.active[2, slot_index(0, 1)]          # the left wheel on its flange
    pts = batch.wheelset(2).points
    assert [p.patch for p in pts] == [0, 1, 2, 0, 1, 2] and [p.side for p in pts] == [0, 0, 0, 1, 1, 1]
    assert pts[slot_index(0, 1)].is_flange and not pts[slot_index(1, 0)].is_flange
