"""Optional numba kernels for the force laws (same equations as the numpy reference functions).

* :func:`polach_forces` - :func:`contact.polach.polach_forces` as one loop over contact points;
* :func:`fused` - Hertz ellipse from penetration, normal force (eq. 16), creepages and Polach in one loop
  (used by :func:`contact.forces.contact_forces`);
* :func:`strip_tangential` - the conformal patches' strip-wise Polach forces (contact.conformal "Tangential
  forces"; no numpy twin: without numba the same code runs interpreted), and :func:`fused_strips`, both in one call.

``AVAILABLE`` is False when numba is not installed or ``RAILCOSIM_NUMBA=0`` is set before import; callers then use
the numpy functions. The equations are documented in contact/hertz.py, normal.py, creepage.py, polach.py.
"""

from __future__ import annotations

import math

import numpy as np

from railcore.numba_opt import AVAILABLE as AVAILABLE  # re-exported: callers read _polach_numba.AVAILABLE
from railcore.numba_opt import njit as _njit

from . import hertz as _hertz
from .kalker import _TABLE as _KALKER

_HERTZ_T = _hertz._TABLE
_HERTZ_H = float(_hertz._LR_H)
_HERTZ_N = int(_hertz._N_TAB)
_RATIO_MAX = float(_hertz.CURVATURE_RATIO_LIMIT)  # ellipse-shape bound of the force laws (contact.hertz)


@_njit
def _bilinear(T, i, w, j, v, m):
    lo = T[i, m, j] * (1.0 - v) + T[i, m, j + 1] * v
    hi = T[i + 1, m, j] * (1.0 - v) + T[i + 1, m, j + 1] * v
    return lo * (1.0 - w) + hi * w


@_njit
def _kalker_c(ak, bk, nu, T):
    """Kalker's creepage coefficients (c11, c22, c23) (-) of the ellipse ak (along rolling), bk (m) and Poisson
    ratio nu, bilinear in Kalker's table (contact.kalker)."""
    y = min(max(nu * 4.0, 0.0), 2.0)
    j = min(int(y), 1)
    v = y - j
    if ak <= bk:
        t = ak / bk - 1.0
    else:
        t = 1.0 - bk / ak
    x = min(max((t + 0.9) * 10.0, 0.0), 18.0)
    i = min(int(x), 17)
    w = x - i
    return _bilinear(T, i, w, j, v, 0), _bilinear(T, i, w, j, v, 1), _bilinear(T, i, w, j, v, 2)


@_njit
def _creep_magnitudes(sx, sy, ph, a, spin):
    """(s, s_c): the creepage magnitude and Polach's combined one with spin (the lateral creepage replaced by
    sy + phi a where that is larger, contact.polach step 1); a the semi-axis along rolling (m)."""
    syc = sy
    if spin:
        t = sy + ph * a
        if abs(t) > abs(sy):
            syc = t
    return math.sqrt(sx * sx + sy * sy), math.sqrt(sx * sx + syc * syc)


@_njit
def _c_jj(c11, c22, sx, sy, s):
    """Kalker's coefficient in the creepage direction sqrt((c11 sx/s)^2 + (c22 sy/s)^2) (c22 at s = 0)."""
    if s > 0.0:
        return math.sqrt((c11 * sx / s) ** 2 + (c22 * sy / s) ** 2)
    return c22


@_njit
def _polach_point(q, ak, bk, sx, sy, ph, Vk, mu0, A, B, kA, kS, G, nu, spin, cap, T):
    """Polach force on the wheel (F_x, F_y) for one point (contact.polach, steps 1-6)."""
    if not (q > 0.0 and ak > 0.0 and bk > 0.0):
        return 0.0, 0.0
    s, sc = _creep_magnitudes(sx, sy, ph, ak, spin)
    if not sc > 0.0:
        return 0.0, 0.0
    c11, c22, c23 = _kalker_c(ak, bk, nu, T)
    cjj = _c_jj(c11, c22, sx, sy, s)
    mu = mu0 * ((1.0 - A) * math.exp(-B * sc * abs(Vk)) + A)
    qmu = q * mu
    if not qmu > 0.0:  # subnormal load underflows to zero
        return 0.0, 0.0
    eps = min(0.25 * math.pi * G * ak * bk * cjj * sc / qmu, 1e30)
    kae = kA * eps
    F = (2.0 / math.pi) * qmu * (kae / (1.0 + kae * kae) + math.atan(kS * eps))
    fx = F * sx / sc
    fy = F * sy / sc
    if spin:
        ks = 1.0 + 6.3 * (1.0 - math.exp(-ak / bk))
        em = min((8.0 / 3.0) * G * bk * math.sqrt(ak * bk) * c23 * sc / (qmu * ks), 1e30)
        fy += 0.375 * ak * qmu * ks * em / (1.0 + em * em) ** 2 * ph / sc
    if cap:
        mag = math.sqrt(fx * fx + fy * fy)
        if mag > qmu:
            fx *= qmu / mag
            fy *= qmu / mag
    return -fx, -fy


@_njit
def _polach_kernel(Q, a, b, sx, sy, phi, V, mu0, A, B, kA, kS, G, nu, spin, cap, T, out_x, out_y):
    for k in range(Q.shape[0]):
        fx, fy = _polach_point(Q[k], a[k], b[k], sx[k], sy[k], phi[k], V[k], mu0, A, B, kA, kS, G, nu, spin, cap, T)
        out_x[k] = fx
        out_y[k] = fy


@_njit
def _hertz_point(A, B, e_star, H, h, n_tab, ratio_max):
    """(g, major per N^(1/3), Hertz constant K, major along t1) for one point (contact.hertz)."""
    big = max(max(A, B), 1e-300)
    small = max(min(A, B), big / ratio_max)
    t = min(max(math.log(big / small) / h, 0.0), n_tab - 1.0 - 1e-9)
    i = int(t)
    u = t - i
    um1 = u - 1.0
    up1 = u + 1.0
    um2 = u - 2.0
    w0 = -u * um1 * um2 / 6.0
    w1 = up1 * um1 * um2 * 0.5
    w2 = -up1 * u * um2 * 0.5
    w3 = up1 * u * um1 / 6.0
    lg = w0 * H[i, 0] + w1 * H[i + 1, 0] + w2 * H[i + 2, 0] + w3 * H[i + 3, 0]
    lrd = w0 * H[i, 1] + w1 * H[i + 1, 1] + w2 * H[i + 2, 1] + w3 * H[i + 3, 1]
    lk = w0 * H[i, 2] + w1 * H[i + 1, 2] + w2 * H[i + 2, 2] + w3 * H[i + 3, 2]
    g = min(math.exp(lg), 1.0)
    major = (math.exp(lrd) / (2.0 * math.pi * small * e_star)) ** (1.0 / 3.0)
    K = (2.0 * math.pi * e_star * major / (3.0 * math.exp(lk))) ** 1.5
    return g, major, K, A <= B


@_njit
def _fused_kernel(delta, ddot, Ac, Bc, vrel, wrel, V, vimp, prm, T, H, out):
    e_star, c_e, v_ref, v_min = prm[0], prm[1], prm[2], prm[3]
    mu0, A, B, kA, kS, G, nu = prm[4], prm[5], prm[6], prm[7], prm[8], prm[9], prm[10]
    spin = prm[11] != 0.0
    cap = prm[12] != 0.0
    h, n_tab, ratio_max = prm[13], prm[14], prm[15]
    for k in range(delta.shape[0]):
        for r in range(10):
            out[r, k] = 0.0
        d = delta[k]
        if not d > 0.0:
            continue
        g, major13, K, along = _hertz_point(Ac[k], Bc[k], e_star, H, h, n_tab, ratio_max)
        n_el = K * d * math.sqrt(d)
        major = major13 * n_el ** (1.0 / 3.0)
        minor = g * major
        if along:
            ak = major
            bk = minor
        else:
            ak = minor
            bk = major
        v0 = max(abs(vimp[k]), v_ref)
        fn = max(n_el * (1.0 + c_e * ddot[k] / v0), 0.0)
        veff = max(abs(V[k]), v_min)
        nx = vrel[k, 0] / veff
        ny = vrel[k, 1] / veff
        ph = wrel[k] / veff
        if V[k] < 0.0:
            ph = -ph
        fx, fy = _polach_point(fn, ak, bk, nx, ny, ph, V[k], mu0, A, B, kA, kS, G, nu, spin, cap, T)
        out[0, k] = fn
        out[1, k] = fx
        out[2, k] = fy
        out[3, k] = ak
        out[4, k] = bk
        out[5, k] = 1.5 * n_el / (math.pi * ak * bk) if ak * bk > 0.0 else 0.0
        out[6, k] = K
        out[7, k] = nx
        out[8, k] = ny
        out[9, k] = ph


def polach_forces(Q, a, b, nu_x, nu_y, phi, V, p):
    """numba path of :func:`contact.polach.polach_forces`; inputs already broadcast float arrays of one shape."""
    shape = Q.shape
    flat = [np.ascontiguousarray(x, dtype=np.float64).reshape(-1) for x in (Q, a, b, nu_x, nu_y, phi, V)]
    out_x = np.empty(flat[0].shape[0])
    out_y = np.empty(flat[0].shape[0])
    _polach_kernel(*flat, p.mu0, p.A, p.B, p.k_A, p.k_S, p.G, p.nu, p.spin, p.cap_at_friction_limit, _KALKER,
                   out_x, out_y)
    return out_x.reshape(shape), out_y.reshape(shape)


def pack_params(e_star, c_e, v_ref, v_min, p):
    """Scalar parameters of :func:`fused` as one float array (fewer arguments, cheaper numba dispatch)."""
    return np.array([e_star, c_e, v_ref, v_min, p.mu0, p.A, p.B, p.k_A, p.k_S, p.G, p.nu, float(p.spin),
                     float(p.cap_at_friction_limit), _HERTZ_H, float(_HERTZ_N), _RATIO_MAX])


def fused(delta, ddot, A, B, vrel, wrel, V, vimp, prm, out):
    """numba path of :func:`contact.forces.contact_forces`; fills ``out`` (10, n) in the ContactForces order.
    ``prm`` from :func:`pack_params`."""
    _fused_kernel(delta, ddot, A, B, vrel, wrel, V, vimp, prm, _KALKER, _HERTZ_T, out)


@_njit
def _hertz_kernel(A, B, L, from_delta, e_star, H, h, n_tab, ratio_max, out):
    """Hertz ellipse for n points; L is the load N (from_delta False) or the penetration delta (True).
    Fills out (5, n): a, b, K, p0, e (contact.hertz.HertzContact order)."""
    for k in range(A.shape[0]):
        g, major13, K, along = _hertz_point(A[k], B[k], e_star, H, h, n_tab, ratio_max)
        lk = L[k]
        if from_delta:
            d = max(lk, 0.0)
            n_el = K * d * math.sqrt(d)
        else:
            n_el = max(lk, 0.0)
        major = major13 * n_el ** (1.0 / 3.0)
        minor = g * major
        if along:
            out[0, k] = major
            out[1, k] = minor
        else:
            out[0, k] = minor
            out[1, k] = major
        out[2, k] = K
        out[3, k] = 1.5 * n_el / (math.pi * major * minor) if major * minor > 0.0 else 0.0
        out[4, k] = math.sqrt(max(1.0 - g * g, 0.0))


def hertz(A, B, L, from_delta, e_star):
    """numba path of contact.hertz: 1-D float64 arrays of one length n; returns out (5, n)."""
    out = np.empty((5, A.shape[0]))
    _hertz_kernel(A, B, L, from_delta, e_star, _HERTZ_T, _HERTZ_H, _HERTZ_N, _RATIO_MAX, out)
    return out


# strip-wise tangential forces of the conformal patches (contact.conformal "Tangential forces") -------------------
# columns of a strip-group row (contact._kernels.NTC layout: TG_SH, TG_KAP, TG_A, TG_V1, TG_V2, TG_OM, TG_P..)
_G_SH, _G_KAP, _G_A, _G_V1, _G_V2, _G_OM, _G_P = 0, 1, 2, 3, 4, 5, 6


@_njit
def _strip_tangential_kernel(tgs, ntgs, N, a, b, V, nx, ny, ph, prm, T, Fx, Fy, dN):
    v_min = prm[3]
    mu0, A, B, kA, kS, G, nu = prm[4], prm[5], prm[6], prm[7], prm[8], prm[9], prm[10]
    spin = prm[11] != 0.0
    cap = prm[12] != 0.0
    for k in range(N.shape[0]):
        Fx[k] = 0.0
        Fy[k] = 0.0
        dN[k] = 0.0
        q = N[k]
        ak = a[k]
        bk = b[k]
        if ntgs[k] <= 0 or not (q > 0.0 and ak > 0.0 and bk > 0.0):
            continue
        c11, c22, c23 = _kalker_c(ak, bk, nu, T)
        Vk = V[k]
        veff = max(abs(Vk), v_min)
        fx_p = 0.0
        fy_p = 0.0
        fn_p = 0.0
        for g in range(ntgs[k]):
            r = tgs[k, g]
            sx = r[_G_V1] / veff
            sy = r[_G_V2] / veff
            phg = r[_G_OM] / veff
            if Vk < 0.0:
                phg = -phg
            s, sc = _creep_magnitudes(sx, sy, phg, r[_G_A], spin)
            if not sc > 0.0:
                continue
            cjj = _c_jj(c11, c22, sx, sy, s)
            mu = mu0 * ((1.0 - A) * math.exp(-B * sc * abs(Vk)) + A)
            # Polach's eps = C a_g s / (mu p_g) with C = 3 G c_jj / (8 a) (a: the patch's ellipse), a_g / p_g = kap / N
            eps = min(0.375 * G * cjj * sc * r[_G_KAP] / (q * ak * mu), 1e30)
            kae = kA * eps
            F = (2.0 / math.pi) * mu * q * r[_G_SH] * (kae / (1.0 + kae * kae) + math.atan(kS * eps))
            gx = -F * sx / sc
            gy = -F * sy / sc
            fx_p += gx * r[_G_P] + gy * r[_G_P + 3]
            fy_p += gx * r[_G_P + 1] + gy * r[_G_P + 4]
            fn_p += gx * r[_G_P + 2] + gy * r[_G_P + 5]
        # the lateral force of spin (Polach, equation 18's F_yS) and the friction limit from the patch centre
        phc = ph[k]
        scp = _creep_magnitudes(nx[k], ny[k], phc, ak, spin)[1]
        mu_c = mu0 * ((1.0 - A) * math.exp(-B * scp * abs(Vk)) + A)
        qmu = q * mu_c
        if spin and scp > 0.0 and qmu > 0.0:
            ks = 1.0 + 6.3 * (1.0 - math.exp(-ak / bk))
            em = min((8.0 / 3.0) * G * bk * math.sqrt(ak * bk) * c23 * scp / (qmu * ks), 1e30)
            fy_p -= 0.375 * ak * qmu * ks * em / (1.0 + em * em) ** 2 * phc / scp
        if cap:
            mag = math.sqrt(fx_p * fx_p + fy_p * fy_p)
            if mag > qmu:
                f = qmu / mag
                fx_p *= f
                fy_p *= f
                fn_p *= f
        Fx[k] = fx_p
        Fy[k] = fy_p
        dN[k] = fn_p


@_njit
def _fused_strips_kernel(delta, ddot, Ac, Bc, vrel, wrel, V, vimp, prm, T, H, out, tgs, ntgs, Fx, Fy, dN):
    _fused_kernel(delta, ddot, Ac, Bc, vrel, wrel, V, vimp, prm, T, H, out)
    _strip_tangential_kernel(tgs, ntgs, out[0], out[3], out[4], V, out[7], out[8], out[9], prm, T, Fx, Fy, dN)


def fused_strips(delta, ddot, A, B, vrel, wrel, V, vimp, prm, out, tgs, ntgs):
    """:func:`fused` and :func:`strip_tangential` in one compiled call (the conformal model's force laws): fills
    ``out`` (10, n) as fused does (its F_x, F_y those of the equivalent ellipse) and returns the strip-wise
    (F_x, F_y, dN) (n,) N."""
    n = delta.shape[0]
    Fx = np.empty(n)
    Fy = np.empty(n)
    dN = np.empty(n)
    _fused_strips_kernel(delta, ddot, A, B, vrel, wrel, V, vimp, prm, _KALKER, _HERTZ_T, out, tgs, ntgs, Fx, Fy, dN)
    return Fx, Fy, dN


def strip_tangential(tgs, ntgs, N, a, b, V, nu_x, nu_y, phi, prm):
    """Strip-wise Polach forces of n conformal patches (contact.conformal "Tangential forces"): tgs (n, NTG, NTC)
    and ntgs (n,) the patches' strip groups (contact._kernels.pipeline_patches), N (n,) the normal loads (N), a, b
    (n,) the semi-axes (m) of the equivalent ellipses of the force laws (Kalker's coefficients, Polach's stiffness
    C = 3 G c / (8 a) and the spin term), V (n,) the reference speeds (m/s), nu_x, nu_y, phi (n,) the patch-centre
    creepages (-, -, 1/m) for the spin term and the friction limit, prm from :func:`pack_params`. Returns (F_x,
    F_y, dN) (n,) N: the tangential force on the wheel along the patch's t1, t2 and the normal component of the
    groups' tangential forces (their tangent planes turn with the profile across a conformal patch)."""
    n = N.shape[0]
    Fx = np.empty(n)
    Fy = np.empty(n)
    dN = np.empty(n)
    _strip_tangential_kernel(tgs, ntgs, np.ascontiguousarray(N, dtype=np.float64),
                             np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64),
                             np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(nu_x, dtype=np.float64),
                             np.ascontiguousarray(nu_y, dtype=np.float64), np.ascontiguousarray(phi, dtype=np.float64),
                             prm, _KALKER, Fx, Fy, dN)
    return Fx, Fy, dN
