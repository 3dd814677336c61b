"""The conformal (semi-Hertzian, multi-patch) normal contact model of contact.conformal.

Oracles:

* Hertz: strips cut from an elliptic gap ``h = A x^2 + B y^2 - delta`` (constant A) give back B (the equivalent
  curvature from the interpenetration integral), Hertz's lateral extent b (the virtual interpenetration with
  Hertz's beta) and Hertz's load; the error falls as the strip spacing squared (piecewise-linear integrals with
  exact zero crossings);
* rigid-body geometry: the rigid depth of a patch on the real S1002/UIC60 pair equals the Hertz model's
  penetration of the same pose (two independent searches of the same minimum);
* continuity: in the quasi-static sweep over the near-conformal flange root (where the rigid point jumps between
  root and flank, tests/test_contact_flange_sweep.py) the resultant normal force and its direction change by a
  small amount per 1 um step;
* the interpreted kernels (RAILCOSIM_NUMBA=0) give the compiled kernels' results;
* a patch keeps its slot while another one appears on the same wheel (eq 16's impact velocity follows it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import test_contact_flange_sweep as flange_sweep

from contact import _kernels as K
from contact.conformal import ConformalParams, hertz_extent_table, patch_summaries, strip_patches, wheel_strips
from contact.geometry_table import straight_track
from contact.hertz import hertz_from_penetration
from contact.search import pack_candidates
from contact.wheelset import ContactConfig, WheelsetContactModel, WheelsetKinematics, _prepare, evaluate_arrays

E, NU = 2.1e11, 0.28
E_STAR = E / (2 * (1 - NU**2))


def _parabola_strips(A, B, delta, h, offset=0.0):
    """Strip records of the gap g(s) = B (s - offset)^2 - delta on the grid s = i h (only the columns the patch
    kernel reads: gap, A, normal, positions)."""
    half = np.sqrt(delta / B) + 3 * h
    i = np.arange(int(np.floor((offset - half) / h)), int(np.ceil((offset + half) / h)) + 1)
    s = i * h
    S = np.zeros((len(s), K.NSC))
    S[:, K.S_G] = B * (s - offset) ** 2 - delta
    S[:, K.S_A] = A
    S[:, K.S_N + 2] = 1.0
    S[:, K.S_PW + 1] = s
    S[:, K.S_PR + 1] = s
    S[:, K.S_YW] = s
    S[:, K.S_U] = s
    S[:, K.S_RHO] = 0.46
    S[:, K.S_CS] = 1.0
    S[:, K.S_OK] = 1.0
    return S


def _row():
    c = np.zeros(K.NF)
    c[K.F_EX] = 1.0
    c[K.F_EY + 1] = 1.0
    c[K.F_EZ + 2] = 1.0
    c[K.F_SIGW] = 1.0
    return c


@pytest.mark.parametrize("A,B", [(1.09, 1.3), (1.09, 4.0), (1.09, 0.3), (0.5, 8.0)])
def test_elliptic_gap_gives_hertz(A, B):
    """Strips of an elliptic gap: B_eff = B, beta = Hertz's b^2 B / delta, extent b and load of Hertz."""
    delta = 8e-5
    errs = []
    for h in (0.4e-3, 0.2e-3, 0.1e-3):
        p = ConformalParams(strip_spacing=h)
        S = _parabola_strips(A, B, delta, h, offset=0.37 * h)   # not centred on a strip
        summ = patch_summaries(_row(), S, p, E_STAR)
        assert len(summ) == 1
        ps = summ[0]
        hz = hertz_from_penetration(np.array([delta]), np.array([A]), np.array([B]), E, NU, E, NU, backend="numpy")
        N_h = float(hz.K[0] * delta**1.5)
        b_h = float(hz.b[0])
        errs.append((abs(ps.B_eff / B - 1), abs(ps.N / N_h - 1), abs(0.5 * (ps.u_hi - ps.u_lo) / b_h - 1),
                     abs(ps.u_centre - 0.37 * h)))
        assert abs(ps.delta / delta - 1) < 1e-9       # the parabolic vertex is exact for a parabola
        assert abs(ps.A_eff - A) < 1e-12
    e = np.array(errs)
    # at the finest spacing (~30-90 strips across the patch) the Hertz quantities within 0.3 %, centre within 1 um
    assert e[-1, 0] < 3e-3 and e[-1, 1] < 1e-3 and e[-1, 2] < 3e-3 and e[-1, 3] < 1e-6
    # second-order convergence of the equivalent curvature (halving h divides the error by ~4)
    assert e[0, 0] / max(e[2, 0], 1e-15) > 8.0


def test_beta_table_limits():
    """beta = b^2 B / delta: 1/2 for a circle (b^2 = R delta, B = 1/(2R)), monotonic in ln(A/B)."""
    tab = hertz_extent_table()
    beta = tab[2:]
    mid = len(beta) // 2
    assert abs(beta[mid] - 0.5) < 1e-9
    assert np.all(np.diff(beta) > 0)
    assert abs(beta[0] + beta[-1] - 1.0) < 1e-6   # symmetry a <-> b: beta(r) + beta(1/r) = 1? (alpha + beta = 1)


@pytest.fixture(scope="module")
def straight():
    model = WheelsetContactModel.from_config(ContactConfig())
    geo = straight_track(model, 1.435, "1/40", length=60.0)
    zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
    return model, geo, zc


def _pose_row(straight, y, dz, yaw=0.0):
    model, geo, zc = straight
    p = np.array([[10.0, y, zc + model.r0 + dz]])
    c, s = np.cos(yaw), np.sin(yaw)
    A = np.array([[[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]])
    v = np.array([[20.0, 0.0, 0.0]])
    w = np.array([[0.0, 20.0 / model.r0, 0.0]])
    _, exps, _ = _prepare(model, geo, p, np.array([10.0]), None, None)
    cf, _ = pack_candidates(model.pack, p, A, model.L, model.r0, exps, v, w)
    return cf, p, A, v, w


@pytest.mark.parametrize("y", [0.002, 0.005, 0.0065, 0.0075])
def test_patch_depth_equals_the_rigid_search(straight, y):
    """The deepest interpenetration of a patch is the Hertz model's penetration at the same pose (rigid
    geometry: the same minimum found by an independent 4-parameter Newton search)."""
    model, geo, zc = straight
    cf, p, A, v, w = _pose_row(straight, y, -5e-5)
    S = wheel_strips(cf[0], model.pack, 0, ConformalParams())
    pat, _ = strip_patches(cf[0], S, ConformalParams())
    kin = WheelsetKinematics(p[0], A[0], v[0], w[0], 10.0)
    from contact.wheelset import evaluate_many

    b, _ = evaluate_many(model, geo, [kin])
    pen_h = b.penetration[0][:2].max()     # the left wheel's deepest Hertz point (tread or flange set)
    assert len(pat) >= 1
    assert abs(pat[:, 2].max() - pen_h) < 2e-7 * max(1.0, pen_h / 1e-4)


def test_strip_spacing_convergence(straight):
    """The load of a real (tread, root) patch converges as the strip spacing is refined."""
    model = straight[0]
    cf = _pose_row(straight, 0.0062, -4e-5)[0]
    Ns = []
    for h in (0.8e-3, 0.4e-3, 0.2e-3, 0.1e-3):
        p = ConformalParams(strip_spacing=h)
        summ = patch_summaries(cf[0], wheel_strips(cf[0], model.pack, 0, p), p, E_STAR)
        Ns.append(sum(s.N for s in summ))
    Ns = np.array(Ns)
    d = np.abs(np.diff(Ns))
    assert Ns[-1] > 1e3
    assert d[-1] < 2e-3 * Ns[-1]
    assert d[-1] < d[0]


# the R = 300 m, 100 mm cant curve and the Hertz model of the flange sweep (its touching heights set the path)
curve = flange_sweep.curve


def test_flange_root_sweep_is_continuous(curve):
    """Quasi-static lateral sweep over the S1002 R13 root on the UIC60 gauge corner (R = 300 m curve, 100 mm cant)
    at a constant 60 kN normal load on the outer wheel (the height solved by Newton at every 5 um step): there the
    Hertz model's rigid point jumps between root and flank (its contact angle by ~0.7 rad in one step,
    tests/test_contact_flange_sweep.py); the conformal patch's resultant turns continuously from the root (~0.5 rad)
    to the flank (~1.2 rad): by less than 0.06 rad per 5 um step (measured max 0.042), spread over more than
    100 um of lateral motion (measured ~200 um)."""
    from test_contact_flange_sweep import _height, _kin

    geo = curve[1]
    A_T = curve[3]
    conf = WheelsetContactModel.from_config(ContactConfig(normal_model="conformal"))

    def force(y, z, warm):
        kin = _kin(curve, y, z)
        b, w = evaluate_arrays(conf, geo, kin.p_S_W[None], kin.A_S_W[None], kin.v_S_W[None], kin.omega_S_W[None],
                               np.array([kin.s_hint]), warm=warm)
        return w, A_T.T @ b.f_normal_W[0, :K.NPATCH].sum(axis=0)

    target = 6e4
    ys = np.arange(0.0060, 0.0076, 5e-6)
    z = _height(curve, ys[0])[0] - 5e-5
    warm = None
    F = []
    for y in ys:
        for _ in range(30):
            _, f = force(y, z, warm)
            dN = (np.linalg.norm(force(y, z - 1e-7, warm)[1]) - np.linalg.norm(f)) / -1e-7
            z += np.clip((target - np.linalg.norm(f)) / dN, -2e-5, 2e-5) if dN != 0 else -1e-5
            if abs(target - np.linalg.norm(f)) < 1e-6 * target:
                break
        warm, f = force(y, z, warm)
        F.append(f)
    F = np.array(F)
    assert np.allclose(np.linalg.norm(F, axis=1), target, rtol=1e-5)
    ang = np.arctan2(-F[:, 1], F[:, 2])          # angle of the resultant from the track's vertical
    assert ang[0] < 0.6 and ang[-1] > 1.15
    assert np.abs(np.diff(ang)).max() < 0.06
    y_lo = ys[np.argmax(ang > 0.6)]
    y_hi = ys[np.argmax(ang > 1.15)]
    assert y_hi - y_lo > 1e-4


_SCRIPT = r"""
import json, sys, numpy as np
sys.path.insert(0, %r)
from contact import _kernels as K
from contact.geometry_table import straight_track
from contact.wheelset import ContactConfig, WheelsetContactModel, evaluate_arrays
model = WheelsetContactModel.from_config(ContactConfig(normal_model="conformal"))
geo = straight_track(model, 1.435, "1/40", length=60.0)
zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
p = np.array([[10.0, y, zc + model.r0 - 4e-5] for y in (0.0, 0.004, 0.0066)])
A = np.repeat(np.eye(3)[None], 3, 0); v = np.tile([20.0, 0, 0], (3, 1)); w = np.tile([0, 20.0 / model.r0, 0.3], (3, 1))
b, warm = evaluate_arrays(model, geo, p, A, v, w, p[:, 0].copy())
b, warm = evaluate_arrays(model, geo, p + 1e-6, A, v, w, p[:, 0].copy(), warm=warm)
print(json.dumps({"numba": K.NUMBA, "N": b.N.tolist(), "f": b.force_W.tolist(), "m": b.moment_W.tolist(),
                  "p": b.p_rail_W.tolist()}))
"""


def _run(numba_flag):
    env = dict(os.environ, RAILCOSIM_NUMBA=numba_flag)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", _SCRIPT % root], env=env, capture_output=True, text=True,
                         timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_interpreted_kernels_agree_with_compiled():
    a, b = _run("1"), _run("0")
    assert b["numba"] is False
    for k in ("N", "f", "m", "p"):
        x, y = np.array(a[k]), np.array(b[k])
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * np.abs(x).max()), k
    assert np.array(a["N"]).max() > 1e4


def test_patch_keeps_its_slot(straight):
    """The tread patch stays in its slot when a flange patch appears on the same wheel."""
    model = WheelsetContactModel.from_config(ContactConfig(normal_model="conformal"))
    geo, zc = straight[1], straight[2]
    warm = None
    slots = []
    for y in np.linspace(0.004, 0.0068, 40):
        p = np.array([[10.0, y, zc + model.r0 - 3e-5]])
        b, warm = evaluate_arrays(model, geo, p, np.eye(3)[None], np.array([[20.0, 0, 0]]),
                                  np.array([[0, 20.0 / model.r0, 0]]), np.array([10.0]), warm=warm)
        act = b.active[0, :K.NPATCH]
        slots.append((act.copy(), b.u_wheel[0, :K.NPATCH].copy()))
    # the slot holding the most field-side patch at the start holds a patch near it throughout
    a0, u0 = slots[0]
    k0 = int(np.flatnonzero(a0)[np.argmax(u0[a0])])
    for act, u in slots:
        if act[k0]:
            assert abs(u[k0] - u0[k0]) < 0.02


def test_yawed_flank_contact_is_found():
    """At 24 mrad of yaw the flank's gap dips ~0.5 mm between two coarse samples 2 mm apart (found by the contact
    table's pose solver, branch h/gauge): the default window gap seeds it, the patch is found and its depth is the
    rigid one of the 4-parameter search."""
    model = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz"))
    geo = straight_track(model, 1.435, "1/40", length=60.0)
    zc = geo.rail(0, np.array([10.0])).r_head_W[0, 2]
    cf = _pose_row((model, geo, zc), 0.0065, -3e-5, yaw=0.024)[0]
    p = ConformalParams()
    summ = patch_summaries(cf[0], wheel_strips(cf[0], model.pack, 0, p), p, E_STAR)
    assert summ and max(s.delta for s in summ) > 1e-6


def test_conformal_params_are_checked():
    from railcore.strict import ConfigError

    with pytest.raises(ConfigError, match="rescan_motion"):
        ConformalParams(window_gap=1e-4, rescan_motion=2e-4)
    with pytest.raises(ConfigError, match="strip_spacing"):
        ConformalParams(strip_spacing=3e-3, coarse_spacing=2e-3)


def _quartic_strips(C, delta, h, offset):
    """Strips of the flat-bottomed gap g(s) = C (s - offset)^4 - delta (the columns of :func:`_parabola_strips`)."""
    half = (delta / C) ** 0.25 + 3 * h
    i = np.arange(int(np.floor((offset - half) / h)), int(np.ceil((offset + half) / h)) + 1)
    S = _parabola_strips(1.0, 1.0, 1.0, h)[:1].repeat(len(i), axis=0)
    s = i * h
    S[:, K.S_G] = C * (s - offset) ** 4 - delta
    for col in (K.S_PW + 1, K.S_PR + 1, K.S_YW, K.S_U):
        S[:, col] = s
    return S


def test_punch_load_is_continuous_in_the_pose():
    """The punch-weighted load integrates the piecewise-linear interpenetration exactly over the patch ellipse, so
    it does not jump when a strip crosses the patch edge: a flat-bottomed gap (quartic, 10 mm wide, ~40 strips)
    shifted by one strip spacing in 40 steps gives the same load to 1e-3 (measured ripple 3e-5, largest step
    3.5e-6; a mean over the strips inside the patch would jump by ~1/40 at every crossing)."""
    h = 0.25e-3
    delta = 50e-6
    C = delta / 5e-3**4
    p = ConformalParams(strip_spacing=h, load_law="punch")
    N = np.array([patch_summaries(_row(), _quartic_strips(C, delta, h, off), p, E_STAR)[0].N
                  for off in np.linspace(0.0, h, 41)])
    assert N.min() > 1e4
    assert (N.max() - N.min()) / N.mean() < 1e-3
    assert np.abs(np.diff(N)).max() / N.mean() < 1e-4


def test_patch_interaction_fixed_point():
    """Two equal parabolic patches D = 12 mm apart press on each other: each one's approach is reduced by the
    other's Boussinesq displacement N / (pi E* D), with its own law N(d) = N_0 (d / delta)^1.5 (N_0 the lone
    patch's load); the model's loads are the root of that scalar equation (scipy brentq) and a lone patch is
    unchanged."""
    from scipy.optimize import brentq

    A, B, delta, h, D = 1.09, 4.0, 8e-5, 0.1e-3, 12e-3
    p = ConformalParams(strip_spacing=h, load_law="punch")
    one = _parabola_strips(A, B, delta, h, offset=0.0)
    (lone,) = patch_summaries(_row(), one, p, E_STAR)
    pat, _ = strip_patches(_row(), one, p)
    assert pat[0, K.P_DE] == pat[0, K.P_DL]
    s = h * np.arange(int(-6e-3 / h), int((D + 6e-3) / h) + 1)
    S = _parabola_strips(A, B, delta, h)[:1].repeat(len(s), axis=0)
    S[:, K.S_G] = np.minimum(B * s**2, B * (s - D) ** 2) - delta
    for col in (K.S_PW + 1, K.S_PR + 1, K.S_YW, K.S_U):
        S[:, col] = s
    two = patch_summaries(_row(), S, p, E_STAR)
    assert len(two) == 2
    # the equivalent law keeps the patches independent
    eq = ConformalParams(strip_spacing=h, load_law="equivalent")
    (lone_eq,) = patch_summaries(_row(), one, eq, E_STAR)
    indep = patch_summaries(_row(), S, eq, E_STAR)
    assert [q.N for q in indep] == pytest.approx([lone_eq.N, lone_eq.N], rel=1e-9)
    N0 = lone.N
    d = brentq(lambda x: x - delta + N0 * (x / delta) ** 1.5 / (np.pi * E_STAR * D), 0.0, delta, xtol=1e-16)
    for q in two:
        assert q.N == pytest.approx(N0 * (d / delta) ** 1.5, rel=1e-4)
    assert 0.8 * N0 < two[0].N < 0.98 * N0   # a real, not negligible effect


def test_patch_unloaded_by_its_neighbour():
    """A shallow patch (1 um) 6 mm from a deep one (80 um) is pressed out by the deep one's Boussinesq displacement
    (~25 um there): with the punch law it carries no load (N = 0, no NaN anywhere), the deep one keeps its lone
    load, and the kernel pipeline's force law gets a zero approach for it."""
    A, B, h, D = 1.09, 4.0, 0.1e-3, 6e-3
    p = ConformalParams(strip_spacing=h, load_law="punch")
    s = h * np.arange(int(-6e-3 / h), int((D + 6e-3) / h) + 1)
    S = _parabola_strips(A, B, 8e-5, h)[:1].repeat(len(s), axis=0)
    S[:, K.S_G] = np.minimum(B * s**2 - 8e-5, B * (s - D) ** 2 - 1e-6)
    for col in (K.S_PW + 1, K.S_PR + 1, K.S_YW, K.S_U):
        S[:, col] = s
    summ = patch_summaries(_row(), S, p, E_STAR)
    assert len(summ) == 2
    deep, shallow = sorted(summ, key=lambda q: -q.delta)
    assert shallow.N == 0.0 and shallow.p_max == 0.0
    assert all(np.isfinite([q.N, q.a, q.b, q.p_max, q.u_centre]).all() for q in summ)
    (lone,) = patch_summaries(_row(), _parabola_strips(A, B, 8e-5, h), p, E_STAR)
    assert deep.N == pytest.approx(lone.N, rel=1e-3)
