"""The interval-mean records (:mod:`vehicle_mbs.outputs` "Recording rule") as running sums, compiled (numba).

:func:`vehicle_mbs.outputs.interval_means` stacks the N contact batches of an interval and averages them;
:class:`IntervalAccumulator` adds each step into running sums instead (:func:`record_step`, one compiled call
per step, no array created) and turns the sums into the record at the interval's end (:func:`record_finish`,
one compiled call), by the same rule:

* per slot: ``active`` = active at any step, n_act = the number of active steps; the forces f_normal_W,
  f_tangent_W (N) = sum over the active steps / N (an inactive step counts as zero force);
* the other per-slot quantities x (packed into :data:`NSTATE` columns, :data:`STATE_COLUMNS`) = the mean weighted
  by w = |f_normal_W + f_tangent_W| (N) over the active steps, sum w x / sum w; one active step gives its x exactly
  (0 + x), active steps without weight the plain mean sum x / n_act, never active 0
  (:func:`vehicle_mbs.outputs.weighted_mean`);
* per wheel (4 wheelsets x 2 sides): Q = (1 / N) sum_steps f_wheel . zeta_T, Y_eta = (1 / N) sum f_wheel . eta_T
  with f_wheel (N) the sum of the wheel's active patch forces of the step and zeta_T, eta_T the track frame's
  axes at the wheelset in that step; n_active, the flange flag and the wheel's s_rail (the patches' mean s_rail
  weighted by their mean normal force |f_normal_W|, same single/plain rules) from the mean point record.

The sums run over the steps in their order, as numpy's reductions over the stacked step axis do, so the state
columns and forces equal the numpy path's; Q and Y_eta may differ by round-off (numpy sums the step and vector
axes in one reduction). tests/test_vehicle_records_nb.py compares both, compiled and interpreted.

:func:`sample_step` / :func:`sample_finish` do the same for the co-simulation's load samples (``cosim.adapters.
mean_sample``: the force on the rail f_W = -(f_n + f_t) (N) of the active steps / N, s_rail and p_rail_W (m)
weighted by |f_W|).
"""

from __future__ import annotations

import math

from contact.slots import FLANGE_ANGLE, NPATCH
from railcore.numba_opt import AVAILABLE as AVAILABLE  # re-exported: callers read _records_nb.AVAILABLE
from railcore.numba_opt import njit as _njit

#: the per-slot quantities averaged with the force weights, in the order of vehicle_mbs.outputs._STATE_FIELDS,
#: and their column counts in the packed state
STATE_COLUMNS = (("s_rail", 1), ("p_wheel_W", 3), ("p_rail_W", 3), ("penetration", 1), ("a", 1), ("b", 1),
                 ("nu_x", 1), ("nu_y", 1), ("phi", 1), ("u_wheel", 1), ("u_rail", 1), ("contact_angle", 1),
                 ("rolling_radius", 1))
NSTATE = 17
C_ANGLE = 15  # column of the contact angle
C_FN, C_FT = NSTATE, NSTATE + 3  # columns of the mean forces in the record's float fields
NVALUE = NSTATE + 6


@_njit
def _add(SWX, SX, k, c, j, x, w):
    SWX[k, c, j] += w * x
    SX[k, c, j] += x


@_njit
def record_step(act, fn, ft, s_rail, p_wheel, p_rail, pen, a, b, nu_x, nu_y, phi, u_wheel, u_rail, angle, rr,
                frames, cnt, W, SWX, SX, FN, FT, QY):
    """Add one step to the running sums (module doc). In: act (m,NSLOT) bool; fn, ft, p_wheel, p_rail (m,NSLOT,3)
    N, m; s_rail, pen, a, b, u_wheel, u_rail, rr (m,NSLOT) m; nu_x, nu_y (-), phi (1/m), angle (rad)
    (m,NSLOT); frames (m,3,3) the track frames at the wheelsets. In/out: cnt (m,NSLOT) int64 active steps, W
    (m,NSLOT) N sum of weights, SWX, SX (m,NSLOT,NSTATE) sums of w x and of x over the active steps, FN, FT
    (m,NSLOT,3) N force sums, QY (m,2,2) N sums of f_wheel . zeta_T (QY[..., 0]) and . eta_T (QY[..., 1])."""
    m, ns = act.shape
    for k in range(m):
        for s in range(2):
            g0 = 0.0
            g1 = 0.0
            g2 = 0.0
            for jp in range(NPATCH):
                c = NPATCH * s + jp
                if not act[k, c]:
                    continue
                f0 = fn[k, c, 0] + ft[k, c, 0]
                f1 = fn[k, c, 1] + ft[k, c, 1]
                f2 = fn[k, c, 2] + ft[k, c, 2]
                g0 += f0
                g1 += f1
                g2 += f2
                w = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
                cnt[k, c] += 1
                W[k, c] += w
                for i in range(3):
                    FN[k, c, i] += fn[k, c, i]
                    FT[k, c, i] += ft[k, c, i]
                _add(SWX, SX, k, c, 0, s_rail[k, c], w)
                for i in range(3):
                    _add(SWX, SX, k, c, 1 + i, p_wheel[k, c, i], w)
                    _add(SWX, SX, k, c, 4 + i, p_rail[k, c, i], w)
                _add(SWX, SX, k, c, 7, pen[k, c], w)
                _add(SWX, SX, k, c, 8, a[k, c], w)
                _add(SWX, SX, k, c, 9, b[k, c], w)
                _add(SWX, SX, k, c, 10, nu_x[k, c], w)
                _add(SWX, SX, k, c, 11, nu_y[k, c], w)
                _add(SWX, SX, k, c, 12, phi[k, c], w)
                _add(SWX, SX, k, c, 13, u_wheel[k, c], w)
                _add(SWX, SX, k, c, 14, u_rail[k, c], w)
                _add(SWX, SX, k, c, 15, angle[k, c], w)
                _add(SWX, SX, k, c, 16, rr[k, c], w)
            QY[k, s, 0] += g0 * frames[k, 0, 2] + g1 * frames[k, 1, 2] + g2 * frames[k, 2, 2]
            QY[k, s, 1] += g0 * frames[k, 0, 1] + g1 * frames[k, 1, 1] + g2 * frames[k, 2, 1]


@_njit
def _mean(cnt, W, SWX, SX, k, c, j):
    """The weighted-mean rule of one state column (module doc)."""
    n = cnt[k, c]
    if n == 0:
        return 0.0
    if n == 1:
        return SX[k, c, j]
    if W[k, c] > 0.0:
        return SWX[k, c, j] / W[k, c]
    return SX[k, c, j] / n


@_njit
def record_finish(n_steps, cnt, W, SWX, SX, FN, FT, QY, V, act, QYm, n_act, flange, sr_wheel, any_act):
    """The record of the interval from the sums of :func:`record_step` over its ``n_steps`` steps. Out: V
    (m,NSLOT,NVALUE) the point record's float fields in POINT_DTYPE's order (the NSTATE state means, then the mean
    forces f_normal_W, f_tangent_W (N)), act (m,NSLOT) bool, QYm (m,2,2) N mean Q and Y_eta, per wheel (m,2): n_act
    int64 active patches, flange bool, sr_wheel (m) the normal-load-weighted s_rail of its active patches and
    any_act bool (False: no active patch, sr_wheel 0)."""
    m, ns = cnt.shape
    for k in range(m):
        for c in range(ns):
            act[k, c] = cnt[k, c] > 0
            for j in range(NSTATE):
                V[k, c, j] = _mean(cnt, W, SWX, SX, k, c, j)
            for i in range(3):
                V[k, c, C_FN + i] = FN[k, c, i] / n_steps
                V[k, c, C_FT + i] = FT[k, c, i] / n_steps
        for s in range(2):
            QYm[k, s, 0] = QY[k, s, 0] / n_steps
            QYm[k, s, 1] = QY[k, s, 1] / n_steps
            na = 0
            fl = False
            wsum = 0.0
            wx = 0.0
            x1 = 0.0
            for jp in range(NPATCH):
                c = NPATCH * s + jp
                if act[k, c]:
                    na += 1
                    if V[k, c, C_ANGLE] > FLANGE_ANGLE:
                        fl = True
                    f0, f1, f2 = V[k, c, C_FN], V[k, c, C_FN + 1], V[k, c, C_FN + 2]
                    N = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
                    wsum += N
                    wx += N * V[k, c, 0]
                    x1 += V[k, c, 0]
            n_act[k, s] = na
            flange[k, s] = fl
            any_act[k, s] = na > 0
            if na == 0:
                sr_wheel[k, s] = 0.0
            elif na == 1:
                sr_wheel[k, s] = x1
            elif wsum > 0.0:
                sr_wheel[k, s] = wx / wsum
            else:
                sr_wheel[k, s] = x1 / na


@_njit
def sample_step(act, fn, ft, s_rail, p_rail, cnt, W, SWX, SX, F):
    """One step of the co-simulation's load sample (module doc), slots flattened: act (n,) bool, fn, ft, p_rail
    (n,3) N, m, s_rail (n,) m. In/out: cnt (n,) int64, W (n,) N, SWX, SX (n,4) sums of w x and x for the columns
    (s_rail, p_rail_W), F (n,3) N the sum of the forces ON THE RAIL -(f_n + f_t) of the active steps."""
    for c in range(act.shape[0]):
        if not act[c]:
            continue
        f0 = -(fn[c, 0] + ft[c, 0])
        f1 = -(fn[c, 1] + ft[c, 1])
        f2 = -(fn[c, 2] + ft[c, 2])
        w = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        cnt[c] += 1
        W[c] += w
        F[c, 0] += f0
        F[c, 1] += f1
        F[c, 2] += f2
        SWX[c, 0] += w * s_rail[c]
        SX[c, 0] += s_rail[c]
        for i in range(3):
            SWX[c, 1 + i] += w * p_rail[c, i]
            SX[c, 1 + i] += p_rail[c, i]


@_njit
def sample_finish(n_steps, cnt, W, SWX, SX, F, s_out, p_out, f_out, act_out):
    """The sample of the interval from the sums of :func:`sample_step`: s_out (n,) m, p_out (n,3) m, f_out (n,3) N
    (the mean force on the rail over all n_steps steps), act_out (n,) bool."""
    for c in range(cnt.shape[0]):
        n = cnt[c]
        act_out[c] = n > 0
        for i in range(3):
            f_out[c, i] = F[c, i] / n_steps
        for j in range(4):
            if n == 0:
                x = 0.0
            elif n == 1:
                x = SX[c, j]
            elif W[c] > 0.0:
                x = SWX[c, j] / W[c]
            else:
                x = SX[c, j] / n
            if j == 0:
                s_out[c] = x
            else:
                p_out[c, j - 1] = x
