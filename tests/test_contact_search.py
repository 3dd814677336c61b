"""Contact search (equations 14-15): centred wheelset, mirror symmetry, Newton vs fallback, an independent
brute-force oracle of the 2D gap, flange onset, and lifted wheelsets."""

import numpy as np
import pytest

from contact import _kernels as K
from contact.geometry_table import contact_table, straight_track
from contact.wheelset import ContactConfig, WheelsetContactModel, geometry_search


@pytest.fixture(scope="module")
def setup():
    model = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz"))
    geo = straight_track(model, 1.435, "1/40")
    zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
    return model, geo, zc


def _rot(psi=0.0, phi=0.0):
    cz, sz, cx, sx = np.cos(psi), np.sin(psi), np.cos(phi), np.sin(phi)
    return np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])


def _search(setup, y, dz=-1e-4, psi=0.0, phi=0.0, warm=None):
    model, geo, zc = setup
    p = np.array([[10.0, y, zc + model.r0 + dz]])
    return geometry_search(model, geo, p, _rot(psi, phi)[None], np.array([10.0]), warm=warm)


def test_centred_wheelset_one_tread_contact_per_wheel(setup):
    model = setup[0]
    out, q, _, _, _ = _search(setup, 0.0)
    o = out[0]
    for side in range(2):
        assert o[side, 0, K.O_OK] == 1.0 and o[side, 0, K.O_PEN] > 0
        assert o[side, 1, K.O_OK] == 0.0  # no flange candidate
        assert abs(o[side, 0, K.O_RHO] - model.r0) < 1e-3
        assert abs(o[side, 0, K.O_YW]) < 0.01 and abs(o[side, 0, K.O_ANGLE]) < 0.06


@pytest.mark.parametrize("y, psi", [(0.003, 0.0), (0.0045, 0.004), (0.007, -0.003)])
def test_mirror_symmetry(setup, y, psi):
    a = _search(setup, y, psi=psi)[0][0]
    b = _search(setup, -y, psi=-psi)[0][0]
    for col in (K.O_OK, K.O_PEN, K.O_YW, K.O_YR, K.O_ANGLE, K.O_RHO):
        assert np.allclose(a[0, :, col], b[1, :, col], atol=1e-9), col
        assert np.allclose(a[1, :, col], b[0, :, col], atol=1e-9), col
    # positions mirror about the track's vertical centre plane (y -> -y)
    assert np.allclose(a[0, :, K.O_PW + 1], -b[1, :, K.O_PW + 1], atol=1e-9)


@pytest.mark.parametrize("y, psi", [(0.0, 0.0), (0.002, 0.003), (0.0065, 0.0), (0.008, 0.005)])
def test_newton_from_perturbed_warm_start_agrees_with_fallback(setup, y, psi):
    out_fb, q_fb, _, _, _ = _search(setup, y, psi=psi)       # cold: scan + Newton
    assert np.all(out_fb[..., K.O_FB] == 1.0)
    ok = out_fb[..., K.O_OK] > 0.5
    assert ok.any()
    from contact.wheelset import ContactWarm

    rng = np.random.default_rng(1)
    q_pert = q_fb + rng.normal(0, 1, q_fb.shape) * np.array([2e-3, 5e-4, 2e-3, 5e-4])
    warm = ContactWarm(q=q_pert, valid=ok.astype(np.int64), active=ok, v_impact=np.zeros(ok.shape))
    out_nw, q_nw, _, _, _ = _search(setup, y, psi=psi, warm=warm)
    assert np.all(out_nw[..., K.O_FB][ok] == 0.0)          # Newton alone converged
    assert np.allclose(q_nw[ok], q_fb[ok], atol=1e-9)
    assert np.allclose(out_nw[ok][:, K.O_PEN], out_fb[ok][:, K.O_PEN], atol=1e-12)


def test_tread_point_matches_brute_force_gap_minimum(setup):
    """Oracle independent of eq 14: at zero yaw the contact is where the vertical gap between the wheel's lowest
    generator and the rail profile is smallest; sample both profile splines densely (no Newton)."""
    model, geo, zc = setup
    y_ws, dz = 0.002, -1e-4
    out = _search(setup, y_ws, dz)[0][0]
    sw, sr = model.pack.splines[0], model.pack.splines[2]
    head = geo.rail(0, np.array([10.0]))
    uw = np.linspace(model.pack.tread[0][0], model.pack.tread[0][1], 40001)
    # left wheel lowest points in world, then into the left rail frame
    pw = np.stack([np.zeros_like(uw), y_ws + model.L + sw.y(uw), zc + model.r0 + dz - (model.r0 + sw.z(uw))], 1)
    loc = (pw - head.r_head_W[0]) @ head.A_rail_W[0]
    ur = sr.u_at_y(loc[:, 1])
    gap = loc[:, 2] - sr.z(ur)
    k = np.argmin(gap)
    assert abs(sw.y(uw[k]) - out[0, 0, K.O_YW]) < 2e-4       # contact position on the wheel
    # penetration along the normal vs vertical gap: equal to first order (cos of the contact angle)
    assert abs(-gap[k] * np.cos(out[0, 0, K.O_ANGLE] - 0.025) - out[0, 0, K.O_PEN]) < 2e-7


def test_flange_contact_in_expected_range(setup):
    model, geo, _ = setup
    ys = np.arange(0.0, 0.0101, 0.0005)
    rows = contact_table(model, geo, ys)
    first = next(r.y for r in rows if r.angle[0] > 1.0)       # > 57 deg: flange
    assert 0.0055 <= first <= 0.0080
    assert all(r.delta_r < 0.0015 for r in rows if r.y <= 0.0045)   # small Delta r on the tread


def test_lifted_wheelset_has_no_contact_and_no_nan(setup):
    out = _search(setup, 0.0, dz=0.01)[0][0]
    assert np.all(np.isfinite(out))
    assert np.all((out[..., K.O_OK] == 0) | (out[..., K.O_PEN] < 0))


@pytest.mark.parametrize("psi", [0.0, 0.004])
def test_warm_started_sweep_with_scan_skipping_matches_cold_searches(setup, psi):
    """Warm starts, the verification scans of tread points and the skipped scans of sets without contact
    (clearance bound) must not miss contact: along a slow lateral sweep on the rigid-contact pose (0.05 mm
    deeper), warm-started step by step, every wheel's deepest penetration equals that of an independent cold
    search, and flange contact starts at the same step."""
    from contact.geometry_table import solve_pose
    from contact.wheelset import ContactWarm

    model, geo, zc = setup
    warm = None
    onset = {}
    skipped = 0
    for y in np.arange(0.0, 0.0080, 0.0002):
        z, phi, _, _ = solve_pose(model, geo, float(y), psi)
        res = {}
        for mode in ("warm", "cold"):
            p = np.array([[10.0, y, z - 5e-5]])
            out, q, _, rigid, sref = geometry_search(model, geo, p, _rot(psi, phi)[None], np.array([10.0]),
                                                     warm=warm if mode == "warm" else None)
            act = out[..., K.O_ACT] > 0.5
            res[mode] = np.where(act, out[..., K.O_PEN], 0.0).max(axis=2)
            if act[0, 0, 1] and mode not in onset:
                onset[mode] = y
            if mode == "warm":
                skipped += int(np.sum((out[..., K.O_FB] == 0) & (out[..., K.O_IT] < 0)))  # scan skipped
                ok = out[..., K.O_OK] > 0.5
                warm = ContactWarm(q=q, valid=ok.astype(np.int64), active=act, v_impact=np.zeros(ok.shape),
                                   rigid=rigid, sref=sref, geometry_id=id(geo))
        assert np.allclose(res["warm"], res["cold"], atol=1e-9), y
    assert "cold" in onset and onset.get("warm") == onset["cold"]
    assert skipped > 10                      # the skipping was exercised
    assert 0.004 <= onset["cold"] <= 0.0075   # flange-root contact of the flange set (flank contact: see above)


def test_contact_curvatures_match_the_analytic_profiles(setup):
    """Principal curvatures at the centred tread contact against independent definitions: the wheel profile
    curvature from Netter's analytic S1002 (finite differences), the rail crown R300 of the UIC60 arc fit, and
    the rolling-direction curvature cos(angle)/rho of a surface of revolution."""
    from contact.profiles import s1002_height

    out = _search(setup, 0.0)[0][0]
    o = out[0, 0]
    S = o[K.O_YW] * 1e3
    h = 0.05
    F1 = (s1002_height(np.array([S + h])) - s1002_height(np.array([S - h])))[0] / (2 * h)
    F2 = (s1002_height(np.array([S + h])) - 2 * s1002_height(np.array([S])) + s1002_height(np.array([S - h])))[0] / h**2
    kw2 = -F2 / (1 + F1**2) ** 1.5 * 1e3        # 1/m, convex towards the rail positive
    assert abs(o[K.O_KW2] - kw2) < 0.02 * abs(kw2) + 0.05
    assert abs(o[K.O_YR]) < 0.009 and abs(o[K.O_KR2] - 1 / 0.3) < 0.02
    # the surface of revolution's normal curvature along the rolling direction: cos(tilt of n from the radius)/rho,
    # where the tilt is the profile slope angle atan(F')
    assert abs(o[K.O_KW1] - np.cos(np.arctan(F1 * 1.0)) / o[K.O_RHO]) < 1e-6
