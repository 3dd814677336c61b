"""Newmark trapezoidal rule and solver backends (oracles: exact discrete solution of the trapezoidal rule,
analytic SDOF response, exact energy balance, dense linear algebra)."""

import numpy as np
import pytest
import scipy.sparse as sp

from track_fe.dynamics.newmark import Newmark, NewmarkState, energy, frequency_error, initial_acceleration, static_solve
from track_fe.model import solvers


def _random_spd(n, rng, density=0.05):
    B = sp.random(n, n, density=density, random_state=rng, format="csr")
    return (B @ B.T + sp.eye(n) * n * 0.1).tocsr()


def _chain(n):
    """A fixed-free spring-mass chain: M = I (kg), K tridiagonal (N/m)."""
    K = sp.diags([2 * np.ones(n), -np.ones(n - 1), -np.ones(n - 1)], [0, 1, -1], format="csr") * 1e4
    K = K.tolil()
    K[n - 1, n - 1] = 1e4
    return sp.eye(n, format="csr"), K.tocsr()


@pytest.mark.parametrize("backend", solvers.available_backends())
def test_backend_solves_spd(backend):
    rng = np.random.default_rng(4)
    A = _random_spd(200, rng)
    b = rng.normal(size=200)
    f = solvers.factorize(A, backend)
    x = f(b)
    assert np.allclose(x, np.linalg.solve(A.toarray(), b), rtol=1e-10, atol=1e-12)
    X = f(np.column_stack([b, -2 * b]))
    assert np.allclose(X[:, 1], -2 * x, rtol=1e-10, atol=1e-12)
    assert f.factor_nnz >= 200 and f.solve_traffic_bytes > 0 and f.name == backend


def test_fallback_when_no_optional_backend(monkeypatch):
    monkeypatch.setattr(solvers, "_AVAILABLE", {n: n == "splu" for n in solvers.BACKENDS})
    assert solvers.available_backends() == ["splu"]
    A = _random_spd(50, np.random.default_rng(0))
    assert solvers.factorize(A, "auto").name == "splu"
    with pytest.raises(ImportError):
        solvers.factorize(A, "pardiso")


def test_unknown_backend_rejected():
    with pytest.raises(ValueError, match="unknown solver backend"):
        solvers.factorize(sp.eye(3, format="csr"), "magic")


def test_trapezoidal_sdof_is_exactly_cos_of_num_frequency():
    """For u0 = 1, v0 = 0 the trapezoidal rule gives u_n = cos(n omega_num dt), omega_num dt = 2 atan(omega dt/2)."""
    w, dt = 2 * np.pi * 50.0, 2e-3
    integ = Newmark(sp.eye(1), None, sp.eye(1) * w**2, dt)
    s = integ.initial_state(np.zeros(1), u0=np.ones(1))
    th = (1 + frequency_error(w, dt)) * w * dt
    assert np.isclose(th, 2 * np.arctan(w * dt / 2))
    for n in range(1, 200):
        s = integ.step(s, np.zeros(1))
        assert abs(s.u[0] - np.cos(n * th)) < 1e-11
    assert frequency_error(1.0, 0.35) == pytest.approx(-0.01, abs=2e-4)


def test_second_order_convergence_damped_forced_sdof():
    m, k, c = 2.0, 8.0e4, 40.0
    F0, W = 100.0, 150.0
    wn = np.sqrt(k / m)
    z = c / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - z**2)
    # exact response from rest to F0 sin(W t)
    H = F0 / (k - m * W**2 + 1j * c * W)
    Xp = lambda t: np.imag(H * np.exp(1j * W * t))  # noqa: E731
    Vp = lambda t: np.imag(1j * W * H * np.exp(1j * W * t))  # noqa: E731
    A0 = -Xp(0.0)
    B0 = (-Vp(0.0) + z * wn * A0) / wd

    def exact(t):
        return np.exp(-z * wn * t) * (A0 * np.cos(wd * t) + B0 * np.sin(wd * t)) + Xp(t)

    T = 0.2
    errs = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        integ = Newmark(sp.eye(1) * m, sp.eye(1) * c, sp.eye(1) * k, dt, solver="splu")
        s = integ.initial_state(np.zeros(1))
        err = 0.0
        for n in range(1, int(round(T / dt)) + 1):
            s = integ.step(s, np.array([F0 * np.sin(W * n * dt)]))
            err = max(err, abs(s.u[0] - exact(n * dt)))
        errs.append(err)
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(rates - 2.0) < 0.15), (errs, rates)


def test_energy_conservation_and_balance():
    M, K = _chain(30)
    rng = np.random.default_rng(5)
    integ = Newmark(M, None, K, 1e-3)
    s = NewmarkState(0.0, rng.normal(size=30) * 1e-3, rng.normal(size=30) * 1e-2, np.zeros(30))
    s = NewmarkState(0.0, s.u, s.v, initial_acceleration(M, None, K, s.u, s.v, np.zeros(30)))
    E0 = energy(M, K, s)
    for _ in range(2000):
        s = integ.step(s, np.zeros(30))
    assert abs(energy(M, K, s) - E0) < 1e-12 * E0
    # forced: energy change = trapezoidal work sum (f_n + f_{n+1})/2 . (u_{n+1} - u_n), exactly
    s = NewmarkState.zeros(30)
    f_old = np.zeros(30)
    work = 0.0
    for n in range(1, 500):
        f = np.sin(0.02 * n) * np.linspace(1, 2, 30)
        s1 = integ.step(s, f)
        work += 0.5 * (f_old + f) @ (s1.u - s.u)
        s, f_old = s1, f
    assert abs(energy(M, K, s) - work) < 1e-10 * abs(work)


def test_step_is_pure_and_model_signature():
    M, K = _chain(5)

    class Model:
        pass

    model = Model()
    model.M, model.C, model.K = M, 0.01 * K, K
    integ = Newmark(model, 1e-3)
    s0 = NewmarkState.zeros(5)
    f = np.ones(5)
    s1 = integ.step(s0, f)
    assert np.all(s0.u == 0) and s1.t == pytest.approx(1e-3)
    assert np.allclose(integ.step(s0, f).u, s1.u)
    with pytest.raises(ValueError):
        Newmark(M, None, K, -1.0)


def test_static_solve():
    M, K = _chain(10)
    f = np.zeros(10)
    f[-1] = 1e4
    u = static_solve(K, f)
    # fixed-free chain of unit springs 1e4 N/m under tip load 1e4 N: u_i = i + 1 (m)
    assert np.allclose(u, np.arange(1, 11))
    # long-time damped response converges to the static solution
    integ = Newmark(M, 50.0 * M, K, 5e-3)
    s = NewmarkState.zeros(10)
    for _ in range(4000):
        s = integ.step(s, f)
    assert np.allclose(s.u, u, rtol=1e-6)
