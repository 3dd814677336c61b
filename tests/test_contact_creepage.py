"""Creepages (contact/creepage.py) and Kalker's coefficients (contact/kalker.py).

Oracles: the definition nu = v_rel / V (pure rolling -> 0, linear in the relative motion, invariant under a
rotation of the tangent frame about n), and Kalker's Table E.3 (Kalker 1990, in shared/data) at its nodes, with the
two typos of other ports checked absent, plus properties of Kalker's theory (C11 = C22 at nu = 0; C11, C22 grow
with the Poisson ratio).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from contact.creepage import creepages
from contact.kalker import KALKER_TABLE_PATH, kalker_coefficients, load_kalker_table

finite = st.floats(-50.0, 50.0, allow_nan=False)
speeds = st.floats(-80.0, 80.0, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(speeds)
def test_pure_rolling_gives_zero(V):
    nx, ny, ph = creepages(np.zeros((3, 3)), np.zeros(3), V)
    assert np.all(nx == 0.0) and np.all(ny == 0.0) and np.all(ph == 0.0)


@settings(max_examples=100, deadline=None)
@given(hnp.arrays(float, (4, 3), elements=finite), hnp.arrays(float, (4,), elements=finite),
       hnp.arrays(float, (4, 3), elements=finite), hnp.arrays(float, (4,), elements=finite),
       st.floats(-3, 3), speeds)
def test_linear_in_relative_motion(v1, w1, v2, w2, c, V):
    r1 = creepages(v1, w1, V)
    r2 = creepages(v2, w2, V)
    r = creepages(v1 + c * v2, w1 + c * w2, V)
    for k in range(3):
        np.testing.assert_allclose(r[k], r1[k] + c * r2[k], rtol=1e-12, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(hnp.arrays(float, (5, 3), elements=finite), hnp.arrays(float, (5,), elements=finite),
       st.floats(-np.pi, np.pi), st.floats(0.5, 80.0))
def test_frame_rotation_about_the_normal(v, w, angle, V):
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    nx, ny, ph = creepages(v, w, V)
    nx2, ny2, ph2 = creepages(v @ R.T, w, V)  # same motion seen in a frame turned by -angle
    np.testing.assert_allclose(nx2, c * nx - s * ny, atol=1e-9)
    np.testing.assert_allclose(ny2, s * nx + c * ny, atol=1e-9)
    np.testing.assert_allclose(ph2, ph, atol=1e-12)


def test_definition_sign_and_regularization():
    v = np.array([[0.3, -0.06, 5.0]])
    nx, ny, ph = creepages(v, np.array([0.9]), 30.0)
    assert nx == pytest.approx(0.01) and ny == pytest.approx(-0.002) and ph == pytest.approx(0.03)
    # backwards: translational creepages keep their sign (the force still opposes the slip), spin flips
    nxb, nyb, phb = creepages(v, np.array([0.9]), -30.0)
    assert nxb == pytest.approx(0.01) and nyb == pytest.approx(-0.002) and phb == pytest.approx(-0.03)
    # standstill: finite, bounded by v_rel / v_min
    nx0, ny0, ph0 = creepages(v, np.array([0.9]), 0.0, v_min=0.05)
    assert nx0 == pytest.approx(6.0) and ph0 == pytest.approx(18.0)
    with pytest.raises(ValueError):
        creepages(v, np.array([0.9]), 1.0, v_min=0.0)


# ---------------------------------------------------------------- Kalker
def _raw_rows():
    rows = {}
    for line in KALKER_TABLE_PATH.read_text().splitlines():
        if line.startswith("#") or line.startswith("case"):
            continue
        p = line.split(",")
        rows[(p[0], float(p[1]))] = [float(x) for x in p[2:]]
    return rows


def test_shipped_table_is_the_reference_copy_with_provenance():
    shipped = KALKER_TABLE_PATH.read_text()
    assert "Table E.3" in shipped and shipped.startswith("#")
    assert load_kalker_table().shape == (19, 4, 3)


@pytest.mark.parametrize("nu_idx,nu", [(0, 0.0), (1, 0.25), (2, 0.5)])
def test_values_at_every_table_node(nu_idx, nu):
    for (case, g), vals in _raw_rows().items():
        a, b = (g, 1.0) if case in ("a<b", "a=b") else (1.0, g)
        got = kalker_coefficients(np.array([a * 5e-3]), np.array([b * 5e-3]), nu)
        for k in range(4):
            assert got[k][0] == pytest.approx(vals[3 * k + nu_idx], rel=1e-12), (case, g, k, nu)


def test_known_typos_absent():
    c23 = kalker_coefficients(np.array([1.0, 0.8]), np.array([0.9, 1.0]), 0.25)[2]
    assert c23[0] == pytest.approx(1.59)  # a>b, g = b/a = 0.9 (a port has 1.57)
    assert c23[1] == pytest.approx(1.25)  # a<b, g = a/b = 0.8 (a port has 1.15)


@settings(max_examples=200, deadline=None)
@given(st.floats(np.log(0.1), np.log(10.0)), st.floats(0.0, 0.5))
def test_interpolation_stays_between_neighbouring_nodes(log_ratio, nu):
    r = float(np.exp(log_ratio))
    t = r - 1.0 if r <= 1.0 else 1.0 - 1.0 / r
    x = (t + 0.9) * 10
    i = min(int(np.floor(x)), 17)
    t_lo, t_hi = -0.9 + 0.1 * i, -0.9 + 0.1 * (i + 1)

    def ratio_of(tt):
        return tt + 1.0 if tt <= 0 else 1.0 / (1.0 - tt)

    nus = np.array([0.0, 0.25, 0.5])
    j = min(int(nu // 0.25), 1)
    corners = [kalker_coefficients(ratio_of(tt), 1.0, nn) for tt in (t_lo, t_hi) for nn in (nus[j], nus[j + 1])]
    got = kalker_coefficients(r, 1.0, nu)
    for k in range(4):
        vals = [c[k] for c in corners]
        assert min(vals) - 1e-12 <= got[k] <= max(vals) + 1e-12


def test_kalker_theory_properties_and_clamping():
    ratios = np.geomspace(0.1, 10.0, 41)
    c11, c22, c23, c33 = kalker_coefficients(ratios, np.ones_like(ratios), 0.0)
    np.testing.assert_allclose(c11, c22, rtol=1e-12)  # nu = 0 decouples the longitudinal and lateral problems
    for k in range(3):
        lo = kalker_coefficients(ratios, np.ones_like(ratios), 0.1)[k]
        hi = kalker_coefficients(ratios, np.ones_like(ratios), 0.4)[k]
        assert np.all(hi >= lo)
    edge = kalker_coefficients(np.array([0.1, 20.0, 0.0]), np.array([1.0, 1.0, 0.0]), 0.6)
    assert edge[0][0] == pytest.approx(4.85) and edge[0][1] == pytest.approx(12.9)
    assert np.all(np.isfinite(np.concatenate(edge)))
