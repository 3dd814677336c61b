"""Normal force with hysteresis damping (paper eq. 16, contact/normal.py).

Oracle: a mass striking the Hertz spring-damper at v0 (1-DOF impact integrated with scipy's solve_ivp) must rebound
at e * v0 for the Lankarani-Nikravesh law (their derivation assumes e close to 1; checked for e >= 0.9 within 2 %),
e = 1 must be conservative, and the printed factor 3(1-e)/4 of the paper must behave as restitution sqrt(e) (the
reason it is not the default). Plus: no tensile force, zero without interference, never NaN.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from contact.normal import NormalContactParams, hysteresis_factor, impact_velocity, normal_force
from railcore.strict import ConfigError, from_mapping


def _rebound_ratio(e, law, v0=0.4, K=1.0e10, m=600.0):
    p = NormalContactParams(restitution=e, law=law, v_ref=1e-6)
    vi = np.array([v0])

    def rhs(t, y):
        return [y[1], -normal_force(np.array([y[0]]), np.array([y[1]]), K, p, v_impact=vi)[0] / m]

    def separated(t, y):
        return y[0]

    separated.terminal = True
    separated.direction = -1
    sol = solve_ivp(rhs, [0.0, 1.0], [1e-13, v0], events=separated, rtol=1e-10, atol=1e-15, max_step=2e-5)
    assert sol.status == 1, "no separation"
    return -sol.y_events[0][0][1] / v0


# Lankarani-Nikravesh and Hunt-Crossley are derived for e close to 1: the rebound ratio misses e by O((1 - e)^2).
# Measured (2026-12-21): LN 0.9 / 0.95 / 0.99 -> +1.46 % / +0.37 % / +0.015 % (1.46 (1 - e)^2); HC +1.00 % /
# +0.25 % / +0.010 %. The bound 2 (1 - e)^2 (+ 2e-5 for the integration) is below the e vs sqrt(e) difference
# (sqrt(0.99) / 0.99 - 1 = 0.5 %) at every e, so a factor that behaves as sqrt(e) (the printed paper's, below)
# fails it: at e = 0.99 the former 2 % tolerance let it pass.
def _restitution_bound(e):
    return 2.0 * (1.0 - e) ** 2 + 2e-5


@pytest.mark.parametrize("e", [0.9, 0.95, 0.99])
def test_lankarani_nikravesh_reproduces_restitution(e):
    r = _rebound_ratio(e, "lankarani_nikravesh")
    assert abs(r / e - 1.0) < _restitution_bound(e)
    assert abs(r / e - 1.0) < 0.5 * abs(np.sqrt(e) / e - 1.0)  # e, not sqrt(e)


def test_elastic_impact_is_conservative():
    assert _rebound_ratio(1.0, "lankarani_nikravesh") == pytest.approx(1.0, abs=1e-6)


def test_printed_paper_factor_behaves_as_sqrt_e():
    # 3(1-e)/4 = 3(1-e'^2)/4 with e' = sqrt(e): it under-damps, the rebound is ~sqrt(e), not e
    assert hysteresis_factor(0.81, "paper") == pytest.approx(hysteresis_factor(0.9, "lankarani_nikravesh"))
    r = _rebound_ratio(0.9, "paper")
    assert r == pytest.approx(np.sqrt(0.9), rel=0.01)
    assert r > 0.9 + 0.04


@pytest.mark.parametrize("e", [0.9, 0.99])
def test_hunt_crossley_option(e):
    r = _rebound_ratio(e, "hunt_crossley")
    assert abs(r / e - 1.0) < _restitution_bound(e)


@pytest.mark.parametrize("e", [0.9, 0.99])
def test_sqrt_e_factor_fails_the_restitution_bound(e):
    """The bound above can fail: the printed paper's factor (rebound ~ sqrt(e)) is outside it at e = 0.9 and
    0.99 (by +5.8 % and +0.51 % against bounds of 2.0 % and 0.022 %)."""
    r = _rebound_ratio(e, "paper")
    assert abs(r / e - 1.0) > 2 * _restitution_bound(e)


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e-3, 1e-3), st.floats(-50.0, 50.0), st.floats(0.0, 1.0),
       st.sampled_from(["lankarani_nikravesh", "paper", "hunt_crossley"]), st.floats(0.0, 10.0))
def test_never_tensile_never_nan_zero_without_interference(delta, delta_dot, e, law, vimp):
    p = NormalContactParams(restitution=e, law=law, v_ref=0.05)
    f = normal_force(np.array([delta]), np.array([delta_dot]), 1e10, p, v_impact=np.array([vimp]))
    assert np.isfinite(f[0]) and f[0] >= 0.0
    if delta <= 0.0:
        assert f[0] == 0.0


def test_static_value_and_persistent_contact_regularization():
    p = NormalContactParams(restitution=0.8, v_ref=0.1)
    K, d = 9.0e10, 5.0e-5
    assert normal_force(np.array([d]), np.array([0.0]), K, p)[0] == pytest.approx(K * d**1.5)
    # persistent rolling: tracked impact velocity ~ 0 -> the reference velocity is v_ref, finite damping
    f = normal_force(np.array([d]), np.array([0.02]), K, p, v_impact=np.array([0.0]))[0]
    assert f == pytest.approx(K * d**1.5 * (1 + 0.75 * (1 - 0.64) * 0.02 / 0.1))
    assert hysteresis_factor(0.5, "paper") == pytest.approx(0.375)


def test_impact_velocity_tracking():
    prev = np.array([False, True, True, False])
    act = np.array([True, True, False, False])
    v = impact_velocity(prev, act, np.array([0.3, 0.5, 0.2, 0.9]), np.array([9.0, 0.4, 0.4, 0.4]))
    np.testing.assert_allclose(v, [0.3, 0.5, 0.0, 0.0])


def test_config_is_strict():
    assert from_mapping(NormalContactParams, {"restitution": 0.7}).restitution == 0.7
    with pytest.raises(ConfigError, match="restitution"):
        from_mapping(NormalContactParams, {"restitution": 1.2})
    with pytest.raises(ConfigError, match="law"):
        from_mapping(NormalContactParams, {"law": "kelvin"})
    with pytest.raises(ConfigError, match="unknown"):
        from_mapping(NormalContactParams, {"e": 0.7})
