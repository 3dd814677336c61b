"""Pure algebra of the exchange (hypothesis): interpolation fields reproduce linear fields exactly and samples
bitwise; the accelerators solve linear fixed-point problems (IQN-ILS in at most n + 1 iterations, the secant
property of a quasi-Newton method on an n-dimensional affine map)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.accel import IQNILS, Aitken
from cosim.errors import CosimError
from cosim.fields import LoadField, RailStateField
from cosim.signals import ContactLoads, RailStates

coef = st.floats(-10, 10, allow_nan=False)


def _linear_sample(t, a, b, c, side, s):
    """u = a + b s + c t in every component (du = c), at stations s of sides side."""
    u = (a + b * s + c * t)[:, None] * np.ones(3)
    du = np.full((s.size, 3), c)
    return RailStates(t, side, s, u, 0.5 * u, du, 0.5 * du)


@settings(max_examples=80, deadline=None)
@given(a=coef, b=coef, c=coef, t0=st.floats(0, 1), h=st.floats(1e-4, 1e-2), w=st.floats(0, 2),
       q=st.floats(0, 1))
def test_rail_field_is_exact_for_fields_linear_in_s_and_t(a, b, c, t0, h, w, q):
    side = np.array([0] * 5 + [1] * 5)
    s = np.concatenate([np.linspace(10, 11, 5), np.linspace(10.2, 11.2, 5)])
    f = RailStateField(_linear_sample(t0, a, b, c, side, s), _linear_sample(t0 + h, a, b, c, side, s + 0.05))
    sq = np.array([10.05 + q * 0.9, 10.25 + q * 0.9])
    t = t0 + w * h  # interpolation (w <= 1) and linear extrapolation (w > 1)
    u, th, du, dth = f.at([0, 1], sq, t)
    exact = a + b * sq + c * t
    np.testing.assert_allclose(u[:, 2], exact, atol=1e-9 * (1 + abs(a) + abs(b) * 12 + abs(c) * 3))
    np.testing.assert_allclose(th, 0.5 * u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(du[:, 0], c, atol=1e-9 * (1 + abs(c)))


def test_rail_field_refuses_queries_outside_the_stations():
    side, s = np.zeros(3, int), np.array([1.0, 2.0, 3.0])
    f = RailStateField(None, _linear_sample(0.0, 0, 1, 0, side, s))
    with pytest.raises(CosimError, match="widen the station window"):
        f.at([0], [3.5], 0.0)
    with pytest.raises(CosimError, match="no station"):
        f.at([1], [2.0], 0.0)
    assert RailStateField(None, _linear_sample(0.0, 0, 1, 0, side, s), clamp=True).at([0], [3.5], 0.0)[0][0, 0] == 3.0


@settings(max_examples=60, deadline=None)
@given(m=st.integers(2, 6), seed=st.integers(0, 2**16), w=st.floats(0, 1))
def test_load_field_returns_samples_bitwise_and_blends_between(m, seed, w):
    rng = np.random.default_rng(seed)
    n = 4
    t = np.cumsum(rng.uniform(1e-4, 1e-3, m))
    L = ContactLoads(t, [0, 0, 1, 1], [0, 0, 1, 1], rng.normal(size=(m, n)), rng.normal(size=(m, n, 3)),
                     rng.normal(size=(m, n, 3)), np.ones((m, n), bool))
    fld = LoadField(L, "constant")
    for i in range(m):
        s, p, f, a = fld.arrays_at(float(t[i]))
        assert f.tobytes() == L.f_W[i].tobytes() and p.tobytes() == L.p_contact_W[i].tobytes()
    i = int(rng.integers(0, m - 1))
    tq = t[i] + w * (t[i + 1] - t[i])
    f = fld.arrays_at(tq)[2]
    wt = (tq - t[i]) / (t[i + 1] - t[i])
    np.testing.assert_allclose(f, (1 - wt) * L.f_W[i] + wt * L.f_W[i + 1], rtol=1e-12, atol=1e-12)
    assert fld.arrays_at(t[-1] + 1.0)[2].tobytes() == L.f_W[-1].tobytes()  # held after the last sample


def test_load_field_keeps_the_position_of_the_point_that_is_active():
    L = ContactLoads([0.0, 1.0], [0], [0], [[5.0], [0.0]], [[[1.0, 2.0, 3.0]], [[0.0, 0.0, 0.0]]],
                     [[[0.0, 0.0, -10.0]], [[0.0, 0.0, 0.0]]], [[True], [False]])
    s, p, f, a = LoadField(L).arrays_at(0.25)
    assert s[0] == 5.0 and p[0].tolist() == [1.0, 2.0, 3.0] and f[0, 2] == -7.5 and a[0]


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_iqn_ils_solves_an_affine_fixed_point_in_n_plus_one_iterations(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A *= 1.5 / max(np.abs(np.linalg.eigvals(A)).max(), 1e-12)  # spectral radius 1.5: plain iteration diverges
    b = rng.normal(size=n)
    x_star = np.linalg.solve(np.eye(n) - A, b)
    acc = IQNILS(omega0=0.1)
    acc.new_step()
    x = np.zeros(n)
    for _ in range(n + 2):
        x = acc.update(x, A @ x + b)
    assert np.linalg.norm(x - x_star) <= 1e-6 * (1 + np.linalg.norm(x_star))


def test_aitken_converges_on_a_scalar_problem_where_plain_iteration_diverges():
    acc = Aitken(omega0=0.1)
    acc.new_step()
    x = 0.0
    for _ in range(6):
        x = acc.update(np.array([x]), np.array([-2.0 * x + 3.0]))[0]
    assert x == pytest.approx(1.0, abs=1e-12)  # x = -2x + 3


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**16), w=st.floats(-0.2, 1.5), clamp=st.booleans(),
       extrap=st.sampled_from(["linear", "constant"]))
def test_one_point_query_is_bitwise_the_vectorized_one(seed, w, clamp, extrap):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 12))
    side = np.repeat([0, 1], k)
    s = np.concatenate([np.sort(rng.uniform(0, 5, k)), np.sort(rng.uniform(0, 5, k))])
    mk = lambda t: RailStates(t, side, s, *(rng.normal(size=(2 * k, 3)) for _ in range(4)))  # noqa: E731
    fld = RailStateField(mk(0.0), mk(1e-4), extrap, clamp=clamp)
    t = w * 1e-4
    for sd in (0, 1):
        lo, hi = s[side == sd].min(), s[side == sd].max()
        for q in (lo, hi, 0.5 * (lo + hi), lo + 0.3 * (hi - lo)) + ((lo - 0.1, hi + 0.1) if clamp else ()):
            v = np.stack(fld.at([sd], [q], t))[:, 0]
            assert fld.at_one(sd, q, t).tobytes() == v.tobytes()
    if not clamp:
        with pytest.raises(CosimError, match="outside"):
            fld.at_one(0, s[side == 0].max() + 1.0, t)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**16), w=st.floats(-0.2, 1.5), clamp=st.booleans(),
       extrap=st.sampled_from(["linear", "constant"]), single=st.booleans(), fast=st.booleans())
def test_per_rail_query_is_bitwise_the_one_point_one(seed, w, clamp, extrap, single, fast):
    """RailStateField.at_side (the vehicle's per-rail query; compiled loop or numpy) = at_one point by point."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 12))
    side = np.repeat([0, 1], k)
    s = np.concatenate([np.sort(rng.uniform(0, 5, k)), np.sort(rng.uniform(0, 5, k))])
    mk = lambda t: RailStates(t, side, s, *(rng.normal(size=(2 * k, 3)) for _ in range(4)))  # noqa: E731
    fld = RailStateField(None if single else mk(0.0), mk(1e-4), extrap, clamp=clamp)
    fld._b.fast = fast
    t = w * 1e-4
    for sd in (0, 1):
        lo, hi = s[side == sd].min(), s[side == sd].max()
        q = np.concatenate([[lo, hi], rng.uniform(lo, hi, 5)] + ([[lo - 0.1, hi + 0.1]] if clamp else []))
        v = fld.at_side(sd, q, t)
        ref = np.stack([fld.at_one(sd, x, t) for x in q], axis=1)
        assert v.tobytes() == ref.tobytes()
    if not clamp:
        with pytest.raises(CosimError, match="outside"):
            fld.at_side(0, np.array([lo, s[side == 0].max() + 1.0]), t)
