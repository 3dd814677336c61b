"""Conformal (semi-Hertzian, multi-patch) normal contact: one elastic patch per interpenetration region.

Why
---
The rigid single-point model puts the whole contact of a wheel at the deepest point of each of two fixed wheel
profile sets (tread, flange). Where the profiles are nearly conformal (the S1002 flange root, R 13 mm, on the UIC60
gauge corner, R 13 mm; the new S1002 tread on the UIC60 crown around the centred position) the interpenetration of
the undeformed surfaces spreads along an arc and its deepest point runs along it under tiny motions: the force
jumps between the ends of the arc (root ~0.45 rad, flank ~1.22 rad) and its direction turns by ~40 degrees
(README "Known limitations" before this model). An elastic patch covers the arc and its pressure centre moves
smoothly. This module's model belongs to the semi-Hertzian family of Kik & Piotrowski (Piotrowski & Kik, Vehicle
System Dynamics 46 (2008) 27-48; review: Piotrowski & Chollet, VSD 43 (2005) 455-483): the patch is estimated from
the interpenetration of the undeformed surfaces, split into lateral strips, with a Hertz-consistent correction.

Geometry: strips over the whole wheel (:func:`contact._kernels.wheel_strips`)
--------------------------------------------------------------------------------
The wheel profile (tread and flange together, wheel-profile arc length u_w) is cut into strips on a fixed grid
``u_w = u_lo + i h`` (h = ``strip_spacing``). For strip i the wheel circle at u_w is brought to its closest approach
to the rail surface (equation 14 with u_w fixed: the circle's point extreme along the rail normal, projected onto
the rail profile in the section at the strip's own longitudinal offset). Each strip gives its normal gap g_i (m,
< 0 = interpenetration of the undeformed surfaces), the wheel and rail points, the rail normal n_i (W), the
rolling radius and the longitudinal relative curvature ``A_i = cos(angle(n_i, wheel radius)) / (2 rho_i)`` (the rail
is straight along the track). A coarse pass every ``coarse_spacing`` finds where the gap is below ``window_gap``;
only there are the fine strips evaluated.

Patches (:func:`contact._kernels.strip_patches`)
------------------------------------------------
A maximal run of interpenetrating strips, pen(s) = -g(s) > 0 with s the lateral (arc-length) coordinate, is one
patch (regions separated by a gap are separate patches: tread and flange in two-point contact; the root-to-flank
arc is one region, hence one patch, not two). pen(s) is taken piecewise linear between the strips, its zero
crossings included, so every integral below is continuous in the pose. Per patch:

* depth ``delta`` = the largest interpenetration (vertex of the parabola through the deepest strip and its
  neighbours), the rigid approach of the patch (m);
* ``I = int pen+ ds`` (m^2) and ``A_eff = int A pen+ ds / I`` (1/m);
* the equivalent lateral curvature ``B_eff = (4 delta^1.5 / (3 I))^2`` (1/m): the parabola ``g = B y^2 - delta`` of
  the same depth and the same interpenetration integral, since ``int (delta - B y^2)+ dy = 4/3 delta sqrt(delta/B)``.
  For an elliptic (Hertzian) gap ``h = A x^2 + B y^2`` this returns B exactly; for a flat, conformal gap of width
  W it gives ``16 delta / (9 W^2)``: a wide, soft-shaped patch instead of the near-singular Hertz constant of the
  local curvature (K ~ B^-1/2 at B -> 0);
* normal load (equation 16's elastic part), ``load_law = "equivalent"``: Hertz's load of the equivalent ellipse
  ``N_e = K_H(A_eff, B_eff) delta^1.5`` (unfloored, below), patches independent;
* ``load_law = "punch"`` (the default): by the reciprocal theorem (Betti) between the patch's pressure and a
  rigid flat elliptic punch on the patch ellipse Omega: ``N = int_Omega (delta - h) p_punch dA / delta_punch``.
  Omega has the lateral extent [u_lo, u_hi] of the virtual interpenetration below (centre y_c, half-width b*) and the
  rolling semi-axis ``a = sqrt((1 - beta) delta / A_eff)`` of the unfloored equivalent Hertz ellipse; the punch
  pressure ~ (1 - x^2/a^2 - eta^2)^-1/2 (eta = (u - y_c)/b*) integrates across the rolling direction to the same
  value on every strip, so ``N_e = k_p mean_{|eta| < 1} [pen(eta) - A a^2 (1 - eta^2)/2]`` with the punch
  stiffness ``k_p = pi E* max(a, b*) / K(1 - (min/max)^2) = 2 E* AGM(a, b*)`` (K the complete elliptic integral,
  AGM the arithmetic-geometric mean). pen and A are piecewise linear between the strips and the mean is their
  exact integral over [u_lo, u_hi] (:func:`contact._kernels._punch_ratio`), so N_e is continuous in the pose. For
  an elliptic (Hertz) gap Omega is Hertz's ellipse and N_e Hertz's load ``K_H(A_eff, B_eff) delta^1.5`` exactly
  (the kernels compute the ratio r = N_e / K_H delta^1.5 and use the tabled K_H, without the curvature-ratio floor
  that the force laws apply for Kalker's tables: :func:`hertz_unfloored`; the floor cost the flank patches, where
  B_eff / A_eff ~ 100, a third of their load against the half-space reference). On a flat-bottomed gap with a steep
  edge (the root-flank arc) it weights the edge as the exact, punch-like pressure does: N_e 17 % above Hertz's load
  of the equivalent ellipse there (tests/test_contact_conformal_reference.py);
* with ``load_law = "punch"`` separate patches of one wheel press on each other
  (:func:`contact._kernels.patch_interaction`): the approach of
  patch k is reduced by the Boussinesq displacement of the others, ``d_k = delta_k - sum_{j != k} N_j / (pi E*
  |u_k - u_j|)`` (u the load centres along the wheel profile), each patch following its own law ``N_k(d) =
  N_k(delta_k) (d / delta_k)^n_k``, iterated to the fixed point (continuous: a patch appears with N_j -> 0; a lone
  patch is unchanged); in two-point contact (tread + root) this removes the 21 % excess of independent patches;
* the force laws (:mod:`contact._polach_numba`, contact.forces) compute N = K_f delta^1.5 with the floored ellipse
  (K_f, needed by Kalker's tables for the tangential law) and eq 16's hysteresis factor per patch with the patch's
  approach rate: they are handed the effective approach ``delta_f = (K_u / K_f)^(2/3) r^(2/3) delta_k (d_k /
  delta_k)^(n_k / 1.5)`` (:func:`hertz_floor_table`), so that K_f delta_f^1.5 = N_e(delta_k) (d_k / delta_k)^n_k;
* the stiffness exponent ``n_k = d ln N_e / d ln delta`` (1.5 for Hertz; ~1.1-1.3 on a flat conformal arc) by the
  same load law at an approach 0.1 % smaller (every strip gap of the patch raised by 1e-3 delta): the vehicle's
  contact linearization springs (k = n N / delta, vehicle_mbs.linearization) and the patch interaction use it;
* load distribution over the strips: Hertz's pressure integrated across the rolling direction is
  ``q(y) = 3 N / (4 b) (1 - y^2 / b^2)``, i.e. proportional to the *virtual* interpenetration
  ``pen(y) - (1 - beta) delta`` with ``beta = b^2 B / delta`` Hertz's lateral extent factor (a function of A/B only,
  :func:`hertz_extent_table`; beta = 1/2 for a circle): the strips' load weights are that virtual interpenetration's
  positive part, which reproduces Hertz's distribution and lateral extent ``b`` for an elliptic gap and spreads the
  load over the arc of a conformal one;
* pressure centre, contact point (wheel and rail), rolling radius, profile coordinates: load-weighted means over the
  strips; normal ``n`` = direction of the load-weighted sum of the strip normals (the resultant's direction, which
  turns continuously as the load moves from root to flank); t1 the wheel's circumferential direction at the centre
  made normal to n, t2 = n x t1;
* the strips are lumped into groups about ``tangential_spacing`` wide for the tangential law (below).

Tangential forces (``tangential = "strips"``, :func:`contact._polach_numba.strip_tangential`)
---------------------------------------------------------------------------------------------
Polach's method (equations 17-18) per strip group: each group g is a strip of the patch running along the rolling
direction, with its own creepages (the relative velocity of its load-weighted wheel and rail points in its own frame
t1_g, t2_g, n_g: across a conformal patch the rolling radius and the normal change, so the longitudinal creepage
and the spin vary from group to group), its load share ``q_g / N = W_g / wsum`` and a semi-elliptic pressure along
rolling of semi-length ``a_g = sqrt(alpha/beta pv_g / A_g)`` (pv_g the group's virtual interpenetration, alpha = 1
- beta: Hertz's a for an elliptic gap). A brush along the strip, its traction growing linearly from the leading
edge with Polach's stiffness ``C = 3 G c_jj / (8 a)`` and bounded by mu p, has the closed-form strip force

    F_g = (2/pi) mu q_g [k_A eps_g / (1 + (k_A eps_g)^2) + arctan(k_S eps_g)],   eps_g = C a_g s_g / (mu p_g)

(the 1-D integral: stick up to xi_s = (1 - eps^2)/(1 + eps^2), slip after), directed against the group's creepage,
with the group's falling friction mu(s_g V) and Polach's spin correction of the creepage magnitude s_g. On an
elliptic patch ``a_g / p_g = (2 pi/3) a^2 b / N`` is the same for every strip, so the sum is exactly Polach's
force of the patch (tests/test_contact_conformal_tangential.py: within the strips' O(h^2) integral error; at small
creepage Kalker's linear theory). The lateral force of spin (equation 18's F_yS) and the friction cap are those of
the patch's equivalent ellipse with the creepages of its centre. The groups' forces are summed in the patch frame;
their small component along the patch normal (the groups' tangent planes turn with the profile across a conformal
patch) is added to the patch's N, so that N n + F_x t1 + F_y t2 is the exact resultant. ``tangential = "patch"``
keeps Polach on the equivalent ellipse (a, b of Hertz for A_eff, B_eff and N_e) with the creepages of the patch
centre, as before this law.

Slots: up to NPATCH = 3 patches per wheel (the three with the largest I if there are more); a patch keeps its slot
from call to call (matched by its centre's wheel coordinate), so that eq 16's impact velocity follows it.

Everything per call is one compiled function (:func:`contact._kernels.pipeline_patches`, interpreted without
numba: the same code, which is the reference path) plus the force laws of :mod:`contact._polach_numba`.
"""

from __future__ import annotations

import weakref
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from railcore.strict import ConfigError, param

from . import _kernels as K
from .hertz import RATIO_MAX, ellipse_shape

__all__ = ["ConformalParams", "NPATCH", "hertz_extent_table", "packed_params", "wheel_strips", "strip_patches",
           "patch_groups"]

NPATCH = K.NPATCH


@dataclass(frozen=True)
class ConformalParams:
    """Parameters of the conformal (semi-Hertzian) model (TOML table ``[vehicle.contact.conformal]`` or
    ``contact.conformal``)."""

    strip_spacing: float = param(0.25e-3, "m", "lateral strip spacing along the wheel profile arc (fine grid; the "
                                 "patch integrals converge as its square, tests/test_contact_conformal.py)",
                                 gt=1e-5, le=2e-3)
    coarse_spacing: float = param(2.0e-3, "m", "spacing of the coarse pass that finds where fine strips are needed",
                                  gt=1e-4, le=5e-3)
    window_gap: float = param(1.2e-3, "m", "coarse-pass gap below which a coarse local minimum seeds the fine strips "
                              "(must exceed the largest dip of the gap between two coarse samples, ~0.5 mm on a "
                              "flank at 24 mrad of yaw, plus rescan_motion)", gt=0.0, le=5e-3)
    rescan_motion: float = param(2.0e-4, "m", "the coarse pass is repeated once the wheel has moved this much "
                                 "relative to the rail since the last one (its seeds are kept in between; 0.2 mm: "
                                 "the car's wheels in a curve oscillate within it, so that the coarse pass, ~40 % "
                                 "of a call's cost, runs on ~1 % of the calls at 0.5 ms steps instead of ~35 % "
                                 "at 0.05 mm, benchmarks/bench_contact.py)", gt=0.0, le=1e-3)
    match_distance: float = param(5.0e-3, "m", "a patch keeps the slot of the previous call's patch whose centre "
                                  "is nearer than this along the wheel profile", gt=0.0, le=0.05)
    load_law: Literal["punch", "equivalent"] = param(
        "punch", "-", "normal load of a patch: punch = weighted by a rigid flat punch on the patch ellipse "
        "(reciprocal theorem) with the Boussinesq interaction of a wheel's patches (within 1-7 % of the exact "
        "half-space load on tread, root, flank, the root-flank arc and in two-point contact); equivalent = Hertz's "
        "load of the equivalent ellipse (A_eff, B_eff), independent patches (17 % low on the arc, 21 % high in "
        "two-point contact; tests/test_contact_conformal_reference.py)")
    tangential: Literal["strips", "patch"] = param(
        "strips", "-", "tangential law: strips = Polach per strip group with each group's own creepages, load and "
        "rolling length (reduces to Polach on an elliptic patch), patch = Polach on the patch's equivalent ellipse "
        "with the creepages of its centre")
    tangential_spacing: float = param(1.0e-3, "m", "width of the strip groups of the strip-wise tangential law "
                                      "(consecutive fine strips lumped; at most contact._kernels.NTG groups per "
                                      "patch)", gt=1e-5, le=5e-3)

    def __post_init__(self) -> None:
        if not self.rescan_motion < self.window_gap:
            raise ConfigError(f"contact.conformal.rescan_motion = {self.rescan_motion} m must be below "
                              f"contact.conformal.window_gap = {self.window_gap} m (a region that could touch after "
                              "that motion must have been a seed).")
        if not self.strip_spacing <= self.coarse_spacing:
            raise ConfigError(f"contact.conformal.strip_spacing = {self.strip_spacing} m must not exceed "
                              f"contact.conformal.coarse_spacing = {self.coarse_spacing} m.")


def packed_params(p: ConformalParams) -> np.ndarray:
    """The kernels' parameter vector (K.NPP,) of :func:`contact._kernels.pipeline_patches`."""
    prm = np.zeros(K.NPP)
    prm[K.PP_HC] = p.coarse_spacing
    prm[K.PP_HF] = p.strip_spacing
    prm[K.PP_GWIN] = p.window_gap
    prm[K.PP_MATCH] = p.match_distance
    prm[K.PP_RESCAN] = p.rescan_motion
    prm[K.PP_TSP] = p.tangential_spacing
    prm[K.PP_LAW] = 1.0 if p.load_law == "punch" else 0.0
    return prm


#: range of ln(A/B) of the normal problem's tables (the unfloored Hertz ellipse, ratio up to 1e4)
LR_MAX = float(np.log(1.0e4))


def hertz_unfloored(A, B, E_star: float):
    """Hertz semi-axes per N^(1/3) (a along t1, b along t2, m/N^(1/3)) and constant K_H (N/m^1.5) of the ellipse
    of relative curvatures A, B (1/m, arrays) without the force laws' floor on the curvature ratio
    (contact.hertz 'Near-conformal contact'): the normal problem of a patch whose equivalent curvatures are very
    unequal (the flank: B_eff / A_eff ~ 100) needs the real ellipse; the floor stays for the tangential law."""
    g, small, rd, k_m, along_t1 = ellipse_shape(A, B, RATIO_MAX)
    major = np.cbrt(rd / (2.0 * np.pi * small * E_star))
    K_h = (2.0 * np.pi * E_star * major / (3.0 * k_m)) ** 1.5
    a = np.where(along_t1, major, g * major)
    b = np.where(along_t1, g * major, major)
    return a, b, K_h


@lru_cache(maxsize=1)
def hertz_extent_table(n: int = 801) -> np.ndarray:
    """Hertz's lateral extent factor ``beta = b^2 B / delta`` (-) against ``ln(A/B)`` over |ln(A/B)| <= LR_MAX, as
    the kernel's table: [lr_min, step, beta_0 .. beta_{n-1}] (the unfloored ellipse, :func:`hertz_unfloored`).

    beta depends on the curvature ratio only (b^2 = beta delta / B, from a^3 ~ N and N = K delta^1.5); it is 1/2
    for a circular patch, tends to 1 for a patch much longer laterally than longitudinally (A >> B) and to 0 for
    the opposite; alpha = a^2 A / delta = 1 - beta (Hertz: a^2 A + b^2 B = delta)."""
    lr = np.linspace(-LR_MAX, LR_MAX, n)
    A = np.exp(lr)
    B = np.ones(n)
    delta = 1e-4
    a1, b1, K_h = hertz_unfloored(A, B, 1.0e11)
    N = K_h * delta**1.5
    b = b1 * np.cbrt(N)
    beta = b**2 * B / delta
    return np.concatenate([[lr[0], lr[1] - lr[0]], beta])


@lru_cache(maxsize=1)
def hertz_floor_table(n: int = 801) -> np.ndarray:
    """The factor (K_unfloored / K_floored)^(2/3) (-) against ln(A/B) over |ln(A/B)| <= LR_MAX, in the layout of
    :func:`hertz_extent_table`: the force laws (contact._polach_numba, contact.forces) compute N = K delta^1.5
    with the curvature-ratio floor (needed by Kalker's tables for the tangential law); given the approach delta
    times this factor they return the unfloored ellipse's load K_unfloored delta^1.5 (1 inside the limit)."""
    from .hertz import _geometry

    lr = np.linspace(-LR_MAX, LR_MAX, n)
    A = np.exp(lr)
    B = np.ones(n)
    K_u = hertz_unfloored(A, B, 1.0e11)[2]
    K_f = _geometry(A, B, 1.0e11)[2]
    return np.concatenate([[lr[0], lr[1] - lr[0]], (K_u / K_f) ** (2.0 / 3.0)])


def wheel_strips(row: np.ndarray, pack, side: int, params: ConformalParams) -> np.ndarray:
    """The fine strips of one wheel (test and diagnostic entry): ``row`` a candidate row of
    :func:`contact._kernels.pack` (NF,), ``pack`` the model's SplinePack, ``side`` 0 left / 1 right.
    Returns (n, NSC) strip records (columns K.S_*; window separators removed)."""
    S = np.empty((K.MAX_STRIPS, K.NSC))
    iw = np.ascontiguousarray(pack.ranges[side])
    ir = np.ascontiguousarray(pack.ranges[2 + side])
    n = K.wheel_strips(row, pack.B, pack.CY, pack.CZ, iw, ir, float(pack.flange[side, 0]),
                       float(pack.tread[side, 1]), packed_params(params), S, np.zeros(K.NMEM))
    S = S[:n]
    return S[S[:, K.S_OK] >= 0.0].copy()


def _run_strip_patches(row: np.ndarray, S: np.ndarray, params: ConformalParams):
    """:func:`contact._kernels.strip_patches` on strips S (n, NSC): (k, pat, prow, tg, ntg) with k patches."""
    S = np.ascontiguousarray(S, dtype=float).copy()
    W = np.empty(len(S) + 1)
    pat = np.empty((16, K.NPC))
    prow = np.empty((16, K.NO))
    pds = np.empty(16)
    tg = np.empty((16, K.NTG, K.NTC))
    ntg = np.zeros(16, dtype=np.int64)
    k = K.strip_patches(row, S, len(S), params.strip_spacing, hertz_extent_table(), W, pat, prow,
                        pds, params.tangential_spacing, tg, ntg, params.load_law == "punch")
    if params.load_law == "punch":
        K.patch_interaction(pat, np.arange(k, dtype=np.int64), k)
    return k, pat, prow, tg, ntg


def strip_patches(row: np.ndarray, S: np.ndarray, params: ConformalParams) -> tuple[np.ndarray, np.ndarray]:
    """Patches of strips S (n, NSC) as returned by :func:`wheel_strips` (one window, no separators): returns
    (pat (k, K.NPC): the patch records of :func:`contact._kernels.strip_patches`, columns K.P_*: ja, jb, delta (m),
    I (m^2), A_eff, B_eff (1/m), beta (-), load-weight sum (m^2), n_eff (-) the elastic load's d ln N / d ln delta
    (of the punch-weighted law), punch load ratio r (-), load centre u_c (m), N / E* (m), approach
    after the interaction of all k patches (m); rows (k, NO) the patches' slot rows in the layout of
    contact._kernels' output columns)."""
    k, pat, prow, _, _ = _run_strip_patches(row, S, params)
    return pat[:k].copy(), prow[:k].copy()


def patch_groups(row: np.ndarray, S: np.ndarray, params: ConformalParams) -> list[np.ndarray]:
    """Per patch of the strips S (:func:`wheel_strips`) its strip groups for the strip-wise tangential law:
    arrays (g, K.NTC) in the columns K.TG_* (:func:`contact._kernels._patch_groups`)."""
    k, _, _, tg, ntg = _run_strip_patches(row, S, params)
    return [tg[i, :ntg[i]].copy() for i in range(k)]


@dataclass(frozen=True, eq=False)
class PatchWarm:
    """History of the conformal model between calls (per wheelset and slot, slot axis 2 NPATCH): active (m, 2N)
    bool, v_impact (m, 2N) m/s (eq 16's reference velocity), u_centre (m, 2N) m the patch centres' wheel profile
    coordinate (slot matching); the cached rigid rail expansions as in ContactWarm."""

    active: np.ndarray
    v_impact: np.ndarray
    u_centre: np.ndarray
    strip_memory: np.ndarray | None = None   # (2m, K.NMEM) the strip search's seeds (contact._kernels.wheel_strips)
    rigid: tuple | None = None
    geometry_id: int = 0

    # the rail-expansion cache of contact.wheelset._prepare reads these two
    @property
    def q(self):
        return None


class _Constants:
    """What every call of :func:`evaluate` hands the kernels for one model and never changes (the model and its
    ContactConfig are frozen): built once per model instead of at every call (~30 us of Python per call)."""

    def __init__(self, model):
        from . import _polach_numba
        from .forces import _packed
        from .wheelset import ContactBatch, _forces, _prepare_expansions

        cfg = model.config
        self.geo_f = np.array([model.L, model.r0])
        self.prm = packed_params(cfg.conformal)
        self.ext = hertz_extent_table()
        self.floor = hertz_floor_table()
        self.law = _packed(cfg.normal, cfg.polach, cfg.v_min)
        self.strips = cfg.conformal.tangential == "strips"
        self.numba_law = cfg.polach.backend != "numpy"
        # the modules evaluate needs (imported here: contact.wheelset imports this module)
        self.modules = (_polach_numba, ContactBatch, _forces, _prepare_expansions)


_CONSTANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _constants(model) -> _Constants:
    c = _CONSTANTS.get(model)
    if c is None:
        c = _CONSTANTS[model] = _Constants(model)
    return c


class RigidRailTable:
    """Rigid rail expansions (:func:`contact.surfaces.rigid_expansion`) about the centreline sections
    ``s0 = s_begin + k DS`` (m, k integer) of one track geometry, computed lazily in blocks of NB sections (one
    vectorized ``geometry.rail`` call per rail and block instead of a per-point evaluation at every renewal) and
    kept for the last MAX_BLOCKS blocks.

    The rigid-track path of :func:`evaluate` takes a renewed expansion from here, centred on the grid section
    nearest the wheelset's (at most DS / 2 = 1 cm away) instead of exactly on it: the expansion is a second-order
    Taylor series used within ``contact.wheelset.REUSE_DIST`` (5 cm) of its centre, so moving the centre by DS / 2
    changes the rail surface it describes by the third-order term only (d3r/ds3 (6 cm)^3 / 6, ~1e-9 m on the
    case-study transitions). The table covers the last MAX_BLOCKS NB DS = 82 m of track used (the car's four
    wheelsets share it), so every section is evaluated once per pass: ~3 sections per 0.5 ms step at 60 km/h."""

    DS = 0.02
    NB = 256
    MAX_BLOCKS = 16

    def __init__(self, geometry):
        self.geometry = geometry
        self.lo, self.hi = float(geometry.s_begin), float(geometry.s_end)
        self.k_max = int(np.floor((float(geometry.s_end) - self.lo) / self.DS))
        self._slots: OrderedDict = OrderedDict()  # block -> its slot in the arrays below (least recent first)
        nb, mb = self.NB, self.MAX_BLOCKS
        # per rail side and slot: the NB sections' expansions (RailExpansion's fields, section axis second)
        self._R = np.empty((2, mb, nb, 3, 3))
        self._A = np.empty((2, mb, nb, 3, 3, 3))
        self._cen = np.empty((2, mb, nb, 3))
        self._s0 = np.empty((2, mb, nb))
        self._sr = np.empty((2, mb, nb))

    def _slot(self, b: int) -> int:
        slot = self._slots.get(b)
        if slot is not None:
            self._slots.move_to_end(b)
            return slot
        from .surfaces import STENCIL_H, rigid_expansion

        slot = len(self._slots) if len(self._slots) < self.MAX_BLOCKS else self._slots.popitem(last=False)[1]
        k = b * self.NB + np.arange(self.NB)
        # the stencil s0 +- STENCIL_H stays on the track (the first and last sections' centres move inwards)
        s0 = np.clip(self.lo + k * self.DS, self.lo + STENCIL_H, self.hi - STENCIL_H)
        for side in (0, 1):
            e = rigid_expansion(self.geometry, side, s0)
            self._R[side, slot] = e.R.transpose(1, 0, 2)
            self._A[side, slot] = e.A.transpose(1, 0, 2, 3)
            self._cen[side, slot] = e.centroid
            self._s0[side, slot] = e.s0
            self._sr[side, slot] = e.s_rail
        self._slots[b] = slot
        return slot

    def expansions(self, s0: np.ndarray) -> tuple:
        """The two rails' expansions (RailExpansion, n sections) about the grid sections nearest s0 (n,) m."""
        from .surfaces import RailExpansion

        k = np.clip(np.rint((np.asarray(s0, dtype=float) - self.lo) / self.DS).astype(np.int64), 0, self.k_max)
        b, j = np.divmod(k, self.NB)
        slot = np.array([self._slot(int(x)) for x in b.tolist()])
        n = k.shape[0]
        out = []
        for side in (0, 1):
            R = np.ascontiguousarray(self._R[side, slot, j].transpose(1, 0, 2))
            A = np.ascontiguousarray(self._A[side, slot, j].transpose(1, 0, 2, 3))
            out.append(RailExpansion(self._s0[side, slot, j], R, A, self._cen[side, slot, j], self._sr[side, slot, j],
                                     np.zeros((n, 3)), np.zeros((n, 3))))
        return tuple(out)


_TABLES: dict = {}


def rigid_table(geometry) -> RigidRailTable:
    """The :class:`RigidRailTable` of ``geometry`` (one per geometry object; the last four kept)."""
    t = _TABLES.get(id(geometry))
    if t is None or t.geometry is not geometry:
        if len(_TABLES) >= 4:
            _TABLES.pop(next(iter(_TABLES)))
        t = _TABLES[id(geometry)] = RigidRailTable(geometry)
    return t


def _rigid_expansions(geometry, p_S, s_hint, warm):
    """contact.wheelset._prepare_expansions on a rigid track (rail_state None) with the renewed expansions from
    :func:`rigid_table`: (exps, rigid), exps = rigid. The same reuse rule (contact.wheelset.REUSE_DIST)."""
    from .wheelset import REUSE_DIST, _section

    rigid = None if warm is None or warm.geometry_id != id(geometry) else warm.rigid
    if rigid is not None:
        dist = np.empty(p_S.shape[0])
        if K.section_offset(p_S, rigid[0].R, rigid[1].R, dist) <= REUSE_DIST:
            return rigid, rigid
        s0 = rigid[0].s0 + dist
    else:
        s0 = _section(geometry, p_S, s_hint)
    rigid = rigid_table(geometry).expansions(s0)
    return rigid, rigid


def evaluate(model, geometry, p_S, A_S, v_S, w_S, s_hint, rail_state=None, warm: PatchWarm | None = None):
    """The conformal model for m wheelsets (contact.wheelset.evaluate_arrays with ``normal_model =
    "conformal"``): returns (ContactBatch with 2 NPATCH slots per wheelset, PatchWarm). Arrays as evaluate_arrays.

    On a rigid track (rail_state None) renewed rail expansions come from :func:`rigid_table` (centred on a 2 cm
    grid of sections); with a rail state from ``contact.wheelset._prepare_expansions`` (centred on the wheelset)."""
    cst = _constants(model)
    _polach_numba, ContactBatch, _forces, _prepare_expansions = cst.modules
    m = p_S.shape[0]
    n = 2 * NPATCH * m
    if rail_state is None and hasattr(geometry, "s_begin"):
        exps, rigid = _rigid_expansions(geometry, p_S, s_hint, warm)
    else:
        exps, rigid = _prepare_expansions(model, geometry, p_S, s_hint, rail_state, warm)
    if warm is None or warm.active.shape[0] != m:
        prev_act = np.zeros(n, dtype=np.bool_)
        prev_v = np.zeros(n)
        prev_u = np.zeros(n)
        smem = np.zeros((2 * m, K.NMEM))
    else:
        prev_act = np.ascontiguousarray(warm.active).reshape(n).copy()
        prev_v = np.ascontiguousarray(warm.v_impact, dtype=float).reshape(n).copy()
        prev_u = np.ascontiguousarray(warm.u_centre, dtype=float).reshape(n).copy()
        # the seeds hold poses in the rail frames of the warm state's geometry and expansions
        same = warm.strip_memory is not None and warm.geometry_id == id(geometry)
        smem = warm.strip_memory.copy() if same else np.zeros((2 * m, K.NMEM))
    cfg = model.config
    pk = model.pack
    e0, e1 = exps
    out = np.empty((n, K.NO))
    qd = np.empty((n, 4))
    delta, ddot, Ac, Bc = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    vrel, wrel, V, v_imp = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n)
    tgs = np.empty((n, K.NTG, K.NTC))
    ntgs = np.zeros(n, dtype=np.int64)
    K.pipeline_patches(p_S, A_S, v_S, w_S, cst.geo_f, pk.tread, pk.flange, pk.ranges, e0.R, e0.A,
                       e0.centroid, e0.v_u, e0.w_theta, e1.R, e1.A, e1.centroid, e1.v_u, e1.w_theta, pk.B, pk.CY,
                       pk.CZ, cst.prm, cst.ext, cst.floor, prev_act, prev_v, prev_u, smem, out, qd,
                       delta, ddot, Ac, Bc, vrel, wrel, V, v_imp, tgs, ntgs)
    if cst.strips and cst.numba_law and _polach_numba.AVAILABLE:
        fo = np.empty((10, n))
        Fx, Fy, dN = _polach_numba.fused_strips(delta, ddot, Ac, Bc, vrel, wrel, V, v_imp, cst.law, fo, tgs, ntgs)
        N, a, b, nu_x, nu_y, phi = fo[0] + dN, fo[3], fo[4], fo[7], fo[8], fo[9]
    else:
        N, Fx, Fy, a, b, nu_x, nu_y, phi = _forces(cfg, delta, Ac, Bc, vrel, wrel, V, ddot, v_imp)
        if cst.strips:
            Fx, Fy, dN = _polach_numba.strip_tangential(tgs, ntgs, N, a, b, V, nu_x, nu_y, phi, cst.law)
            N = N + dN
    f_n = np.empty((n, 3))
    f_t = np.empty((n, 3))
    force = np.empty((m, 3))
    moment = np.empty((m, 3))
    s_rail = np.empty(n)
    K.assemble_slots(out, N, Fx, Fy, p_S, qd, e0.s_rail, e1.s_rail, e0.R, e1.R, f_n, f_t, force, moment, s_rail,
                     2 * NPATCH)
    act = out[:, K.O_ACT] > 0.5
    ns = 2 * NPATCH
    A_C = out[:, _AC_COLS]
    ftc = np.empty((n, 2))
    ftc[:, 0] = Fx
    ftc[:, 1] = Fy
    batch = ContactBatch(
        active=act.reshape(m, ns), s_rail=s_rail.reshape(m, ns), p_wheel_W=out[:, K.O_PW:K.O_PW + 3].reshape(m, ns, 3),
        p_rail_W=out[:, K.O_PR:K.O_PR + 3].reshape(m, ns, 3), A_contact_W=A_C.reshape(m, ns, 3, 3),
        u_wheel=out[:, K.O_YW].reshape(m, ns), u_rail=out[:, K.O_YR].reshape(m, ns),
        penetration=out[:, K.O_PEN].reshape(m, ns), a=a.reshape(m, ns), b=b.reshape(m, ns),
        nu_x=nu_x.reshape(m, ns), nu_y=nu_y.reshape(m, ns), phi=phi.reshape(m, ns),
        contact_angle=out[:, K.O_ANGLE].reshape(m, ns), rolling_radius=out[:, K.O_RHO].reshape(m, ns),
        N=N.reshape(m, ns), f_normal_W=f_n.reshape(m, ns, 3), f_tangent_W=f_t.reshape(m, ns, 3),
        f_tangent_C=ftc.reshape(m, ns, 2), force_W=force, moment_W=moment, n_exp=out[:, K.O_NEFF].reshape(m, ns))
    new_warm = PatchWarm(active=act.reshape(m, ns), v_impact=v_imp.reshape(m, ns), u_centre=prev_u.reshape(m, ns),
                         strip_memory=smem, rigid=rigid, geometry_id=id(geometry))
    return batch, new_warm


#: columns of the kernel output holding A_contact_W[i, j] (columns t1, t2, n)
_AC_COLS = np.array([[K.O_T1 + i, K.O_T2 + i, K.O_N + i] for i in range(3)])


@dataclass(frozen=True)
class PatchSummary:
    """What the fast model says of one patch (for comparisons with an exact elastic solution): delta (m) rigid
    depth, A_eff, B_eff (1/m) equivalent curvatures, beta (-), N (N) elastic normal load (punch-weighted, with the
    interaction of the wheel's other patches: r K_H d^1.5), a, b (m) semi-axes of the unfloored Hertz ellipse of
    A_eff, B_eff carrying N (a along the rolling direction), p_max = 3 N / (2 pi a b) (Pa; 0 if N = 0),
    area = pi a b (m^2), u_centre (m) the load centre along the wheel profile (u_w), u_lo, u_hi (m) the lateral
    extent of the patch (where the virtual interpenetration pen - (1 - beta) delta > 0), the strip index range."""

    delta: float
    A_eff: float
    B_eff: float
    beta: float
    N: float
    a: float
    b: float
    p_max: float
    area: float
    u_centre: float
    u_lo: float
    u_hi: float
    ja: int
    jb: int


def patch_summaries(row: np.ndarray, S: np.ndarray, params: ConformalParams, E_star: float) -> list[PatchSummary]:
    """Per patch of the strips S (from :func:`wheel_strips`) the fast model's load, ellipse and extent (Hertz of
    the equivalent curvatures, :mod:`contact.hertz`, contact modulus E_star in Pa)."""
    pat, rows = strip_patches(row, S, params)
    out = []
    u = S[:, K.S_U]
    pen = -S[:, K.S_G]
    for k in range(len(pat)):
        ja, jb, dl, _, Ae, Be, beta = int(pat[k, 0]), int(pat[k, 1]), *pat[k, 2:7]
        a1, b1, K_h = hertz_unfloored(np.array([Ae]), np.array([Be]), E_star)
        # the model's load: punch ratio (1 with the equivalent law) times Hertz's of the equivalent ellipse, at the
        # interacting approach with the patch's own exponent (as contact._kernels.pipeline_patches)
        N = float(pat[k, K.P_R] * K_h[0] * dl ** 1.5 * (pat[k, K.P_DE] / dl) ** pat[k, K.P_NEFF])
        a, b = float(a1[0] * np.cbrt(N)), float(b1[0] * np.cbrt(N))
        pv = pen[ja:jb + 1] - (1.0 - beta) * dl
        uu = u[ja:jb + 1]
        # zero crossings of the piecewise-linear virtual interpenetration
        pos = np.flatnonzero(pv > 0)
        i0, i1 = pos[0], pos[-1]
        u_lo = uu[i0] if i0 == 0 else uu[i0 - 1] + (uu[i0] - uu[i0 - 1]) * (-pv[i0 - 1]) / (pv[i0] - pv[i0 - 1])
        u_hi = uu[i1] if i1 == len(uu) - 1 else uu[i1] + (uu[i1 + 1] - uu[i1]) * pv[i1] / (pv[i1] - pv[i1 + 1])
        # the load centre in wheel-profile coordinates: weights as in the kernel (positive part, linear)
        w = np.zeros(len(uu))
        for j in range(len(uu) - 1):
            w2 = np.zeros(2)
            K._seg_weights(params.strip_spacing, pv[j], pv[j + 1], w2)
            w[j] += w2[0]
            w[j + 1] += w2[1]
        # a patch the others' interaction unloads entirely (punch law) has N = 0: no ellipse, p_max 0
        p_max = 1.5 * N / (np.pi * a * b) if N > 0.0 else 0.0
        out.append(PatchSummary(dl, Ae, Be, beta, N, a, b, p_max, float(np.pi * a * b),
                                float((w * uu).sum() / w.sum()), float(u_lo), float(u_hi), ja, jb))
    return out
