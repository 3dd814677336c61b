"""The fast conformal (semi-Hertzian) normal contact model against the exact half-space solution of the SAME strips.

What is compared
----------------
For a left S1002 wheel on UIC60 (benchmark file) at rail inclination 1:40 or 1:20, lateral shift y (wheelset to the
left positive), no yaw, no roll, the wheelset lowered until the rigid interpenetration of the undeformed surfaces
``delta = -min g`` is 30 or 80 um (wheel loads ~10-100 kN), the fast model's strips S
(:func:`contact.conformal.wheel_strips`, default :class:`contact.conformal.ConformalParams`: 0.25 mm strips) give

* the fast model: :func:`contact.conformal.patch_summaries`, with both load laws (``load_law = "equivalent"``:
  N = K_H(A_eff, B_eff) delta^1.5, independent patches; ``"punch"``, the default: per patch the punch-weighted
  load N = r K_H(A_eff, B_eff) d^1.5 with the approach d reduced by the wheel's other patches), the unfloored
  Hertz ellipse a, b of A_eff, B_eff carrying N, p_max = 3N / (2 pi a b), area = pi a b, load centre u_centre
  and lateral extent [u_lo, u_hi] along the wheel profile arc u_w);
* the reference: the exact frictionless half-space problem of the gap ``h(x, s) = g(s) - min g + A(s) x^2`` on the
  same strips (s = S_U, g = S_G, A = S_A; windows joined, the strips between windows marked far apart) pressed by the
  same approach ``-min g`` (tests/halfspace_strips.py, nx = 64 cells along x, one cell per strip laterally).

Both see identical geometry, so the differences are the fast model's approximations alone: the equivalent ellipse
(B_eff from the interpenetration integral, A_eff the interpenetration-weighted mean, the lateral extent from the
virtual interpenetration), the punch-weighted load on that ellipse, the load distribution proportional to the
virtual interpenetration, the point-load (Boussinesq) interaction of separate patches, and its depth delta (the
vertex of the parabola through the deepest strips, larger than -min g by <= 4.7e-3 relative, on the flank at
30 um; <= 4.4e-4 elsewhere).

The reference is converged on these grids: against strips of 0.0625 mm and nx = 128 at the same pose its load
differs by <= 5e-4, its pressure centre by <= 4 um, its p_max by <= 2.2 % and its area (a cell count, first order in
the cell size) by <= 1 % (5 % on the flank, 3 cells across) (``test_reference_is_converged``, slow).

Measured (fast vs reference; running this module as a script prints the table; 18 configurations; edges and
centre along the wheel profile arc u_w; W the reference patch width). The load column ``N`` is the model, with
the punch-weighted load and the patches' interaction; ``N before`` the previous model (Hertz's load of the
unfloored equivalent ellipse, independent patches; the script's column "unfl"):

==================  ===========================  ===========  ===========  ===========  =======  ===========  ==========
class (contact      configurations               N before     N            area         edges    centre       p_max
angle)              (inclination, y mm, um)
==================  ===========================  ===========  ===========  ===========  =======  ===========  ==========
tread (1-5 deg)     1:40 3/30, 3/80; 1:20 0/30,  +0.1..+4.0%  -1.1..-0.1%  -4.9..+2.0%  <= 0.94  <= 0.04 mm   -0.4..-17%
                    0/80, 3/80                                                          mm
centred tread,      1:40 0/80, 0.25/30, 0.5/80   -6.5..-8.5%  -1.2..-2.4%  +1.2..+4.1%  <= 0.71  +0.09..+0.24 -21..-36%
near-conformal                                                                          (W 21)   mm
flange root         1:40 6.2/80, 6.6/30, 6.6/80; +0.8..+4.3%  -0.4..-0.7%  -1.1..-3.5%  <= 0.81  <= 0.07 mm   -3..-15%
(21-28 deg)         1:20 6.5/30
root-flank arc      1:40 6.72/30, 6.76/80;       -17.3..      -6.1..-7.0%  -2.2..+1.3%  <= 0.44  +0.62..+0.82 -47..-51%
(49-52 deg)         1:20 6.73/30                 -17.5%                                          mm
flank (70 deg)      1:40 7/80; 1:20 8/30         -1.8..+0.3%  -1.2..-2.7%  -1.9..-8.4%  <= 0.15  <= 0.03 mm   -6..+4%
two-point (tread    1:20 6.4/80                  +21.5%       -0.7%        -0.5%        -        -            -
+ root, 3 patches)
==================  ===========================  ===========  ===========  ===========  =======  ===========  ==========

Why, and what the tests hold to:

* the load (all classes): by the reciprocal theorem against a rigid flat elliptic punch on the patch ellipse
  (contact.conformal, normal load): exact for an elliptic gap, and on a flat-bottomed gap it weights the patch
  edge as the exact pressure does. Before it, the load was Hertz's of the equivalent ellipse: 6-9 % low on the
  centred tread (flat-bottomed over ~20 mm), 17 % low on the root-flank arc. The tests hold N within 3 % (tread,
  root), 4 % (centred tread), 4 % (flank), 9 % (arc) and 3 % (two-point total).
* tread, centred tread, root: area within 10 % (includes the reference's cell-count error, ~ half a cell along the
  perimeter), edges within 0.2 W + 0.25 mm (the strip grid's 0.25 mm), centre within 0.03 W. p_max of the
  equivalent ellipse within 20 % on tread and root; on the centred tread it is an average, not a peak (the exact
  pressure has local maxima over the flat gap): 5 % above to 45 % below the exact maximum.
* flank: B_eff / A_eff = 90..125 there (a long thin patch, a/b ~ 20), beyond the force laws' curvature-ratio floor
  of 36.5 (axis ratio g >= 0.1, Kalker's table range): the normal problem uses the unfloored ellipse (with the
  floor it was 29-38 % low); the floor belongs to the tangential law only.
* root-flank arc: where the deepest point jumps from the root (~35 deg) to the flank (~70 deg) the gap is flat to
  +-5 um over 10 mm and rises steeply at the flank end; the exact pressure has a punch-like peak at that edge
  (strip load 4 times the mean). The punch-weighted load takes most of it (N 6-7 % low, was 17 %); the load
  distribution over the strips is still the virtual interpenetration's, so the centre stays 0.6-0.8 mm off
  towards the root and p_max half the exact one (not held by a test).
* two-point: three rigid overlaps (root 80 um, tread 47 and 35 um) are three patches in both models, and the exact
  patches press on each other (Boussinesq: u = N_j / (pi E* d), ~8 um from 43 kN at 15 mm): with the interaction
  the total is within 1 % (independent patches: 21 % high) and each patch within 3 % of the exact patch there.

The model's formulas, also written here in their strip-sampled form as independent checks of the kernels
(:func:`punch_weighted_load`: the strip mean instead of the exact piecewise-linear integral; :func:`interacting_loads`:
30 fixed-point sweeps over the Hertz laws of the equivalent ellipses), give against the same reference: tread
-1.0..+0.6 %, centred -1.6..-2.5 %, root -0.8..-0.1 %, flank -2.1..-1.7 %, arc -5.9..-7.4 %; two-point total
+0.9 %.

Also here: an elliptic gap g = B s^2 - delta with constant A gives Hertz's load and lateral semi-axis (checks the
B_eff / beta construction against both contact.hertz and the reference), and the strip-spacing convergence of the
fast model at fixed poses.
"""

from __future__ import annotations

import numpy as np
import pytest
from halfspace_strips import solve_given_rigid_penetration

from contact import _kernels as K
from contact.conformal import ConformalParams, patch_summaries, wheel_strips
from contact.geometry_table import straight_track
from contact.hertz import (
    RATIO_MAX,
    contact_modulus,
    ellipse_shape,
    hertz_from_penetration,
)
from contact.search import pack_candidates
from contact.wheelset import ContactConfig, WheelsetContactModel, _prepare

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


@pytest.fixture(scope="module")
def model():
    return WheelsetContactModel.from_config(ContactConfig())  # S1002 / UIC60 (benchmark file, 1:40 cant)


_GEO: dict = {}


def _geometry(model, inclination):
    """The straight track of the measured configurations: they were measured (table above) with the gauge taken 14
    mm below the crown in the inclined rail frame; since the track is gauged as EN 13848-1 does, the same rail
    positions have a gauge wider by 2 (gfo cos a - 0.014 sin a - offset_EN(a)) = 0.16 mm (1:40) / 0.43 mm (1:20)."""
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


def _ids(cases):
    return [f"{c}-{i.replace('/', ':')}-y{y}-{p}um" for c, i, y, p in cases]


# ----------------------------------------------------------------------------------------------------------------
# tread, centred tread, flange root: the model's accuracy


# load tolerances per law (measured in the module docstring's table: "N before" is the equivalent law, "N" the
# punch-weighted one)
N_TOL = {"equivalent": {"tread": 0.06, "root": 0.06, "centred": 0.12},
         "punch": {"tread": 0.03, "root": 0.03, "centred": 0.04}}
PMAX_BAND = {"tread": (-0.20, 0.20), "root": (-0.20, 0.20), "centred": (-0.45, 0.05)}


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("case", TREAD + CENTRED + ROOT, ids=_ids(TREAD + CENTRED + ROOT))
def test_fast_model_matches_reference(model, case, law):
    """Load, area, lateral extent, pressure centre and maximum pressure of the fast model within the tolerances of
    the module docstring (measured values there and in the comments), for both load laws."""
    cls, inc, y, pen = case
    c = compare(model, inc, y, pen, LAWS[law])
    assert not c["boundary"]
    assert len(c["fast"]) == len(c["ref"].patches) == 1
    # load at the same rigid approach (measured: equivalent +0.1..+4.3 % tread/root, -6.5..-8.5 % centred; punch
    # -1.1..-0.1 % tread/root, -1.2..-2.4 % centred)
    assert c["N_f"] == pytest.approx(c["N_r"], rel=N_TOL[law][cls])
    # area of the equivalent ellipse vs the exact contact area (measured -4.9..+4.8 %; cell-count error included)
    assert c["area_f"] == pytest.approx(c["area_r"], rel=0.10)
    # lateral extent and pressure centre along the wheel profile (measured: edges <= 0.94 mm, centre <= 0.24 mm)
    W = c["hi_r"] - c["lo_r"]
    assert abs(c["lo_f"] - c["lo_r"]) <= 0.2 * W + 0.25e-3
    assert abs(c["hi_f"] - c["hi_r"]) <= 0.2 * W + 0.25e-3
    assert abs(c["c_f"] - c["c_r"]) <= 0.03 * W
    # maximum pressure (measured -0.3..-17 % tread/root; -21..-37 % centred: the ellipse's p_max is an average there)
    lo, hi = PMAX_BAND[cls]
    assert lo < c["p_f"] / c["p_r"] - 1.0 < hi


# ----------------------------------------------------------------------------------------------------------------
# flank, root-flank arc, two-point: the unfloored ellipse fixed the flank for both laws; the punch-weighted load and
# the interaction fixed the arc and two-point contact, which the equivalent law still gets wrong (strict xfails)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("case", FLANK, ids=_ids(FLANK))
def test_flank_load(model, case, law):
    """Since the normal problem uses the unfloored ellipse (contact.conformal.hertz_unfloored) the flank's load is
    the exact one within 4 % (measured -1.2 / -2.7 % punch, -1.8 / +0.3 % equivalent; it was 29-38 % low with the
    force law's curvature-ratio floor)."""
    c = compare(model, *case[1:], LAWS[law])
    assert c["N_f"] == pytest.approx(c["N_r"], rel=0.04)


@pytest.mark.parametrize("case", FLANK, ids=_ids(FLANK))
def test_flank_unfloored_hertz_matches_reference(model, case):
    """The flank's strips, A_eff and B_eff are right: the Hertz load of the same equivalent ellipse without the
    curvature-ratio floor is the exact load within 3 % (measured -1.8 / +0.3 % here; -1.0..+2.0 % on 24 flank poses
    1:40 y 6.88-7.28 mm, 1:20 y 6.83-6.95 mm at 30 and 80 um); the patch is where the reference puts it (centre
    within 0.05 mm, edges within 0.3 mm: measured <= 0.03, <= 0.15)."""
    c = compare(model, *case[1:])
    (f,) = c["fast"]
    assert c["ratio"] > 36.6  # beyond the force laws' floor
    assert hertz_unfloored(f.A_eff, f.B_eff, f.delta) == pytest.approx(c["N_r"], rel=0.03)
    assert abs(c["c_f"] - c["c_r"]) < 0.05e-3
    assert abs(c["lo_f"] - c["lo_r"]) < 0.3e-3 and abs(c["hi_f"] - c["hi_r"]) < 0.3e-3


_XFAIL_ARC = pytest.mark.xfail(strict=True, reason="equivalent law on the root-flank arc: flat-bottomed gap with a "
                               "steep flank edge, punch-like exact pressure; N 17.3-17.5 % low (module docstring)")
_XFAIL_TWO = pytest.mark.xfail(strict=True, reason="equivalent law: separate patches are independent; the exact ones "
                               "press on each other (sum of loads 21 % high at 1:20 y 6.4 mm, 80 um)")


@pytest.mark.parametrize("law", [pytest.param("equivalent", marks=_XFAIL_ARC), "punch"])
@pytest.mark.parametrize("case", ARC, ids=_ids(ARC))
def test_root_flank_arc(model, case, law):
    """Flat-bottomed gap with a steep flank edge (punch-like exact pressure): the punch-weighted load within 9 % of
    the exact one (measured -6.1..-7.0 %; Hertz's load of the equivalent ellipse is 17.3-17.5 % low). The centre
    (0.6-0.8 mm off) and p_max (-50 %) are not held: the load distribution is still the virtual interpenetration's."""
    c = compare(model, *case[1:], LAWS[law])
    assert c["N_f"] == pytest.approx(c["N_r"], rel=0.09)


@pytest.mark.parametrize("law", [pytest.param("equivalent", marks=_XFAIL_TWO), "punch"])
@pytest.mark.parametrize("case", TWO_POINT, ids=_ids(TWO_POINT))
def test_two_point_total_load(model, case, law):
    """Separate patches press on each other: with the Boussinesq interaction the total load within 3 % of the exact
    one (measured -0.7 %; independent patches +21.5 %), each patch within 6 % of the reference patch at its centre
    (measured in the strip-sampled form of the same formulas -2.3..+1.8 %; independent +7, +62, +44 %)."""
    c = compare(model, *case[1:], LAWS[law])
    assert len(c["fast"]) == len(c["ref"].patches) == 3
    assert c["N_f"] == pytest.approx(c["N_r"], rel=0.03)
    for q in c["fast"]:
        r = min(c["ref"].patches, key=lambda p: abs(p.y_c - q.u_centre))
        assert abs(r.y_c - q.u_centre) < 0.5e-3
        assert q.N == pytest.approx(r.N, rel=0.06)


# ----------------------------------------------------------------------------------------------------------------
# the model's formulas in their strip-sampled form (independent checks of the kernels) against the reference


@pytest.mark.parametrize("case", TREAD + CENTRED + ROOT + ARC + FLANK, ids=_ids(TREAD + CENTRED + ROOT + ARC + FLANK))
def test_proposed_punch_weighted_load(model, case):
    """:func:`punch_weighted_load` with the unfloored ellipse: measured vs the reference tread -1.0..+0.6 %, centred
    -1.6..-2.5 %, root -0.8..-0.1 %, flank -2.1..-1.7 %, root-flank arc -5.9..-7.4 %; and the kernel's exact
    integral of the same formula within 1.5 % of it (the strip mean's sampling error; measured <= 1.1 %)."""
    c = compare(model, *case[1:], PUNCH)
    (f,) = c["fast"]
    tol = 0.09 if case[0] == "arc" else 0.04
    assert punch_weighted_load(c["S"], f) == pytest.approx(c["N_r"], rel=tol)
    assert f.N == pytest.approx(punch_weighted_load(c["S"], f), rel=0.015)


@pytest.mark.parametrize("case", TWO_POINT, ids=_ids(TWO_POINT))
def test_proposed_patch_interaction(model, case):
    """:func:`interacting_loads` on the three patches of the two-point pose: the total within 3 % of the exact one
    (measured +0.9 %; independent patches +21.5 %), each patch within 6 % of the reference patch at its centre
    (measured -2.3..+1.8 %; independent +7, +62, +44 %)."""
    c = compare(model, *case[1:])
    N = interacting_loads(c["fast"], lambda q: hertz_unfloored(q.A_eff, q.B_eff, q.delta))
    assert N.sum() == pytest.approx(c["N_r"], rel=0.03)
    for q, n in zip(c["fast"], N):
        r = min(c["ref"].patches, key=lambda p: abs(p.y_c - q.u_centre))
        assert abs(r.y_c - q.u_centre) < 0.5e-3
        assert n == pytest.approx(r.N, rel=0.06)


# ----------------------------------------------------------------------------------------------------------------
# elliptic strip data: Hertz


def _elliptic_strips(row, A, B, delta, h):
    """Strip records of the gap g = B s^2 - delta (m), constant A (1/m), on the grid s = i h over 1.5 times the
    overlap half-width (the other columns: a plausible wheel-rail point, vertical normal)."""
    half = 1.5 * np.sqrt(delta / B)
    s = h * np.arange(-int(half / h), int(half / h) + 1)
    S = np.zeros((s.size, K.NSC))
    S[:, K.S_G] = B * s**2 - delta
    S[:, K.S_A] = A
    S[:, K.S_U] = s
    S[:, K.S_YW] = s
    S[:, K.S_YR] = s
    S[:, K.S_PW + 1] = s
    S[:, K.S_PR + 1] = s
    S[:, K.S_N + 2] = 1.0
    S[:, K.S_RHO] = 0.46
    S[:, K.S_CS] = 1.0
    S[:, K.S_OK] = 1.0
    return S


@pytest.mark.parametrize("ratio", [0.2, 1.0, 5.0, 20.0])
def test_elliptic_gap_gives_hertz(model, ratio):
    """g = B s^2 - delta with constant A: the fast model's N and lateral semi-axis b are Hertz's (contact.hertz at the
    exact A, B; and the exact half-space solution of the same strips). 32 strips per overlap half-width; measured
    for A/B = 5..1/20: B_eff +4.9e-4 (the piecewise-linear interpenetration integral, second order in the spacing),
    N vs Hertz -0.7..-1.5e-4, b -2.9e-4, a < 5e-5, lateral extent 2b -1.9..-4.2e-4; vs the reference N -1.9..-2.7e-4,
    p_max +2.5..+2.9e-4, b within 0.2 strip."""
    row, _ = loaded_pose(model, "1/40", 3e-3, 50e-6)
    A = 1.0
    B = ratio * A
    delta = 50e-6
    h = np.sqrt(delta / B) / 32
    params = ConformalParams(strip_spacing=h)
    S = _elliptic_strips(row, A, B, delta, h)
    (f,) = patch_summaries(row, S, params, E_STAR)
    hz = hertz_from_penetration(np.array([delta]), np.array([A]), np.array([B]), E_WHEEL, NU_WHEEL, E_WHEEL,
                                NU_WHEEL, backend="numpy")
    assert f.B_eff == pytest.approx(B, rel=1e-3)
    assert f.N == pytest.approx(hz.K[0] * delta**1.5, rel=1e-3)
    assert f.b == pytest.approx(hz.b[0], rel=1e-3)
    assert f.a == pytest.approx(hz.a[0], rel=1e-3)
    # the lateral extent from the virtual interpenetration is Hertz's 2 b
    assert f.u_hi - f.u_lo == pytest.approx(2.0 * hz.b[0], rel=1e-3)
    assert f.u_centre == pytest.approx(0.0, abs=1e-3 * hz.b[0])
    ref = solve_given_rigid_penetration(S[:, K.S_U], S[:, K.S_G], S[:, K.S_A], E_STAR, nx=NX)
    assert f.N == pytest.approx(ref.N, rel=1e-3)
    b_ref = 0.5 * (ref.y_max - ref.y_min + ref.dy)
    assert abs(f.b - b_ref) <= 0.5 * ref.dy
    assert f.p_max == pytest.approx(ref.p_max, rel=2e-3)


# ----------------------------------------------------------------------------------------------------------------
# strip-spacing convergence of the fast model


@pytest.mark.parametrize("case", [("tread", "1/40", 3.0, 80), ("centred", "1/40", 0.25, 80),
                                  ("root", "1/20", 6.5, 30), ("flank", "1/40", 7.0, 80)],
                         ids=lambda c: f"{c[0]}-{c[1].replace('/', ':')}-y{c[2]}")
def test_strip_spacing_convergence(model, case):
    """At a fixed pose, halving the strip spacing (0.25 -> 0.125 mm) changes N by < 0.7 % and the load centre by
    < 5 um, and the integrals converge at second order (the next halving changes N ~4 times less). Measured with
    the punch-weighted load (N at 0.5 / 0.25 / 0.125 / 0.0625 mm, successive relative changes): tread 1:40 y 3 mm
    80 um +1.5e-3 / +3.6e-4 / +9.2e-5; centred 1:40 y 0.25 mm 80 um +4.2e-4 / +1.1e-4 / +2.7e-5; root 1:20 y 6.5 mm
    30 um +1.1e-2 / +2.9e-3 / +7.3e-4; flank 1:40 y 7 mm 80 um (5 strips across the patch at 0.25 mm) +2.2e-2 /
    +5.4e-3 / +1.4e-3; centre changes <= 7.1 / 1.6 / 0.4 um."""
    _, inc, y, pen = case
    row, _ = loaded_pose(model, inc, y * 1e-3, pen * 1e-6)
    out = []
    for h in (0.25e-3, 0.125e-3, 0.0625e-3):
        p = ConformalParams(strip_spacing=h)
        fs = patch_summaries(row, wheel_strips(row, model.pack, 0, p), p, E_STAR)
        f = max(fs, key=lambda q: q.N)
        out.append((sum(q.N for q in fs), f.u_centre))
    (N1, c1), (N2, c2), (N3, _) = out
    assert abs(N2 / N1 - 1.0) < 7e-3
    assert abs(c2 - c1) < 5e-6
    assert abs(N3 - N2) < 0.4 * abs(N2 - N1) + 1e-5 * N3  # second order: ratio 1/4 (measured 0.25..0.27)


# ----------------------------------------------------------------------------------------------------------------
# the reference itself on these configurations (finer grids)


@pytest.mark.slow
@pytest.mark.parametrize("case", [("tread", "1/40", 3.0, 80), ("centred", "1/40", 0.25, 80),
                                  ("arc", "1/20", 6.73, 30), ("flank", "1/40", 7.0, 80)],
                         ids=lambda c: f"{c[0]}-{c[1].replace('/', ':')}-y{c[2]}")
def test_reference_is_converged(model, case):
    """The reference at one cell per 0.25 mm strip and nx = 64 against strips of 0.0625 mm and nx = 128 at the same
    pose: load within 2e-3, pressure centre within 10 um (measured <= 4.9e-4 and <= 4 um; p_max <= 2.2 %, area
    <= 1 %, flank 5 %): the comparisons above are not reference error."""
    _, inc, y, pen = case
    row, S = loaded_pose(model, inc, y * 1e-3, pen * 1e-6)
    s, g, A = uniform_strips(S, 0.25e-3)
    coarse = solve_given_rigid_penetration(s, g, A, E_STAR, nx=NX)
    p = ConformalParams(strip_spacing=0.0625e-3)
    s, g, A = uniform_strips(wheel_strips(row, model.pack, 0, p), p.strip_spacing)
    fine = solve_given_rigid_penetration(s, g, A, E_STAR, nx=128)
    assert coarse.N == pytest.approx(fine.N, rel=2e-3)
    assert coarse.y_c == pytest.approx(fine.y_c, abs=10e-6)


if __name__ == "__main__":  # the measurement table of the module docstring
    m = WheelsetContactModel.from_config(ContactConfig())
    print(f"{'class':10s} {'inc':5s} {'y mm':>5s} {'um':>3s} {'deg':>5s} {'np':>5s} {'N f/r kN':>15s} {'dN':>7s} "
          f"{'dArea':>7s} {'dlo mm':>7s} {'dhi mm':>7s} {'W mm':>6s} {'dc mm':>6s} {'dpmax':>7s} {'B/A':>6s} "
          f"{'unfl':>7s} {'punch':>7s} {'inter':>7s}")
    for cls, inc, y, pen in ALL:
        c = compare(m, inc, y, pen)
        unf = sum(hertz_unfloored(q.A_eff, q.B_eff, q.delta) for q in c["fast"])
        pw = sum(punch_weighted_load(c["S"], q) for q in c["fast"])
        it = interacting_loads(c["fast"], lambda q: hertz_unfloored(q.A_eff, q.B_eff, q.delta)).sum()
        print(f"{cls:10s} {inc:5s} {y:5.2f} {pen:3d} {c['angle']:5.1f} {len(c['fast'])}/{len(c['ref'].patches):<3d} "
              f"{c['N_f'] / 1e3:7.2f}/{c['N_r'] / 1e3:7.2f} {c['N_f'] / c['N_r'] - 1:+7.3f} "
              f"{c['area_f'] / c['area_r'] - 1:+7.3f} {(c['lo_f'] - c['lo_r']) * 1e3:+7.2f} "
              f"{(c['hi_f'] - c['hi_r']) * 1e3:+7.2f} {(c['hi_r'] - c['lo_r']) * 1e3:6.2f} "
              f"{(c['c_f'] - c['c_r']) * 1e3:+6.2f} {c['p_f'] / c['p_r'] - 1:+7.3f} {c['ratio']:6.1f} "
              f"{unf / c['N_r'] - 1:+7.3f} {pw / c['N_r'] - 1:+7.3f} {it / c['N_r'] - 1:+7.3f}", flush=True)
