"""The half-space normal-contact reference (tests/halfspace_reference.py) against independent oracles.

Oracles
* the influence coefficient: numerical quadrature of Boussinesq's 1/r kernel (scipy dblquad) off the rectangle,
  the closed form at the centre of a square (8 a asinh(1) p / (pi E*) for side 2a, Johnson 1985 eq. 3.25 at
  x = y = 0) and the point-load limit N / (pi E* r) far away;
* the FFT convolution: a direct double sum over the influence coefficients;
* the complementarity conditions, re-checked with the direct sum (contact: u = delta - h; outside: u >= delta - h);
* Hertz (Johnson, *Contact Mechanics*, 1985, sections 3.6 and 4.2) written here with scipy's ellipk/ellipe and
  brentq, independently of contact/hertz.py (which is compared too): load at a given approach, semi-axes, maximum
  pressure, contact area, the per-strip half-length a sqrt(1 - y^2/b^2), for curvature ratios A/B 1:10 .. 10:1;
  the discretization error converges at second order (load, maximum pressure) when the cell size is halved;
* load- and approach-controlled solutions of the same problem coincide;
* a rigid circular flat punch: N = 2 a E* delta (Johnson 1985 eq. 3.36), p(r) = N / (2 pi a sqrt(a^2 - r^2));
* two Hertz contacts at a distance d: each sees the displacement of the other's Hertz pressure (Johnson eq. 3.42b
  outside the circle, -> N / (pi E* d)), so N = 2 K (delta - u_other(N/2, d))^1.5 to first order; far apart they
  become independent.
* strip data (gap_from_strips / solve_given_rigid_penetration) of an elliptic gap reproduce Hertz.

Tolerances are the measured discretization errors of the grids used, with a margin (comments at each test).
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from halfspace_reference import (
    HalfSpaceOperator,
    centred_axis,
    influence_coefficients,
    rectangle_displacement,
    solve_normal_contact,
)
from halfspace_strips import gap_from_strips, solve_given_rigid_penetration, solve_strips_given_load
from scipy.integrate import dblquad
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from contact.hertz import contact_modulus, hertz_contact, hertz_from_penetration

E_STEEL, NU_STEEL = 2.1e11, 0.3
E_STAR = 1.0 / (2.0 * (1.0 - NU_STEEL**2) / E_STEEL)  # Pa, steel on steel


# ----------------------------------------------------------------------------------------------------------------
# independent Hertz solution (Johnson 1985, section 3.6)


def hertz_oracle(A, B, delta, E_star):
    """Hertz contact of the gap A x^2 + B y^2 (1/m) at the approach delta (m): (a, b, N, p0).

    a along x, b along y (m); N (N); p0 (Pa). With e^2 = m = 1 - (minor/major)^2 and the major axis along the smaller
    curvature (Johnson eqs. 3.60-3.64 in the form A_m = p0 minor / (E* m major^2) (K - E),
    B_M = p0 minor / (E* m major^2) ((major/minor)^2 E - K), delta = p0 minor K / E*):
    B_M/A_m = (E/(1-m) - K)/(K - E), major^2 = delta (K - E) / (A_m K m), p0 = delta E* / (K minor),
    N = 2/3 pi a b p0.
    """
    if A == B:  # sphere on a plane, R = 1/(2A): a^2 = R delta, N = 4/3 E* sqrt(R) delta^1.5, p0 = 2 E* a / (pi R)
        R = 0.5 / A
        a = np.sqrt(R * delta)
        return a, a, 4.0 / 3.0 * E_star * np.sqrt(R) * delta**1.5, 2.0 * E_star * a / (np.pi * R)
    small, big = min(A, B), max(A, B)
    m = brentq(lambda m: (ellipe(m) / (1.0 - m) - ellipk(m)) / (ellipk(m) - ellipe(m)) - big / small,
               1e-12, 1.0 - 1e-14, xtol=1e-16, rtol=1e-15)
    K, E = ellipk(m), ellipe(m)
    major = np.sqrt(delta * (K - E) / (small * K * m))
    minor = major * np.sqrt(1.0 - m)
    p0 = delta * E_star / (K * minor)
    N = 2.0 / 3.0 * np.pi * major * minor * p0
    a, b = (major, minor) if A <= B else (minor, major)
    return a, b, N, p0


def hertz_grid(A, B, delta, n, margin=4.0 / 3.0):
    """Grid of n x n cells on |x| <= margin a, |y| <= margin b and the gap on it. margin 4/3 puts the Hertz
    edge on the axes exactly on a cell boundary for every n divisible by 8, so that halving the cell size keeps the
    edge's position in the grid (a clean convergence sequence)."""
    a, b, _, _ = hertz_oracle(A, B, delta, E_STAR)
    x = centred_axis(margin * a, n)
    y = centred_axis(margin * b, n)
    return x, y, A * x[:, None] ** 2 + B * y[None, :] ** 2


def direct_displacement(p, dx, dy, E_star):
    """u = C * p by the direct double sum (the oracle of the FFT convolution)."""
    nx, ny = p.shape
    C = influence_coefficients(nx, ny, dx, dy, E_star)
    u = np.zeros_like(p)
    for i in range(nx):
        for j in range(ny):
            u[i, j] = np.sum(C[nx - 1 - i : 2 * nx - 1 - i, ny - 1 - j : 2 * ny - 1 - j] * p)
    return u


# ----------------------------------------------------------------------------------------------------------------
# influence coefficients and convolution


def test_rectangle_displacement_matches_quadrature_and_closed_forms():
    hx, hy = 0.7e-3, 0.3e-3
    for (x, y) in [(2.0e-3, 0.5e-3), (0.3e-3, 1.1e-3), (-1.5e-3, -0.9e-3)]:  # points off the rectangle
        quad_val, _ = dblquad(lambda eta, xi, x=x, y=y: 1.0 / np.hypot(x - xi, y - eta), -hx, hx, -hy, hy,
                              epsabs=1e-16, epsrel=1e-11)
        assert rectangle_displacement(x, y, hx, hy, E_STAR) == pytest.approx(quad_val / (np.pi * E_STAR), rel=1e-9)
    # a point inside: split into four rectangles with the point at a corner (integrable singularity, polar form
    # int_0^atan(t/s) s / cos(phi) dphi + ... is what dblquad handles well away from the corner)
    x, y = 0.2e-3, -0.1e-3
    tot = 0.0
    for (x1, x2) in [(-hx, x), (x, hx)]:
        for (y1, y2) in [(-hy, y), (y, hy)]:
            v, _ = dblquad(lambda eta, xi: 1.0 / np.hypot(x - xi, y - eta), x1, x2, y1, y2, epsabs=1e-16, epsrel=1e-10)
            tot += v
    assert rectangle_displacement(x, y, hx, hy, E_STAR) == pytest.approx(tot / (np.pi * E_STAR), rel=1e-7)
    # centre of a square of side 2c: 8 c asinh(1) / (pi E*)
    c = 0.4e-3
    assert rectangle_displacement(0.0, 0.0, c, c, E_STAR) == pytest.approx(8 * c * np.arcsinh(1.0) / (np.pi * E_STAR),
                                                                           rel=1e-14)
    # far away: the point load limit (area 4 hx hy) / (pi E* r)
    r = 0.5
    assert rectangle_displacement(r, 0.0, hx, hy, E_STAR) == pytest.approx(4 * hx * hy / (np.pi * E_STAR * r), rel=1e-5)
    # on the edge and at a corner: finite and continuous
    edge = rectangle_displacement(hx, 0.0, hx, hy, E_STAR)
    assert np.isfinite(edge) and edge == pytest.approx(rectangle_displacement(hx * (1 + 1e-9), 0.0, hx, hy, E_STAR),
                                                       rel=1e-7)
    assert np.isfinite(rectangle_displacement(hx, hy, hx, hy, E_STAR))


def test_fft_convolution_equals_direct_sum():
    rng = np.random.default_rng(3)
    nx, ny, dx, dy = 9, 6, 0.2e-3, 0.35e-3
    p = rng.random((nx, ny)) * 1e9
    op = HalfSpaceOperator(nx, ny, dx, dy, E_STAR)
    u_dir = direct_displacement(p, dx, dy, E_STAR)
    assert np.allclose(op(p), u_dir, rtol=1e-12, atol=1e-12 * np.abs(u_dir).max())
    # symmetry of the operator (reciprocity): q . C p == p . C q
    q = rng.random((nx, ny)) * 1e9
    assert np.sum(q * op(p)) == pytest.approx(np.sum(p * op(q)), rel=1e-12)


def test_complementarity_holds_checked_by_direct_sum():
    """The solved pressure satisfies the contact conditions, re-evaluated without the FFT."""
    A, B, delta = 25.0, 60.0, 15e-6
    x, y, h = hertz_grid(A, B, delta, 24)
    r = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    u = direct_displacement(r.pressure, r.dx, r.dy, E_STAR)
    on = r.contact
    assert np.all(r.pressure >= 0.0) and on.sum() > 50
    assert np.max(np.abs(u[on] - (delta - h[on]))) < 1e-8 * delta
    assert np.min(u[~on] - (delta - h[~on])) > -1e-8 * delta
    assert r.residual < 1e-8
    assert r.N == pytest.approx(r.pressure.sum() * r.dx * r.dy, rel=1e-14)


# ----------------------------------------------------------------------------------------------------------------
# Hertz


def test_hertz_oracle_agrees_with_contact_hertz():
    for ratio in (1.0, 1 / 3, 1 / 10, 3.0, 10.0, 30.0):
        A, B, delta = 25.0, 25.0 / ratio, 20e-6
        a, b, N, p0 = hertz_oracle(A, B, delta, E_STAR)
        hc = hertz_from_penetration(np.array([delta]), np.array([A]), np.array([B]), E_STEEL, NU_STEEL, E_STEEL,
                                    NU_STEEL, backend="numpy")
        assert hc.a[0] == pytest.approx(a, rel=1e-8)
        assert hc.b[0] == pytest.approx(b, rel=1e-8)
        assert hc.K[0] * delta**1.5 == pytest.approx(N, rel=1e-8)
        assert hc.p0[0] == pytest.approx(p0, rel=1e-8)
    assert contact_modulus(E_STEEL, NU_STEEL, E_STEEL, NU_STEEL) == pytest.approx(E_STAR, rel=1e-15)


@pytest.mark.parametrize("ratio", [1.0, 1 / 3, 1 / 10, 3.0, 10.0])
def test_hertz_contact_on_a_64_grid(ratio):
    """Measured at 64 x 64 (margin 4/3): load +1.2..1.3e-4, p_max -3.3e-4, area +1.0..1.2e-2, extents within a cell."""
    A, B, delta = 25.0, 25.0 / ratio, 20e-6
    a, b, N, p0 = hertz_oracle(A, B, delta, E_STAR)
    x, y, h = hertz_grid(A, B, delta, 64)
    r = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    assert not r.touches_boundary and len(r.patches) == 1
    assert r.N == pytest.approx(N, rel=5e-4)
    assert r.p_max == pytest.approx(p0, rel=1e-3)
    assert r.area == pytest.approx(np.pi * a * b, rel=3e-2)
    # extents: the edge lies within a cell beyond the extreme contact cell centres
    assert abs(0.5 * (r.x_max - r.x_min + r.dx) - a) <= r.dx
    assert abs(0.5 * (r.y_max - r.y_min + r.dy) - b) <= r.dy
    # centre at the origin by symmetry
    assert abs(r.x_c) < 1e-9 * a and abs(r.y_c) < 1e-9 * b
    # per strip: half-length a sqrt(1 - y^2/b^2) to within a cell, load per length pi/2 p0 a(y) sqrt(1-y^2/b^2)...
    inner = np.abs(y) < 0.9 * b
    a_y = a * np.sqrt(1.0 - (y[inner] / b) ** 2)
    assert np.max(np.abs(r.half_length[inner] - a_y)) <= r.dx
    # ... integrated across x: dN/dy = pi/2 p0 a (1 - y^2/b^2)
    q = 0.5 * np.pi * p0 * a * (1.0 - (y[inner] / b) ** 2)
    assert np.max(np.abs(r.strip_load[inner] - q)) < 2e-2 * q.max()
    # semi-axes from the pressure's second moments (Hertz: <x^2> = a^2/5)
    X, Y = np.meshgrid(x, y, indexing="ij")
    P = r.pressure
    assert np.sqrt(5 * (P * X**2).sum() / P.sum()) == pytest.approx(a, rel=1e-3)
    assert np.sqrt(5 * (P * Y**2).sum() / P.sum()) == pytest.approx(b, rel=1e-3)


def _hertz_errors(ratio, n):
    A, B, delta = 25.0, 25.0 / ratio, 20e-6
    _, _, N, p0 = hertz_oracle(A, B, delta, E_STAR)
    x, y, h = hertz_grid(A, B, delta, n)
    r = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    return r.N / N - 1.0, r.p_max / p0 - 1.0


def _assert_second_order(errors):
    """Successive errors of the load and the maximum pressure fall by 4 (between 3 and 5.5: order 1.6..2.5)."""
    for k in range(len(errors) - 1):
        for q in range(2):
            rate = errors[k][q] / errors[k + 1][q]
            assert 3.0 < rate < 5.5, (k, q, errors)


@pytest.mark.parametrize("ratio", [1.0, 10.0])
def test_hertz_discretization_error_converges_at_second_order(ratio):
    """Measured (margin 4/3): load 2.55e-3, 4.8e-4, 1.15e-4 at n = 16, 32, 64 (sphere), p_max -5.4e-3, -1.3e-3,
    -3.3e-4: rates 4.2..5.3 and 4.0..4.1."""
    _assert_second_order([_hertz_errors(ratio, n) for n in (16, 32, 64)])


@pytest.mark.slow
@pytest.mark.parametrize("ratio", [1 / 10, 1.0, 10.0])
def test_hertz_discretization_error_converges_fine_grids(ratio):
    _assert_second_order([_hertz_errors(ratio, n) for n in (64, 128, 256)])


def test_load_and_approach_control_agree():
    A, B, delta = 25.0, 80.0, 20e-6
    x, y, h = hertz_grid(A, B, delta, 48)
    r_d = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    r_n = solve_normal_contact(h, x, y, E_STAR, load=r_d.N)
    assert r_n.delta == pytest.approx(delta, rel=1e-8)
    assert r_n.N == pytest.approx(r_d.N, rel=1e-12)
    assert np.array_equal(r_n.contact, r_d.contact)
    assert np.max(np.abs(r_n.pressure - r_d.pressure)) < 1e-7 * r_d.p_max
    # and the load-controlled solution at the Hertz load has the Hertz approach (discretization: 1e-4 at 48)
    _, _, N, _ = hertz_oracle(A, B, delta, E_STAR)
    assert solve_normal_contact(h, x, y, E_STAR, load=N).delta == pytest.approx(delta, rel=5e-4)
    # and contact.hertz's load -> ellipse, from the other side
    hc = hertz_contact(np.array([N]), np.array([A]), np.array([B]), E_STEEL, NU_STEEL, E_STEEL, NU_STEEL,
                       backend="numpy")
    assert r_n.p_max == pytest.approx(hc.p0[0], rel=2e-3)


def test_no_contact_and_zero_load():
    x, y, h = hertz_grid(25.0, 25.0, 10e-6, 16)
    r = solve_normal_contact(h + 1e-6, x, y, E_STAR, delta=0.5e-6)  # approach below the smallest gap
    assert r.N == 0.0 and not r.contact.any() and r.area == 0.0 and np.isnan(r.x_c) and r.patches == ()
    r = solve_normal_contact(h, x, y, E_STAR, load=0.0)
    assert r.N == 0.0 and not r.contact.any()


def test_bad_input_is_refused():
    x, y, h = hertz_grid(25.0, 25.0, 10e-6, 16)
    with pytest.raises(ValueError, match="exactly one"):
        solve_normal_contact(h, x, y, E_STAR)
    with pytest.raises(ValueError, match="exactly one"):
        solve_normal_contact(h, x, y, E_STAR, delta=1e-6, load=1.0)
    with pytest.raises(ValueError, match=">= 0"):
        solve_normal_contact(h - 1e-6, x, y, E_STAR, delta=1e-6)
    with pytest.raises(ValueError, match="shape"):
        solve_normal_contact(h[:-1], x, y, E_STAR, delta=1e-6)
    with pytest.raises(ValueError, match="uniformly"):
        solve_normal_contact(h, x**3, y, E_STAR, delta=1e-6)
    with pytest.raises(ValueError, match="E_star"):
        solve_normal_contact(h, x, y, -1.0, delta=1e-6)
    with pytest.raises(ValueError, match="NaN"):
        solve_normal_contact(np.where(h > h.max() / 2, np.nan, h), x, y, E_STAR, delta=1e-6)


# ----------------------------------------------------------------------------------------------------------------
# further checks: flat punch, two contacts


def test_flat_punch():
    """Rigid circular flat punch of radius a (cells with centre inside the circle can touch): N = 2 a E* delta,
    p = N / (2 pi a sqrt(a^2 - r^2)). Measured at 64 x 64: load -0.49 %, pressure within 1 % for r < 0.6 a."""
    a, delta = 1e-3, 1e-6
    x = centred_axis(1.05 * a, 64)
    y = x.copy()
    R2 = x[:, None] ** 2 + y[None, :] ** 2
    h = np.where(R2 < a * a, 0.0, np.inf)
    r = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    N = 2 * a * E_STAR * delta
    assert r.N == pytest.approx(N, rel=1e-2)
    assert np.array_equal(r.contact, R2 < a * a)  # the whole punch face is in contact (pressure > 0 everywhere)
    inner = R2 < (0.6 * a) ** 2
    p_exact = N / (2 * np.pi * a * np.sqrt(a * a - R2[inner]))
    assert np.max(np.abs(r.pressure[inner] / p_exact - 1.0)) < 2e-2
    assert np.allclose(r.displacement[r.contact], delta, rtol=1e-8)


def _u_outside_hertz(N, r, a):
    """Displacement (m) at distance r >= a from the centre of a circular Hertz pressure of load N (N), radius a (m)
    (Johnson 1985 eq. 3.42b with (1 - nu^2)/E -> 1/E*)."""
    p0 = 3 * N / (2 * np.pi * a * a)
    return p0 / (2 * a * E_STAR) * ((2 * a * a - r * r) * np.arcsin(a / r) + r * a * np.sqrt(1 - a * a / (r * r)))


@pytest.mark.parametrize("d_over_a", [2.5, 4.0, 8.0])
def test_two_hertz_contacts_interact_through_the_half_space(d_over_a):
    """Two spheres (R = 20 mm) at a distance d, each pressed by delta: the load drops because each contact sees the
    other's displacement. Measured (cell a/16): the drop equals the first-order prediction within 1.2 % of itself;
    the drop itself is 20 % at d = 2.5 a and 7 % at 8 a."""
    R, delta = 0.02, 20e-6
    A = 0.5 / R
    a = np.sqrt(R * delta)
    K = 4.0 / 3.0 * E_STAR * np.sqrt(R)
    N1 = K * delta**1.5
    D = d_over_a * a
    dx = a / 16
    nx, ny = round((D + 2.6 * a) / dx), round(2.6 * a / dx)
    x, y = centred_axis(nx * dx / 2, nx), centred_axis(ny * dx / 2, ny)
    X, Y = np.meshgrid(x, y, indexing="ij")
    h = np.minimum(A * ((X - D / 2) ** 2 + Y**2), A * ((X + D / 2) ** 2 + Y**2))
    r = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    n_pred = brentq(lambda n: n - K * (delta - _u_outside_hertz(n, D, a)) ** 1.5, 0.0, N1)
    assert len(r.patches) == 2
    for pt in r.patches:
        assert pt.N == pytest.approx(r.N / 2, rel=1e-9)
        # each pressure centre stays near its sphere, pushed outward by the other's displacement gradient
        # (measured 0.054 a at d = 2.5 a, 0.023 a at 4 a)
        assert 0.0 < abs(pt.x_c) - D / 2 < 0.1 * a
    assert (r.N / 2 - N1) == pytest.approx(n_pred - N1, rel=3e-2)
    assert r.N < 2 * N1


# ----------------------------------------------------------------------------------------------------------------
# strip data


def test_gap_from_strips_builds_the_gap():
    s = np.linspace(-3e-3, 3e-3, 13)
    g = -2e-5 + 40.0 * s**2 + 1e-3 * s
    A = 1.0 + 0.1 * s
    grid = gap_from_strips(s, g, A, 4e-3, 10)
    assert grid.h.shape == (10, 13)
    assert grid.delta_rigid == pytest.approx(-g.min())
    assert np.allclose(grid.x, -4e-3 + (np.arange(10) + 0.5) * 0.8e-3)
    assert np.array_equal(grid.y, s)
    assert np.allclose(grid.h, g[None, :] - g.min() + A[None, :] * grid.x[:, None] ** 2, rtol=0, atol=1e-18)
    assert grid.h.min() >= 0.0
    with pytest.raises(ValueError, match="uniformly"):
        gap_from_strips(s**3, g, A, 4e-3, 10)
    with pytest.raises(ValueError, match="A"):
        gap_from_strips(s, g, -A, 4e-3, 10)
    with pytest.raises(ValueError, match="same shape"):
        gap_from_strips(s, g[:-1], A, 4e-3, 10)
    with pytest.raises(ValueError, match="x_half"):
        gap_from_strips(s, g, A, 0.0, 10)


@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0])
def test_strip_data_of_an_elliptic_gap_reproduce_hertz(ratio):
    """g(s) = -delta + B s^2 and A constant is the Hertz gap pressed by delta. Wheel-like numbers: A = 1.1 /m (R 0.46
    m). With 64 strips across the rigid overlap and 64 cells along x: load, p_max within 2e-3, the
    per-strip half-length within a cell."""
    A0, delta = 1.1, 0.1e-3
    B0 = A0 / ratio
    a, b, N, p0 = hertz_oracle(A0, B0, delta, E_STAR)
    b_rigid = np.sqrt(delta / B0)
    s = centred_axis(1.3 * b_rigid, 84)  # about 64 strips inside the overlap, the rest cropped
    g = -delta + B0 * s**2
    r = solve_given_rigid_penetration(s, g, np.full_like(s, A0), E_STAR, nx=64)
    # the approach is measured from the deepest strip centre (s = +-dy/2 here, not 0): the same physical problem
    assert r.delta == -g.min()
    assert not r.touches_boundary
    assert r.y.size < s.size  # cropped to the overlap
    assert r.N == pytest.approx(N, rel=2e-3)
    assert r.p_max == pytest.approx(p0, rel=2e-3)
    assert abs(0.5 * (r.y_max - r.y_min + r.dy) - b) <= r.dy
    inner = np.abs(r.y) < 0.9 * b
    assert np.max(np.abs(r.half_length[inner] - a * np.sqrt(1 - (r.y[inner] / b) ** 2))) <= r.dx
    assert r.x_c == pytest.approx(0.0, abs=1e-9 * a) and r.y_c == pytest.approx(0.0, abs=1e-9 * b)


def test_rigid_penetration_of_two_wells_gives_two_patches_and_no_overlap_none():
    """A tread-like well and a smaller flange-root-like well 12 mm apart: two patches, the deeper one carrying more
    load; the lateral position of each patch's pressure centre lies inside its well. Without overlap: no contact."""
    s = centred_axis(12e-3, 120)
    g = np.minimum(-0.08e-3 + 2.0 * (s + 6e-3) ** 2, -0.05e-3 + 8.0 * (s - 6e-3) ** 2)
    A = np.full_like(s, 1.1)
    r = solve_given_rigid_penetration(s, g, A, E_STAR, nx=48)
    assert len(r.patches) == 2
    big, small = r.patches
    assert big.N > small.N > 0.0
    assert abs(big.y_c + 6e-3) < 1e-3 and abs(small.y_c - 6e-3) < 1e-3
    assert sum(p.N for p in r.patches) == pytest.approx(r.N, rel=1e-12)
    assert np.isfinite(r.strip_x_c[r.half_length > 0]).all()
    r0 = solve_given_rigid_penetration(s, g + 1e-3, A, E_STAR, nx=16)
    assert r0.N == 0.0 and r0.patches == ()


@pytest.mark.slow
def test_200_grid_solves_in_seconds(capsys):
    """Not a performance assertion: solves a 200 x 200 Hertz case and prints the time (2-8 s on the shared
    2-core machine, 80-100 iterations)."""
    A, B, delta = 25.0, 10.0, 20e-6
    x, y, h = hertz_grid(A, B, delta, 200)
    t0 = time.perf_counter()
    r = solve_normal_contact(h, x, y, E_STAR, delta=delta)
    dt = time.perf_counter() - t0
    _, _, N, p0 = hertz_oracle(A, B, delta, E_STAR)
    with capsys.disabled():
        print(f"\n200x200 half-space solve: {dt:.2f} s, {r.iterations} iterations, load error {r.N / N - 1:+.2e}, "
              f"p_max error {r.p_max / p0 - 1:+.2e}")
    assert r.N == pytest.approx(N, rel=1e-4)


def test_strips_given_load_matches_hertz_and_the_rigid_penetration_solve():
    """Load control on strip data: the Hertz load gives the Hertz approach (measured 1e-4 at 64 x ~64 cells) and the
    load of a rigid-penetration solve gives back its approach; the grid window is found from a poor first guess."""
    A0, B0, delta = 1.1, 3.0, 0.05e-3
    _, _, N, p0 = hertz_oracle(A0, B0, delta, E_STAR)
    s = centred_axis(1.5 * np.sqrt(delta / B0), 96)
    g = -delta + B0 * s**2
    A = np.full_like(s, A0)
    r = solve_strips_given_load(s, g, A, E_STAR, N, nx=64)
    h_shift = -(g.min() + delta)  # the deepest strip is at s = +-ds/2: delta is measured from there
    assert r.delta + h_shift == pytest.approx(delta, rel=1e-3)
    assert r.N == pytest.approx(N, rel=1e-12)
    assert r.p_max == pytest.approx(p0, rel=2e-3)
    assert not r.touches_boundary
    # the final grid holds the rigid overlap window at the solved approach, and is at most 1.25 times longer
    h0 = g - g.min()
    x_need = 1.05 * np.sqrt(np.maximum(r.delta - h0, 0.0) / A0).max()
    assert x_need <= r.x[-1] + 0.5 * r.dx <= 1.25 * x_need
    r_d = solve_given_rigid_penetration(s, g, A, E_STAR, nx=64)
    r_n = solve_strips_given_load(s, g, A, E_STAR, r_d.N, nx=64)
    assert r_n.delta == pytest.approx(r_d.delta, rel=2e-3)  # grids differ (window of the first solve), so 1e-3
    with pytest.raises(ValueError, match="extend s"):
        solve_strips_given_load(s, g, A, E_STAR, 20 * N, nx=32)
    with pytest.raises(ValueError, match="load"):
        solve_strips_given_load(s, g, A, E_STAR, -1.0)
