"""The conformal model's strip search (contact._kernels.wheel_strips) against an exhaustive evaluation.

The search evaluates only the fine strips of the patches and their closing neighbours, seeded from a coarse pass
that is repeated only after rescan_motion of relative motion, and each strip stops its passes and Newton steps on
tolerances (contact._kernels.TOL_P, TOL_U) from a start extrapolated from its neighbours. Oracle: every strip of
the fine grid over the whole wheel profile (tread and flange), each from a cold start and converged with a fixed,
generous number of passes (8) and Newton steps (40), no tolerance; the patches of both strip sets are formed by
the same contact._kernels.strip_patches. Along a motion from the tread over the flange root to the flank (warm
search memory carried from pose to pose, as in a run) the fast search must give the reference's total elastic
load within 1e-5 (relative), its load centre (wheel profile coordinate) within 0.1 um and the resultant's direction
within 5e-6 rad (measured <= 2.2e-7, 4e-11 m, 5e-7 rad; the search before fails it: 5.0e-4 in load; on the car's
own motion in the R = 300 m curve, benchmarks/bench_contact.py --accuracy, 0.5 ms steps: 5.1e-8, < 0.01 um and
1.7e-7 rad, where the search before, 2 passes x 6 Newton steps per strip from the neighbour's start, gave 3.5e-4,
0.25 um, 6.9e-5 rad).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import test_contact_conformal

from contact import _kernels as K
from contact.conformal import ConformalParams, packed_params, patch_summaries, strip_patches, wheel_strips
from contact.search import pack_candidates
from contact.wheelset import _prepare

E, NU = 2.1e11, 0.28
E_STAR = E / (2 * (1 - NU**2))


straight = test_contact_conformal.straight   # the straight-track fixture


def _rows(straight, x, y, dz, yaw, roll=0.0):
    model, geo, zc = straight
    p = np.array([[x, y, zc + model.r0 + dz]])
    c, s = np.cos(yaw), np.sin(yaw)
    cr, sr = np.cos(roll), np.sin(roll)
    A = (np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr],
                                                                              [0.0, sr, cr]]))[None]
    v = np.array([[20.0, 0.0, 0.0]])
    w = np.array([[0.0, 20.0 / model.r0, 0.0]])
    _, exps, _ = _prepare(model, geo, p, np.array([x]), None, None)
    cf, ci = pack_candidates(model.pack, p, A, model.L, model.r0, exps, v, w)
    return cf, ci


def exhaustive_strips(row, pack, side, h):
    """Every strip of the fine grid u_w = u_lo + i h over the whole wheel profile, each converged from a cold
    start (8 passes, 40 Newton steps, no tolerances): (n, NSC) strip records."""
    iw0, iw1 = (int(v) for v in pack.ranges[side])
    ir0, ir1 = (int(v) for v in pack.ranges[2 + side])
    lo, hi = float(pack.flange[side, 0]), float(pack.tread[side, 1])
    nf = int((hi - lo) / h) + 1
    S = np.empty((nf, K.NSC))
    n0 = (float(row[K.F_A0 + 2]), float(row[K.F_A0 + 5]), float(row[K.F_A0 + 8]))
    for i in range(nf):
        K._strip(row, pack.B, pack.CY, pack.CZ, iw0, iw1, ir0, ir1, lo + i * h, -1, math.nan, n0, S[i], 8, 40)
        if S[i, K.S_OK] < 0.5:
            S[i, K.S_G] = 1.0
    return S


def _resultant(row, S, params):
    """Total elastic load (N), its centre along the wheel profile (m) and the unit direction of sum N n, with the
    equivalent load law (independent patches: this compares strip sets, not load laws)."""
    params = replace(params, load_law="equivalent")
    summ = patch_summaries(row, S, params, E_STAR)
    _, prow = strip_patches(row, S, params)
    N = np.array([s.N for s in summ])
    if len(N) == 0:
        return 0.0, math.nan, np.full(3, math.nan)
    u = np.array([s.u_centre for s in summ])
    f = (N[:, None] * prow[:, K.O_N:K.O_N + 3]).sum(axis=0)
    return float(N.sum()), float((N * u).sum() / N.sum()), f / np.linalg.norm(f)


@pytest.mark.timeout(900)
def test_search_matches_the_exhaustive_strips_along_a_flanging_motion(straight):
    """Tread -> flange root -> flank and back, 20 um lateral steps with a yaw oscillation (up to 6 mrad), on both
    wheels, the search memory carried over as in a run; height and roll follow the motion so that both wheels
    keep a depth of ~60 um (wheel loads of 40-150 kN, the deepest being the flank's)."""
    model = straight[0]
    pk = model.pack
    p = ConformalParams()
    prm = packed_params(p)
    mem = np.zeros((2, K.NMEM))
    Sb = np.empty((K.MAX_STRIPS, K.NSC))
    ys = np.concatenate([np.arange(0.0, 0.0076, 2e-5), np.arange(0.0076, 0.004, -2e-5)])
    worst = np.zeros(3)
    n_loaded = 0
    dz, roll = -4e-5, 0.0
    for k, y in enumerate(ys):
        x = 10.0 + 0.01 * k            # rolling on: the rail expansion is renewed every 5 cm
        cf, ci = _rows(straight, x, y, dz, 0.006 * np.sin(0.013 * k), roll)
        lift = np.zeros(2)          # what each wheel should rise to get back to a 60 um depth (m)
        for side in (0, 1):
            j = 2 * side
            row = cf[j]
            n = K.wheel_strips(row, pk.B, pk.CY, pk.CZ, ci[j, 0:2], ci[j, 2:4], float(pk.flange[side, 0]),
                               float(pk.tread[side, 1]), prm, Sb, mem[side])
            fast = Sb[:n][Sb[:n, K.S_OK] >= 0.0].copy()
            if len(fast):
                jd = int(np.argmin(fast[:, K.S_G]))
                lift[side] = (-fast[jd, K.S_G] - 6e-5) / max(abs(fast[jd, K.S_N + 2]), 0.2)
            if k % 8:                   # the reference (~600 converged strips) on every 8th pose
                continue
            ref = exhaustive_strips(row, pk, side, p.strip_spacing)
            Nf, uf, nf = _resultant(row, fast, p)
            Nr, ur, nr = _resultant(row, ref, p)
            if Nr < 1e3:
                assert abs(Nf - Nr) < 1.0   # no load the reference does not have (N)
                continue
            n_loaded += 1
            err = (abs(Nf / Nr - 1.0), abs(uf - ur), math.acos(min(1.0, float(nf @ nr))))
            worst = np.maximum(worst, err)
        # the next pose: height and roll (the wheels 1.5 m apart) towards a 60 um depth on both wheels
        dz += 0.8 * 0.5 * (lift[0] + lift[1])
        roll += 0.8 * (lift[0] - lift[1]) / 1.5
    assert n_loaded > 100
    assert worst[0] < 1e-5, f"load: {worst[0]:.2e}"
    assert worst[1] < 1e-7, f"centre: {worst[1]:.2e} m"
    assert worst[2] < 5e-6, f"direction: {worst[2]:.2e} rad"


@pytest.mark.parametrize("y,yaw", [(0.0, 0.0), (0.004, 0.004), (0.0066, 0.0), (0.0072, -0.006), (0.007, 0.006)])
def test_strip_tolerances_leave_converged_strips(straight, y, yaw):
    """At a depth of 80 um (a wheel load of 50-150 kN), a strip stopped on TOL_P / TOL_U from a neighbour's start
    equals the strip converged from its own result
    (8 passes, 40 Newton steps): gap within 1e-11 m, normal within 2e-5 rad, wheel point within 5 TOL_P and the
    longitudinal relative curvature within 1e-4 relative (measured at 6 mrad of yaw on the flange 1.3e-12 m,
    4.8e-6 rad, 2.3 um and 2.1e-5: the passes converge more slowly there than TOL_P's step suggests, the gap is
    stationary); the strips
    of the patch and its closing neighbours (gap < 50 um). Not at large yaw: at 24 mrad on the flank the passes'
    fixed point converges slowly and neither 2 (the search before), 4 nor 8 passes agree to better than ~5 um of
    gap there (a limitation of the strip solver, not of its tolerances)."""
    model = straight[0]
    pk = model.pack
    dz = 0.0
    for _ in range(40):  # lower the wheelset until the left wheel's deepest strip is 80 um deep
        cf, ci = _rows(straight, 10.0, y, dz, yaw)
        S = wheel_strips(cf[0], pk, 0, ConformalParams())
        j = int(np.argmin(S[:, K.S_G])) if len(S) else -1
        d = -S[j, K.S_G] if j >= 0 else -1e-3
        if abs(d - 8e-5) < 1e-6:
            break
        dz -= (8e-5 - d) / (max(abs(S[j, K.S_N + 2]), 0.2) if j >= 0 else 1.0)
    assert abs(d - 8e-5) < 1e-6
    row = cf[0]
    iw0, iw1, ir0, ir1 = (int(v) for v in ci[0])
    ref = exhaustive_strips(row, pk, 0, 2.5e-4)
    res = np.empty(K.NSC)
    conv = np.empty(K.NSC)
    worst = np.zeros(4)
    for i in np.flatnonzero((ref[:, K.S_G] < 5e-5) & (ref[:, K.S_OK] > 0.5)):
        a = ref[i - 1]                  # start: the neighbour's rail parameter and normal
        K._strip_core(row, pk.B, pk.CY, pk.CZ, iw0, iw1, ir0, ir1, ref[i, K.S_U], -1, -1, a[K.S_UR],
                      (a[K.S_N], a[K.S_N + 1], a[K.S_N + 2]), res, K.FINE_PASSES, 6, K.TOL_P, K.TOL_U)
        K._strip(row, pk.B, pk.CY, pk.CZ, iw0, iw1, ir0, ir1, ref[i, K.S_U], -1, res[K.S_UR],
                 (res[K.S_N], res[K.S_N + 1], res[K.S_N + 2]), conv, 8, 40)
        worst = np.maximum(worst, (abs(res[K.S_G] - conv[K.S_G]),
                                   np.linalg.norm(res[K.S_N:K.S_N + 3] - conv[K.S_N:K.S_N + 3]),
                                   np.linalg.norm(res[K.S_PW:K.S_PW + 3] - conv[K.S_PW:K.S_PW + 3]),
                                   abs(res[K.S_A] / conv[K.S_A] - 1.0)))
    assert worst[0] < 1e-11 and worst[1] < 2e-5 and worst[2] < 5 * K.TOL_P and worst[3] < 1e-4, worst
