"""scenarios.assessment on synthetic signals with known answers.

Oracles: the mean of a linear function over a window is its value at the window centre; of sin(k x) it is
sin(k c) sinc(k L / 2); quantiles of 0..N are q N (linear between order statistics); Nadal's limit is tan(g) at
mu = 0 and 1.2003 for the S1002's 70 degrees at mu = 0.36; Prud'homme's limit for a 10 t axle; a profile with
a straight 60-degree flank has a 60-degree flange angle; a wheel signal with a 2 m plateau reaches the plateau.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenarios.assessment import (
    AssessmentSettings,
    assess,
    assess_track,
    max_flange_angle,
    nadal_limit,
    prudhomme_limit,
    quantile,
    sliding_mean,
    track_shift_force,
    unloading,
)


@given(a=st.floats(-1e3, 1e3), b=st.floats(-1e3, 1e3), n=st.integers(5, 60),
       seed=st.integers(0, 2**31 - 1), window=st.floats(0.1, 3.0))
@settings(max_examples=60, deadline=None)
def test_sliding_mean_of_a_linear_signal_is_its_centre_value_on_any_sampling(a, b, n, seed, window):
    rng = np.random.default_rng(seed)
    x = np.sort(rng.uniform(0.0, 10.0, n))
    x = x[np.concatenate([[True], np.diff(x) > 1e-9])]
    if x[-1] - x[0] < window:
        c, m = sliding_mean(x, a + b * x, window, None)
        assert c.size == 0 and m.size == 0
        return
    c, m = sliding_mean(x, a + b * x, window, 0.25)
    assert c.size and c[0] == pytest.approx(x[0] + window / 2) and c[-1] <= x[-1] - window / 2 + 1e-9
    np.testing.assert_allclose(m, a + b * c, rtol=1e-9, atol=1e-9 * (1 + abs(a) + 10 * abs(b)))


def test_sliding_mean_of_a_sine_is_damped_by_the_sinc():
    k, L = 2 * np.pi / 3.0, 2.0  # 3 m wavelength
    x = np.linspace(0.0, 30.0, 30001)
    c, m = sliding_mean(x, np.sin(k * x), L, 0.5)
    exact = np.sin(k * c) * np.sin(k * L / 2) / (k * L / 2)
    np.testing.assert_allclose(m, exact, atol=2e-7)  # trapezoid error of the 1 mm sampling
    # the window's length is what makes a wavelength of L vanish
    c, m = sliding_mean(x, np.sin(np.pi * x), L, 0.5)
    np.testing.assert_allclose(m, 0.0, atol=1e-6)


def test_sliding_mean_of_several_columns_and_at_the_samples():
    x = np.linspace(0.0, 10.0, 101)
    y = np.column_stack([np.ones_like(x), 2 * x])
    c, m = sliding_mean(x, y, 2.0, None)
    np.testing.assert_allclose(c, x[(x >= 1.0 - 1e-12) & (x <= 9.0 + 1e-12)])
    np.testing.assert_allclose(m[:, 0], 1.0)
    np.testing.assert_allclose(m[:, 1], 2 * c, atol=1e-12)


def test_sliding_mean_rejects_bad_input():
    with pytest.raises(ValueError, match="increase strictly"):
        sliding_mean(np.array([0.0, 1.0, 1.0, 2.0]), np.zeros(4))
    with pytest.raises(ValueError, match="window"):
        sliding_mean(np.arange(5.0), np.zeros(5), window=-1.0)


def test_quantile_is_linear_between_order_statistics():
    v = np.random.default_rng(1).permutation(np.arange(2001.0))
    assert quantile(v, 0.9985) == pytest.approx(0.9985 * 2000)
    assert quantile(v, 0.5) == 1000.0
    assert math.isnan(quantile([], 0.9985)) and quantile([np.nan, 3.0], 0.5) == 3.0


def test_nadal_limit():
    assert nadal_limit(math.radians(70.0), 0.36) == pytest.approx(1.2003, abs=1e-4)
    assert nadal_limit(0.9, 0.0) == pytest.approx(math.tan(0.9))
    # (tan 60 - 0.4) / (1 + 0.4 tan 60) = 1.33205 / 1.69282 = 0.78688
    assert nadal_limit(math.radians(60.0), 0.4) == pytest.approx(0.78688, abs=1e-5)


def test_prudhomme_limit():
    # P = 100 kN (a 10.2 t axle): 10 + 100/3 = 43.33 kN; freight alpha 0.85
    assert prudhomme_limit(100e3) == pytest.approx(43.333e3, rel=1e-4)
    assert prudhomme_limit(100e3, 0.85) == pytest.approx(0.85 * 43.333e3, rel=1e-4)


def test_max_flange_angle_of_a_straight_flank():
    g, g2 = math.radians(60.0), math.radians(40.0)
    # flange back (rising towards the tip, not counted), tip at -65 mm / 28 mm, a 40-degree piece of 8 mm height,
    # the 60-degree flank down to the tread, the tread at 1:40
    y = [-0.070, -0.065]
    z = [0.010, 0.028]
    y.append(y[-1] + 0.008 / math.tan(g2)), z.append(z[-1] - 0.008)
    y.append(y[-1] + 0.020 / math.tan(g)), z.append(z[-1] - 0.020)
    y.append(0.03), z.append(-(0.03 - y[-2]) / 40.0)
    assert max_flange_angle(np.array(y), np.array(z)) == pytest.approx(g, rel=1e-12)


def test_track_shift_force_and_unloading():
    np.testing.assert_allclose(track_shift_force([30e3, 0.0], [10e3, 20e3]), [20e3, -20e3])
    np.testing.assert_allclose(unloading([50e3, 0.0, 60e3], 50e3), [0.0, 1.0, -0.2])


def _signals(n=4001, length=100.0):
    """4 wheelsets 2.56 m / 19 m apart along x, Q = 50 kN, Y/Q = 0.1 except the assessed features below."""
    x0 = np.linspace(0.0, length, n)
    s_ws = x0[:, None] + np.array([21.56, 19.0, 2.56, 0.0])[None, :]
    Q = np.full((n, 8), 50e3)
    YQ = np.full((n, 8), 0.1)
    return x0, s_ws, Q, YQ


def test_assess_finds_a_plateau_and_the_track_shift_force():
    _, s_ws, Q, YQ = _signals()
    # wheel 1 (wheelset 0, right): Y/Q = 0.9 on a 4 m plateau 40-44 m of its wheelset
    on = (s_ws[:, 0] >= 40.0) & (s_ws[:, 0] <= 44.0)
    YQ[on, 1] = 0.9
    Y = YQ * Q
    # wheelset 2: left pushes 50 kN more than the right on 10 m -> track shift force 50 kN (sign: left - right)
    sel = (s_ws[:, 2] >= 50.0) & (s_ws[:, 2] <= 60.0)
    Y[sel, 4] += 50e3
    # wheel 6 unloaded to 20 kN for one sample: dQ/Q0 = 0.6, Q max of wheel 7 = 80 kN for one sample
    Q[2000, 6], Q[2001, 7] = 20e3, 80e3
    Q0 = np.full(8, 50e3)
    r = assess(s_ws, Q, Y, YQ, Q0, flange_angle=math.radians(70.0), mu=0.36)
    # a 2 m window inside the 4 m plateau: its sliding mean reaches 0.9 exactly (a centre 0.5 m grid in it)
    assert r["YQ_max"] == pytest.approx(0.9, abs=1e-9) and r["YQ_wheel"] == 1
    assert r["YQ_max_w0"] == pytest.approx(0.1) and r["YQ_q"] <= r["YQ_max"]
    assert r["sumY_max"] == pytest.approx(50e3, rel=1e-9) and r["sumY_wheelset"] == 2
    # wheelset 0 on the plateau: 5 kN left - 45 kN right; wheelset 1, equal Y on both wheels: no net force
    assert r["sumY_max_ws0"] == pytest.approx(40e3, rel=1e-9)
    assert r["sumY_max_ws1"] == pytest.approx(0.0, abs=1e-6)
    assert r["sumY_limit"] == pytest.approx(10e3 + 100e3 / 3)
    assert r["Q_max"] == 80e3 and r["Q_q"] == pytest.approx(50e3)  # one sample in 4001 is above the 99.85 %
    assert r["dQ_Q0_max"] == pytest.approx(0.6)
    assert r["YQ_limit"] == pytest.approx(1.2003, abs=1e-4)


def test_assess_restricts_to_the_arc_length_range():
    _, s_ws, Q, YQ = _signals()
    YQ[:, 3] = 0.1 + 0.01 * s_ws[:, 1]  # rises along its wheelset (wheelset 1): 0.29 at 19 m ... 1.29 at 119 m
    r = assess(s_ws, Q, YQ * Q, YQ, np.full(8, 50e3), flange_angle=1.2, mu=0.3,
               settings=AssessmentSettings(s_from=30.0, s_to=60.0))
    # linear: the last window centre 1 m inside 60 m, at or before 59 m on the 0.5 m grid from 31 m
    assert r["YQ_max"] == pytest.approx(0.1 + 0.01 * 59.0, abs=1e-9) and r["YQ_wheel"] == 3


def test_assess_track_takes_absolute_maxima_and_ignores_unloaded_wheels():
    r = assess_track(np.array([[-1e-3, np.nan], [2e-4, -3e-3]]), np.array([[np.nan, np.nan]]), None,
                     np.array([5e-4, -7e-4]))
    assert r["rail_vertical_max"] == 3e-3 and math.isnan(r["rail_lateral_max"])
    assert math.isnan(r["obs_vertical_max"]) and r["obs_lateral_max"] == 7e-4
    assert all(math.isnan(r[k]) for k in ("pad_vertical_max", "ballast_lateral_max"))
    r = assess_track(spring_peaks={"pad": {"vertical": 4e4, "lateral": 5e3}, "ballast_below": {"vertical": 1e4}})
    assert (r["pad_vertical_max"], r["pad_lateral_max"], r["ballast_vertical_max"]) == (4e4, 5e3, 1e4)
    assert math.isnan(r["ballast_lateral_max"]) and math.isnan(r["rail_vertical_max"])
