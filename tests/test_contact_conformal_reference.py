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
from conformal_reference_cases import (
    ALL,
    ARC,
    CENTRED,
    E_STAR,
    E_WHEEL,
    FLANK,
    LAWS,
    NU_WHEEL,
    NX,
    PUNCH,
    ROOT,
    TREAD,
    TWO_POINT,
    case_ids,
    compare,
    hertz_unfloored,
    interacting_loads,
    loaded_pose,
    punch_weighted_load,
    uniform_strips,
)
from halfspace_strips import solve_given_rigid_penetration

from contact import _kernels as K
from contact.conformal import ConformalParams, patch_summaries, wheel_strips
from contact.hertz import hertz_from_penetration
from contact.wheelset import ContactConfig, WheelsetContactModel


@pytest.fixture(scope="module")
def model():
    return WheelsetContactModel.from_config(ContactConfig())  # S1002 / UIC60 (benchmark file, 1:40 cant)


# ----------------------------------------------------------------------------------------------------------------
# tread, centred tread, flange root: the model's accuracy


# load tolerances per law (measured in the module docstring's table: "N before" is the equivalent law, "N" the
# punch-weighted one)
N_TOL = {"equivalent": {"tread": 0.06, "root": 0.06, "centred": 0.12},
         "punch": {"tread": 0.03, "root": 0.03, "centred": 0.04}}
PMAX_BAND = {"tread": (-0.20, 0.20), "root": (-0.20, 0.20), "centred": (-0.45, 0.05)}


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("case", TREAD + CENTRED + ROOT, ids=case_ids(TREAD + CENTRED + ROOT))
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
@pytest.mark.parametrize("case", FLANK, ids=case_ids(FLANK))
def test_flank_load(model, case, law):
    """Since the normal problem uses the unfloored ellipse (contact.conformal.hertz_unfloored) the flank's load is
    the exact one within 4 % (measured -1.2 / -2.7 % punch, -1.8 / +0.3 % equivalent; it was 29-38 % low with the
    force law's curvature-ratio floor)."""
    c = compare(model, *case[1:], LAWS[law])
    assert c["N_f"] == pytest.approx(c["N_r"], rel=0.04)


@pytest.mark.parametrize("case", FLANK, ids=case_ids(FLANK))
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
@pytest.mark.parametrize("case", ARC, ids=case_ids(ARC))
def test_root_flank_arc(model, case, law):
    """Flat-bottomed gap with a steep flank edge (punch-like exact pressure): the punch-weighted load within 9 % of
    the exact one (measured -6.1..-7.0 %; Hertz's load of the equivalent ellipse is 17.3-17.5 % low). The centre
    (0.6-0.8 mm off) and p_max (-50 %) are not held: the load distribution is still the virtual interpenetration's."""
    c = compare(model, *case[1:], LAWS[law])
    assert c["N_f"] == pytest.approx(c["N_r"], rel=0.09)


@pytest.mark.parametrize("law", [pytest.param("equivalent", marks=_XFAIL_TWO), "punch"])
@pytest.mark.parametrize("case", TWO_POINT, ids=case_ids(TWO_POINT))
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


SINGLE = TREAD + CENTRED + ROOT + ARC + FLANK  # the single-patch classes


@pytest.mark.parametrize("case", SINGLE, ids=case_ids(SINGLE))
def test_proposed_punch_weighted_load(model, case):
    """:func:`punch_weighted_load` with the unfloored ellipse: measured vs the reference tread -1.0..+0.6 %, centred
    -1.6..-2.5 %, root -0.8..-0.1 %, flank -2.1..-1.7 %, root-flank arc -5.9..-7.4 %; and the kernel's exact
    integral of the same formula within 1.5 % of it (the strip mean's sampling error; measured <= 1.1 %)."""
    c = compare(model, *case[1:], PUNCH)
    (f,) = c["fast"]
    tol = 0.09 if case[0] == "arc" else 0.04
    assert punch_weighted_load(c["S"], f) == pytest.approx(c["N_r"], rel=tol)
    assert f.N == pytest.approx(punch_weighted_load(c["S"], f), rel=0.015)


@pytest.mark.parametrize("case", TWO_POINT, ids=case_ids(TWO_POINT))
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
