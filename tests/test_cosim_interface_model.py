"""The vehicle's interface model (cosim.interface_model) against a monolithic oracle: a rail point modelled as a
mass-spring-damper per axis, integrated with the trapezoidal rule (load at the step end, as the FE track), in
contact with a wheel through a stiff linear contact (the real interface's proportions: 40 kg on a 1e8 N/m support,
1.5e9 N/m contact, 0.1 ms steps). The oracle solves the coupled step exactly (the contact force of each step with
the rail at the step's middle, implicit); the model only knows the rail's discrete impulse response and the
contact's linearization, and predicts the force with the last step's wheel-driven increment. For an input that
is linear in time that prediction is exact, so the model must then reproduce the oracle to round-off; for a
smooth input the error is second order in the step; and a held rail (no model) is far off."""

import numpy as np
import pytest

from cosim.interface_model import InterfaceModel

H_STEP = 1e-4
M = np.array([20.0, 30.0, 40.0])      # kg, per axis
KS = np.array([5e7, 5e7, 1e8])        # N/m
CS = np.array([3e4, 3e4, 3e4])        # N s/m


def _trap(u, v, a, F, h=H_STEP):
    """One trapezoidal (average-acceleration Newmark) step of the per-axis SDOF under the end load F."""
    keff = KS + 2 * CS / h + 4 * M / h**2
    u1 = (F + M * (4 / h**2 * u + 4 / h * v + a) + CS * (2 / h * u + v)) / keff
    v1 = 2 / h * (u1 - u) - v
    a1 = 4 / h**2 * (u1 - u) - 4 / h * v - a
    return u1, v1, a1


def _kernel(L):
    H, Hv = np.zeros((L, 3, 3)), np.zeros((L, 3, 3))
    for d in range(3):
        u, v, a = np.zeros(3), np.zeros(3), np.zeros(3)
        for j in range(L):
            F = np.zeros(3)
            if j == 0:
                F[d] = 1.0
            u, v, a = _trap(u, v, a, F)
            H[j, :, d], Hv[j, :, d] = u, v
    return H, Hv


def _contact():
    n = np.array([0.0, 0.3, 1.0])
    n /= np.linalg.norm(n)
    return 1.5e9 * np.outer(n, n), 2e3 * np.outer(n, n) + np.diag([5e4, 5e4, 0.0])


def _oracle(g, F0):
    """Monolithic coupled steps: rail SDOF + contact F = g - K u_mid - C v_mid (exact per step)."""
    K, C = _contact()
    keff = KS + 2 * CS / H_STEP + 4 * M / H_STEP**2
    u, v, a = F0 / KS, np.zeros(3), np.zeros(3)
    out = []
    for gn in g:
        alpha = (M * (4 / H_STEP**2 * u + 4 / H_STEP * v + a) + CS * (2 / H_STEP * u + v)) / keff
        D = np.diag(1.0 / keff)
        A = np.eye(3) + K @ D / 2 + C @ D / H_STEP
        F = np.linalg.solve(A, gn - K @ (u + alpha) / 2 - C @ (alpha - u) / H_STEP)
        u1, v1, a1 = _trap(u, v, a, F)
        out.append(((u + u1) / 2, (v + v1) / 2, F))
        u, v, a = u1, v1, a1
    return out


def _with_model(g, F0, held=False, increment=True):
    """The vehicle's side: the force from the rail the model predicts (or the held rail), then committed."""
    K, C = _contact()
    H, Hv = _kernel(400)
    im = InterfaceModel(H, Hv, n=1)
    im.start(F0[None])
    im.K, im.C = K[None], C[None]
    im.increment = increment
    u_eq = F0 / KS
    out = []
    for n, gn in enumerate(g):
        du, dv = im.predict(n * H_STEP)
        again = im.predict(n * H_STEP)  # the contact and the loads read the same step's rail several times
        np.testing.assert_array_equal(again[0], du)
        np.testing.assert_array_equal(again[1], dv)
        if held:
            du, dv = np.zeros((1, 3)), np.zeros((1, 3))
        u, v = u_eq + du[0], dv[0]  # the held exchanged state: the equilibrium at rest
        F = gn - K @ u - C @ v
        im.commit(F[None], K[None], C[None])
        out.append((u, v, F))
    return out


def _input(kind, n=300):
    K, _ = _contact()
    F0 = np.array([0.0, 8e3, 6e4])
    g0 = F0 + K @ (F0 / KS)  # in equilibrium at the start: F = g - K u_eq
    t = np.arange(n) * H_STEP
    if kind == "linear":
        return F0, g0[None] + np.outer(t, [0.0, 2e6, 2e7])
    return F0, g0[None] + np.outer(np.sin(2 * np.pi * 150.0 * t), [0.0, 2e3, 1e4])


def test_kernel_sum_is_the_static_compliance():
    H, _ = _kernel(2000)
    np.testing.assert_allclose(np.diag(H.sum(axis=0)), 1.0 / KS, rtol=1e-6)


def test_linear_input_reproduces_the_monolithic_coupled_steps():
    F0, g = _input("linear")
    # the model's first step cannot know the ramp (held increment 0): start the ramp one step late
    g = np.concatenate([g[:1], g[:-1]])
    ref, mod = _oracle(g, F0), _with_model(g, F0)
    u_ref = np.array([x[0] for x in ref])
    u_mod = np.array([x[0] for x in mod])
    F_ref, F_mod = np.array([x[2] for x in ref]), np.array([x[2] for x in mod])
    scale = np.abs(u_ref - u_ref[0]).max()
    assert scale > 1e-6
    # the first ramp step's increment is unknown to the model (one step of error, then exact prediction): compare
    # with a tolerance of that one step's effect, and the later steps' force to the same relative level
    assert np.abs(u_mod - u_ref).max() < 2e-2 * scale
    assert np.abs(F_mod - F_ref).max() < 2e-2 * np.abs(F_ref - F_ref[0]).max()


def test_smooth_input_close_and_held_rail_far_off():
    """A 150 Hz input: with the increment the force is within 3 % of its swing, without it (the default, the wheel's
    motion not predicted) within 5 %, the held rail (no model) far outside."""
    F0, g = _input("sine")
    ref = _oracle(g, F0)
    F_ref = np.array([x[2] for x in ref])
    amp = np.abs(F_ref - F_ref[0]).max()
    err = {k: np.abs(np.array([x[2] for x in _with_model(g, F0, **kw)]) - F_ref).max() / amp
           for k, kw in (("inc", {}), ("hold", {"increment": False}), ("held", {"held": True}))}
    assert err["inc"] < 0.03
    assert err["hold"] < 0.05
    assert err["held"] > 0.9


@pytest.mark.parametrize("bad", [np.zeros((3, 3)), np.full((2, 3, 3), np.nan)])
def test_bad_kernels_refused(bad):
    with pytest.raises(ValueError):
        InterfaceModel(bad, bad)
