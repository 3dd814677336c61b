"""The configurations and the comparison of tests/test_contact_conformal_reference.py (test support): the measured
wheel-rail configurations (class, inclination, lateral shift, rigid interpenetration), the loaded pose of each, the
fast conformal model's patches against the exact half-space reference on the same strips (:func:`compare`, cached),
and the closed forms the tests also use (Hertz without the model's floors, the punch-weighted load, the patches'
interaction). Units: m, N, Pa unless a name says mm / um."""

from __future__ import annotations

import numpy as np
from halfspace_strips import solve_given_rigid_penetration

from contact import _kernels as K
from contact.conformal import ConformalParams, patch_summaries, wheel_strips
from contact.geometry_table import straight_track
from contact.hertz import (
    RATIO_MAX,
    contact_modulus,
    ellipse_shape,
)
from contact.search import pack_candidates
from contact.wheelset import _prepare

E_WHEEL, NU_WHEEL = 2.1e11, 0.28  # contact.normal.NormalContactParams defaults (wheel and rail alike)
E_STAR = float(contact_modulus(E_WHEEL, NU_WHEEL, E_WHEEL, NU_WHEEL))
S0 = 10.0  # m, track position of the wheelset
NX = 64  # reference cells along the rolling direction
DEFAULT = ConformalParams()  # 0.25 mm strips, the punch-weighted load with the patches' interaction
PUNCH = ConformalParams(load_law="punch")
EQUIVALENT = ConformalParams(load_law="equivalent")  # Hertz's load of the equivalent ellipse, independent patches
LAWS = {"equivalent": EQUIVALENT, "punch": PUNCH}

# (class, inclination, y (mm), rigid interpenetration (um))
TREAD = [("tread", "1/40", 3.0, 30), ("tread", "1/40", 3.0, 80), ("tread", "1/20", 0.0, 30),
         ("tread", "1/20", 0.0, 80), ("tread", "1/20", 3.0, 80)]
CENTRED = [("centred", "1/40", 0.0, 80), ("centred", "1/40", 0.25, 30), ("centred", "1/40", 0.5, 80)]
ROOT = [("root", "1/40", 6.2, 80), ("root", "1/40", 6.6, 30), ("root", "1/40", 6.6, 80), ("root", "1/20", 6.5, 30)]
ARC = [("arc", "1/40", 6.72, 30), ("arc", "1/40", 6.76, 80), ("arc", "1/20", 6.73, 30)]
FLANK = [("flank", "1/40", 7.0, 80), ("flank", "1/20", 8.0, 30)]
TWO_POINT = [("two-point", "1/20", 6.4, 80)]
ALL = TREAD + CENTRED + ROOT + ARC + FLANK + TWO_POINT


_GEO: dict = {}


def _geometry(model, inclination):
    """The straight track of the measured configurations: they were measured (the table of
    tests/test_contact_conformal_reference.py) with the gauge taken 14 mm below the crown in the inclined rail frame;
    since the track is gauged as EN 13848-1 does, the same rail positions have a gauge wider by
    2 (gfo cos a - 0.014 sin a - offset_EN(a)) = 0.16 mm (1:40) / 0.43 mm (1:20)."""
    import math

    from track_fe.geometry.rail_section import UIC60_GAUGE_FACE_OFFSET, uic60_gauge_point

    key = (id(model), inclination)
    if key not in _GEO:
        num, den = (float(x) for x in inclination.split("/"))
        a = math.atan(num / den)
        d = UIC60_GAUGE_FACE_OFFSET * math.cos(a) - 0.014 * math.sin(a) - uic60_gauge_point(a).offset
        _GEO[key] = straight_track(model, 1.435 + 2 * d, inclination, length=60.0)
    return _GEO[key]


def _row(model, geo, y, z):
    """Candidate row (K.NF,) of the left wheel for the wheelset centre at (S0, y, z) (m), no yaw or roll."""
    p = np.array([[S0, y, z]])
    A = np.eye(3)[None]
    v = np.array([[20.0, 0.0, 0.0]])
    w = np.array([[0.0, 20.0 / model.r0, 0.0]])
    _, exps, _ = _prepare(model, geo, p, np.array([S0]), None, None)
    return pack_candidates(model.pack, p, A, model.L, model.r0, exps, v, w)[0][0]


def loaded_pose(model, inclination, y, pen, params=DEFAULT):
    """(row, S): the left wheel at lateral shift y (m) lowered until -min g = pen (m) to 1e-4 relative (secant
    on the height with the deepest strip's normal)."""
    geo = _geometry(model, inclination)
    zc = geo.rail(0, np.array([S0])).r_head_W[0, 2]
    z = zc + model.r0 + 2e-3
    for _ in range(60):
        row = _row(model, geo, y, z)
        S = wheel_strips(row, model.pack, 0, params)
        if len(S) == 0:  # no strip within the coarse window gap (0.1 mm) yet
            z -= 5e-5
            continue
        j = int(np.argmin(S[:, K.S_G]))
        d = -S[j, K.S_G]
        if abs(d - pen) < 1e-4 * pen:
            return row, S
        z -= (pen - d) / max(abs(S[j, K.S_N + 2]), 0.2)  # Newton on the height: d(pen)/dz = -n_z
    raise RuntimeError(f"no pose with {pen * 1e6:.0f} um interpenetration at y = {y * 1e3:.2f} mm")


def uniform_strips(S, h):
    """(s, g, A) on the uniform strip grid spanning all windows of S (the fast model's grid u_lo + i h): strips
    between windows (not evaluated, gap above the coarse window_gap) get g = 1 mm, which keeps them out of contact."""
    u = S[:, K.S_U]
    i = np.rint((u - u[0]) / h).astype(int)
    s = u[0] + h * np.arange(i[-1] + 1)
    g = np.full(s.size, 1e-3)
    A = np.interp(s, u, S[:, K.S_A])
    g[i] = S[:, K.S_G]
    A[i] = S[:, K.S_A]
    return s, g, A


_CACHE: dict = {}


def compare(model, inclination, y_mm, pen_um, params=DEFAULT, nx=NX):
    """Fast model vs reference at one configuration: dict of the compared quantities (SI units) of the whole wheel
    (N, area) and of its largest patch (extent, centre, p_max), and both models' patch lists (cached per model,
    configuration, params and nx: several tests look at the same solution)."""
    key = (id(model), inclination, y_mm, pen_um, params, nx)
    if key not in _CACHE:
        _CACHE[key] = _compare(model, inclination, y_mm, pen_um, params, nx)
    return _CACHE[key]


def _compare(model, inclination, y_mm, pen_um, params, nx):
    row, S = loaded_pose(model, inclination, y_mm * 1e-3, pen_um * 1e-6, params)
    fast = patch_summaries(row, S, params, E_STAR)
    s, g, A = uniform_strips(S, params.strip_spacing)
    ref = solve_given_rigid_penetration(s, g, A, E_STAR, nx=nx)
    f = max(fast, key=lambda q: q.N)
    r = ref.patches[0]
    j = int(np.argmin(S[:, K.S_G]))
    return {
        "fast": fast, "ref": ref, "S": S, "row": row,
        "N_f": sum(q.N for q in fast), "N_r": ref.N, "area_f": sum(q.area for q in fast), "area_r": ref.area,
        "lo_f": f.u_lo, "hi_f": f.u_hi, "lo_r": r.y_min - 0.5 * ref.dy, "hi_r": r.y_max + 0.5 * ref.dy,
        "c_f": f.u_centre, "c_r": r.y_c, "p_f": f.p_max, "p_r": r.p_max,
        "angle": float(np.degrees(np.arctan2(-S[j, K.S_N + 1], S[j, K.S_N + 2]))),
        "ratio": f.B_eff / f.A_eff, "boundary": ref.touches_boundary}


def hertz_unfloored(A, B, delta):
    """Hertz load (N) of the gap A x^2 + B y^2 at approach delta without the force law's curvature-ratio floor
    (contact.hertz's shape relation and constant with ratio_max = RATIO_MAX)."""
    _, small, rd, k_m, _ = ellipse_shape(np.array([A]), np.array([B]), RATIO_MAX)
    major = np.cbrt(rd / (2.0 * np.pi * small * E_STAR))
    K_h = (2.0 * np.pi * E_STAR * major / (3.0 * k_m)) ** 1.5
    return float(K_h[0] * delta**1.5)


def hertz_axes_unfloored(A, B, delta):
    """(a, b) (m): semi-axes along x (rolling) and y of the unfloored Hertz ellipse of A x^2 + B y^2 at delta."""
    g, small, rd, _, along = ellipse_shape(np.array([A]), np.array([B]), RATIO_MAX)
    major = float(np.cbrt(rd / (2.0 * np.pi * small * E_STAR))[0] * np.cbrt(hertz_unfloored(A, B, delta)))
    minor = float(g[0]) * major
    return (major, minor) if bool(along[0]) else (minor, major)


def punch_weighted_load(S, patch):
    """The model's punch-weighted load of one patch in its strip-sampled form (contact.conformal integrates the
    piecewise-linear interpenetration exactly instead; this is an independent check of the kernel).

    Reciprocal theorem (Betti) between the patch's pressure and a rigid flat punch on the same contact area Omega:
    ``N = int_Omega (delta - h) p_punch dA / delta_punch``. With Omega the ellipse of the fast model's lateral
    extent (centre y_c = (u_lo + u_hi)/2, half-width b* = (u_hi - u_lo)/2) and the longitudinal semi-axis ``a`` of the
    unfloored equivalent Hertz ellipse, the punch pressure p ~ (1 - x^2/a^2 - eta^2)^-1/2 (eta = (s - y_c)/b*)
    integrates over x to the same value on every strip, and ``int (delta - h) p dx`` over strip j is closed form:

        N = k_p * mean_{strips |eta_j| < 1} [pen_j - A_j a^2 (1 - eta_j^2) / 2],
        k_p = pi E* max(a, b*) / K(1 - (min(a, b*)/max(a, b*))^2)   (rigid elliptical flat punch, N / delta).

    For a Hertz gap (Omega = Hertz's ellipse) this is Hertz's load exactly; on a flat-bottomed gap it weights the
    patch edge as the exact pressure does. (The strip mean is discontinuous when a strip crosses the edge: the
    kernel integrates the piecewise-linear pen over eta exactly.)"""
    from scipy.special import ellipk

    u = S[:, K.S_U]
    pen = -S[:, K.S_G]
    A = S[:, K.S_A]
    a, _ = hertz_axes_unfloored(patch.A_eff, patch.B_eff, patch.delta)
    yc, b = 0.5 * (patch.u_lo + patch.u_hi), 0.5 * (patch.u_hi - patch.u_lo)
    eta = (u - yc) / b
    m = np.abs(eta) < 1.0
    big, small = max(a, b), min(a, b)
    k_p = np.pi * big * E_STAR / ellipk(1.0 - (small / big) ** 2)
    return float(k_p * np.mean(pen[m] - A[m] * a * a * (1.0 - eta[m] ** 2) / 2.0))


def interacting_loads(patches, load):
    """The model's elastic interaction of separate patches (contact._kernels.patch_interaction), written here
    independently (checked against the reference and the kernel): each patch's approach
    is reduced by the Boussinesq displacement of the others, u = N_j / (pi E* d_kj) (d the distance of the load
    centres along the profile), ``N_k = load_k(delta_k - sum_j u_kj)`` with load_k(d) = K_k d^1.5 the patch's own
    law; fixed point, 30 sweeps. Returns the loads (N)."""
    d = np.array([q.delta for q in patches])
    K_k = np.array([load(q) / q.delta**1.5 for q in patches])
    c = np.array([q.u_centre for q in patches])
    D = np.abs(c[:, None] - c[None, :])
    np.fill_diagonal(D, np.inf)
    N = K_k * d**1.5
    for _ in range(30):
        N = K_k * np.maximum(d - (N[None, :] / (np.pi * E_STAR * D)).sum(axis=1), 0.0) ** 1.5
    return N


def case_ids(cases):
    return [f"{c}-{i.replace('/', ':')}-y{y}-{p}um" for c, i, y, p in cases]
