"""Mid-step sampling of the frozen contact loads (vehicle_mbs.simulation module doc, ``solver.contact_sampling``).

Oracles: the exact rotation at constant angular velocity (scipy's matrix exponential) for the pose prediction;
for the dynamics, the converged flange-contact statistics of a 0.1 ms run against which the start-sampled
scheme at 0.25 ms is known to fail (its h/2 lag drives the leading wheelset's roll oscillation).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from vehicle_mbs import _prestep_nb
from vehicle_mbs.simulation import advance_pose

finite = st.floats(-60.0, 60.0, allow_nan=False)


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=21, max_size=21), st.integers(0, 2**31 - 1), st.floats(0.0, 5e-3))
def test_advance_pose_is_the_exact_constant_rate_motion(vals, seed, tau):
    x = np.array(vals).reshape(7, 3)
    rng = np.random.default_rng(seed)
    p, v, w = x, rng.normal(0, 20, (7, 3)), x[::-1] * rng.uniform(0, 2)
    if seed % 5 == 0:
        w[0] = 0.0  # zero rate: the identity
    A = Rotation.random(7, random_state=seed).as_matrix()
    A_T = Rotation.random(7, random_state=seed + 1).as_matrix()
    s = rng.uniform(0, 1000, 7)
    p_c, A_c, s_c = advance_pose(p, A, v, w, A_T, s, tau)
    for k in range(7):
        np.testing.assert_allclose(A_c[k], expm(_skew(w[k]) * tau) @ A[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(A_c[k] @ A_c[k].T, np.eye(3), rtol=0, atol=1e-12)
    np.testing.assert_allclose(p_c, p + tau * v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s_c, s + tau * np.einsum("ni,ni->n", A_T[:, :, 0], v), rtol=0, atol=1e-9)
    # the kernel (compiled when numba is there; its Python source always) agrees with the numpy reference
    kernels = [_prestep_nb.advance_pose]
    if hasattr(_prestep_nb.advance_pose, "py_func"):
        kernels.append(_prestep_nb.advance_pose.py_func)
    for kern in kernels:
        out = np.empty((7, 3)), np.empty((7, 3, 3)), np.empty(7)
        kern(p, A, v, w, A_T, s, tau, *out)
        for a, b in zip(out, (p_c, A_c, s_c)):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-12)


def test_mid_step_rates_predict_the_mean_position_and_the_mid_step_axle():
    """Constant accelerations: the predicted position is the mean of p + v t + a t^2/2 over the step (exact), and
    on a wheelset spinning at w_s about its axle while its frame yaws at Omega (A(t) = Rz(Omega t) A0 Ry(w_s t),
    the steady curve) the predicted axle direction is the one at mid-step to O(h^3); the constant-rate prediction
    misses it by Omega w_s h^2/8 (the spin x yaw term)."""
    from vehicle_mbs.step_forces import mid_step_rates

    h, Om, ws = 5e-4, 16.7 / 300.0, 16.7 / 0.43
    rng = np.random.default_rng(1)
    p0, a = rng.normal(size=(1, 3)), rng.normal(0, 3, (1, 3))
    A0 = Rotation.random(random_state=2).as_matrix()

    def pose(t):
        return expm(_skew([0, 0, Om * t])) @ A0 @ expm(_skew([0, ws * t, 0]))

    def omega(t):   # W: the yaw rate plus the spin about the current axle
        return np.array([0, 0, Om]) + ws * pose(t)[:, 1]

    v0 = rng.normal(0, 20, (1, 3))
    w0, w_prev = omega(0.0)[None], omega(-h)[None]
    v_prev = v0 - a * h
    A_T, s = np.eye(3)[None], np.zeros(1)
    v_e, w_e = mid_step_rates(v0, w0, (v_prev, w_prev))
    p_c, A_c, _ = advance_pose(p0, A0[None], v_e, w_e, A_T, s, 0.5 * h)
    tt = np.linspace(0.0, h, 20001)
    p_mean = np.trapezoid(p0 + v0 * tt[:, None] + 0.5 * a * tt[:, None] ** 2, tt, axis=0) / h
    np.testing.assert_allclose(p_c[0], p_mean, rtol=0, atol=1e-13)
    axle_mid = pose(0.5 * h)[:, 1]
    err = np.abs(A_c[0][:, 1] - axle_mid).max()
    assert err < 1e-9, err      # O(h^3): 1e-10 here, against 7e-8 for the constant-rate prediction
    _, A_c0, _ = advance_pose(p0, A0[None], v0, w0, A_T, s, 0.5 * h)    # constant rates
    err0 = np.linalg.norm(A_c0[0][:, 1] - axle_mid)
    assert err0 == pytest.approx(Om * ws * h**2 / 8, rel=0.03)
    assert mid_step_rates(v0, w0, None) == (v0, w0)


def _flange_run(dt: float, sampling: str, T: float = 1.2):
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.simulation import VehicleSimulation

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    cfg = load_vehicle_config("manchester_passenger_iberian", {
        "run": {"s_start": 300.0}, "solver": {"dt": dt, "settle_time": 1.0, "contact_sampling": sampling,
                                              # every step recorded: the percentiles of the instantaneous
                                              # values (records of N steps are N-step means)
                                              "record_every": 1}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(T)
    r = sim.results()
    late = r["t"] > 0.5
    # the leading wheelset's outer (left, R = 300 m right curve) wheel, in sustained flange contact
    return np.percentile(r["wheels"]["Q"][late, 0], [1, 50, 99]), np.percentile(r["wheels"]["Y"][late, 0], [1, 50, 99])


@pytest.fixture(scope="module")
def converged():
    return _flange_run(1e-4, "midpoint")


@pytest.mark.parametrize("sampling, ok", [("midpoint", True), ("start", False)])
def test_flange_contact_statistics_at_quarter_millisecond(converged, sampling, ok):
    """In the R = 300 m curve the outer wheel of the leading wheelset is in flange contact: the 1/50/99 %
    percentiles of its Q and Y at dt = 0.25 ms with mid-step sampling agree with the 0.1 ms run within 10 %
    (and 2.5 kN); sampled at the step start they do not (Y 1 % percentile ~11 kN instead of ~27 kN)."""
    Qr, Yr = converged
    Q, Y = _flange_run(2.5e-4, sampling)
    err = max(float(np.max(np.abs(Q - Qr) / (0.1 * np.abs(Qr) + 2.5e3))),
              float(np.max(np.abs(Y - Yr) / (0.1 * np.abs(Yr) + 2.5e3))))
    assert (err <= 1.0) == ok, (sampling, Q, Qr, Y, Yr)
