"""Hertz contact ellipse: classical table, closed-form limits and an independent elasticity integral.

Oracles
* Timoshenko & Goodier, *Theory of Elasticity* (3rd ed., 1970), article 140 (pressure between two bodies in
  contact, general case), table of the
  coefficients m, n vs theta, cos(theta) = (B - A)/(A + B): a = m c, b = n c, c = (3 N / (4 E* (A + B)))^(1/3)
  (their k1 + k2 = 1/(pi E*)). Values are printed to 3 decimals and known to carry last-digit rounding slips,
  so the tolerance is 2.5e-3.
* the shape relation of Johnson, *Contact Mechanics* (1985) section 3.6 written with scipy's ellipk/ellipe (parameter
  m = e^2) and solved by brentq: independent of the Carlson-form table inside contact.hertz.
* sphere on plane (A = B = 1/(2R)): a^3 = 3 N R / (4 E*), N = 4/3 E* sqrt(R) delta^1.5 (Johnson section 4.2);
  two equal cylinders crossed at 90 deg behave as a sphere of the same radius on a plane.
* Boussinesq: the surface displacement produced by the Hertz pressure, integrated numerically, equals
  delta - A x^2 - B y^2 inside the ellipse (this checks a, b, p0 and the Hertz constant K all at once).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import dblquad, quad
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from contact.hertz import (
    contact_modulus,
    ellipse_shape,
    hertz_constant,
    hertz_contact,
    hertz_from_penetration,
    relative_curvatures,
)

E_STEEL, NU_STEEL = 2.1e11, 0.3

# Timoshenko & Goodier (1970), article 140: theta (deg), m, n
TG_TABLE = np.array(
    [
        (30, 2.731, 0.493),
        (35, 2.397, 0.530),
        (40, 2.136, 0.567),
        (45, 1.926, 0.604),
        (50, 1.754, 0.641),
        (55, 1.611, 0.678),
        (60, 1.486, 0.717),
        (65, 1.378, 0.759),
        (70, 1.284, 0.802),
        (75, 1.202, 0.846),
        (80, 1.128, 0.893),
        (85, 1.061, 0.944),
        (90, 1.000, 1.000),
    ]
)


def test_timoshenko_goodier_m_n_table():
    theta = np.radians(TG_TABLE[:, 0])
    s = 2.7  # A + B (1/m); the coefficients are independent of it
    A = 0.5 * s * (1.0 - np.cos(theta))
    B = 0.5 * s * (1.0 + np.cos(theta))
    N, E = 7.0e4, 1.3e11
    hc = hertz_contact(np.full_like(A, N), A, B, E, 0.0, np.inf, 0.0)
    c = np.cbrt(3.0 * N / (4.0 * E * s))
    np.testing.assert_allclose(hc.a / c, TG_TABLE[:, 1], atol=2.5e-3)
    np.testing.assert_allclose(hc.b / c, TG_TABLE[:, 2], atol=2.5e-3)


def _johnson_g(ratio):
    """minor/major from B/A = [E(m)/g^2 - K(m)] / [K(m) - E(m)], m = 1 - g^2 (Johnson 1985, section 3.6)."""
    if ratio == 1.0:
        return 1.0

    def f(g):
        m = 1.0 - g * g
        return (ellipe(m) / (g * g) - ellipk(m)) / (ellipk(m) - ellipe(m)) - ratio

    return brentq(f, 1e-5, 1.0 - 1e-9, xtol=1e-15, rtol=1e-14)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, np.log(1e4)))
def test_shape_matches_elliptic_integral_relation(log_ratio):
    ratio = float(np.exp(log_ratio))
    if ratio < 1.0 + 1e-6:  # brentq on the K - E form loses precision at the circle
        ratio = 1.0
    g, *_ = ellipse_shape(np.array([1.0]), np.array([ratio]))
    assert g[0] == pytest.approx(_johnson_g(ratio), rel=1e-8, abs=1e-12)


def test_size_and_approach_match_elliptic_integral_formulas():
    A, B, N = 0.9, 6.5, 9.0e4
    E_star = contact_modulus(E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    g = _johnson_g(B / A)
    m = 1.0 - g * g
    a_major = np.cbrt(3.0 * N * (ellipk(m) - ellipe(m)) / (2.0 * np.pi * m * A * E_star))
    delta = 3.0 * N * ellipk(m) / (2.0 * np.pi * a_major * E_star)
    hc = hertz_contact(N, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    assert hc.a == pytest.approx(a_major, rel=1e-9)
    assert hc.b == pytest.approx(g * a_major, rel=1e-9)
    assert hc.K == pytest.approx(N / delta**1.5, rel=1e-9)
    assert hc.p0 == pytest.approx(3.0 * N / (2.0 * np.pi * hc.a * hc.b), rel=1e-12)
    assert hc.e == pytest.approx(np.sqrt(m), rel=1e-9)


@pytest.mark.parametrize("R", [0.01, 0.46, 3.0])
def test_sphere_on_plane(R):
    N = 5.0e4
    E_star = contact_modulus(E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    hc = hertz_contact(N, 1.0 / (2 * R), 1.0 / (2 * R), E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    a_ref = np.cbrt(3.0 * N * R / (4.0 * E_star))
    assert hc.a == pytest.approx(a_ref, rel=1e-10)
    assert hc.b == pytest.approx(a_ref, rel=1e-10)
    assert hc.e == pytest.approx(0.0, abs=1e-6)
    assert hc.K == pytest.approx(4.0 / 3.0 * E_star * np.sqrt(R), rel=1e-10)
    assert hertz_constant(1 / (2 * R), 1 / (2 * R), E_STEEL, NU_STEEL, E_STEEL, NU_STEEL) == pytest.approx(hc.K,
                                                                                                             rel=1e-14)


def test_crossed_cylinders_are_a_sphere_on_a_plane():
    R = 0.2
    A, B = relative_curvatures(1 / R, 0.0, 0.0, 1 / R, 0.0)
    assert A == pytest.approx(0.5 / R) and B == pytest.approx(0.5 / R)
    A, B = relative_curvatures(1 / R, 0.0, 1 / R, 0.0, np.pi / 2)  # same, rail turned by 90 deg
    assert A == pytest.approx(0.5 / R) and B == pytest.approx(0.5 / R)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-20, 50), st.floats(-20, 50), st.floats(-20, 50), st.floats(-20, 50), st.floats(-np.pi, np.pi)
)
def test_relative_curvatures_johnson_closed_form(kw1, kw2, kr1, kr2, psi):
    A, B = relative_curvatures(kw1, kw2, kr1, kr2, psi)
    assert A + B == pytest.approx(0.5 * (kw1 + kw2 + kr1 + kr2), abs=1e-9)
    diff = 0.5 * np.sqrt(
        max((kw1 - kw2) ** 2 + (kr1 - kr2) ** 2 + 2 * (kw1 - kw2) * (kr1 - kr2) * np.cos(2 * psi), 0.0)
    )
    assert abs(B - A) == pytest.approx(diff, abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(st.floats(-20, 50), st.floats(-20, 50), st.floats(-20, 50), st.floats(-20, 50))
def test_relative_curvatures_aligned_fast_path_equals_general(kw1, kw2, kr1, kr2):
    A0, B0 = relative_curvatures(kw1, kw2, kr1, kr2, 0.0)
    A1, B1 = relative_curvatures(kw1, kw2, kr1, kr2, np.array([1e-12]))
    assert A0 == pytest.approx(A1[0], abs=1e-9) and B0 == pytest.approx(B1[0], abs=1e-9)


def test_relative_curvatures_wheel_on_rail_aligned():
    # wheel radius 0.46 m, profile radius -0.5 m (slightly concave), rail head 0.3 m, straight rail
    A, B = relative_curvatures(1 / 0.46, -1 / 0.5, 0.0, 1 / 0.3, 0.0)
    assert A == pytest.approx(0.5 / 0.46) and B == pytest.approx(0.5 * (1 / 0.3 - 1 / 0.5))


def _boussinesq_displacement(x0, y0, a, b, p0, E_star):
    """Surface displacement (sum of both bodies) under the Hertz pressure at (x0, y0) inside the ellipse:
    u = 1/(pi E*) int p / r dA, in polar coordinates around the point (inner radial integral in closed form)."""

    def radial(theta):
        c, s = np.cos(theta), np.sin(theta)
        al = c * c / a**2 + s * s / b**2
        be = x0 * c / a**2 + y0 * s / b**2
        ga = x0**2 / a**2 + y0**2 / b**2
        rc = -be / al
        R = np.sqrt(be * be + al * (1.0 - ga)) / al

        def F(t):
            return 0.5 * (t * np.sqrt(max(R * R - t * t, 0.0)) + R * R * np.arcsin(np.clip(t / R, -1, 1)))

        return np.sqrt(al) * (F(R) - F(-rc))

    val, _ = quad(radial, 0.0, 2 * np.pi, epsabs=0, epsrel=1e-12, limit=200)
    return p0 * val / (np.pi * E_star)


# ratios inside CURVATURE_RATIO_LIMIT
@pytest.mark.parametrize("A,B", [(1.087, 6.0), (4.0, 1.5), (2.0, 2.0), (0.8, 28.0)])
def test_boussinesq_displacement_closes_the_gap(A, B):
    N = 8.0e4
    E_star = contact_modulus(E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    hc = hertz_contact(N, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    a, b, p0 = float(hc.a), float(hc.b), float(hc.p0)
    delta = (N / float(hc.K)) ** (2.0 / 3.0)
    u0 = _boussinesq_displacement(0.0, 0.0, a, b, p0, E_star)
    assert u0 == pytest.approx(delta, rel=1e-7)
    for fx, fy in [(0.5, 0.0), (0.0, 0.6), (0.3, -0.4)]:
        x, y = fx * a, fy * b
        u = _boussinesq_displacement(x, y, a, b, p0, E_star)
        assert u == pytest.approx(delta - A * x * x - B * y * y, rel=1e-7)


def test_pressure_integrates_to_the_load():
    hc = hertz_contact(6.0e4, 1.1, 7.0, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    a, b, p0 = float(hc.a), float(hc.b), float(hc.p0)
    total, _ = dblquad(
        lambda y, x: p0 * np.sqrt(max(1 - (x / a) ** 2 - (y / b) ** 2, 0.0)),
        -a,
        a,
        lambda x: -b * np.sqrt(max(1 - (x / a) ** 2, 0.0)),
        lambda x: b * np.sqrt(max(1 - (x / a) ** 2, 0.0)),
        epsabs=1e-6,
        epsrel=1e-9,
    )
    assert total == pytest.approx(6.0e4, rel=1e-6)


def test_axes_follow_the_smaller_curvature_and_swap_symmetrically():
    h1 = hertz_contact(1e5, 1.0, 5.0, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    h2 = hertz_contact(1e5, 5.0, 1.0, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    assert h1.a > h1.b
    assert h2.a == pytest.approx(h1.b, rel=1e-14) and h2.b == pytest.approx(h1.a, rel=1e-14)
    assert h2.K == pytest.approx(h1.K, rel=1e-14)


def test_penetration_form_is_consistent_and_zero_load_is_clean():
    A = np.array([1.1, 1.1, 2.0, 0.9])
    B = np.array([5.0, 0.0, -1.0, 40.0])  # includes degenerate curvatures (floored, never NaN)
    N = np.array([7e4, 1e4, 0.0, -5.0])
    hc = hertz_contact(N, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    for arr in (hc.a, hc.b, hc.K, hc.p0, hc.e):
        assert arr.shape == (4,) and np.all(np.isfinite(arr))
    assert hc.a[2] == hc.b[2] == hc.p0[2] == 0.0 and hc.a[3] == 0.0
    delta = (np.maximum(N, 0) / hc.K) ** (2 / 3)
    hp = hertz_from_penetration(delta, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    np.testing.assert_allclose(hp.a, hc.a, rtol=1e-12)
    np.testing.assert_allclose(hp.p0, hc.p0, rtol=1e-12)
    assert np.all(hertz_from_penetration(-1e-5, 1.0, 3.0, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL).a == 0.0)


def test_typical_wheel_rail_contact_magnitudes():
    """S1002-like tread on a UIC60 crown at 100 kN: a few mm semi-axes and ~1 GPa peak pressure (sanity)."""
    A, B = relative_curvatures(1 / 0.46, 0.0, 0.0, 1 / 0.3, 0.0)
    hc = hertz_contact(1.0e5, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    assert 4e-3 < hc.a < 9e-3 and 3e-3 < hc.b < 8e-3
    assert 0.8e9 < hc.p0 < 1.5e9


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 20), st.integers(0, 2**31 - 1))
def test_numba_kernel_equals_numpy_reference(n, seed):
    from contact import _polach_numba

    if not _polach_numba.AVAILABLE:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(seed)
    A = rng.uniform(-1.0, 5.0, n)
    B = rng.uniform(-1.0, 80.0, n)
    N = rng.uniform(-1e4, 2e5, n)
    d = rng.uniform(-1e-5, 2e-4, n)
    for fn, load in ((hertz_contact, N), (hertz_from_penetration, d)):
        r1 = fn(load, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL, backend="numpy")
        r2 = fn(load, A, B, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL, backend="numba")
        for name in ("a", "b", "K", "p0", "e"):
            np.testing.assert_allclose(getattr(r2, name), getattr(r1, name), rtol=1e-12, atol=0, err_msg=name)


def test_numpy_fallback_without_numba(monkeypatch):
    from contact import _polach_numba

    ref = hertz_contact(np.array([5e4, 1e5]), np.array([1.0, 2.0]), np.array([4.0, 0.5]), E_STEEL, NU_STEEL,
                        E_STEEL, NU_STEEL, backend="numpy")
    monkeypatch.setattr(_polach_numba, "AVAILABLE", False)
    got = hertz_contact(np.array([5e4, 1e5]), np.array([1.0, 2.0]), np.array([4.0, 0.5]), E_STEEL, NU_STEEL,
                        E_STEEL, NU_STEEL)
    np.testing.assert_array_equal(got.a, ref.a)
    k = hertz_constant(np.array([1.0, 2.0]), np.array([4.0, 0.5]), E_STEEL, NU_STEEL, E_STEEL, NU_STEEL)
    np.testing.assert_array_equal(k, ref.K)
    with pytest.raises(RuntimeError, match="numba"):
        hertz_contact(1e5, 1.0, 2.0, E_STEEL, NU_STEEL, E_STEEL, NU_STEEL, backend="numba")
