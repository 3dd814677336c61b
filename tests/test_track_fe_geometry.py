"""Track design geometry against closed forms: Fresnel clothoids, circles, cant, inclination, gauge, symmetry."""

import math

import numpy as np
import pytest
from rail_point_check import assert_point_path_is_vectorized
from scipy.special import fresnel

from railcore.strict import from_mapping
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml


def geom(segments, **kw):
    return TrackGeometry.from_config(from_mapping(GeometryConfig, dict(segments=segments, **kw)))


def test_clothoid_points_match_fresnel_integrals():
    R, L = 150.0, 60.0
    g = geom([{"kind": "transition", "length": L}, {"kind": "curve", "length": 40.0, "radius": R,
                                                    "direction": "left"}])
    s = np.linspace(0.0, L, 13)
    a = math.sqrt(math.pi * R * L)
    S, C = fresnel(s / a)
    r, A = g.centreline(s)
    np.testing.assert_allclose(r[:, 0], a * C, atol=1e-9, rtol=0)
    np.testing.assert_allclose(r[:, 1], a * S, atol=1e-9, rtol=0)
    np.testing.assert_allclose(np.arctan2(A[:, 1, 0], A[:, 0, 0]), s**2 / (2 * R * L), atol=1e-12)
    np.testing.assert_allclose(g.kappa(s), s / (R * L), atol=1e-15)


def test_right_clothoid_mirrors_fresnel():
    R, L = 80.0, 25.0
    g = geom([{"kind": "straight", "length": 5.0}, {"kind": "transition", "length": L},
              {"kind": "curve", "length": 10.0, "radius": R, "direction": "right"}])
    s = np.linspace(0.0, L, 7)
    a = math.sqrt(math.pi * R * L)
    S, C = fresnel(s / a)
    r, _ = g.centreline(5.0 + s)
    np.testing.assert_allclose(r[:, 0], 5.0 + a * C, atol=1e-9)
    np.testing.assert_allclose(r[:, 1], -a * S, atol=1e-9)


def test_circle_chord_and_sagitta():
    R = 50.0
    g = geom([{"kind": "curve", "length": 0.5 * math.pi * R, "radius": R, "direction": "left"}])
    s = np.linspace(0.0, 0.5 * math.pi * R, 17)
    r, _ = g.centreline(s)
    chord = np.linalg.norm(r - r[0], axis=1)
    np.testing.assert_allclose(chord, 2 * R * np.sin(s / (2 * R)), atol=1e-9)
    # centre at (0, R): every point at distance R
    np.testing.assert_allclose(np.linalg.norm(r[:, :2] - [0.0, R], axis=1), R, atol=1e-9)
    np.testing.assert_allclose(r[-1], [R, R, 0.0], atol=1e-9)


def suburban():
    return TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))


def test_frames_orthonormal_right_handed():
    g = suburban()
    s = np.linspace(g.s_begin, g.s_end, 977)
    _, A = g.centreline(s)
    mats = [A] + [g.rail(side, s).A_rail_W for side in (0, 1)]
    for M in mats:
        np.testing.assert_allclose(np.einsum("nki,nkj->nij", M, M), np.broadcast_to(np.eye(3), M.shape),
                                   atol=1e-13)
        np.testing.assert_allclose(np.linalg.det(M), 1.0, atol=1e-13)


def test_cant_roll_and_rail_heights():
    g = suburban()
    s = np.array([300.0, 1055.7, 225.0])
    h = g.cross_level(s)
    np.testing.assert_allclose(h, [0.1, -0.1, 0.05], atol=1e-15)  # right curve: left (outer) raised
    _, A = g.centreline(s)
    # eta_c is tilted from the horizontal by phi = asin(h/D); zeta_c from the vertical by the same angle
    np.testing.assert_allclose(np.arcsin(A[:, 2, 1]), np.arcsin(h / g.D), atol=1e-13)
    np.testing.assert_allclose(np.arccos(A[:, 2, 2]), np.abs(np.arcsin(h / g.D)), atol=1e-8)
    zl = g.rail(0, s).r_centroid_W[:, 2]
    zr = g.rail(1, s).r_centroid_W[:, 2]
    np.testing.assert_allclose(zl - zr, h, atol=1e-13)


def test_left_right_symmetry_on_straight():
    g = geom([{"kind": "straight", "length": 30.0}], inclination="1/20")
    s = np.linspace(0, 30, 7)
    left, right = g.rail(0, s), g.rail(1, s)
    mirror = np.array([1.0, -1.0, 1.0])
    for a, b in ((left.r_head_W, right.r_head_W), (left.r_centroid_W, right.r_centroid_W)):
        np.testing.assert_allclose(a, b * mirror, atol=1e-14)
    # mirrored frame: M A_r M with eta flipped back
    Mr = np.diag(mirror)
    np.testing.assert_allclose(left.A_rail_W, Mr @ right.A_rail_W @ Mr, atol=1e-14)
    np.testing.assert_allclose(left.s_rail, right.s_rail, atol=1e-12)
    np.testing.assert_allclose(left.s_rail, s, atol=1e-12)


def test_huge_radius_matches_straight():
    s = np.linspace(0.0, 100.0, 11)
    a = geom([{"kind": "curve", "length": 100.0, "radius": 1e12, "direction": "right"}])
    b = geom([{"kind": "straight", "length": 100.0}])
    for side in (0, 1):
        pa, pb = a.rail(side, s), b.rail(side, s)
        np.testing.assert_allclose(pa.r_head_W, pb.r_head_W, atol=1e-8)
        np.testing.assert_allclose(pa.A_rail_W, pb.A_rail_W, atol=1e-10)
        np.testing.assert_allclose(pa.s_rail, pb.s_rail, atol=1e-9)


def test_rail_arc_length_in_curve():
    R, ang = 300.0, 0.7
    g = geom([{"kind": "curve", "length": R * ang, "radius": R, "direction": "left"}], gauge=1.668,
             inclination="1/20")
    assert g.rail_length(0) == pytest.approx((R - g.D / 2) * ang, abs=1e-9)
    assert g.rail_length(1) == pytest.approx((R + g.D / 2) * ang, abs=1e-9)
    # with cant the centroid axes are D/2 cos(phi) from the centre line horizontally
    gc = geom([{"kind": "curve", "length": R * ang, "radius": R, "direction": "left", "cant": 0.15}],
              gauge=1.668, inclination="1/20")
    c = math.cos(math.asin(0.15 / gc.D))
    assert gc.rail_length(0) == pytest.approx((R - c * gc.D / 2) * ang, abs=1e-9)
    assert gc.rail_length(1) == pytest.approx((R + c * gc.D / 2) * ang, abs=1e-9)


@pytest.mark.parametrize("incl, n", [("1/20", 20.0), ("1/40", 40.0), (0.05, 20.0), ("1:40", 40.0)])
def test_inclination_and_gauge_measured_back(incl, n):
    G = 1.668
    g = geom([{"kind": "straight", "length": 10.0}, {"kind": "transition", "length": 20.0},
              {"kind": "curve", "length": 30.0, "radius": 200.0, "direction": "right", "cant": 0.12}],
             gauge=G, inclination=incl)
    alpha = math.atan(1.0 / n)
    assert g.inclination == pytest.approx(alpha, abs=1e-15)
    s = np.array([5.0, 20.0, 45.0])
    _, A = g.centreline(s)
    pts = []
    for side, sigma in ((0, 1.0), (1, -1.0)):
        p = g.rail(side, s)
        # rail zeta leans towards the track centre by alpha: zeta_r . eta_c = -sigma sin(alpha)
        np.testing.assert_allclose(np.einsum("ni,ni->n", p.A_rail_W[:, :, 2], A[:, :, 1]),
                                   -sigma * math.sin(alpha), atol=1e-14)
        np.testing.assert_allclose(np.einsum("ni,ni->n", p.A_rail_W[:, :, 0], A[:, :, 0]), 1.0, atol=1e-14)
        # the centroid is centroid_depth below the crown along zeta_r
        np.testing.assert_allclose(np.linalg.norm(p.r_head_W - p.r_centroid_W, axis=1), g.centroid_depth,
                                   atol=1e-14)
        # EN 13848-1 gauge point (since the gauge-convention change: no longer the un-inclined profile's point
        # 14 mm below the crown carried by the inclination): offset towards the centre in the track plane and
        # its height, both from the crown in track-aligned axes
        gp = p.r_head_W - sigma * g.gauge_point.offset * A[:, :, 1] + g.gauge_point.height * A[:, :, 2]
        pts.append(gp)
    np.testing.assert_allclose(np.linalg.norm(pts[0] - pts[1], axis=1), G, atol=1e-12)
    # and the gauge points lie on the track's eta axis direction (symmetric about the centreline)
    np.testing.assert_allclose(np.einsum("ni,ni->n", pts[0] - pts[1], A[:, :, 1]), G, atol=1e-12)


def test_dr_ds_matches_finite_difference():
    g = load_sharp()
    s = np.array([105.0, 130.0, 190.0, 195.0, 300.0])
    e = 1e-4
    for side in (0, 1):
        fd = (g.rail(side, s + e).r_head_W - g.rail(side, s - e).r_head_W) / (2 * e)
        np.testing.assert_allclose(g.rail(side, s).dr_ds_W, fd, atol=1e-7)


def load_sharp():
    return TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_sharp_curves.toml"))


def test_s_from_rail_inverts_s_rail():
    g = load_sharp()
    s = np.linspace(g.s_begin, g.s_end, 301)
    for side in (0, 1):
        np.testing.assert_allclose(g.s_from_rail(side, g.s_rail(side, s)), s, atol=1e-9)
        # few points go through the plain-float path
        np.testing.assert_allclose(g.s_from_rail(side, g.s_rail(side, s[::50])), s[::50], atol=1e-9)
    with pytest.raises(ValueError):
        g.s_from_rail(0, [g.rail_length(0) + 1.0])


def test_windowing_keeps_global_arc_length():
    full = suburban()
    cfg = load_geometry_toml(DATA_DIR / "geometry_suburban.toml")
    import dataclasses

    win = TrackGeometry.from_config(dataclasses.replace(cfg, s_start=150.0, s_end=600.0))
    assert (win.s_begin, win.s_end, win.length) == (150.0, 600.0, 450.0)
    s = np.linspace(150.0, 600.0, 91)
    for side in (0, 1):
        a, b = win.rail(side, s), full.rail(side, s)
        np.testing.assert_allclose(a.r_head_W, b.r_head_W, atol=1e-12)
        np.testing.assert_allclose(a.s_rail, b.s_rail, atol=1e-12)
        np.testing.assert_allclose(a.A_rail_W, b.A_rail_W, atol=1e-14)
    with pytest.raises(ValueError):
        win.rail(0, 149.0)
    with pytest.raises(ValueError):
        win.rail(0, 600.5)


def test_case_study_layout():
    g = suburban()
    assert g.length == pytest.approx(1460.8)
    assert g.gauge == 1.668 and g.inclination == pytest.approx(math.atan(0.05))
    np.testing.assert_allclose(g.kappa([100.0, 225.0, 300.0, 675.3, 1055.7, 1235.8, 1400.0]),
                               [0, -0.5 / 300, -1 / 300, 0, 1 / 300, 0.5 / 300, 0], atol=1e-15)
    np.testing.assert_allclose(g.cross_level([100.0, 225.0, 300.0, 475.0, 675.3, 1055.7]),
                               [0, 0.05, 0.1, 0.05, 0.0, -0.1], atol=1e-15)
    # total heading change: -(200 + 50)/300 + (310.2 + 50)/300
    assert g.heading(1460.8)[0] == pytest.approx((-(200 + 50) + (310.2 + 50)) / 300.0, abs=1e-12)


def test_table1_and_csv(tmp_path):
    g = load_sharp()
    t = g.table(0.5)
    n = int(round(g.length / 0.5)) + 1
    assert t["s_c"].shape == (n,) or t["s_c"].shape == (n + 1,)
    assert t["s_c"][0] == g.s_begin and t["s_c"][-1] == g.s_end
    for k in ("r_c", "xi_c", "eta_c", "zeta_c", "r_lr", "xi_lr", "eta_lr", "zeta_lr", "r_rr", "zeta_rr"):
        assert t[k].shape == (t["s_c"].size, 3)
    path = g.write_table_csv(tmp_path / "t1.csv", ds=2.0)
    data = np.genfromtxt(path, delimiter=",", names=True)
    np.testing.assert_allclose(data["s_lr"], g.s_rail(0, data["s_c"]), atol=1e-8)
    np.testing.assert_allclose(data["r_rr_y"], g.rail(1, data["s_c"]).r_centroid_W[:, 1], atol=1e-8)


def test_fast_scalar_path_equals_vectorized():
    g = load_sharp()
    s = np.concatenate([np.linspace(g.s_begin, g.s_end, 53), [100.0, 110.0, 188.53981633974483]])
    for side in (0, 1):
        assert_point_path_is_vectorized(g, side, s)
    small, big = g.rail(1, s[:5]), g.rail_vectorized(1, s[:5])  # rail() uses the float path for <= 12 points
    for f in ("s_rail", "r_head_W", "r_centroid_W", "A_rail_W", "dr_ds_W"):
        np.testing.assert_allclose(getattr(small, f), getattr(big, f), atol=1e-12)
    with pytest.raises(ValueError):
        g.rail(0, [10.0, g.s_end + 1.0])
    with pytest.raises(ValueError):
        g.rail_point(0, g.s_end + 1.0)
    with pytest.raises(ValueError):
        g.rail_point(2, 10.0)


def test_grade_ramp_is_a_parabolic_vertical_curve():
    g1, g2, L = 0.012, -0.008, 40.0
    g = geom([{"kind": "straight", "length": 30.0, "grade": g1}, {"kind": "transition", "length": L},
              {"kind": "straight", "length": 30.0, "grade": g2}])
    s = np.array([10.0, 30.0, 45.0, 70.0, 85.0, 100.0])
    z = g.centreline(s)[0][:, 2]
    t = np.clip(s - 30.0, 0, L)
    z_ref = g1 * np.minimum(s, 30.0) + g1 * t + 0.5 * (g2 - g1) / L * t**2 + g2 * np.maximum(s - 70.0, 0)
    np.testing.assert_allclose(z, z_ref, atol=1e-10)
    np.testing.assert_allclose(g.grade(s), [g1, g1, g1 + (g2 - g1) * 15 / L, g2, g2, g2], atol=1e-15)
    # s is the 3D arc length: the horizontal run is shorter
    from scipy.integrate import quad

    r_end = g.centreline(100.0)[0][0]
    ramp = quad(lambda u: math.sqrt(1 - (g1 + (g2 - g1) * u / L) ** 2), 0, L, epsabs=1e-13)[0]
    assert r_end[0] == pytest.approx(30 * math.sqrt(1 - g1**2) + ramp + 30 * math.sqrt(1 - g2**2), abs=1e-10)


def test_table1_case_study_against_hand_computed_clothoid():
    """Table 1 rows of the case study in the first clothoid (200-250 m, to R = 300 m right) vs Fresnel."""
    g = suburban()
    t = g.table(12.5)
    R, L = 300.0, 50.0
    a = math.sqrt(math.pi * R * L)
    for s in (212.5, 225.0, 237.5, 250.0):
        i = int(np.flatnonzero(np.isclose(t["s_c"], s))[0])
        S, C = fresnel((s - 200.0) / a)
        np.testing.assert_allclose(t["r_c"][i], [200.0 + a * C, -a * S, 0.0], atol=1e-9)
        th = -((s - 200.0) ** 2) / (2 * R * L)
        np.testing.assert_allclose(t["xi_c"][i], [math.cos(th), math.sin(th), 0.0], atol=1e-12)
        h = 0.1 * (s - 200.0) / L
        phi = math.asin(h / g.D)
        eta = [-math.sin(th) * math.cos(phi), math.cos(th) * math.cos(phi), math.sin(phi)]
        np.testing.assert_allclose(t["eta_c"][i], eta, atol=1e-12)
        np.testing.assert_allclose(t["r_lr"][i], t["r_c"][i] + 0.5 * g.D * np.array(eta), atol=1e-9)
        np.testing.assert_allclose(t["r_rr"][i], t["r_c"][i] - 0.5 * g.D * np.array(eta), atol=1e-9)
    # straight before the clothoid: rails at +-D/2, rail arc length = centreline arc length
    i = int(np.flatnonzero(np.isclose(t["s_c"], 100.0))[0])
    np.testing.assert_allclose(t["r_lr"][i], [100.0, 0.5 * g.D, 0.0], atol=1e-12)
    assert t["s_lr"][i] == pytest.approx(100.0, abs=1e-12) and t["s_rr"][i] == pytest.approx(100.0, abs=1e-12)


def test_crown_height_difference_in_canted_curve():
    g = suburban()
    s = np.array([300.0])
    phi = math.asin(0.1 / g.D)
    dz = g.rail(0, s).r_head_W[0, 2] - g.rail(1, s).r_head_W[0, 2]
    assert dz == pytest.approx(g.D * math.sin(phi) - 2 * g.centroid_depth * math.sin(phi) * math.sin(g.inclination),
                               abs=1e-13)
