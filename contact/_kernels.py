"""Scalar contact-search kernels (equations 14-15), compiled with numba when available.

Set the environment variable ``RAILCOSIM_NUMBA=0`` before importing to force the pure-Python path (same code,
interpreted; slow but identical results, tested in tests/test_contact_search_modes.py).

Surfaces (see :mod:`contact.surfaces` for the full description and frames):

* wheel  ``r_w(s_w, u_w) = p_S + sig_w (L + y_w(u_w)) e_y + (r0 + z_w(u_w)) (sin s_w e_x - cos s_w e_z)``
  with ``(e_x, e_y, e_z)`` the non-spinning axle frame (columns in W), ``sig_w = +1`` left wheel, -1 right;
* rail   ``r_r(s, u_r) = R(s) + A(s) (0, sig_r y_r(u_r), z_r(u_r))`` with the rail head origin ``R`` and frame ``A``
  expanded to second order about the section ``s0``: ``R = R0 + R1 ds + R2 ds^2/2``, same for ``A``;
  ``sig_r = +1`` left rail, -1 right (docs/interfaces.md: y_p to the left).

Equation 14 (Pombo): with ``d = r_r - r_w`` and ``n = t_s x t_u`` (outward rail normal, into the wheel)::

    d . t_s = 0,   d . t_u = 0,   n . t_ws = 0,   n . t_wu = 0

solved by Newton with the analytic Jacobian (second derivatives of both surfaces). Equation 15: penetration
``delta = d . n/|n| > 0``.

Per candidate (one wheel's tread or flange set against its rail), :func:`solve_candidates`:

1. Newton from the warm start (previous solution) when it was valid;
2. otherwise the fallback scan (:func:`_scan`): the wheel circles' lowest points over the set, their vertical gap
   to the rail profile in the section, the lowest interior discrete local minimum (preferring the part of the set
   outside the tread/flange overlap) seeds Newton; a second seed (the lowest overall) is tried if that fails;
3. a set without a valid point keeps a sound lower bound of its clearance; its later scans are skipped while the
   wheel has provably moved less than that (:func:`_moved`);
4. a warm tread point is re-checked by a scan after every VERIFY_DIST of relative motion, so that a deeper local
   minimum (the contact jump of near-conformal treads) is not missed;
5. a flange set within FLANGE_SECOND_GAP of contact is searched every step for its two deepest distinct local
   minima (the S1002 R13 root on the UIC60 gauge corner, contact angle ~0.5 rad, and the flank, ~1.2 rad; seeds:
   the remembered second minimum and both scan seeds) and the deepest is the set's point, so that its penetration
   is the largest one, continuous in the pose. A warm start that follows one of them misses the other's
   penetration, which then appears in one step as a 100-300 kN impact; that made the leading outer wheel of the
   car bounce on the flange in the 300 m curves (tests/test_contact_flange_sweep.py). Where the two depths cross,
   the point jumps and its normal turns by ~40 degrees: the contact jump of the rigid-point model (both minima
   end one near-conformal interpenetration arc, one patch: counted as two Hertz points they doubled the flange
   stiffness and the car's flanging wheel bounced, README "Known limitations"). A flange point
   that neither its warm start nor the scan finds again is continued from the last one by seeds shifted along
   both profiles (SHIFT_SEEDS).

Everything compiled lives in this one module on purpose: numba's on-disk cache does not notice changes in the
source of *other* modules whose jitted functions are called, so splitting it would risk running stale code.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .slots import NPATCH as _SLOTS_NPATCH

_USE_NUMBA = os.environ.get("RAILCOSIM_NUMBA", "1") != "0"
NUMBA = False
if _USE_NUMBA:
    try:
        import numba

        _jit = numba.njit(cache=True, fastmath=False, nogil=True)
        NUMBA = True
    except ImportError:  # optional accelerator
        _jit = None
if not NUMBA:

    def _jit(f):
        return f


# column layout of the candidate input rows (float) -------------------------------------------------------------
F_PS, F_EX, F_EY, F_EZ = 0, 3, 6, 9
F_SIGW, F_L, F_R0, F_UWLO, F_UWHI = 12, 13, 14, 15, 16
F_R0V, F_R1V, F_R2V = 17, 20, 23
F_A0, F_A1, F_A2 = 26, 35, 44
F_SIGR, F_UEXCL, F_UPREF = 53, 54, 55
# F_UEXCL: the flange set's samples above it (the overlap) are left out of its clearance bound;
# (F_UPREF, F_UEXCL): the part of a set outside the overlap, whose minima the scan prefers
F_VS, F_WS, F_VU, F_WT, F_CEN = 56, 59, 62, 65, 68   # wheelset v, omega; rail section v, omega; centroid
NF = 71
# output columns
O_OK, O_PEN, O_PW, O_PR, O_N, O_T1, O_T2 = 0, 1, 2, 5, 8, 11, 14
O_RHO, O_KW1, O_KW2, O_KR2, O_ANGLE, O_YW, O_YR, O_IT, O_FB = 17, 18, 19, 20, 21, 22, 23, 24, 25
O_VREL, O_OMN, O_VREF, O_PENDOT, O_ACT = 26, 29, 30, 31, 32   # v_rel in the contact frame, omega_rel.n, V, rate
O_A, O_B = 33, 34                                              # relative curvatures along t1, t2 (1/m)
O_NEFF = 35    # d ln N / d ln delta of the elastic load (1.5 Hertz; the conformal patches' own, contact.conformal)
NO = 36
#: scan memory per candidate (see solve_candidates): flag, conservative gap lower bound, tape-circle centre and
#: axle direction in the rail frame at the time of the scan; [8:12] the flange set's second local minimum
#: (ds, u_r, s_w, u_w) and [12] its flag (1 = remembered)
NS = 13
#: a flange point closer than this (m) to contact makes the search look for the set's second local minimum
FLANGE_SECOND_GAP = 2e-3
#: continuation seeds (m) for a flange point lost by Newton and scan: shifts along both profiles
SHIFT_SEEDS = np.array([-0.001, 0.001, -0.002, 0.002, -0.003, 0.003, -0.004, 0.004, -0.006, 0.006])
SKIP_MARGIN = 2e-4
#: clearance bounds are computed up to this distance (m)
D_CAP = 6e-3
#: relative motion (m) after which a warm-started tread point is checked against a scan for a deeper minimum
VERIFY_DIST = 2e-4
DUPLICATE_DIST = 1e-3

MAX_IT = 30
TOL_STEP = 1e-11
CONFORMAL_TOL = 0.02


@_jit
def _find(B, i0, i1, u):
    """Segment index j in [i0, i1-2] with B[j] <= u < B[j+1] (binary search)."""
    lo = i0
    hi = i1 - 1
    if u <= B[lo]:
        return lo
    if u >= B[hi]:
        return hi - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if B[mid] <= u:
            lo = mid
        else:
            hi = mid
    return lo


@_jit
def _pp(B, C, j, u):
    """Value, first and second derivative of the cubic in segment j at u."""
    t = u - B[j]
    a3 = C[0, j]
    a2 = C[1, j]
    a1 = C[2, j]
    a0 = C[3, j]
    return ((a3 * t + a2) * t + a1) * t + a0, (3.0 * a3 * t + 2.0 * a2) * t + a1, 6.0 * a3 * t + 2.0 * a2


# 3-vectors are tuples of floats (no heap allocation under numba)
@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@_jit
def _mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@_jit
def _axpy(a, s, b):
    """a + s b"""
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


@_jit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_jit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_jit
def _vec(c, k):
    return (c[k], c[k + 1], c[k + 2])


@_jit
def _col(c, k, j):
    """Column j of the 3x3 matrix stored row-major at c[k:k+9]."""
    return (c[k + j], c[k + 3 + j], c[k + 6 + j])


@_jit
def _geom(c, B, CY, CZ, iw0, iw1, ir0, ir1, q, want_jac):
    """Residual F (4,) of equation 14, its Jacobian J (4,4) (zeros unless want_jac) and geometric quantities at
    q = (ds, u_r, s_w, u_w). Returns (F, J, r_w, r_r, n (unnormalized), t_ws, e_r, wheel y, y', y'', z', z'',
    rail y, y', y'', z', z'')."""
    ds, ur, sw, uw = q[0], q[1], q[2], q[3]
    pS = _vec(c, F_PS)
    ex = _vec(c, F_EX)
    ey = _vec(c, F_EY)
    ez = _vec(c, F_EZ)
    sigw = c[F_SIGW]
    L = c[F_L]
    r0 = c[F_R0]
    sigr = c[F_SIGR]
    # wheel profile and surface of revolution
    jw = _find(B, iw0, iw1, uw)
    yw, yw1, yw2 = _pp(B, CY, jw, uw)
    zw, zw1, zw2 = _pp(B, CZ, jw, uw)
    rho = r0 + zw
    sn = math.sin(sw)
    cs = math.cos(sw)
    er = _axpy(_mul(ex, sn), -cs, ez)          # radial direction at angle s_w
    et = _axpy(_mul(ex, cs), sn, ez)           # circumferential direction
    rw = _axpy(_axpy(pS, sigw * (L + yw), ey), rho, er)
    tws = _mul(et, rho)
    twu = _axpy(_mul(ey, sigw * yw1), zw1, er)
    # rail profile, section expanded to second order in ds
    jr = _find(B, ir0, ir1, ur)
    yr, yr1, yr2 = _pp(B, CY, jr, ur)
    zr, zr1, zr2 = _pp(B, CZ, jr, ur)
    py, pz = sigr * yr, zr
    py1, pz1 = sigr * yr1, zr1
    py2, pz2 = sigr * yr2, zr2
    h2 = 0.5 * ds * ds
    a1 = _axpy(_axpy(_col(c, F_A0, 1), ds, _col(c, F_A1, 1)), h2, _col(c, F_A2, 1))
    a2 = _axpy(_axpy(_col(c, F_A0, 2), ds, _col(c, F_A1, 2)), h2, _col(c, F_A2, 2))
    d1 = _axpy(_col(c, F_A1, 1), ds, _col(c, F_A2, 1))
    d2 = _axpy(_col(c, F_A1, 2), ds, _col(c, F_A2, 2))
    R = _axpy(_axpy(_vec(c, F_R0V), ds, _vec(c, F_R1V)), h2, _vec(c, F_R2V))
    Rd = _axpy(_vec(c, F_R1V), ds, _vec(c, F_R2V))
    rr = _axpy(_axpy(R, py, a1), pz, a2)
    ts = _axpy(_axpy(Rd, py, d1), pz, d2)
    tu = _axpy(_mul(a1, py1), pz1, a2)
    n = _mul(_cross(ts, tu), sigr)             # outward (into the wheel) for profiles ordered field side positive
    d = _sub(rr, rw)
    F = np.empty(4)
    F[0] = _dot(d, ts)
    F[1] = _dot(d, tu)
    F[2] = _dot(n, tws)
    F[3] = _dot(n, twu)
    J = np.zeros((4, 4))
    if want_jac:
        e1 = _col(c, F_A2, 1)
        e2 = _col(c, F_A2, 2)
        rss = _axpy(_axpy(_vec(c, F_R2V), py, e1), pz, e2)
        rsu = _axpy(_mul(d1, py1), pz1, d2)
        ruu = _axpy(_mul(a1, py2), pz2, a2)
        ns = _mul(_add(_cross(rss, tu), _cross(ts, rsu)), sigr)
        nu = _mul(_add(_cross(rsu, tu), _cross(ts, ruu)), sigr)
        wss = _mul(er, -rho)
        wsu = _mul(et, zw1)
        wuu = _axpy(_mul(ey, sigw * yw2), zw2, er)
        J[0, 0] = _dot(ts, ts) + _dot(d, rss)
        J[0, 1] = _dot(tu, ts) + _dot(d, rsu)
        J[0, 2] = -_dot(tws, ts)
        J[0, 3] = -_dot(twu, ts)
        J[1, 0] = _dot(ts, tu) + _dot(d, rsu)
        J[1, 1] = _dot(tu, tu) + _dot(d, ruu)
        J[1, 2] = -_dot(tws, tu)
        J[1, 3] = -_dot(twu, tu)
        J[2, 0] = _dot(ns, tws)
        J[2, 1] = _dot(nu, tws)
        J[2, 2] = _dot(n, wss)
        J[2, 3] = _dot(n, wsu)
        J[3, 0] = _dot(ns, twu)
        J[3, 1] = _dot(nu, twu)
        J[3, 2] = _dot(n, wsu)
        J[3, 3] = _dot(n, wuu)
    return F, J, rw, rr, n, tws, er, yw, yw1, yw2, zw1, zw2, yr, yr1, yr2, zr1, zr2


@_jit
def _solve4(J, b):
    """Solve the 4x4 system J x = b by Gaussian elimination with partial pivoting (NaN if singular)."""
    M = J.copy()
    x = b.copy()
    for k in range(4):
        p = k
        for i in range(k + 1, 4):
            if abs(M[i, k]) > abs(M[p, k]):
                p = i
        if not abs(M[p, k]) > 1e-300:
            x[:] = np.nan
            return x
        if p != k:
            for j in range(4):
                t = M[k, j]
                M[k, j] = M[p, j]
                M[p, j] = t
            t = x[k]
            x[k] = x[p]
            x[p] = t
        for i in range(k + 1, 4):
            f = M[i, k] / M[k, k]
            for j in range(k, 4):
                M[i, j] -= f * M[k, j]
            x[i] -= f * x[k]
    for k in range(3, -1, -1):
        acc = x[k]
        for j in range(k + 1, 4):
            acc -= M[k, j] * x[j]
        x[k] = acc / M[k, k]
    return x


@_jit
def _newton(c, B, CY, CZ, iw, ir, q):
    """Newton iterations on equation 14 from q (modified in place); returns iterations used (< 0: failed)."""
    uwlo, uwhi = c[F_UWLO], c[F_UWHI]
    urlo, urhi = B[ir[0]], B[ir[1] - 1]
    for it in range(MAX_IT):
        F, J, rw, rr, n, tws, er, yw, yw1, yw2, zw1, zw2, yr, yr1, yr2, zr1, zr2 = _geom(
            c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], q, True)
        dq = _solve4(J, -F)
        if not np.all(np.isfinite(dq)):
            return -1
        # trust region: keep the step inside the locally valid expansion and profile ranges
        scale = 1.0
        for k in range(4):
            lim = 0.04 if k == 2 else (0.02 if k == 0 else 0.004)
            if abs(dq[k]) * scale > lim:
                scale = lim / abs(dq[k])
        q += scale * dq
        if q[3] < uwlo - 0.002 or q[3] > uwhi + 0.002 or q[1] < urlo or q[1] > urhi:
            return -1
        if abs(q[2]) > 0.6 or abs(q[0]) > 0.3:
            return -1
        if scale == 1.0 and abs(dq[0]) + abs(dq[1]) + abs(dq[3]) + 0.5 * abs(dq[2]) < TOL_STEP:
            return it + 1
    return -1


@_jit
def _rail_segment_at_y(CY, ir0, ir1, y):
    """Rail spline segment whose break value y(B[j]) = CY[3, j] is the last one <= y (binary search; the rail
    profile's y increases along its parameter, a validated property of the profile)."""
    lo = ir0
    hi = ir1 - 2
    while hi - lo > 0:
        mid = (lo + hi + 1) // 2
        if CY[3, mid] <= y:
            lo = mid
        else:
            hi = mid - 1
    return lo


@_jit
def _scan(c, B, CY, CZ, iw, ir, q, nsamp, RV, qalt):
    """Fallback seed: for nsamp wheel profile parameters in the set, the wheel circle's lowest point with respect
    to the rail's up axis at s0 and its height over the rail profile in the s0 section (the yaw-corrected section);
    q <- the lowest interior discrete local minimum, preferring those outside the overlap with the other set;
    qalt <- the lowest one overall (qalt[0] = nan when it is the same). Returns (found, g_low): g_low (m) is a lower
    bound of the
    Euclidean clearance between the wheel set's section curve (samples with u_w <= c[F_UEXCL]) and the rail
    profile: the smallest distance from a
    sample to the rail polyline vertices RV (nv, 2) minus half the largest sample chord and half the largest vertex
    spacing (each curve point lies within half a chord of a sample or vertex) minus 0.1 mm for the sagittae."""
    uwlo, uwhi = c[F_UWLO], c[F_UWHI]
    pS = _vec(c, F_PS)
    ex = _vec(c, F_EX)
    ey = _vec(c, F_EY)
    ez = _vec(c, F_EZ)
    sigw, L, r0, sigr = c[F_SIGW], c[F_L], c[F_R0], c[F_SIGR]
    R0 = _vec(c, F_R0V)
    R1 = _vec(c, F_R1V)
    a0 = _col(c, F_A0, 0)
    a1 = _col(c, F_A0, 1)
    zeta = _col(c, F_A0, 2)
    v = _axpy(zeta, -_dot(zeta, ey), ey)
    v = _mul(v, -1.0 / math.sqrt(_dot(v, v)))
    sw = math.atan2(_dot(v, ex), -_dot(v, ez))
    speed = math.sqrt(_dot(R1, R1))
    ir0, ir1 = ir[0], ir[1]
    ylo = CY[3, ir0]
    yhi, _, _ = _pp(B, CY, ir1 - 2, B[ir1 - 1])
    best = np.inf
    best_any = np.inf
    best_pref = False
    g_prev2 = np.inf
    g_prev = np.inf
    found = False
    d_min = np.inf      # squared
    chord = 0.0
    yt_prev = np.nan
    zt_prev = np.nan
    x_prev = 0.0
    ur_prev = 0.0
    uw_prev = 0.0
    for k in range(nsamp + 1):
        g = np.inf
        x0 = 0.0
        ur = 0.0
        uw = uwlo + (uwhi - uwlo) * k / (nsamp - 1)
        if k < nsamp:
            jw = _find(B, iw[0], iw[1], uw)
            yw, _, _ = _pp(B, CY, jw, uw)
            zw, _, _ = _pp(B, CZ, jw, uw)
            p = _axpy(_axpy(pS, sigw * (L + yw), ey), r0 + zw, v)
            dp = _sub(p, R0)
            x0 = _dot(a0, dp)
            yt = sigr * _dot(a1, dp)        # side-neutral lateral coordinate of the wheel point
            zt = _dot(zeta, dp)
            if k > 0:
                chord = max(chord, math.sqrt((yt - yt_prev) ** 2 + (zt - zt_prev) ** 2))
            yt_prev = yt
            zt_prev = zt
            if uw <= c[F_UEXCL]:
                # vertices within D_CAP laterally (RV is sorted by y): the bound is capped at D_CAP anyway
                nvv = RV.shape[0]
                lo_v = 0
                hi_v = nvv
                while lo_v < hi_v:
                    mid = (lo_v + hi_v) // 2
                    if RV[mid, 0] < yt - D_CAP:
                        lo_v = mid + 1
                    else:
                        hi_v = mid
                iv = lo_v
                while iv < nvv and RV[iv, 0] <= yt + D_CAP:
                    dv = (RV[iv, 0] - yt) ** 2 + (RV[iv, 1] - zt) ** 2
                    if dv < d_min:
                        d_min = dv
                    iv += 1
            if ylo < yt < yhi:
                # rail y increases along its parameter (validated profile): binary search of the segment on
                # the break values y(B[j]) = CY[3, j], then Newton on the segment's cubic
                jj = _rail_segment_at_y(CY, ir0, ir1, yt)
                yb1 = CY[3, jj + 1] if jj + 1 < ir1 - 1 else yhi
                ur = B[jj]
                if yb1 > CY[3, jj]:
                    ur = B[jj] + (B[jj + 1] - B[jj]) * (yt - CY[3, jj]) / (yb1 - CY[3, jj])
                for _ in range(3):
                    ym, ym1, _ = _pp(B, CY, jj, ur)
                    if ym1 != 0.0:
                        ur -= (ym - yt) / ym1
                zr, _, _ = _pp(B, CZ, jj, ur)
                g = zt - zr
        # sample k-1 is an interior discrete local minimum? (minima outside the overlap with the other set win,
        # so that a tread and a flange point can be found at once)
        if 2 <= k <= nsamp - 1 and g_prev < np.inf and g_prev <= g_prev2 and g_prev <= g:   # interior, on the rail
            if g_prev < best_any:
                best_any = g_prev
                qalt[0] = x_prev / speed
                qalt[1] = ur_prev
                qalt[3] = uw_prev
            pref = c[F_UPREF] < uw_prev < c[F_UEXCL]
            if (pref and not best_pref) or (pref == best_pref and g_prev < best):
                best = g_prev
                best_pref = pref
                q[0] = x_prev / speed
                q[1] = ur_prev
                q[3] = uw_prev
                found = True
        g_prev2 = g_prev
        g_prev = g
        x_prev = x0
        ur_prev = ur
        uw_prev = uw
    q[2] = sw
    qalt[2] = sw
    if best_any == best and qalt[3] == q[3]:
        qalt[0] = np.nan
    hv = 0.0
    for iv in range(1, RV.shape[0]):
        hv = max(hv, math.sqrt((RV[iv, 0] - RV[iv - 1, 0]) ** 2 + (RV[iv, 1] - RV[iv - 1, 1]) ** 2))
    # with yaw, the flange ring reaches the gauge face ahead of / behind the lowest points: up to
    # sqrt(2 r h) ~ 0.2 m (h ~ 40 mm below the crown) times the yaw of the axle relative to the rail
    yaw = abs(_dot(a0, ey))
    g_low = math.sqrt(min(d_min, D_CAP * D_CAP)) - 0.5 * chord - 0.5 * hv - 1e-4 - 0.2 * yaw
    return found, g_low


@_jit
def _moved(c, xr, er_, mem, klong):
    """Measure (m) of the motion of the wheel relative to the rail frame since the pose stored in mem[2:8]:
    lateral + vertical shift of the tape-circle centre + klong x its longitudinal shift (the rail's lateral and
    vertical slope along the track, e.g. irregularities) + (r0 + 0.13 m) x the change of the axle direction.
    With klong = 0.01 it bounds the displacement of any wheel surface point (used for skipping scans)."""
    return (abs(xr[1] - mem[3]) + abs(xr[2] - mem[4]) + klong * abs(xr[0] - mem[2])
            + (c[F_R0] + 0.13) * math.sqrt((er_[0] - mem[5]) ** 2 + (er_[1] - mem[6]) ** 2 + (er_[2] - mem[7]) ** 2))


@_jit
def _remember(mem, xr, er_):
    for k in range(3):
        mem[2 + k] = xr[k]
        mem[5 + k] = er_[k]


@_jit
def _quality(c, B, CY, CZ, iw, ir, q):
    """(valid, penetration) of a converged point: inside its set and a genuine local minimum (as in
    solve_candidates), penetration (m) along the unit normal."""
    F, J, rw, rr, nr, tws, er, yw, yw1, yw2, zw1, zw2, yr, yr1, yr2, zr1, zr2 = _geom(
        c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], q, False)
    nn = _mul(nr, 1.0 / math.sqrt(_dot(nr, nr)))
    ok = _curvatures(c, B, CZ, iw, q, nn, er, yw1, yw2, zw1, zw2, yr1, yr2, zr1, zr2)[4]
    return ok, _dot(_sub(rr, rw), nn)


@_jit
def _curvatures(c, B, CZ, iw, q, nn, er, yw1, yw2, zw1, zw2, yr1, yr2, zr1, zr2):
    """(rho (m) rolling radius, kw1, kw2, kr2 (1/m) principal curvatures, valid) of a point q with unit normal nn
    and the profile derivatives of :func:`_geom`; valid: inside its set and a genuine local minimum of the
    separation."""
    rho = c[F_R0] + _pp(B, CZ, _find(B, iw[0], iw[1], q[3]), q[3])[0]
    # principal curvatures, convex positive: wheel rolling direction cos(angle(n, radial))/rho; wheel profile
    # -kappa_w (z_w is a radius offset, so a tread bulging towards the rail has z_w'' < 0); rail profile
    # -kappa_r (z_r up: a crown has z_r'' < 0); u runs towards +y in both
    kw1 = -_dot(nn, er) / rho
    kw2 = -(yw1 * zw2 - zw1 * yw2) / (yw1 * yw1 + zw1 * zw1) ** 1.5
    kr2 = -(yr1 * zr2 - zr1 * yr2) / (yr1 * yr1 + zr1 * zr1) ** 1.5
    inside = c[F_UWLO] <= q[3] <= c[F_UWHI]
    # genuine local minimum of the separation: positive relative curvature; a (numerically) conformal
    # pair, e.g. the S1002 flange root R13 on the UIC60 gauge corner R13, counts within 2 %
    local_min = (kw2 + kr2 > -CONFORMAL_TOL * (abs(kw2) + abs(kr2))) and kw1 > 0.0
    return rho, kw1, kw2, kr2, inside and local_min


@_jit
def _scan_ref(c):
    """Tape-circle centre (3) and axle direction (3) of the candidate's wheel in the rail frame at s0."""
    pS = _vec(c, F_PS)
    ey = _vec(c, F_EY)
    dp = _sub(_axpy(pS, c[F_SIGW] * c[F_L], ey), _vec(c, F_R0V))
    a0 = _col(c, F_A0, 0)
    a1 = _col(c, F_A0, 1)
    a2 = _col(c, F_A0, 2)
    return (_dot(a0, dp), _dot(a1, dp), _dot(a2, dp)), (_dot(a0, ey), _dot(a1, ey), _dot(a2, ey))


@_jit
def _second_minimum(c, B, CY, CZ, iw, ir, qj, q2nd, srj, ns, rv, ok1, pen1):
    """Deepest and second-deepest distinct valid local minima of a flange set (distinct: wheel parameters more
    than 1 mm apart). Seeds: the remembered second minimum (srj[8:12], with the primary's ds) and both seeds of a
    scan. qj (in/out) becomes the deepest, q2nd (out) the second one. Returns (found second, primary swapped)."""
    seeds = np.full((3, 4), np.nan)
    if srj[12] == 1.0:
        seeds[0, :] = srj[8:12]
        seeds[0, 0] = qj[0]
    qs = np.zeros(4)
    qa = np.zeros(4)
    found, _ = _scan(c, B, CY, CZ, iw, ir, qs, ns, rv, qa)
    if found:
        seeds[1, :] = qs
        if not np.isnan(qa[0]):
            seeds[2, :] = qa
    pen_b = pen1 if ok1 else -1e300
    has2 = False
    pen2 = -1e300
    swapped = False
    for k in range(3):
        if np.isnan(seeds[k, 0]):
            continue
        q3 = seeds[k].copy()
        if _newton(c, B, CY, CZ, iw, ir, q3) < 0:
            continue
        ok3, pen3 = _quality(c, B, CY, CZ, iw, ir, q3)
        if not ok3:
            continue
        if pen_b > -1e299 and abs(q3[3] - qj[3]) <= 1e-3:
            # the same minimum or a deeper neighbour of it (the flank holds close shallow minima)
            if pen3 > pen_b + 1e-12:
                qj[:] = q3
                pen_b = pen3
                swapped = True
            continue
        if pen3 > pen_b:
            if pen_b > -1e299:
                q2nd[:] = qj
                pen2 = pen_b
                has2 = True
            qj[:] = q3
            pen_b = pen3
            swapped = True
        elif not has2 or pen3 > pen2:
            q2nd[:] = q3
            pen2 = pen3
            has2 = True
    return has2, swapped


@_jit
def _vrel(c, pw, pr):
    """Relative velocity (W, m/s) of the wheel's material point pw (v_S + omega x (p_w - p_S)) against the rail's
    pr (u_dot + theta_dot x (p_r - centroid))."""
    vw = _add(_vec(c, F_VS), _cross(_vec(c, F_WS), _sub(pw, _vec(c, F_PS))))
    vr = _add(_vec(c, F_VU), _cross(_vec(c, F_WT), _sub(pr, _vec(c, F_CEN))))
    return _sub(vw, vr)


@_jit
def _kinematics(c, pw, pr, nn, t1, t2, o):
    """The kinematic columns of an output row o for the contact frame (t1, t2, nn) at the wheel point pw and the
    rail point pr (W): material-point velocities, wheel v_S + omega x (p_w - p_S), rail u_dot + theta_dot x
    (p_r - centroid); v_rel = v_w - v_r in the contact frame (O_VREL), the relative spin about n (O_OMN), the
    reference speed v_S . t1 (O_VREF) and the approach rate (O_PENDOT)."""
    vrel = _vrel(c, pw, pr)
    o[O_VREL] = _dot(vrel, t1)
    o[O_VREL + 1] = _dot(vrel, t2)
    o[O_VREL + 2] = _dot(vrel, nn)
    o[O_OMN] = _dot(_sub(_vec(c, F_WS), _vec(c, F_WT)), nn)
    o[O_VREF] = _dot(_vec(c, F_VS), t1)
    o[O_PENDOT] = -o[O_VREL + 2]


@_jit
def solve_candidates(cf, ci, B, CY, CZ, q, warm, out, nsamp, sref, RV):
    """Contact search for n candidates (one wheel's tread or flange set against one rail each).

    cf (n, NF) float rows (layout above); ci (n, 4) int: wheel spline break range [i0, i1), rail range;
    B (m,), CY, CZ (4, m): concatenated spline breaks/coefficients; q (n, 4) in/out parameters
    (ds = s - s0 (m), u_r (m), s_w (rad), u_w (m)); warm (n,) int: 1 = try q first; out (n, NO) results;
    RV (2, nv, 2): rail profile polyline vertices per side (side-neutral y, z) for the scan's clearance bound;
    sref (n, NS) in/out scan memory (flag, g_low, pose): flag 1 = the last scan found no valid point: its
    clearance bound g_low and the wheel's pose in the rail frame are kept, and later scans of that set are skipped
    while the wheel has provably moved less than g_low - SKIP_MARGIN (:func:`_moved`); flag 2 = a tread point
    was verified against a scan at the stored pose (re-verified after VERIFY_DIST of motion).
    """
    n = cf.shape[0]
    for j in range(n):
        c = cf[j]
        iw = ci[j, 0:2]
        ir = ci[j, 2:4]
        qj = q[j].copy()
        its = -1
        fb = 0.0
        xr, er_ = _scan_ref(c)
        rv = RV[0 if c[F_SIGR] > 0 else 1]
        # the flange set's features (R13 root, flank) are coarser than the tread's near-conformal minima
        ns = nsamp if c[F_UEXCL] > 1e299 else max(8, (nsamp * 5) // 8)
        if warm[j] == 1:
            its = _newton(c, B, CY, CZ, iw, ir, qj)
        if its < 0:
            skip = sref[j, 0] == 1.0 and sref[j, 1] - _moved(c, xr, er_, sref[j], 0.01) > SKIP_MARGIN
            if not skip:
                fb = 1.0
                qj[:] = 0.0
                qa = np.zeros(4)
                found, g_low = _scan(c, B, CY, CZ, iw, ir, qj, ns, rv, qa)
                sref[j, 0] = 0.0
                if found:
                    its = _newton(c, B, CY, CZ, iw, ir, qj)
                    if its < 0 and not np.isnan(qa[0]):
                        qj[:] = qa
                        its = _newton(c, B, CY, CZ, iw, ir, qj)
                if its < 0:
                    # no valid point: remember the clearance bound so that the next scans can be skipped
                    sref[j, 0] = 1.0
                    sref[j, 1] = g_low
                    _remember(sref[j], xr, er_)
                else:
                    sref[j, 0] = 2.0
                    _remember(sref[j], xr, er_)
        elif c[F_UEXCL] > 1e299 and (sref[j, 0] != 2.0 or _moved(c, xr, er_, sref[j], 0.002) > VERIFY_DIST):
            # a tread may hold two local minima (near-conformal profiles): the warm start follows the old one, so
            # after every VERIFY_DIST of relative motion a scan checks for a deeper one (the contact jump)
            q2 = np.zeros(4)
            qa = np.zeros(4)
            found, _ = _scan(c, B, CY, CZ, iw, ir, q2, ns, rv, qa)
            if found and abs(q2[3] - qj[3]) > 1e-3 and _newton(c, B, CY, CZ, iw, ir, q2) >= 0:
                ok1, pen1 = _quality(c, B, CY, CZ, iw, ir, qj)
                ok2, pen2 = _quality(c, B, CY, CZ, iw, ir, q2)
                if ok2 and (pen2 > pen1 or not ok1):
                    qj[:] = q2
                    fb = 2.0
            sref[j, 0] = 2.0
            _remember(sref[j], xr, er_)
        # flange set: the two deepest local minima (module docstring, item 5)
        q2nd = np.zeros(4)
        if c[F_UEXCL] <= 1e299 and its < 0 and warm[j] == 1:
            # the set had a point one step ago that neither its warm start nor the scan seeds reach (a minimum
            # between the root arc and the flank moves fast along both profiles): continuation seeds shifted
            # along both profiles by the same arc length, keep the deepest valid one
            pen_b = -1e300
            for k in range(len(SHIFT_SEEDS)):
                q3 = q[j].copy()
                q3[1] += SHIFT_SEEDS[k]
                q3[3] += SHIFT_SEEDS[k]
                if _newton(c, B, CY, CZ, iw, ir, q3) >= 0:
                    ok3, pen3 = _quality(c, B, CY, CZ, iw, ir, q3)
                    if ok3 and pen3 > pen_b:
                        pen_b = pen3
                        qj[:] = q3
                        its = 1
                        fb = 2.0
            if its >= 0:
                sref[j, 0] = 2.0
                _remember(sref[j], xr, er_)
        if c[F_UEXCL] <= 1e299:
            ok1, pen1 = False, -1e300
            if its >= 0:
                ok1, pen1 = _quality(c, B, CY, CZ, iw, ir, qj)
            if (its >= 0 and pen1 > -FLANGE_SECOND_GAP) or (its < 0 and sref[j, 12] == 1.0):
                has2, swapped = _second_minimum(c, B, CY, CZ, iw, ir, qj, q2nd, sref[j], ns, rv,
                                                      ok1, pen1)
                sref[j, 12] = 0.0
                if swapped:
                    fb = 2.0
                    if its < 0:
                        its = 1
                if has2:
                    sref[j, 8:12] = q2nd
                    sref[j, 12] = 1.0
            else:
                sref[j, 12] = 0.0
        o = out[j]
        o[:] = 0.0
        o[O_FB] = fb
        o[O_IT] = its
        if its < 0:
            continue
        F, J, rw, rr, nr, tws, er, yw, yw1, yw2, zw1, zw2, yr, yr1, yr2, zr1, zr2 = _geom(
            c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], qj, False)
        inv = 1.0 / math.sqrt(_dot(nr, nr))
        nn = _mul(nr, inv)
        t1 = _axpy(tws, -_dot(tws, nn), nn)
        t1 = _mul(t1, 1.0 / math.sqrt(_dot(t1, t1)))
        t2 = _cross(nn, t1)
        rho, kw1, kw2, kr2, ok = _curvatures(c, B, CZ, iw, qj, nn, er, yw1, yw2, zw1, zw2, yr1, yr2, zr1, zr2)
        pen = _dot(_sub(rr, rw), nn)
        ey = _vec(c, F_EY)
        ez = _vec(c, F_EZ)
        o[O_OK] = 1.0 if ok else 0.0
        o[O_PEN] = pen
        for i in range(3):
            o[O_PW + i] = rw[i]
            o[O_PR + i] = rr[i]
            o[O_N + i] = nn[i]
            o[O_T1 + i] = t1[i]
            o[O_T2 + i] = t2[i]
        o[O_RHO] = rho
        o[O_KW1] = kw1
        o[O_KW2] = kw2
        o[O_KR2] = kr2
        o[O_ANGLE] = math.atan2(-c[F_SIGW] * _dot(nn, ey), _dot(nn, ez))
        o[O_YW] = yw
        o[O_YR] = yr
        _kinematics(c, rw, rr, nn, t1, t2, o)
        # relative curvatures of the gap (Johnson eq 3.1-3.3 with aligned principal directions, rail k1 = 0)
        o[O_A] = 0.5 * kw1
        o[O_B] = 0.5 * (kw2 + kr2)
        o[O_NEFF] = 1.5
        q[j] = qj
    # the tread and flange sets of a wheel (rows 2i, 2i+1) may find the same point in their overlap: keep one
    for j in range(0, n - 1, 2):
        if out[j, O_OK] > 0.5 and out[j + 1, O_OK] > 0.5 and abs(out[j, O_YW] - out[j + 1, O_YW]) < DUPLICATE_DIST:
            out[j + 1, O_OK] = 0.0
    for j in range(n):
        out[j, O_ACT] = 1.0 if (out[j, O_OK] > 0.5 and out[j, O_PEN] > 0.0) else 0.0


@_jit
def pack(p_S, A_S, v_S, w_S, L, r0, tread, flange, ranges, R_l, A_l, C_l, VU_l, WT_l, R_r, A_r, C_r, VU_r, WT_r,
         cf, ci):
    """Fill candidate rows cf (4m, NF), ci (4m, 4) for m wheelsets, order (wheelset, side, set).

    p_S, v_S, w_S (m,3); A_S (m,3,3) body -> world; tread/flange (2,2) set ranges per side; ranges (4,2) spline
    break ranges; per rail side: R (3,m,3) head expansion, A (3,m,3,3) frame expansion, C (m,3) centroid,
    VU, WT (m,3) section velocity and angular velocity.
    """
    m = p_S.shape[0]
    for i in range(m):
        ey = (A_S[i, 0, 1], A_S[i, 1, 1], A_S[i, 2, 1])
        ex = (ey[1], -ey[0], 0.0)                       # e_y x z_W: horizontal, forward
        ex = _mul(ex, 1.0 / math.sqrt(_dot(ex, ex)))
        ez = _cross(ex, ey)
        for side in range(2):
            sig = 1.0 if side == 0 else -1.0
            R = R_l if side == 0 else R_r
            A = A_l if side == 0 else A_r
            C = C_l if side == 0 else C_r
            VU = VU_l if side == 0 else VU_r
            WT = WT_l if side == 0 else WT_r
            for st in range(2):
                j = 4 * i + 2 * side + st
                c = cf[j]
                for k in range(3):
                    c[F_PS + k] = p_S[i, k]
                    c[F_EX + k] = ex[k]
                    c[F_EY + k] = ey[k]
                    c[F_EZ + k] = ez[k]
                    c[F_R0V + k] = R[0, i, k]
                    c[F_R1V + k] = R[1, i, k]
                    c[F_R2V + k] = R[2, i, k]
                    c[F_VS + k] = v_S[i, k]
                    c[F_WS + k] = w_S[i, k]
                    c[F_VU + k] = VU[i, k]
                    c[F_WT + k] = WT[i, k]
                    c[F_CEN + k] = C[i, k]
                    for l in range(3):
                        c[F_A0 + 3 * k + l] = A[0, i, k, l]
                        c[F_A1 + 3 * k + l] = A[1, i, k, l]
                        c[F_A2 + 3 * k + l] = A[2, i, k, l]
                c[F_SIGW] = sig
                c[F_SIGR] = sig
                c[F_L] = L
                c[F_R0] = r0
                rng = tread[side] if st == 0 else flange[side]
                # the flange set's clearance bound leaves out the overlap, which the tread set guards
                c[F_UEXCL] = 1e300 if st == 0 else tread[side][0]
                c[F_UPREF] = flange[side][1] if st == 0 else -1e300
                c[F_UWLO] = rng[0]
                c[F_UWHI] = rng[1]
                ci[j, 0] = ranges[side, 0]
                ci[j, 1] = ranges[side, 1]
                ci[j, 2] = ranges[2 + side, 0]
                ci[j, 3] = ranges[2 + side, 1]


@_jit
def assemble_slots(oz, N, Fx, Fy, p_S, q, s_rail_l, s_rail_r, R_l, R_r, f_n, f_t, force, moment, s_rail, nslot):
    """Forces on the wheels from the per-slot results (nslot slots per wheelset, the first half on the left wheel)
    (slots zeroed where inactive): f_n = N n,
    f_t = Fx t1 + Fy t2 (4m, 3); per wheelset the resultant force and moment about its centre p_S (m, 3), applied at
    the wheel points; s_rail (4m,) = rail arc length of the section + ds |d r_head/ds| (the point's centreline
    offset ds times the rail's arc-length rate; R_l, R_r (3, m, 3) the rail expansions)."""
    m = p_S.shape[0]
    for i in range(m):
        for k in range(3):
            force[i, k] = 0.0
            moment[i, k] = 0.0
        for sl in range(nslot):
            j = nslot * i + sl
            for k in range(3):
                f_n[j, k] = N[j] * oz[j, O_N + k]
                f_t[j, k] = Fx[j] * oz[j, O_T1 + k] + Fy[j] * oz[j, O_T2 + k]
            if oz[j, O_ACT] == 0.0:
                s_rail[j] = 0.0
                continue
            R = R_l if 2 * sl < nslot else R_r
            rate = math.sqrt(R[1, i, 0] ** 2 + R[1, i, 1] ** 2 + R[1, i, 2] ** 2)
            s_rail[j] = (s_rail_l[i] if 2 * sl < nslot else s_rail_r[i]) + q[j, 0] * rate
            f = (f_n[j, 0] + f_t[j, 0], f_n[j, 1] + f_t[j, 1], f_n[j, 2] + f_t[j, 2])
            r = (oz[j, O_PW] - p_S[i, 0], oz[j, O_PW + 1] - p_S[i, 1], oz[j, O_PW + 2] - p_S[i, 2])
            mm = _cross(r, f)
            for k in range(3):
                force[i, k] += f[k]
                moment[i, k] += mm[k]


@_jit
def assemble(oz, N, Fx, Fy, p_S, q, s_rail_l, s_rail_r, R_l, R_r, f_n, f_t, force, moment, s_rail):
    """:func:`assemble_slots` for the Hertz model's four slots per wheelset (left tread, left flange, right tread,
    right flange)."""
    assemble_slots(oz, N, Fx, Fy, p_S, q, s_rail_l, s_rail_r, R_l, R_r, f_n, f_t, force, moment, s_rail, 4)


@_jit
def section_offset(p_S, R_l, R_r, dist):
    """Signed distance (m) of each wheelset centre from the cached section along the mean rail tangent -> dist
    (m,); returns max |dist|. R_l, R_r: (3, m, 3) rail expansions (position, d/ds, d2/ds2)."""
    big = 0.0
    for i in range(p_S.shape[0]):
        t = (R_l[1, i, 0] + R_r[1, i, 0], R_l[1, i, 1] + R_r[1, i, 1], R_l[1, i, 2] + R_r[1, i, 2])
        nt = math.sqrt(_dot(t, t))
        d = 0.0
        for k in range(3):
            d += (p_S[i, k] - 0.5 * (R_l[0, i, k] + R_r[0, i, k])) * t[k] / nt
        dist[i] = d
        big = max(big, abs(d))
    return big


@_jit
def _no_law_inputs(j, delta, ddot, Ac, Bc, vrel, wrel):
    """Force-law inputs of an inactive slot j: no approach, unit curvatures, no motion."""
    delta[j] = 0.0
    ddot[j] = 0.0
    Ac[j] = 1.0
    Bc[j] = 1.0
    for k in range(3):
        vrel[j, k] = 0.0
    wrel[j] = 0.0


@_jit
def _law_inputs(o, j, d, was, prev_v, delta, ddot, Ac, Bc, vrel, wrel, v_imp):
    """Force-law inputs of slot j from its output row o with the approach d (m) handed to the law; eq 16's impact
    velocity kept from the previous call if the slot was active (was)."""
    delta[j] = d
    ddot[j] = o[O_PENDOT]
    Ac[j] = o[O_A]
    Bc[j] = o[O_B]
    for k in range(3):
        vrel[j, k] = o[O_VREL + k]
    wrel[j] = o[O_OMN]
    approach = max(ddot[j], 0.0)
    v_imp[j] = max(prev_v[j], approach) if was else approach


@_jit
def pipeline_geometry(p_S, A_S, v_S, w_S, geo_f, tread, flange, ranges, Rl, Al, Cl, VUl, WTl, Rr, Ar, Cr, VUr,
                      WTr, B, CY, CZ, RV, q, warm, sref, prev_act, prev_v, nsamp, out, delta, ddot, Ac, Bc, vrel,
                      wrel, V, v_imp):
    """pack + solve_candidates for m wheelsets, inactive rows zeroed (except O_OK, O_IT, O_FB), and the inputs
    of the force laws per slot (n = 4m): delta, ddot, Ac, Bc (1 where inactive), vrel (n,3), wrel, V, and the
    impact velocity v_imp (contact.normal.impact_velocity: the approach velocity at onset, then the maximum)."""
    m = p_S.shape[0]
    n = 4 * m
    cf = np.empty((n, NF))
    ci = np.empty((n, 4), dtype=np.int64)
    pack(p_S, A_S, v_S, w_S, geo_f[0], geo_f[1], tread, flange, ranges, Rl, Al, Cl, VUl, WTl, Rr, Ar, Cr, VUr,
         WTr, cf, ci)
    solve_candidates(cf, ci, B, CY, CZ, q, warm, out, nsamp, sref, RV)
    for j in range(n):
        V[j] = out[j, O_VREF]
        if out[j, O_ACT] == 0.0:
            for k in range(NO):
                if k != O_OK and k != O_IT and k != O_FB:
                    out[j, k] = 0.0
            _no_law_inputs(j, delta, ddot, Ac, Bc, vrel, wrel)
            v_imp[j] = 0.0
            continue
        _law_inputs(out[j], j, out[j, O_PEN], prev_act[j], prev_v, delta, ddot, Ac, Bc, vrel, wrel, v_imp)



# ---------------------------------------------------------------------------------------------------------------
# Conformal (semi-Hertzian) multi-patch normal contact: strips, patches, slot rows (contact.conformal documents the
# model and its equations; everything compiled stays in this module for numba's cache, see the module docstring)
# ---------------------------------------------------------------------------------------------------------------
#: strip record columns: gap (m, > 0 separated), wheel point (3), rail point (3), unit rail normal n (3) (W),
#: longitudinal relative curvature A (1/m), centreline offset ds (m), rail u_r (m), rail y_r (m), wheel y_w (m),
#: rolling radius (m), sin/cos of the wheel angle s_w, valid flag, strip lateral position u_w (m)
S_G, S_PW, S_PR, S_N, S_A, S_DS, S_UR = 0, 1, 4, 7, 10, 11, 12
S_YR, S_YW, S_RHO, S_SN, S_CS, S_OK, S_U = 13, 14, 15, 16, 17, 18, 19
NSC = 20
#: slots (patches) per wheel of the conformal model; the wheelset's slot k is side k // NPATCH, patch k % NPATCH
NPATCH = _SLOTS_NPATCH  # contact.slots: the record layout all models share
#: parameters (prm) of :func:`pipeline_patches`: coarse strip spacing (m), fine strip spacing (m), coarse gap (m)
#: below which a window of fine strips is evaluated, and the slot-matching distance (m)
PP_HC, PP_HF, PP_GWIN, PP_MATCH, PP_RESCAN, PP_TSP, PP_LAW = 0, 1, 2, 3, 4, 5, 6
NPP = 7   # PP_TSP: strip-group width (m); PP_LAW: 1 = punch-weighted load with interaction, 0 = equivalent
#: strip groups of a patch for its tangential forces (:func:`_patch_groups`): at most NTG per patch; columns: load
#: share (-), kap = (pi/2) (alpha/beta) wsum / A_g (m^3, a_g / p_g = kap / N), a_g the group's semi-length along
#: rolling (m), v_rel . t1_g, v_rel . t2_g (m/s), omega_rel . n_g (rad/s), then t1_g and t2_g in the patch frame
#: (t1, t2, n) (6 direction cosines)
NTG = 48
TG_SH, TG_KAP, TG_A, TG_V1, TG_V2, TG_OM, TG_P = 0, 1, 2, 3, 4, 5, 6
NTC = 12
#: largest number of evaluated fine strips per wheel (buffer size; the patches and their neighbours only)
MAX_STRIPS = 1024
#: patch record columns (:func:`strip_patches`): strip range ja, jb, rigid depth delta (m), interpenetration
#: integral I (m^2), A_eff, B_eff (1/m), beta (-), load-weight sum (m^2), n_eff = d ln N / d ln delta (-) of
#: the patch's elastic load (the punch-weighted law, by a 0.1 % smaller approach), punch load ratio r (-) (the
#: load over Hertz's of the equivalent ellipse at delta), load centre u_c along the wheel profile (m), elastic
#: load per contact modulus N / E* (m) at delta, approach after the patches' interaction (m) (:func:`patch_interaction`)
P_JA, P_JB, P_DL, P_I, P_A, P_B, P_BETA, P_WS, P_NEFF, P_R, P_UC, P_NE, P_DE = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12
NPC = 13


@_jit
def _walk(B, i0, i1, j, u):
    """Segment index j in [i0, i1-2] with B[j] <= u < B[j+1], walking from the hint j (neighbouring strips move
    by one or two segments, so this beats the binary search of :func:`_find`)."""
    if j < i0 or j > i1 - 2:
        return _find(B, i0, i1, u)
    while j > i0 and u < B[j]:
        j -= 1
    while j < i1 - 2 and u >= B[j + 1]:
        j += 1
    return j


@_jit
def _rail_u_at_y(B, CY, ir0, ir1, y):
    """Rail profile parameter (m) where the side-neutral lateral coordinate y_r equals y (y_r increases along the
    rail profile: break values CY[3, j] searched, then linear within the segment): a start for the projection."""
    j = _rail_segment_at_y(CY, ir0, ir1, y)
    y1 = CY[3, j + 1] if j + 1 < ir1 - 1 else CY[3, j] + (B[j + 1] - B[j])
    if y1 > CY[3, j]:
        return B[j] + (B[j + 1] - B[j]) * min(max((y - CY[3, j]) / (y1 - CY[3, j]), 0.0), 1.0)
    return B[j]


@_jit
def _strip(c, B, CY, CZ, iw0, iw1, ir0, ir1, uw, jr, ur, nW, res, npass=2, nnewton=6, tol_p=0.0):
    """:func:`_strip_core` without a wheel-segment hint and with Newton's step tolerance 1e-11 m (the entry of
    callers outside the strip search, e.g. contact.geometry_table); returns (jr, ur, nW)."""
    _, jr, ur, nW = _strip_core(c, B, CY, CZ, iw0, iw1, ir0, ir1, uw, -1, jr, ur, nW, res, npass, nnewton, tol_p,
                                1e-11)
    return jr, ur, nW


@_jit
def _strip_core(c, B, CY, CZ, iw0, iw1, ir0, ir1, uw, jw, jr, ur, nW, res, npass, nnewton, tol_p, tol_u):
    """One lateral strip of the conformal model: the wheel circle at profile parameter uw (m) against the rail.

    Solves equation 14 with u_w fixed (the Pombo conditions d || n_r and n_r . t_ws = 0) for a rail that is
    prismatic over the strip's lead (its section frame is taken from the second-order expansion at the strip's
    own offset ds): the circle's point extreme in the direction -n (closed form: centre - rho m/|m|, m the
    projection of n onto the circle's plane) is projected onto the rail profile (Newton on u_r), which gives the
    new n; the passes converge (the section coordinates of the extreme point depend on n only to second order).
    jr, ur, nW: rail segment, parameter and normal from the previous strip (warm start). Fills res (NSC,) and
    returns (jw, jr, ur, nW); jw: wheel segment hint (-1: none). npass, nnewton: at most that many passes and
    Newton iterations per pass (the coarse pass of :func:`wheel_strips` needs only the gap to ~1 um); Newton
    stops after a full (not safeguarded) step below tol_u (m): it converges quadratically (the remaining error is
    ~tol_u^2 / rho_r, below 1e-12 m for tol_u = 1e-7 m on the R 13 mm gauge corner) and the gap depends on the
    projection's u_r only to second order (the projection is orthogonal).
    tol_p (m): a further pass is skipped when it would move the circle's extreme point by less than this (the
    default 0 always makes npass passes). The pass's result is stationary in that point: moving it by e along the
    circle changes the gap by ~A e^2 (A ~ 1/m) and the section coordinates of the point by ~yaw e, so tol_p = 1 um
    leaves the gap within 1e-12 m and the normal within ~1e-6 rad of the converged ones (the extreme point's own
    longitudinal position within tol_p)."""
    pS = _vec(c, F_PS)
    ey = _vec(c, F_EY)
    ex = _vec(c, F_EX)
    ez = _vec(c, F_EZ)
    sigw = c[F_SIGW]
    sigr = c[F_SIGR]
    jw = _walk(B, iw0, iw1, jw, uw)
    yw, _, _ = _pp(B, CY, jw, uw)
    zw, _, _ = _pp(B, CZ, jw, uw)
    rho = c[F_R0] + zw
    cw = _axpy(pS, sigw * (c[F_L] + yw), ey)
    R0 = _vec(c, F_R0V)
    R1 = _vec(c, F_R1V)
    rate2 = _dot(R1, R1)
    ulo = B[ir0]
    uhi = B[ir1 - 1]
    ok = True
    g = 1.0
    P = cw
    Pr = cw
    mm = 1.0
    ds = 0.0
    y = 0.0
    er = (0.0, 0.0, -1.0)
    for ipass in range(npass):
        en = _dot(nW, ey)
        m = _axpy(nW, -en, ey)
        mm2 = math.sqrt(_dot(m, m))
        if mm2 < 1e-9:
            ok = False
            break
        er2 = _mul(m, -1.0 / mm2)
        if ipass > 0:
            d = _sub(er2, er)
            if rho * math.sqrt(_dot(d, d)) < tol_p:
                break
        mm = mm2
        er = er2
        P = _axpy(cw, rho, er)
        ds = _dot(_sub(P, R0), R1) / rate2
        h2 = 0.5 * ds * ds
        R = _axpy(_axpy(R0, ds, R1), h2, _vec(c, F_R2V))
        a1 = _axpy(_axpy(_col(c, F_A0, 1), ds, _col(c, F_A1, 1)), h2, _col(c, F_A2, 1))
        a2 = _axpy(_axpy(_col(c, F_A0, 2), ds, _col(c, F_A1, 2)), h2, _col(c, F_A2, 2))
        dP = _sub(P, R)
        ys = sigr * _dot(dP, a1)
        zs = _dot(dP, a2)
        if ur != ur:  # NaN: cold start from the lateral coordinate
            ur = _rail_u_at_y(B, CY, ir0, ir1, ys)
            jr = -1
        y1 = 1.0
        z1 = 0.0
        z = 0.0
        for _ in range(nnewton):
            jr = _walk(B, ir0, ir1, jr, ur)
            y, y1, y2 = _pp(B, CY, jr, ur)
            z, z1, z2 = _pp(B, CZ, jr, ur)
            f = (y - ys) * y1 + (z - zs) * z1
            fp = y1 * y1 + z1 * z1 + (y - ys) * y2 + (z - zs) * z2
            tol = tol_u
            if fp < 0.1 * (y1 * y1 + z1 * z1):
                fp = y1 * y1 + z1 * z1
                tol = 1e-11     # a safeguarded step is no sign of convergence
            du = -f / fp
            if du > 5e-3:
                du = 5e-3
            elif du < -5e-3:
                du = -5e-3
            un = min(max(ur + du, ulo), uhi)
            if abs(un - ur) < tol:
                ur = un
                break
            ur = un
        jr = _walk(B, ir0, ir1, jr, ur)
        y, y1, _ = _pp(B, CY, jr, ur)
        z, z1, _ = _pp(B, CZ, jr, ur)
        nrm = math.sqrt(y1 * y1 + z1 * z1)
        nsy = -z1 / nrm
        nsz = y1 / nrm
        g = (ys - y) * nsy + (zs - z) * nsz
        nW = _axpy(_mul(a1, sigr * nsy), nsz, a2)
        nW = _mul(nW, 1.0 / math.sqrt(_dot(nW, nW)))
        Pr = _axpy(_axpy(R, sigr * y, a1), z, a2)
        if ur <= ulo or ur >= uhi:
            ok = False
    if ok:
        # the longitudinal curvature from the final normal (the circle's radius projected on it: first order in
        # n . e_y, which a pass skipped on tol_p does not bound)
        m = _axpy(nW, -_dot(nW, ey), ey)
        mm = math.sqrt(_dot(m, m))
    res[S_G] = g if ok else 1.0
    for i in range(3):
        res[S_PW + i] = P[i]
        res[S_PR + i] = Pr[i]
        res[S_N + i] = nW[i]
    res[S_A] = 0.5 * mm / rho
    res[S_DS] = ds
    res[S_UR] = ur
    res[S_YR] = y
    res[S_YW] = yw
    res[S_RHO] = rho
    res[S_SN] = _dot(er, ex)
    res[S_CS] = -_dot(er, ez)
    res[S_OK] = 1.0 if ok else 0.0
    res[S_U] = uw
    return jw, jr, ur, nW


#: per-wheel memory of :func:`wheel_strips` between calls: [0] valid flag, [1] unused, [2:8] the pose of the last
#: coarse pass (tape-circle centre and axle direction in the rail frame at the wheel, _local_ref), [8] number of
#: seeds, then per seed (fine index, u_r, n (3)); NSEED seeds at most
NSEED = 8
NMEM = 9 + 5 * NSEED
#: a fine strip's further pass is skipped when it would move the circle's extreme point by less than this (m;
#: :func:`_strip`'s tol_p: the gap stays within 1e-12 m, the normal within ~1e-6 rad of the converged ones)
TOL_P = 1e-6
#: at most this many passes per fine strip (two make the pass's error ~1e-9 m of gap from a neighbour's normal at
#: the conformal gauge corner, which the third removes; with TOL_P most strips stop after one)
FINE_PASSES = 4
#: Newton's step tolerance (m) on the rail parameter of the strips (see :func:`_strip_core`): after a full Newton
#: step of 1e-7 m the error is ~1e-14 / rho_r < 1e-12 m (quadratic convergence), the gap's error its square
TOL_U = 1e-7


@_jit
def _local_ref(c):
    """Tape-circle centre (3, m) and axle direction (3) of the candidate's wheel in the rail frame at the wheel's
    own section (the expansion evaluated at its offset ds): unlike :func:`_scan_ref` (the frame at s0) independent
    of where the expansion is centred, so that neither its renewal nor the curvature of the track between s0 and
    the wheel (the axle turns by ds / R relative to the frame at s0) counts as motion of the wheel."""
    pS = _vec(c, F_PS)
    ey = _vec(c, F_EY)
    cw = _axpy(pS, c[F_SIGW] * c[F_L], ey)
    R0 = _vec(c, F_R0V)
    R1 = _vec(c, F_R1V)
    ds = _dot(_sub(cw, R0), R1) / _dot(R1, R1)
    h2 = 0.5 * ds * ds
    dp = _sub(cw, _axpy(_axpy(R0, ds, R1), h2, _vec(c, F_R2V)))
    a0 = _axpy(_axpy(_col(c, F_A0, 0), ds, _col(c, F_A1, 0)), h2, _col(c, F_A2, 0))
    a1 = _axpy(_axpy(_col(c, F_A0, 1), ds, _col(c, F_A1, 1)), h2, _col(c, F_A2, 1))
    a2 = _axpy(_axpy(_col(c, F_A0, 2), ds, _col(c, F_A1, 2)), h2, _col(c, F_A2, 2))
    return (_dot(a0, dp), _dot(a1, dp), _dot(a2, dp)), (_dot(a0, ey), _dot(a1, ey), _dot(a2, ey))


@_jit
def wheel_strips(c, B, CY, CZ, iw, ir, uw_lo, uw_hi, prm, S, mem):
    """The strips of one wheel (candidate row c of :func:`pack`) over [uw_lo, uw_hi] of its profile (m).

    Seeds: every local minimum of a coarse pass (every prm[PP_HC] of wheel-profile arc length) with a gap below
    prm[PP_GWIN]. From each seed the fine grid ``uw_lo + i prm[PP_HF]`` is walked downhill to its local minimum and,
    where that interpenetrates, outwards both ways to the first strip with a non-negative gap: only the strips of
    the patches and their two closing neighbours are evaluated. The seeds (moved to the fine minima found) and the
    pose of the coarse pass are kept in ``mem`` (NMEM,); while the wheel has moved less than prm[PP_RESCAN] relative
    to the rail since that pass (:func:`_moved`, which bounds the displacement of any wheel point) the coarse pass is
    skipped: a region that could interpenetrate now had a coarse gap below that motion plus the largest dip of the
    gap between two coarse samples (up to ~0.5 mm on a yawed flank), i.e. below PP_GWIN, so it is one of the seeds.
    Fills S (MAX_STRIPS, NSC) with the fine strips
    in increasing u_w and returns their number; runs of consecutive grid indices are separated by a row with
    S_OK = -1."""
    hc = prm[PP_HC]
    hf = prm[PP_HF]
    gwin = prm[PP_GWIN]
    nf = int((uw_hi - uw_lo) / hf) + 1
    # the fine strips by grid index: in S itself when it is long enough (no per-call buffer of nf rows; the
    # rows are compacted in place at the end, which only moves rows down)
    inplace = nf <= S.shape[0]
    F = S if inplace else np.empty((nf, NSC))
    done = np.zeros(nf, dtype=np.bool_)
    tmp = np.empty(NSC)
    xr, er_ = _local_ref(c)
    nseed = 0
    si = np.empty(NSEED, dtype=np.int64)
    sur = np.empty(NSEED)
    sn = np.empty((NSEED, 3))
    # the pose is compared in the rail frame at the wheel's own section (_local_ref); the longitudinal offset
    # hardly matters (klong 1e-4)
    if mem[0] == 1.0 and _moved(c, xr, er_, mem, 1e-4) < prm[PP_RESCAN]:
        nseed = int(mem[8])
        for k in range(nseed):
            si[k] = int(mem[9 + 5 * k])
            sur[k] = mem[10 + 5 * k]
            for i in range(3):
                sn[k, i] = mem[11 + 5 * k + i]
    else:
        nc = int((uw_hi - uw_lo) / hc) + 1
        gc = np.empty(nc)
        wur = np.empty(nc)
        wn = np.empty((nc, 3))
        jr = -1
        jw = -1
        ur = np.nan
        nW = _col(c, F_A0, 2)
        for k in range(nc):
            uw = min(uw_lo + k * hc, uw_hi)
            jw, jr, ur, nW = _strip_core(c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], uw, jw, jr, ur, nW, tmp, 1, 3,
                                         0.0, TOL_U)
            gc[k] = tmp[S_G] if tmp[S_OK] > 0.5 else 1.0
            wur[k] = ur
            for i in range(3):
                wn[k, i] = nW[i]
        for k in range(nc):
            if gc[k] >= gwin or (k > 0 and gc[k - 1] < gc[k]) or (k + 1 < nc and gc[k + 1] < gc[k]):
                continue
            if nseed < NSEED:
                si[nseed] = min(max(int(round(k * hc / hf)), 0), nf - 1)
                sur[nseed] = wur[k]
                for i in range(3):
                    sn[nseed, i] = wn[k, i]
                nseed += 1
        mem[0] = 1.0
        _remember(mem, xr, er_)
    kept = 0
    for k in range(nseed):
        i = si[k]
        if i < 0 or i >= nf or done[i]:
            continue
        ur = sur[k]
        jr = -1
        nW = (sn[k, 0], sn[k, 1], sn[k, 2])
        jw, jr, ur, nW = _strip_core(c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], uw_lo + i * hf, -1, jr, ur, nW, F[i],
                                     FINE_PASSES, 6, TOL_P, TOL_U)
        done[i] = True
        # downhill to the fine local minimum
        while True:
            best = i
            for d in (-1, 1):
                ii = i + d
                if 0 <= ii < nf:
                    if not done[ii]:
                        _strip_core(c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], uw_lo + ii * hf, jw, jr, ur, nW, F[ii],
                                    FINE_PASSES, 6, TOL_P, TOL_U)
                        done[ii] = True
                    if F[ii, S_OK] > 0.5 and F[ii, S_G] < F[best, S_G]:
                        best = ii
            if best == i:
                break
            i = best
            jr = _walk(B, ir[0], ir[1], jr, F[i, S_UR])
            ur = F[i, S_UR]
            nW = _vec(F[i], S_N)
        # the seed follows its minimum
        mem[9 + 5 * kept] = i
        mem[10 + 5 * kept] = F[i, S_UR]
        for q in range(3):
            mem[11 + 5 * kept + q] = F[i, S_N + q]
        kept += 1
        if F[i, S_OK] < 0.5 or F[i, S_G] >= 0.0:
            continue
        # outwards to the closing neighbours; each strip starts from the linear extrapolation of the previous two
        # (u_r and n are smooth in u_w: the start is off by ~h^2, so Newton takes 1-2 steps and one pass is
        # mostly enough, see _strip's tol_p)
        for d in (-1, 1):
            ii = i
            jr2 = _walk(B, ir[0], ir[1], jr, F[i, S_UR])
            jw2 = jw
            while 0 <= ii + d < nf:
                ii += d
                if not done[ii]:
                    a = ii - d
                    b = ii - 2 * d
                    ur2 = F[a, S_UR]
                    n2 = _vec(F[a], S_N)
                    if 0 <= b < nf and done[b] and F[b, S_OK] > 0.5 and F[a, S_OK] > 0.5:
                        ur2 = 2.0 * F[a, S_UR] - F[b, S_UR]
                        n2 = (2.0 * F[a, S_N] - F[b, S_N], 2.0 * F[a, S_N + 1] - F[b, S_N + 1],
                              2.0 * F[a, S_N + 2] - F[b, S_N + 2])
                        b2 = b - d
                        if 0 <= b2 < nf and done[b2] and F[b2, S_OK] > 0.5:
                            # quadratic in u_r: the start is then off by ~h^3 (one Newton step)
                            ur2 = 3.0 * (F[a, S_UR] - F[b, S_UR]) + F[b2, S_UR]
                    jw2, jr2, _, _ = _strip_core(c, B, CY, CZ, iw[0], iw[1], ir[0], ir[1], uw_lo + ii * hf, jw2, jr2,
                                                 ur2, n2, F[ii], FINE_PASSES, 6, TOL_P, TOL_U)
                    done[ii] = True
                if F[ii, S_OK] < 0.5 or F[ii, S_G] >= 0.0:
                    break
    mem[8] = kept
    n = 0
    prev = -2
    for i in range(nf):
        if not done[i]:
            continue
        if F[i, S_OK] < 0.5:
            F[i, S_G] = 1.0
        if prev >= 0 and i != prev + 1 and n < MAX_STRIPS:
            S[n, S_OK] = -1.0
            n += 1
        if n >= MAX_STRIPS:
            break
        if not (inplace and n == i):
            S[n, :] = F[i, :]
        n += 1
        prev = i
    return n


@_jit
def _beta(lr, tab):
    """A table of ln(A/B) = lr, linear, clamped at the ends: tab[0] = lr_min, tab[1] = step, tab[2:] the values
    (Hertz's lateral extent factor beta = b^2 B / delta of contact.conformal.hertz_extent_table, or the floor
    factor of hertz_floor_table)."""
    x = (lr - tab[0]) / tab[1]
    nt = tab.shape[0] - 2
    if x <= 0.0:
        return tab[2]
    if x >= nt - 1:
        return tab[nt + 1]
    i = int(x)
    f = x - i
    return tab[2 + i] * (1.0 - f) + tab[3 + i] * f


@_jit
def _seg_weights(h, p0, p1, w):
    """Integral of the positive part of the linear function p0 -> p1 over a segment of length h, lumped to its
    two nodes so that sum(w_i s_i) is the exact first moment: w (2,) += nodal shares; returns the integral."""
    if p0 <= 0.0 and p1 <= 0.0:
        return 0.0
    if p0 >= 0.0 and p1 >= 0.0:
        w[0] += h * (2.0 * p0 + p1) / 6.0
        w[1] += h * (p0 + 2.0 * p1) / 6.0
        return 0.5 * h * (p0 + p1)
    # one zero crossing: the positive triangle, its centroid 2/3 of the way from the crossing to the positive node
    if p0 > 0.0:
        t = p0 / (p0 - p1)             # crossing at t h from node 0
        area = 0.5 * p0 * t * h
        cen = t / 3.0                   # centroid (fraction of h from node 0)
    else:
        t = p1 / (p1 - p0)
        area = 0.5 * p1 * t * h
        cen = 1.0 - t / 3.0
    w[0] += area * (1.0 - cen)
    w[1] += area * cen
    return area


@_jit
def _agm(x, y):
    """Arithmetic-geometric mean of x, y > 0 (m): the rigid flat elliptic punch of semi-axes x, y has the stiffness
    N / delta = pi E* max / K(1 - (min/max)^2) = 2 E* AGM(x, y), since K(1 - k'^2) = pi / (2 AGM(1, k'))."""
    for _ in range(40):
        if abs(x - y) <= 1e-15 * x:
            break
        x, y = 0.5 * (x + y), math.sqrt(x * y)
    return 0.5 * (x + y)


@_jit
def _punch_ratio(S, ja, jb, dl, A_eff, B_eff, beta, cut):
    """Load ratio r = N / N_H (-) of one patch (strips S[ja:jb+1]) by the reciprocal theorem against a rigid flat
    elliptic punch on the patch ellipse (model of contact.conformal): N = k_p mean_{|eta|<1} [pen - A a^2
    (1 - eta^2) / 2], eta = (u - y_c) / b*, with [y_c - b*, y_c + b*] the lateral extent of the virtual
    interpenetration pen - cut (its outermost zero crossings, cut = (1 - beta) delta), a = sqrt((1 - beta) delta /
    A_eff) the rolling semi-axis of the unfloored equivalent Hertz ellipse and k_p = 2 E* AGM(a, b*); N_H = 2 E*
    AGM(a, b) 2 delta / 3 (b = sqrt(beta delta / B_eff)) is the same formula on the Hertz gap, i.e. Hertz's load of
    the equivalent ellipse. pen and A are piecewise linear between the strips and the integral is exact over the
    clipped segments (Simpson: the integrand is cubic there), so r is continuous in the pose. Returns (r, u_lo,
    u_hi)."""
    u_lo = S[ja, S_U]
    u_hi = S[jb, S_U]
    first = True
    for j in range(ja, jb + 1):
        pv = -S[j, S_G] - cut
        if pv <= 0.0:
            continue
        if first:
            first = False
            if j > ja:
                p0 = -S[j - 1, S_G] - cut
                u_lo = S[j - 1, S_U] + (S[j, S_U] - S[j - 1, S_U]) * (-p0) / (pv - p0)
            else:
                u_lo = S[j, S_U]
        if j < jb:
            p1 = -S[j + 1, S_G] - cut
            if p1 <= 0.0:
                u_hi = S[j, S_U] + (S[j + 1, S_U] - S[j, S_U]) * pv / (pv - p1)
            else:
                u_hi = S[j + 1, S_U]
        else:
            u_hi = S[j, S_U]
    bs = 0.5 * (u_hi - u_lo)
    if first or bs <= 0.0:
        return 1.0, u_lo, u_hi
    yc = 0.5 * (u_hi + u_lo)
    a2 = (1.0 - beta) * dl / A_eff
    total = 0.0
    for j in range(ja, jb):
        x0 = S[j, S_U]
        x1 = S[j + 1, S_U]
        lo = max(x0, u_lo)
        hi = min(x1, u_hi)
        if hi <= lo or x1 <= x0:
            continue
        q0 = -S[j, S_G]
        q1 = -S[j + 1, S_G]
        A0 = S[j, S_A]
        A1 = S[j + 1, S_A]
        fsum = 0.0
        for k in range(3):
            x = lo + 0.5 * k * (hi - lo)
            t = (x - x0) / (x1 - x0)
            e = (x - yc) / bs
            f = q0 + (q1 - q0) * t - 0.5 * a2 * (A0 + (A1 - A0) * t) * (1.0 - e * e)
            fsum += f * (4.0 if k == 1 else 1.0)
        total += (hi - lo) * fsum / 6.0
    mean = total / (2.0 * bs)
    a = math.sqrt(a2)
    b = math.sqrt(beta * dl / B_eff)
    return _agm(a, bs) / _agm(a, b) * mean / (2.0 * dl / 3.0), u_lo, u_hi


@_jit
def patch_interaction(pat, idx, nk):
    """Elastic interaction of the separate patches idx[:nk] of one wheel (model of contact.conformal): the approach
    of patch k is reduced by the Boussinesq displacement of the others' loads, ``d_k = delta_k - sum_{j != k}
    N_j / (pi E* |u_k - u_j|)`` (u the load centres along the wheel profile, m), with each patch's own law
    ``N_k(d) = N_k(delta_k) (d / delta_k)^1.5``; Jacobi fixed point (at most 3 patches, displacements ~10 % of the
    approach: converges in a few sweeps). Fills pat[:, P_DE] (m); a lone patch keeps d = delta. Continuous: a
    patch appears with N -> 0."""
    for k in range(nk):
        pat[idx[k], P_DE] = pat[idx[k], P_DL]
    if nk < 2:
        return
    d = np.empty(nk)
    nn = np.empty(nk)
    for k in range(nk):
        d[k] = pat[idx[k], P_DL]
        nn[k] = pat[idx[k], P_NE]
    for _ in range(50):
        change = 0.0
        for k in range(nk):
            pk = pat[idx[k]]
            u = 0.0
            for j in range(nk):
                if j != k:
                    dist = max(abs(pk[P_UC] - pat[idx[j], P_UC]), 1e-6)
                    u += nn[j] / (math.pi * dist)
            dk = max(pk[P_DL] - u, 0.0)
            change = max(change, abs(dk - d[k]) / pk[P_DL])
            d[k] = dk
        for k in range(nk):
            pk = pat[idx[k]]
            nn[k] = pk[P_NE] * (d[k] / pk[P_DL]) ** pk[P_NEFF]
        if change < 1e-12:
            break
    for k in range(nk):
        pat[idx[k], P_DE] = d[k]


@_jit
def _patch_load(S, ja, jb, i0, i1, hf, tab, w2, punch):
    """The normal problem of one patch (strips S[ja:jb+1], interpenetrating i0..i1, spacing hf m; model of
    contact.conformal): (I (m^2) the rigid interpenetration integral, Wd (m) its width, delta (m) the depth,
    A_eff, B_eff (1/m) the equivalent curvatures, beta (-), cut = (1 - beta) delta (m), r (-) the punch load
    ratio (1 unless punch: the load of the equivalent Hertz ellipse), N / E* (m) the elastic load per contact
    modulus); I = 0 or delta = 0 for no patch."""
    # rigid interpenetration integral I = int pen+ ds and the A-weighted one
    I = 0.0
    IA = 0.0
    Wd = 0.0
    kmax = i0
    for j in range(ja, jb):
        w2[0] = 0.0
        w2[1] = 0.0
        I += _seg_weights(hf, -S[j, S_G], -S[j + 1, S_G], w2)
        IA += w2[0] * S[j, S_A] + w2[1] * S[j + 1, S_A]
        # width of the interpenetration (d I / d delta for a rigid approach): the segment's positive part
        p0 = -S[j, S_G]
        p1 = -S[j + 1, S_G]
        if p0 > 0.0 and p1 > 0.0:
            Wd += hf
        elif p0 > 0.0:
            Wd += hf * p0 / (p0 - p1)
        elif p1 > 0.0:
            Wd += hf * p1 / (p1 - p0)
    for j in range(i0, i1 + 1):
        if S[j, S_G] < S[kmax, S_G]:
            kmax = j
    # depth: the vertex of the parabola through the deepest strip and its neighbours (continuous in the pose)
    dl = -S[kmax, S_G]
    if ja < kmax < jb:
        pm = -S[kmax - 1, S_G]
        pp = -S[kmax + 1, S_G]
        den = 2.0 * dl - pm - pp
        if den > 0.0:
            dl = dl + (pp - pm) ** 2 / (8.0 * den)
    if I <= 0.0 or dl <= 0.0:
        return 0.0, 0.0, 0.0, 1.0, 1.0, 0.5, 0.0, 1.0, 0.0
    A_eff = IA / I
    # lateral relative curvature of the parabola with the same depth and integral: I = 4/3 delta sqrt(delta/B)
    B_eff = (4.0 * dl * math.sqrt(dl) / (3.0 * I)) ** 2
    beta = _beta(math.log(A_eff / B_eff), tab)
    cut = (1.0 - beta) * dl
    r = _punch_ratio(S, ja, jb, dl, A_eff, B_eff, beta, cut)[0] if punch else 1.0
    # N / E* at delta: Hertz's load of the equivalent ellipse (the punch formula on its own gap) times r
    ne = r * 4.0 / 3.0 * dl * _agm(math.sqrt((1.0 - beta) * dl / A_eff), math.sqrt(beta * dl / B_eff))
    return I, Wd, dl, A_eff, B_eff, beta, cut, r, ne


@_jit
def strip_patches(c, S, n, hf, tab, W, pat, prow, pds, tsp, tg, ntg, punch):
    """Patches of one wheel from its strips S[:n] (model of contact.conformal): each maximal run of interpenetrating
    strips (gap < 0) of one window is a patch. Per patch k (up to pat's rows): pat[k] (NPC,) the record of columns
    P_* (P_DE = delta: :func:`patch_interaction` sets it), its slot row prow[k] (:func:`_patch_row`) and centre
    offset pds[k]; W (MAX_STRIPS,) is scratch for the nodal load weights; tg (pat rows, NTG, NTC), ntg (pat
    rows,) the patches' strip groups for the tangential forces (:func:`_patch_groups`, groups about tsp (m) wide);
    punch: the punch-weighted load (else Hertz's load of the equivalent ellipse). Returns the number of patches
    filled."""
    npat = 0
    i = 0
    w2 = np.zeros(2)
    gb = np.empty(n)
    while i < n:
        if S[i, S_OK] < 0.0 or S[i, S_G] >= 0.0:
            i += 1
            continue
        i0 = i
        while i + 1 < n and S[i + 1, S_OK] >= 0.0 and S[i + 1, S_G] < 0.0:
            i += 1
        i1 = i
        i += 1
        # neighbours (outside the patch, gap >= 0) close the integrals with their zero crossings
        ja = i0 - 1 if (i0 > 0 and S[i0 - 1, S_OK] >= 0.0) else i0
        jb = i1 + 1 if (i1 + 1 < n and S[i1 + 1, S_OK] >= 0.0) else i1
        I, Wd, dl, A_eff, B_eff, beta, cut, r, ne = _patch_load(S, ja, jb, i0, i1, hf, tab, w2, punch)
        if I <= 0.0 or dl <= 0.0:
            continue
        # the elastic load's d ln N / d ln delta (the vehicle's contact springs, patch_interaction): the same load
        # law at an approach smaller by 0.1 % (all gaps of the patch raised, restored bitwise afterwards)
        eta = 1e-3 * dl
        for j in range(ja, jb + 1):
            gb[j - ja] = S[j, S_G]
            S[j, S_G] += eta
        _, _, dl2, _, _, _, _, _, ne2 = _patch_load(S, ja, jb, i0, i1, hf, tab, w2, punch)
        for j in range(ja, jb + 1):
            S[j, S_G] = gb[j - ja]
        n_eff = math.log(ne / ne2) / math.log(dl / dl2) if (ne2 > 0.0 and dl2 > 0.0 and dl2 < dl) else 1.5
        # load weights of the virtual interpenetration pen - (1 - beta) delta (Hertz's patch for a parabola)
        for j in range(ja, jb + 1):
            W[j] = 0.0
        wsum = 0.0
        for j in range(ja, jb):
            w2[0] = 0.0
            w2[1] = 0.0
            wsum += _seg_weights(hf, -S[j, S_G] - cut, -S[j + 1, S_G] - cut, w2)
            W[j] += w2[0]
            W[j + 1] += w2[1]
        if wsum <= 0.0:
            continue
        p = pat[npat]
        p[0] = ja
        p[1] = jb
        p[2] = dl
        p[3] = I
        p[4] = A_eff
        p[5] = B_eff
        p[6] = beta
        p[7] = wsum
        p[P_NEFF] = n_eff
        p[P_R] = r
        uc = 0.0
        for j in range(ja, jb + 1):
            uc += W[j] * S[j, S_U]
        p[P_UC] = uc / wsum
        p[P_NE] = ne
        p[P_DE] = dl
        pds[npat] = _patch_row(c, S, W, p, prow[npat])
        ntg[npat] = _patch_groups(c, S, W, p, prow[npat], hf, tsp, tg[npat])
        npat += 1
        if npat == pat.shape[0]:
            break
    return npat


@_jit
def _strip_sums(S, W, j0, j1):
    """Load-weighted sums over the strips j0 <= j < j1 with weights W > 0: (sum W, sum W p_w, sum W p_r, unit
    normal of sum W n, sum W sin, sum W cos of the wheel angle)."""
    ws = 0.0
    pw = (0.0, 0.0, 0.0)
    pr = (0.0, 0.0, 0.0)
    nn = (0.0, 0.0, 0.0)
    sn = 0.0
    cs = 0.0
    for j in range(j0, j1):
        w = W[j]
        if w <= 0.0:
            continue
        ws += w
        pw = _axpy(pw, w, _vec(S[j], S_PW))
        pr = _axpy(pr, w, _vec(S[j], S_PR))
        nn = _axpy(nn, w, _vec(S[j], S_N))
        sn += w * S[j, S_SN]
        cs += w * S[j, S_CS]
    if ws > 0.0:
        nn = _mul(nn, 1.0 / math.sqrt(_dot(nn, nn)))
    return ws, pw, pr, nn, sn, cs


@_jit
def _wheel_frame(c, sn, cs, nn):
    """t1 = the wheel's circumferential direction at the wheel angle atan2(sn, cs) made normal to nn; t2 = nn x t1."""
    ang = math.atan2(sn, cs)
    et = _axpy(_mul(_vec(c, F_EX), math.cos(ang)), math.sin(ang), _vec(c, F_EZ))
    t1 = _axpy(et, -_dot(et, nn), nn)
    t1 = _mul(t1, 1.0 / math.sqrt(_dot(t1, t1)))
    return t1, _cross(nn, t1)


@_jit
def _patch_row(c, S, W, p, o):
    """Slot row o (NO,) of one patch p (strip_patches' record) in the layout of solve_candidates' rows: load-
    weighted centre (wheel and rail points, offset ds, radii and profile coordinates), the normal of the pressure
    resultant, t1 the wheel's circumferential direction there, kinematics as in solve_candidates; O_PEN = delta,
    O_A, O_B = the equivalent curvatures A_eff, B_eff. Returns the centre's ds (m)."""
    ja = int(p[0])
    jb = int(p[1])
    ws, pw, pr, nn, sn, cs = _strip_sums(S, W, ja, jb + 1)
    ds = 0.0
    rho = 0.0
    yw = 0.0
    yr = 0.0
    for j in range(ja, jb + 1):
        w = W[j]
        if w <= 0.0:
            continue
        ds += w * S[j, S_DS]
        rho += w * S[j, S_RHO]
        yw += w * S[j, S_YW]
        yr += w * S[j, S_YR]
    inv = 1.0 / ws
    pw = _mul(pw, inv)
    pr = _mul(pr, inv)
    ds *= inv
    ey = _vec(c, F_EY)
    ez = _vec(c, F_EZ)
    t1, t2 = _wheel_frame(c, sn, cs, nn)
    o[:] = 0.0
    o[O_OK] = 1.0
    o[O_PEN] = p[2]
    for i in range(3):
        o[O_PW + i] = pw[i]
        o[O_PR + i] = pr[i]
        o[O_N + i] = nn[i]
        o[O_T1 + i] = t1[i]
        o[O_T2 + i] = t2[i]
    o[O_RHO] = rho * inv
    o[O_KW1] = 2.0 * p[4]
    o[O_ANGLE] = math.atan2(-c[F_SIGW] * _dot(nn, ey), _dot(nn, ez))
    o[O_YW] = yw * inv
    o[O_YR] = yr * inv
    o[O_IT] = jb - ja + 1
    _kinematics(c, pw, pr, nn, t1, t2, o)
    o[O_A] = p[4]
    o[O_B] = p[5]
    o[O_NEFF] = p[P_NEFF]
    o[O_ACT] = 1.0
    return ds


@_jit
def _patch_groups(c, S, W, p, o, hf, tsp, tg):
    """The strip groups of one patch for its strip-wise tangential forces (contact.conformal "Tangential forces"):
    consecutive strips of the patch p (strip_patches' record) are lumped into groups about tsp (m) wide (at most
    NTG); per group its load share W_g / wsum, its rolling semi-length a_g = sqrt(alpha/beta pv_g / A_g) (pv_g =
    W_g / h_g the group's mean virtual interpenetration, alpha = 1 - beta: Hertz's a for an elliptic gap), the
    factor kap = (pi/2)(alpha/beta) wsum / A_g giving a_g / p_g = kap / N (p_g the group's peak pressure of a
    semi-elliptic distribution along rolling carrying its share of N), and the group's own kinematics (creepages
    in its frame t1_g (wheel circumferential, normal to n_g), t2_g = n_g x t1_g, n_g the load-weighted strip
    normal) with t1_g, t2_g expressed in the patch frame of its row o. Returns the number of groups (tg rows)."""
    ja = int(p[0])
    jb = int(p[1])
    beta = p[6]
    wsum = p[7]
    ab = (1.0 - beta) / beta
    nstr = jb - ja + 1
    gs = max(1, int(tsp / hf + 0.5))
    if (nstr + gs - 1) // gs > NTG:
        gs = (nstr + NTG - 1) // NTG
    t1 = (o[O_T1], o[O_T1 + 1], o[O_T1 + 2])
    t2 = (o[O_T2], o[O_T2 + 1], o[O_T2 + 2])
    nP = (o[O_N], o[O_N + 1], o[O_N + 2])
    ng = 0
    j = ja
    while j <= jb:
        je = min(j + gs, jb + 1)
        wg, pw, pr, nn, sn, cs = _strip_sums(S, W, j, je)
        Ag = 0.0
        for k in range(j, je):
            if W[k] > 0.0:
                Ag += W[k] * S[k, S_A]
        hg = (je - j) * hf
        j = je
        if wg <= 0.0:
            continue
        inv = 1.0 / wg
        Ag *= inv
        pw = _mul(pw, inv)
        pr = _mul(pr, inv)
        g1, g2 = _wheel_frame(c, sn, cs, nn)
        vrel = _vrel(c, pw, pr)
        r = tg[ng]
        r[TG_SH] = wg / wsum
        r[TG_KAP] = 0.5 * math.pi * ab * wsum / Ag
        r[TG_A] = math.sqrt(ab * (wg / hg) / Ag)
        r[TG_V1] = _dot(vrel, g1)
        r[TG_V2] = _dot(vrel, g2)
        r[TG_OM] = _dot(_sub(_vec(c, F_WS), _vec(c, F_WT)), nn)
        r[TG_P] = _dot(g1, t1)
        r[TG_P + 1] = _dot(g1, t2)
        r[TG_P + 2] = _dot(g1, nP)
        r[TG_P + 3] = _dot(g2, t1)
        r[TG_P + 4] = _dot(g2, t2)
        r[TG_P + 5] = _dot(g2, nP)
        ng += 1
    return ng


@_jit
def pipeline_patches(p_S, A_S, v_S, w_S, geo_f, tread, flange, ranges, Rl, Al, Cl, VUl, WTl, Rr, Ar, Cr, VUr,
                     WTr, B, CY, CZ, prm, tab, ftab, prev_act, prev_v, prev_u, smem, out, qd, delta, ddot,
                     Ac, Bc, vrel, wrel, V, v_imp, tgs, ntgs):
    """The conformal model's counterpart of :func:`pipeline_geometry` for m wheelsets: per wheel the strips over the
    whole profile (tread and flange together), its patches, and up to NPATCH slot rows; out (n = 2 NPATCH m, NO)
    rows (inactive zeroed), qd (n, 4) with qd[:, 0] the centre's centreline offset ds (m) for :func:`assemble`,
    and the force-law inputs as in pipeline_geometry. Slots keep their identity from call to call: a patch takes
    the previously active slot of the same wheel whose centre u_w (prev_u, m; updated in place) is nearest
    (within prm[PP_MATCH]), else the first free one, so that eq 16's impact velocity (prev_v) follows its patch.
    More than NPATCH patches on one wheel: the NPATCH with the largest interpenetration integrals are kept (and,
    with the punch-weighted law prm[PP_LAW], interact: :func:`patch_interaction`). delta: the effective approach
    for the force laws' floored ellipse, (K_u/K_f)^(2/3) r^(2/3) delta (d/delta)^(n/1.5) (ftab, the punch ratio
    r, the interacting approach d and the stiffness exponent n of the patch record). smem (2m, NMEM):
    wheel_strips' memory per wheel (zeros: none; updated in place). tgs (n, NTG, NTC), ntgs (n,) int: each slot's
    strip groups for the strip-wise tangential forces (:func:`_patch_groups`; ntgs 0 if inactive)."""
    m = p_S.shape[0]
    punch = prm[PP_LAW] != 0.0
    cf = np.empty((4 * m, NF))
    ci = np.empty((4 * m, 4), dtype=np.int64)
    pack(p_S, A_S, v_S, w_S, geo_f[0], geo_f[1], tread, flange, ranges, Rl, Al, Cl, VUl, WTl, Rr, Ar, Cr, VUr,
         WTr, cf, ci)
    S = np.empty((MAX_STRIPS, NSC))
    W = np.empty(MAX_STRIPS)
    pat = np.empty((16, NPC))
    prow = np.empty((16, NO))
    pds = np.empty(16)
    tg = np.empty((16, NTG, NTC))
    ntg = np.zeros(16, dtype=np.int64)
    rows = np.empty((NPATCH, NO))
    rfac = np.empty(NPATCH)
    rds = np.empty(NPATCH)
    ru = np.empty(NPATCH)
    keep = np.empty(16, dtype=np.int64)
    for i in range(m):
        for side in range(2):
            j4 = 4 * i + 2 * side
            c = cf[j4]
            uw_lo = flange[side, 0]
            uw_hi = tread[side, 1]
            ns = wheel_strips(c, B, CY, CZ, ci[j4, 0:2], ci[j4, 2:4], uw_lo, uw_hi, prm, S, smem[2 * i + side])
            npat = strip_patches(c, S, ns, prm[PP_HF], tab, W, pat, prow, pds, prm[PP_TSP], tg, ntg, punch)
            # the NPATCH largest by interpenetration integral
            nk = 0
            for k in range(npat):
                keep[nk] = k
                nk += 1
            if nk > NPATCH:
                for a in range(nk):
                    for b in range(a + 1, nk):
                        if pat[keep[b], 3] > pat[keep[a], 3]:
                            t = keep[a]
                            keep[a] = keep[b]
                            keep[b] = t
                nk = NPATCH
            if punch:
                patch_interaction(pat, keep, nk)
            for k in range(nk):
                rows[k, :] = prow[keep[k]]
                # approach handed to the force laws (floored ellipse K_f): K_f delta_f^1.5 = r K_u delta^1.5 (d/delta)^n
                pk = pat[keep[k]]
                rfac[k] = pk[P_R] ** (2.0 / 3.0) * (pk[P_DE] / pk[P_DL]) ** (pk[P_NEFF] / 1.5)
                rds[k] = pds[keep[k]]
                ru[k] = rows[k, O_YW]
            base = (2 * i + side) * NPATCH
            taken = np.zeros(NPATCH, dtype=np.bool_)
            slot_of = np.full(NPATCH, -1, dtype=np.int64)
            for k in range(nk):
                best = -1
                bd = prm[PP_MATCH]
                for sl in range(NPATCH):
                    if prev_act[base + sl] and not taken[sl] and abs(prev_u[base + sl] - ru[k]) < bd:
                        bd = abs(prev_u[base + sl] - ru[k])
                        best = sl
                if best >= 0:
                    taken[best] = True
                    slot_of[k] = best
            for k in range(nk):
                if slot_of[k] < 0:
                    for sl in range(NPATCH):
                        if not taken[sl] and not prev_act[base + sl]:
                            taken[sl] = True
                            slot_of[k] = sl
                            break
                if slot_of[k] < 0:
                    for sl in range(NPATCH):
                        if not taken[sl]:
                            taken[sl] = True
                            slot_of[k] = sl
                            break
            for sl in range(NPATCH):
                j = base + sl
                out[j, :] = 0.0
                for kk in range(4):
                    qd[j, kk] = 0.0
                _no_law_inputs(j, delta, ddot, Ac, Bc, vrel, wrel)
                V[j] = 0.0
                ntgs[j] = 0
            for k in range(nk):
                j = base + slot_of[k]
                was = prev_act[j]
                out[j, :] = rows[k]
                kk0 = keep[k]
                ntgs[j] = ntg[kk0]
                for g in range(ntg[kk0]):
                    tgs[j, g, :] = tg[kk0, g, :]
                qd[j, 0] = rds[k]
                V[j] = out[j, O_VREF]
                d = out[j, O_PEN] * rfac[k] * _beta(math.log(out[j, O_A] / out[j, O_B]), ftab)
                _law_inputs(out[j], j, d, was, prev_v, delta, ddot, Ac, Bc, vrel, wrel, v_imp)
                prev_u[j] = ru[k]
            for sl in range(NPATCH):
                j = base + sl
                if out[j, O_ACT] == 0.0:
                    v_imp[j] = 0.0

if not NUMBA:
    # interpreted path: the per-sample scan loop is replaced by its vectorized numpy twin (same results)
    from ._scan_np import scan_np as _scan_vectorized

    _scan_scalar = _scan
    _scan = _scan_vectorized
