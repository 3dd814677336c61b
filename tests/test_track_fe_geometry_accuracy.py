"""Interpolation accuracy of TrackGeometry against an independent ODE integration (< 1e-7 m, < 1e-7 rad)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from railcore.strict import from_mapping
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import TrackGeometry

# sharp, canted, graded: R = 50 m with 12 m clothoids, grade ramping 0 -> 2 % -> -1 %
SEGMENTS = [
    {"kind": "straight", "length": 7.3},
    {"kind": "transition", "length": 12.0},
    {"kind": "curve", "length": 41.0, "radius": 50.0, "direction": "left", "cant": 0.11, "grade": 0.02},
    {"kind": "transition", "length": 12.0},
    {"kind": "curve", "length": 33.0, "radius": 65.0, "direction": "right", "cant": 0.09, "grade": -0.01},
    {"kind": "transition", "length": 9.0, "grade": -0.01},
    {"kind": "straight", "length": 10.0},
]
# the same functions written by hand: (s0, s1, kappa0, kappa1, h0, h1, g0, g1)
PIECES = [
    (0.0, 7.3, 0, 0, 0, 0, 0, 0),
    (7.3, 19.3, 0, 1 / 50, 0, -0.11, 0, 0.02),
    (19.3, 60.3, 1 / 50, 1 / 50, -0.11, -0.11, 0.02, 0.02),
    (60.3, 72.3, 1 / 50, -1 / 65, -0.11, 0.09, 0.02, -0.01),
    (72.3, 105.3, -1 / 65, -1 / 65, 0.09, 0.09, -0.01, -0.01),
    (105.3, 114.3, -1 / 65, 0, 0.09, 0, -0.01, -0.01),
    (114.3, 124.3, 0, 0, 0, 0, 0, 0),
]


def lin(s, a, b, s0, s1):
    return a + (b - a) * (s - s0) / (s1 - s0)


def oracle_centreline():
    """solve_ivp of theta' = kappa, r' = (cos b cos th, cos b sin th, sin b), sin b = g, piece by piece."""
    sols, y0 = [], np.zeros(4)
    for (s0, s1, k0, k1, h0, h1, g0, g1) in PIECES:
        def rhs(s, y, s0=s0, s1=s1, k0=k0, k1=k1, g0=g0, g1=g1):
            k, g = lin(s, k0, k1, s0, s1), lin(s, g0, g1, s0, s1)
            cb = math.sqrt(1 - g * g)
            return [k, cb * math.cos(y[0]), cb * math.sin(y[0]), g]
        sol = solve_ivp(rhs, (s0, s1), y0, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
        sols.append((s0, s1, sol.sol, (h0, h1, g0, g1)))
        y0 = sol.y[:, -1]
    return sols


def oracle(s, D, alpha, c):
    """Centreline point, track frame (Rodrigues roll of the horizontal normal) and rail points at s."""
    for s0, s1, f, (h0, h1, g0, g1) in oracle_centreline.cache:  # right-continuous like TrackGeometry
        if s0 <= s < s1 or s == s1 == PIECES[-1][1]:
            th, x, y, z = f(s)
            g, h = lin(s, g0, g1, s0, s1), lin(s, h0, h1, s0, s1)
            break
    cb = math.sqrt(1 - g * g)
    t = np.array([cb * math.cos(th), cb * math.sin(th), g])
    n0 = np.cross([0.0, 0.0, 1.0], t)
    n0 /= np.linalg.norm(n0)
    b0 = np.cross(t, n0)
    phi = math.asin(h / D)
    eta = math.cos(phi) * n0 + math.sin(phi) * b0
    zeta = np.cross(t, eta)
    r = np.array([x, y, z])
    rails = []
    for sigma in (1.0, -1.0):
        a = sigma * alpha
        eta_r = math.cos(a) * eta + math.sin(a) * zeta
        zeta_r = np.cross(t, eta_r)
        cent = r + sigma * D / 2 * eta
        rails.append((cent, cent + c * zeta_r, np.column_stack([t, eta_r, zeta_r])))
    return r, np.column_stack([t, eta, zeta]), rails


oracle_centreline.cache = None


@pytest.fixture(scope="module")
def sols():
    oracle_centreline.cache = oracle_centreline()
    return oracle_centreline.cache


def angle_between(A, B):
    """Rotation angle (rad) of A^T B."""
    c = (np.trace(A.T @ B) - 1) / 2
    return math.acos(min(1.0, max(-1.0, c))) if c < 1 - 1e-12 else np.linalg.norm(A - B) / math.sqrt(2)


@pytest.mark.parametrize("table_ds", [1.0, 2.0])
def test_rails_match_independent_integration(sols, table_ds):
    cfg = from_mapping(GeometryConfig, {"segments": SEGMENTS, "gauge": 1.668, "inclination": "1/20",
                                        "table_ds": table_ds})
    g = TrackGeometry.from_config(cfg)
    rng = np.random.default_rng(1)
    s = np.sort(np.concatenate([rng.uniform(0, 124.3, 300), [p[0] for p in PIECES[1:]]]))
    r_c, A_c = g.centreline(s)
    L, R = g.rail(0, s), g.rail(1, s)
    err_r = err_a = 0.0
    for i, si in enumerate(s):
        r, A, rails = oracle(si, g.D, g.inclination, g.centroid_depth)
        err_r = max(err_r, np.abs(r_c[i] - r).max())
        err_a = max(err_a, angle_between(A_c[i], A))
        for pose, (cent, head, Ar) in ((L, rails[0]), (R, rails[1])):
            err_r = max(err_r, np.abs(pose.r_centroid_W[i] - cent).max(), np.abs(pose.r_head_W[i] - head).max())
            err_a = max(err_a, angle_between(pose.A_rail_W[i], Ar))
    assert err_r < 1e-7
    assert err_a < 1e-7


def test_rail_arc_length_against_chord_sum(sols):
    g = TrackGeometry.from_config(from_mapping(GeometryConfig, {"segments": SEGMENTS, "gauge": 1.668,
                                                                "inclination": "1/20"}))
    # oracle: polygon length of the oracle centroid axis, Richardson-extrapolated from h and h/2
    def polygon(n):
        s = np.linspace(0, 124.3, n + 1)
        pts = np.array([[oracle(si, g.D, g.inclination, g.centroid_depth)[2][k][0] for k in (0, 1)] for si in s])
        return np.linalg.norm(np.diff(pts, axis=0), axis=2).sum(axis=0)
    p1, p2 = polygon(2000), polygon(4000)
    ref = p2 + (p2 - p1) / 3
    np.testing.assert_allclose([g.rail_length(0), g.rail_length(1)], ref, atol=1e-7)
    # first-order closed form: a rail axis at lateral offset +-D/2 from the centreline has ds_rail =
    # (1 -+ kappa D/2) ds, so L_right - L_left = D * int kappa ds = D * (net heading change), 0.3908 rad here (left
    # R = 50 m curve 0.12 + 0.82 rad with its clothoids, right R = 65 m curve -0.5077 - 0.0692 rad, the reversing
    # clothoid +0.0277 rad). Cant (cos phi = 0.998) and its coupling with the grade changes shift it: measured
    # 2026-12-21 the difference is 0.43 % below D * dtheta, the mean 0.66 mm above the centreline length. Catches
    # the rails swapped or offset by D instead of D / 2 (the former assertion `a < L < b or a != b` held for any
    # unequal pair).
    dtheta = 12.0 / 100.0 + 41.0 / 50.0 + 12.0 * (1 / 50 - 1 / 65) / 2 - 33.0 / 65.0 - 9.0 / 130.0
    L0, L1 = g.rail_length(0), g.rail_length(1)
    assert L1 - L0 == pytest.approx(g.D * dtheta, rel=1e-2)
    assert 0.5 * (L0 + L1) == pytest.approx(124.3, abs=2e-3)


def test_hermite_table_converges_at_sixth_order():
    """Quintic Hermite on the table: halving table_ds cuts the clothoid position error by ~2^6 = 64."""
    from scipy.special import fresnel

    R, L = 50.0, 40.0
    a = math.sqrt(math.pi * R * L)
    s = np.linspace(0, L, 4001)
    S, C = fresnel(s / a)
    errs = []
    for ds in (2.0, 1.0):
        cfg = from_mapping(GeometryConfig, {"table_ds": ds, "segments": [
            {"kind": "transition", "length": L}, {"kind": "curve", "length": 10.0, "radius": R, "direction": "left"}]})
        r, _ = TrackGeometry.from_config(cfg).centreline(s)
        errs.append(max(np.abs(r[:, 0] - a * C).max(), np.abs(r[:, 1] - a * S).max()))
    assert errs[0] < 1e-9
    assert 40.0 < errs[0] / errs[1] < 100.0
