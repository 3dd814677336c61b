"""Property tests of the small pure algebra under TrackGeometry (hypothesis)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from track_fe.geometry.kernels import _frame, _hermite5, _omega
from track_fe.geometry.segments import parse_inclination, rail_distance_D

finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-5, 5, **finite), min_size=18, max_size=18), st.floats(0.1, 3.0, **finite))
def test_quintic_hermite_reproduces_quintics(c, h):
    """A quintic in s is reproduced exactly from its value, slope and curvature at both ends."""
    c = np.array(c).reshape(6, 3)
    p = lambda s: sum(c[k] * s**k for k in range(6))  # noqa: E731
    dp = lambda s: sum(k * c[k] * s ** (k - 1) for k in range(1, 6))  # noqa: E731
    ddp = lambda s: sum(k * (k - 1) * c[k] * s ** (k - 2) for k in range(2, 6))  # noqa: E731
    coef = _hermite5(p(0.0)[None], dp(0.0)[None], ddp(0.0)[None], p(h)[None], dp(h)[None], ddp(h)[None],
                     np.array([h]))[0]
    for u in (0.0, 0.13, 0.5, 0.77, 1.0):
        val = sum(coef[k] * u**k for k in range(6))
        np.testing.assert_allclose(val, p(u * h), atol=1e-9 * (1 + np.abs(p(u * h)).max()))


angles = st.floats(-7.0, 7.0, **finite)
grades = st.floats(-0.2, 0.2, **finite)
rolls = st.floats(-0.3, 0.3, **finite)


@settings(max_examples=80, deadline=None)
@given(angles, grades, rolls)
def test_frame_is_a_rotation_with_horizontal_eta_at_zero_roll(theta, g, psi):
    A = _frame(np.array([theta]), np.array([g]), np.array([psi]))[0]
    np.testing.assert_allclose(A.T @ A, np.eye(3), atol=1e-14)
    assert abs(np.linalg.det(A) - 1) < 1e-14
    np.testing.assert_allclose(A[2, 0], g, atol=1e-15)  # tangent rises by the grade
    np.testing.assert_allclose(math.asin(A[2, 1]), math.asin(math.cos(math.asin(g)) * math.sin(psi)), atol=1e-12)
    A0 = _frame(np.array([theta]), np.array([g]), np.array([0.0]))[0]
    assert abs(A0[2, 1]) < 1e-15


@settings(max_examples=60, deadline=None)
@given(angles, grades, rolls, st.floats(-0.05, 0.05, **finite), st.floats(-0.01, 0.01, **finite),
       st.floats(-0.02, 0.02, **finite))
def test_omega_is_the_body_angular_velocity(theta, g, psi, kappa, gp, psip):
    """dA/ds = A skew(omega) for theta' = kappa, g' = gp, psi' = psip (central difference oracle)."""
    g = max(min(g, 0.19), -0.19)
    e = 1e-6
    A = lambda d: _frame(np.array([theta + kappa * d]), np.array([g + gp * d]), np.array([psi + psip * d]))[0]  # noqa
    dA = (A(e) - A(-e)) / (2 * e)
    w = np.array(_omega(np.array([kappa]), np.array([g]), np.array([gp]), np.array([psi]), np.array([psip])))[:, 0]
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    np.testing.assert_allclose(dA, A(0.0) @ W, atol=1e-9)


@given(st.integers(5, 200))
def test_inclination_notations(n):
    assert parse_inclination(f"1/{n}") == 1 / n
    assert parse_inclination(f"1:{n}") == 1 / n
    assert parse_inclination(1 / n) == 1 / n


@given(st.floats(0.6, 2.0, **finite), st.floats(0.0, 0.1, **finite), st.floats(0.01, 0.05, **finite),
       st.floats(0.05, 0.12, **finite))
def test_rail_distance_geometry(G, alpha, gpo, c):
    """D puts the EN 13848-1 gauge points of both rails exactly G apart: each lies gpo (m) from its crown towards
    the centre in the track plane (the gauge point is measured horizontally on the laid rail, so no inclination
    factor on gpo; before the convention change gpo was an un-inclined profile offset and took cos(alpha))."""
    D = rail_distance_D(G, alpha, gpo, c)
    # left rail: centroid at y = D/2; crown = centroid + c zeta_r, zeta_r = (0, -sin(alpha), cos(alpha)) in the
    # track frame; the gauge point gpo further towards the centre (-y)
    crown = np.array([D / 2, 0.0]) + c * np.array([-math.sin(alpha), math.cos(alpha)])
    y_left = crown[0] - gpo
    assert abs(2 * y_left - G) < 1e-12
    assert rail_distance_D(G, 0.0, gpo, c) == G + 2 * gpo
