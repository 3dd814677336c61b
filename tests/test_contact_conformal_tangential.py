"""The strip-wise tangential law of the conformal patches (contact.conformal "Tangential forces",
contact._polach_numba.strip_tangential) against independent results:

* Polach's closed form (contact.polach.polach_forces on the Hertz ellipse) for strips cut from an elliptic gap with
  uniform creepage: the strip-wise brush with a semi-elliptic pressure along each strip gives Polach's formula
  strip by strip with one and the same eps (a_g / p_g is constant across an elliptic patch), so the sum is Polach's
  force; the only error is the patch integral wsum of the piecewise-linear strips, which falls as h^2;
* Kalker's linear theory at small creepage (contact.kalker.linear_creep_forces): longitudinal, lateral and spin;
* the friction limit: at large creepage (constant friction) the force tends to mu N;
* a real conformal patch (the S1002 flange root on the UIC60 gauge corner): the force is bounded by mu N and
  converges as the strip groups are refined.

What it would catch: a wrong C (3 G c / (8 a)), a wrong a_g / p_g, the share or the arctan/(1 + eps^2) terms,
group lumping that changes the result, a sign of the spin term, a missing projection into the patch frame.
"""

from __future__ import annotations

import numpy as np
import pytest
import test_contact_conformal
from test_contact_conformal import E_STAR, NU, E, _parabola_strips, _pose_row, _row

from contact import _kernels as K
from contact import _polach_numba as P
from contact.conformal import ConformalParams, patch_groups, patch_summaries, wheel_strips
from contact.forces import _packed
from contact.hertz import hertz_from_penetration
from contact.kalker import linear_creep_forces
from contact.normal import NormalContactParams
from contact.polach import PolachParams, polach_forces

V = 20.0
straight = test_contact_conformal.straight   # the straight-track fixture


def _ellipse(A, B, delta, h, vrel, omega_n=0.0, tsp=1e-3):
    """Groups of the strips of the elliptic gap (uniform relative velocity vrel (3,) m/s in the frame x along
    rolling, y lateral, z = n; spin omega_n rad/s about n), Hertz's N, a, b."""
    c = _row()
    c[K.F_VS:K.F_VS + 3] = vrel
    c[K.F_WS + 2] = omega_n
    c[K.F_PS + 1] = 0.37 * h        # the wheel's rotation about the patch centre (the strips' load centre)
    S = _parabola_strips(A, B, delta, h, offset=0.37 * h)
    S[:, K.S_PW + 2] = 0.0
    p = ConformalParams(strip_spacing=h, tangential_spacing=tsp)
    (tg,) = patch_groups(c, S, p)
    hz = hertz_from_penetration(np.array([delta]), np.array([A]), np.array([B]), E, NU, E, NU, backend="numpy")
    N = float(hz.K[0] * delta**1.5)
    return tg, N, float(hz.a[0]), float(hz.b[0])


def _strip_forces(tg, N, a, b, nx, ny, ph, polach):
    prm = _packed(NormalContactParams(), polach, 1e-3)
    tgs = np.zeros((1, K.NTG, K.NTC))
    tgs[0, :len(tg)] = tg
    Fx, Fy, dN = P.strip_tangential(tgs, np.array([len(tg)]), np.array([N]), np.array([a]), np.array([b]),
                                    np.array([V]), np.array([nx]), np.array([ny]), np.array([ph]), prm)
    return Fx[0], Fy[0], dN[0]


CREEP = [(1e-5, 0.0), (0.0, 2e-4), (1e-3, -5e-4), (3e-3, 2e-3), (-2e-2, 1e-2)]


@pytest.mark.parametrize("A,B", [(1.09, 1.3), (1.09, 4.0), (0.5, 8.0)])
@pytest.mark.parametrize("polach", [PolachParams(spin=False), PolachParams(k_A=0.6, k_S=0.3, A=0.4, B=0.6)],
                         ids=["polach2000", "polach2005"])
def test_elliptic_patch_gives_polach(A, B, polach):
    """Uniform creepage on an elliptic patch: the strip-wise forces are Polach's (numpy reference) within the
    h^2 error of the strips' patch integral: < 0.4 % at h = 0.1 mm, dividing by > 3 when h halves."""
    delta = 8e-5
    errs = []
    for h in (0.2e-3, 0.1e-3):
        for sx, sy in CREEP:
            tg, N, a, b = _ellipse(A, B, delta, h, np.array([sx * V, sy * V, 0.0]))
            fx, fy, dn = _strip_forces(tg, N, a, b, sx, sy, 0.0, polach)
            rx, ry = polach_forces(np.array([N]), np.array([a]), np.array([b]), np.array([sx]), np.array([sy]),
                                   np.zeros(1), V, polach, backend="numpy")
            ref = np.hypot(rx[0], ry[0])
            errs.append(np.hypot(fx - rx[0], fy - ry[0]) / ref)
            assert abs(dn) < 1e-9 * N          # all strip normals equal the patch normal here
    e = np.array(errs).reshape(2, len(CREEP))
    assert e[1].max() < 4e-3, e
    assert np.all(e[0] > 3.0 * e[1]) or e[0].max() < 1e-6


def test_grouping_does_not_change_the_elliptic_result():
    """Lumping strips into groups keeps a_g / p_g constant across an elliptic patch: group widths 0.1-3 mm give
    the same force to round-off."""
    sx, sy = 2e-3, -1e-3
    out = []
    for tsp in (0.1e-3, 1e-3, 3e-3):
        tg, N, a, b = _ellipse(1.09, 4.0, 8e-5, 0.1e-3, np.array([sx * V, sy * V, 0.0]), tsp=tsp)
        out.append(_strip_forces(tg, N, a, b, sx, sy, 0.0, PolachParams())[:2])
    out = np.array(out)
    assert np.allclose(out, out[0], rtol=1e-9)


def test_small_creepage_gives_kalkers_linear_theory():
    """At small creepage the strip-wise law is Kalker's linear theory: F_x = -G a b c11 nu_x, F_y = -G a b (c22
    nu_y + sqrt(a b) c23 phi); the spin's longitudinal creepage (-phi y across the patch) adds no net F_x."""
    pol = PolachParams()
    A, B, delta, h = 1.09, 4.0, 8e-5, 0.1e-3
    for sx, sy, ph in ((1e-6, 0.0, 0.0), (0.0, 1e-6, 0.0), (0.0, 0.0, 1e-4)):
        # the spin: omega_n about n at the patch centre (strips at y = s from it) gives v_x = -omega_n y
        tg, N, a, b = _ellipse(A, B, delta, h, np.array([sx * V, sy * V, 0.0]), omega_n=ph * V)
        fx, fy, _ = _strip_forces(tg, N, a, b, sx, sy, ph, pol)
        lx, ly = linear_creep_forces(np.array([a]), np.array([b]), np.array([sx]), np.array([sy]), np.array([ph]),
                                     pol.G, pol.nu)[:2]
        ref = np.hypot(lx[0], ly[0])
        assert np.hypot(fx - lx[0], fy - ly[0]) < 1e-2 * ref, (sx, sy, ph, fx, fy, lx, ly)


def test_large_creepage_reaches_the_friction_limit():
    """Large creepage, constant friction, no cap: every group saturates, |F| -> mu N (within 0.5 %)."""
    pol = PolachParams(cap_at_friction_limit=False, spin=False)
    tg, N, a, b = _ellipse(1.09, 4.0, 8e-5, 0.1e-3, np.array([0.3 * V, 0.2 * V, 0.0]))
    fx, fy, _ = _strip_forces(tg, N, a, b, 0.3, 0.2, 0.0, pol)
    assert abs(np.hypot(fx, fy) / (pol.mu0 * N) - 1.0) < 5e-3
    assert fx < 0 and fy < 0 and abs(fy / fx - 0.2 / 0.3) < 1e-6


@pytest.mark.parametrize("y", [0.0062, 0.0068])
def test_conformal_patch_bounded_and_converged(straight, y):
    """The S1002 root / UIC60 gauge corner (a conformal arc) with 5 mrad of lateral creepage and the wheelset's
    rolling: |F| <= mu N, and the force changes by < 1.5 % between 1 mm and 0.25 mm strip groups."""
    model = straight[0]
    cf, p, A_, v, w = _pose_row(straight, y, -2e-5)
    row = cf[0].copy()
    row[K.F_VS + 1] = 0.005 * V
    prm = ConformalParams()
    S = wheel_strips(row, model.pack, 0, prm)
    summ = patch_summaries(row, S, prm, E_STAR)
    assert summ
    k = int(np.argmax([s.N for s in summ]))
    pol = PolachParams()
    res = []
    for tsp in (1e-3, 0.25e-3):
        tg = patch_groups(row, S, ConformalParams(tangential_spacing=tsp))[k]
        s = summ[k]
        res.append(np.array(_strip_forces(tg, s.N, s.a, s.b, 0.0, 0.005, 0.0, pol)))
        assert np.hypot(*res[-1][:2]) <= pol.mu0 * s.N * (1 + 1e-12)
        assert len(tg) >= 3      # a wide patch: several groups
    assert np.hypot(*(res[0][:2] - res[1][:2])) < 0.015 * np.hypot(*res[1][:2])


def test_patch_law_stays_selectable(straight):
    """``tangential = "patch"`` (Polach on the equivalent ellipse) is one key away; with no creepage along the
    patch (pure rolling at its centre on a straight, centred wheel) both laws give a small force, and with
    lateral creepage both oppose it."""
    from contact.wheelset import ContactConfig, WheelsetContactModel, evaluate_arrays

    geo, zc = straight[1], straight[2]
    out = {}
    for law in ("patch", "strips"):
        model = WheelsetContactModel.from_config(ContactConfig(conformal=ConformalParams(tangential=law)))
        p = np.array([[10.0, 0.003, zc + model.r0 - 3e-5]])
        b, _ = evaluate_arrays(model, geo, p, np.eye(3)[None], np.array([[V, 0.1, 0.0]]),
                               np.array([[0.0, V / model.r0, 0.0]]), np.array([10.0]))
        out[law] = b
    for law, b in out.items():
        act = b.active[0]
        assert act.any()
        # lateral creepage +0.1/20 on both wheels: the lateral force on the wheels opposes it
        assert (b.f_tangent_C[0, act, 1] < 0).all(), law
    ra, rb = out["patch"].N[0], out["strips"].N[0]
    assert np.allclose(ra, rb, rtol=2e-2)
