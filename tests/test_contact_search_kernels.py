"""Small pure algebra of the search kernels, property-based: the 4x4 elimination against numpy.linalg.solve, the
piecewise-cubic evaluation against scipy's CubicSpline, and the scan's clearance bound against brute force."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from contact import _kernels as K
from contact.spline import ProfileSpline, eval_pp

finite = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=16, max_size=16), st.lists(finite, min_size=4, max_size=4))
def test_solve4_matches_numpy(entries, rhs):
    J = np.array(entries).reshape(4, 4) + 25.0 * np.eye(4)   # well conditioned
    b = np.array(rhs)
    assert np.allclose(K._solve4(J, b), np.linalg.solve(J, b), rtol=1e-10, atol=1e-12)


def test_solve4_singular_gives_nan():
    assert np.all(np.isnan(K._solve4(np.zeros((4, 4)), np.ones(4))))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-5e-3, 5e-3, allow_nan=False), min_size=12, max_size=12), st.floats(0.0, 1.0))
def test_piecewise_cubic_matches_scipy(zs, f):
    y = np.linspace(-0.03, 0.03, 12)
    sp = ProfileSpline.from_points(y, np.array(zs), min_dist=0.0)
    u = sp.u0 + f * (sp.u1 - sp.u0)
    ref = CubicSpline(sp.breaks, sp.z(sp.breaks))
    for der in (0, 1, 2):
        assert np.isclose(eval_pp(sp.breaks, sp.cz, u, der), ref(u, der), rtol=1e-6, atol=1e-9)
    j = K._find(sp.breaks, 0, len(sp.breaks), u)
    v, d1, d2 = K._pp(sp.breaks, sp.cz, j, u)
    assert np.isclose(v, sp.z(u), atol=1e-15) and np.isclose(d1, sp.z(u, 1)) and np.isclose(d2, sp.z(u, 2))


@pytest.fixture(scope="module")
def model_geo():
    from contact.geometry_table import straight_track
    from contact.wheelset import ContactConfig, WheelsetContactModel

    model = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz"))
    return model, straight_track(model, 1.435, "1/40")


def _candidates(model_geo, y, dz, psi):
    """The packed scan candidates of one wheelset at s = 10 m, lateral shift y (m), height dz (m) above rail
    contact and yaw psi (rad): (model, p (1,3), A (3,3), rail expansions, cf, ci)."""
    from contact.search import pack_candidates
    from contact.surfaces import rigid_expansion

    model, geo = model_geo
    zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
    c, s = np.cos(psi), np.sin(psi)
    A = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p = np.array([[10.0, y, zc + model.r0 + dz]])
    exps = tuple(rigid_expansion(geo, side, np.array([10.0])) for side in (0, 1))
    cf, ci = pack_candidates(model.pack, p, A[None], model.L, model.r0, exps)
    return model, p, A, exps, cf, ci


@pytest.mark.parametrize("y, dz, psi", [(0.0, 1e-3, 0.0), (0.004, 5e-4, 0.003), (-0.006, 2e-3, -0.005),
                                        (0.007, 3e-3, 0.008), (0.002, 4e-3, -0.008)])
def test_scan_clearance_bound_is_below_the_true_3d_clearance(model_geo, y, dz, psi):
    """The bound that lets scans be skipped must never exceed the true distance between the flange set (3D
    surface of revolution, yawed) and the rail, found here by brute force with a k-d tree."""
    from scipy.spatial import cKDTree

    from contact.surfaces import axle_frame

    model, p, A, exps, cf, ci = _candidates(model_geo, y, dz, psi)
    pk = model.pack
    ex, ey, ez = (v[0] for v in axle_frame(A[None]))
    for side in (0, 1):
        j = 2 * side + 1                                   # flange set
        q, qa = np.zeros(4), np.zeros(4)
        _, g_low = K._scan(cf[j], pk.B, pk.CY, pk.CZ, ci[j, 0:2], ci[j, 2:4], q, 40, pk.RV[side], qa)
        # brute force: wheel points of the flange set outside the overlap, all around the lower circumference
        sw = pk.splines[side]
        u = np.arange(pk.flange[side][0], cf[j, K.F_UEXCL], 1e-4)
        ang = np.linspace(-0.35, 0.35, 141)
        sig = 1.0 if side == 0 else -1.0
        U, S = np.meshgrid(u, ang, indexing="ij")
        pts = (p[0] + sig * (model.L + sw.y(U))[..., None] * ey
               + (model.r0 + sw.z(U))[..., None] * (np.sin(S)[..., None] * ex - np.cos(S)[..., None] * ez))
        e = exps[side]
        loc = (pts.reshape(-1, 3) - e.R[0, 0]) @ e.A[0, 0]
        sr = pk.splines[2 + side]
        ur = np.linspace(sr.u0, sr.u1, 8001)
        tree = cKDTree(np.c_[sr.y(ur), sr.z(ur)])
        d, _ = tree.query(np.c_[sig * loc[:, 1], loc[:, 2]])
        assert g_low <= d.min() - 7.5e-5, (side, g_low, d.min())
        assert g_low > min(d.min(), 6e-3) - 4e-3          # and not vacuous: within a few mm of the truth


@pytest.mark.parametrize("y, dz, psi", [(0.0, -1e-4, 0.0), (0.004, -1e-4, 0.003), (-0.0065, 0.0, -0.004),
                                        (0.008, 2e-3, 0.006)])
def test_vectorized_scan_equals_the_scalar_loop(model_geo, y, dz, psi):
    from contact._scan_np import scan_np

    scalar = getattr(K, "_scan_scalar", None) or getattr(K._scan, "py_func", K._scan)
    model, p, A, exps, cf, ci = _candidates(model_geo, y, dz, psi)
    pk = model.pack
    for j in range(4):
        res = []
        for fn in (scalar, scan_np):
            q, qa = np.zeros(4), np.zeros(4)
            found, g_low = fn(cf[j], pk.B, pk.CY, pk.CZ, ci[j, 0:2], ci[j, 2:4], q, 40, pk.RV[j // 2], qa)
            res.append((found, g_low, q, qa))
        assert res[0][0] == res[1][0]
        assert abs(res[0][1] - res[1][1]) < 1e-12
        assert np.allclose(res[0][2], res[1][2], atol=1e-13, equal_nan=True)
        assert np.allclose(res[0][3], res[1][3], atol=1e-13, equal_nan=True)
