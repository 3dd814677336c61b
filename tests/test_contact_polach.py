"""Polach creep forces (contact/polach.py).

Oracles
* Kalker's linear theory at small creepage (Kalker 1990; F = G a b C_ij nu, spin F_y = G (ab)^1.5 C23 phi), with
  the force on the wheel opposing the creepage;
* saturation |F| -> mu Q at large creepage and |F| <= mu Q everywhere;
* odd symmetry F(-nu, -phi) = -F(nu, phi);
* Polach (2000) magnitude law eps/(1+eps^2) + atan(eps), evaluated here independently from the published formula;
* Polach (2005): initial slope scaled by (k_A + k_S)/2, falling friction mu(w) decreasing with slip velocity;
* the published K_M expression equals the closed form used in the code;
* the spin condition |s_y + phi a| > |s_y| (spin that opposes lateral creepage does not enlarge s_C);
* numba kernel = numpy implementation, and the numpy fallback when numba is absent.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contact import _polach_numba
from contact.kalker import kalker_coefficients, linear_creep_forces
from contact.polach import PolachParams, friction_coefficient, polach_forces, spin_factor_published, tangential_forces
from railcore.strict import ConfigError, from_mapping

G = 8.0e10
Q = 8.0e4
BACKENDS = ["numpy", "numba"] if _polach_numba.AVAILABLE else ["numpy"]
creep = st.floats(-0.2, 0.2, allow_nan=False)
spin = st.floats(-20.0, 20.0, allow_nan=False)
axis = st.floats(5e-4, 1.2e-2)


def _f(nx, ny, ph, a=6e-3, b=4e-3, V=30.0, p=None, backend="numpy", q=Q):
    p = p or PolachParams(G=G)
    fx, fy = polach_forces(np.atleast_1d(q), np.atleast_1d(a), np.atleast_1d(b), np.atleast_1d(nx),
                           np.atleast_1d(ny), np.atleast_1d(ph), np.atleast_1d(V), p, backend=backend)
    return fx, fy


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("a,b", [(6e-3, 4e-3), (3e-3, 7e-3), (5e-3, 5e-3), (9e-3, 1.5e-3)])
def test_small_creepage_reduces_to_kalker_linear_theory(a, b, backend):
    c11, c22, c23, _ = kalker_coefficients(a, b, 0.28)
    nu = 1e-5
    fx, fy = _f(nu, 0.0, 0.0, a, b, backend=backend)
    assert fx[0] == pytest.approx(-G * a * b * c11 * nu, rel=0.01) and fy[0] == 0.0
    fx, fy = _f(0.0, -nu, 0.0, a, b, backend=backend)
    assert fy[0] == pytest.approx(G * a * b * c22 * nu, rel=0.01) and fx[0] == 0.0
    phi = 1e-3  # 1/m
    fx, fy = _f(0.0, 0.0, phi, a, b, backend=backend)
    assert fy[0] == pytest.approx(-G * (a * b) ** 1.5 * c23 * phi, rel=0.01)
    # combined lateral + spin of the same sense: linear superposition F_y = -G ab (C22 nu_y + sqrt(ab) C23 phi)
    fx, fy = _f(0.0, nu, phi, a, b, backend=backend)
    assert fy[0] == pytest.approx(-G * a * b * (c22 * nu + np.sqrt(a * b) * c23 * phi), rel=0.01)


@pytest.mark.parametrize("backend", BACKENDS)
def test_linear_spin_coupling_is_independent_of_longitudinal_creepage(backend):
    """eps_M must use the total s_C: with s_yC (as two public ports do) the spin force at small creepage would be
    scaled by |s_yC|/s_C and no longer be Kalker's G (ab)^1.5 C23 phi when longitudinal creepage is present."""
    a, b = 6e-3, 4e-3
    c11, _, c23, _ = kalker_coefficients(a, b, 0.28)
    for nx in [-2e-5, 1e-5, 4e-5]:
        fx, fy = _f(nx, 0.0, 1e-3, a, b, backend=backend)
        assert fy[0] == pytest.approx(-G * (a * b) ** 1.5 * c23 * 1e-3, rel=0.01)
        assert fx[0] == pytest.approx(-G * a * b * c11 * nx, rel=0.01)


@settings(max_examples=100, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), axis, axis)
def test_small_creepage_matches_kalker_linear_function(ux, uy, up, a, b):
    """Random small creepage mixes: Polach -> linear_creep_forces (exact for pure directions; for mixed
    longitudinal/lateral creepage Polach blends C11 and C22 into c_jj, so only the direction-pure parts are exact)."""
    nx, ny, ph = 1e-6 * ux, 0.0, 1e-4 * up
    fx, fy = _f(nx, ny, ph, a, b)
    lx, ly, _ = linear_creep_forces(a, b, nx, ny, ph, G, 0.28)
    scale = G * a * b * 1e-6 * 5 + G * (a * b) ** 1.5 * 1e-4 * 5
    assert fx[0] == pytest.approx(lx, rel=0.01, abs=1e-3 * scale)
    assert fy[0] == pytest.approx(ly, rel=0.01, abs=1e-3 * scale)
    fx, fy = _f(0.0, 1e-6 * uy, ph, a, b)
    lx, ly, _ = linear_creep_forces(a, b, 0.0, 1e-6 * uy, ph, G, 0.28)
    assert fy[0] == pytest.approx(ly, rel=0.01, abs=1e-3 * scale)


@settings(max_examples=200, deadline=None)
@given(creep, creep, axis, axis)
def test_without_spin_the_force_opposes_the_creepage(nx, ny, a, b):
    fx, fy = _f(nx, ny, 0.0, a, b)
    assert fx[0] * nx + fy[0] * ny <= 0.0  # dissipative
    assert abs(fx[0] * ny - fy[0] * nx) <= 1e-9 * (abs(fx[0]) + abs(fy[0])) * (abs(nx) + abs(ny))  # anti-parallel


@pytest.mark.parametrize("backend", BACKENDS)
def test_saturation_at_mu_q(backend):
    p = PolachParams(G=G, mu0=0.35)
    for nx, ny in [(0.5, 0.0), (0.0, -0.4), (0.3, 0.3)]:
        fx, fy = _f(nx, ny, 0.0, p=p, backend=backend)
        assert np.hypot(fx, fy)[0] == pytest.approx(0.35 * Q, rel=2e-3)
        assert np.sign(fx[0]) == -np.sign(nx) and np.sign(fy[0]) == -np.sign(ny)




@settings(max_examples=300, deadline=None)
@given(creep, creep, spin, axis, axis, st.floats(0.0, 2e5), st.floats(0.0, 60.0),
       st.floats(0.3, 1.0), st.floats(0.05, 1.0), st.floats(0.05, 1.0), st.floats(0.0, 2.0), st.sampled_from(BACKENDS))
def test_bounded_by_friction_and_odd(nx, ny, ph, a, b, q, V, kA, kS_frac, A, B, backend):
    p = PolachParams(G=G, mu0=0.4, k_A=kA, k_S=kA * kS_frac, A=A, B=B)
    fx, fy = _f(nx, ny, ph, a, b, V=V, p=p, backend=backend, q=q)
    assert np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))
    assert np.hypot(fx, fy)[0] <= 0.4 * q * (1 + 1e-12) + 1e-9
    gx, gy = _f(-nx, -ny, -ph, a, b, V=V, p=p, backend=backend, q=q)
    assert gx[0] == pytest.approx(-fx[0], abs=1e-9 * (1 + q)) and gy[0] == pytest.approx(-fy[0], abs=1e-9 * (1 + q))


@settings(max_examples=200, deadline=None)
@given(creep, creep, axis, axis)
def test_without_spin_never_exceeds_mu_q_even_uncapped(nx, ny, a, b):
    p = PolachParams(G=G, cap_at_friction_limit=False)
    fx, fy = _f(nx, ny, 0.0, a, b, p=p)
    assert np.hypot(fx, fy)[0] <= 0.3 * Q * (1 + 1e-12)


def test_magnitude_law_2000_for_longitudinal_creepage():
    a, b = 6e-3, 4e-3
    c11 = kalker_coefficients(a, b, 0.28)[0]
    p = PolachParams(G=G, mu0=0.3)
    for nx in [1e-4, 1e-3, 3e-3, 1e-2]:
        # eps = 2/3 C pi a^2 b s/(Q mu)
        eps = 2.0 / 3.0 * (3.0 / 8.0 * G / a * c11) * np.pi * a * a * b * nx / (Q * 0.3)
        ref = 2 * Q * 0.3 / np.pi * (eps / (1 + eps**2) + np.arctan(eps))
        assert -_f(nx, 0.0, 0.0, a, b, p=p)[0][0] == pytest.approx(ref, rel=1e-12)


def test_2005_reduction_factors_scale_the_initial_slope():
    p = PolachParams(G=G, k_A=0.8, k_S=0.3)
    lin = -_f(1e-6, 0.0, 0.0)[0][0]
    red = -_f(1e-6, 0.0, 0.0, p=p)[0][0]
    assert red / lin == pytest.approx((0.8 + 0.3) / 2, rel=1e-3)
    # and the 2005 law with k_A = k_S = 1 is the 2000 law
    p1 = PolachParams(G=G, k_A=1.0, k_S=1.0, A=1.0, B=0.0)
    for nx in [1e-4, 2e-3, 5e-2]:
        assert _f(nx, 2e-3, 0.4, p=p1)[1][0] == pytest.approx(_f(nx, 2e-3, 0.4)[1][0], rel=1e-14)


def test_falling_friction():
    w = np.linspace(0.0, 20.0, 201)
    mu = friction_coefficient(w, 0.55, 0.4, 0.6)
    assert mu[0] == pytest.approx(0.55) and mu[-1] == pytest.approx(0.55 * 0.4, rel=1e-4)
    assert np.all(np.diff(mu) < 0)
    # at large creepage the force follows mu(w): it falls with creepage after the adhesion optimum
    p = PolachParams(G=G, mu0=0.55, A=0.4, B=0.6, k_A=1.0, k_S=0.4)
    s = np.array([0.02, 0.05, 0.1, 0.2])
    fx = -polach_forces(np.full(4, Q), np.full(4, 6e-3), np.full(4, 4e-3), s, np.zeros(4), np.zeros(4),
                        np.full(4, 30.0), p)[0]
    assert np.all(np.diff(fx) < 0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e4, 1e4))
def test_published_spin_factor_equals_closed_form(eps_m):
    closed = -2.0 / 3.0 * abs(eps_m) / (1.0 + eps_m**2) ** 2
    assert spin_factor_published(eps_m) == pytest.approx(closed, rel=1e-6, abs=1e-9 * (1 + abs(eps_m)))


def test_spin_condition_direction():
    """Opposing spin leaves s_C = s (Polach 2000: s_yC = s_y + phi a only if |s_y + phi a| > |s_y|)."""
    p = PolachParams(G=G)
    nx, ny, a = 3e-3, 2e-3, 6e-3
    fx0 = _f(nx, ny, 0.0, a=a, p=p)[0][0]
    assert _f(nx, ny, -0.1, a=a, p=p)[0][0] == pytest.approx(fx0, rel=1e-14)  # -0.1*a opposes ny: s_C unchanged
    # same-sense spin enlarges s_C, so less of the (nearly saturated) force is left for the longitudinal direction
    assert abs(_f(nx, ny, +0.5, a=a, p=p)[0][0]) < abs(fx0)


def test_zero_load_and_zero_creepage_give_zero_force():
    fx, fy = polach_forces(np.array([0.0, -3.0, 5e4, 5e4]), np.array([6e-3, 6e-3, 0.0, 6e-3]),
                           np.array([4e-3, 4e-3, 4e-3, 4e-3]), np.array([0.01, 0.01, 0.01, 0.0]),
                           np.array([0.0, 0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0, 0.0]), 20.0, PolachParams())
    assert np.all(fx == 0.0) and np.all(fy == 0.0)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 20), st.integers(0, 2**31 - 1))
def test_numba_equals_numpy(n, seed):
    if not _polach_numba.AVAILABLE:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(seed)
    args = (rng.uniform(-1e3, 1.5e5, n), rng.uniform(0, 1e-2, n), rng.uniform(1e-4, 1e-2, n),
            rng.normal(0, 0.01, n), rng.normal(0, 0.01, n), rng.normal(0, 2.0, n), rng.uniform(-40, 40, n))
    p = PolachParams(mu0=0.5, A=0.4, B=0.6, k_A=0.9, k_S=0.5)
    r1 = polach_forces(*args, p, backend="numpy")
    r2 = polach_forces(*args, p, backend="numba")
    np.testing.assert_allclose(r2[0], r1[0], rtol=1e-10, atol=1e-7)
    np.testing.assert_allclose(r2[1], r1[1], rtol=1e-10, atol=1e-7)


def test_fallback_without_numba(monkeypatch):
    monkeypatch.setattr(_polach_numba, "AVAILABLE", False)
    p = PolachParams()
    fx, fy = tangential_forces(np.array([5e4]), np.array([6e-3]), np.array([4e-3]), np.array([1e-3]),
                               np.array([0.0]), np.array([0.0]), np.array([30.0]), p)
    ref = polach_forces(np.array([5e4]), np.array([6e-3]), np.array([4e-3]), np.array([1e-3]),
                        np.array([0.0]), np.array([0.0]), np.array([30.0]), p, backend="numpy")
    assert fx[0] == ref[0][0] and fy[0] == ref[1][0]
    with pytest.raises(RuntimeError, match="numba"):
        polach_forces(np.array([5e4]), np.array([6e-3]), np.array([4e-3]), np.array([1e-3]),
                      np.array([0.0]), np.array([0.0]), np.array([30.0]), p, backend="numba")


def test_params_are_strict():
    assert from_mapping(PolachParams, {"mu0": 0.4, "k_A": 0.9, "k_S": 0.4}).k_S == 0.4
    with pytest.raises(ConfigError, match="k_S"):
        from_mapping(PolachParams, {"k_A": 0.3, "k_S": 0.5})
    with pytest.raises(ConfigError, match="mu0"):
        from_mapping(PolachParams, {"mu0": float("nan")})
    with pytest.raises(ConfigError, match="unknown"):
        from_mapping(PolachParams, {"mu": 0.3})
