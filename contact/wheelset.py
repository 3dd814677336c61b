"""Per-wheelset contact pipeline: search (eqs 14-15) -> creepages -> Hertz normal force (eq 16) -> Polach (eqs 17-18).

Typical use (the vehicle calls this every force evaluation)::

    model = WheelsetContactModel.from_config(ContactConfig())          # once
    batch, warm = evaluate_many(model, geometry, kins, rail_state=None, warm=warm)
    batch.force_W[i], batch.moment_W[i]      # (3,) total force / moment ON wheelset i about its centre (N, N m)

:func:`evaluate_arrays` is the same on stacked arrays (no per-wheelset objects; the fastest entry).
Results use the patch-slot layout of :mod:`contact.slots`: ``NSLOT = 2 * NPATCH`` slots per wheelset, slot ``k``
on side ``k // NPATCH`` (0 left) holding patch ``k % NPATCH`` of that wheel. This rigid-point Hertz model has two
candidate contact points per wheel (tread set, flange set of the wheel profile): patch 0 is the tread-set point,
patch 1 the flange-set point, patch 2 is always inactive. Inactive slots carry zeros, never NaN.

Per active point (all W unless stated): the wheel material point moves with ``v_w = v_S + omega_S x (p_w - p_S)``,
the rail material point with ``v_r = v_W + omega_W x (p_r - r_centroid)`` (rail section rates of the
``RailSectionState``, 0 if rigid); ``v_rel_C = A_C^T (v_w - v_r)``, ``omega_rel_n = (omega_S - omega_W) . n``;
creepages with the reference speed ``V = v_S . t1``; penetration ``delta = (p_r - p_w) . n`` and its rate
``(v_r - v_w) . n``; principal curvatures (wheel rolling ``cos/rho``, wheel and rail profile, rail longitudinal 0)
-> relative curvatures ``A = k_w1/2``, ``B = (k_w2 + k_r2)/2`` (:func:`contact.hertz.relative_curvatures` with
aligned principal axes); then :func:`contact.forces.contact_forces`: Hertz constant, ``N`` by eq 16 with the
tracked impact velocity (:func:`contact.normal.impact_velocity`), the ellipse of the elastic load ``K delta^1.5``,
creepages and Polach's ``(F_x, F_y)`` along ``(t1, t2)``. Forces ON THE WHEEL: ``f_normal_W = N n``,
``f_tangent_W = F_x t1 + F_y t2``, applied at the wheel point ``p_w``; the resultant moment is about ``p_S``.

With numba the whole chain runs in three compiled calls (:mod:`contact._pipeline_nb`); without it (or with
``fused=False``) the same functions are composed in numpy; both are tested to agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from railcore.strict import ConfigError, param

from . import _kernels as K
from . import _pipeline_nb, _polach_numba
from .conformal import ConformalParams
from .forces import _packed, contact_forces
from .normal import NormalContactParams, impact_velocity
from .polach import PolachParams
from .profiles import RailProfile, WheelProfile, load_rail_profile, load_wheel_profile
from .results import ContactBatch, ContactPoint, WheelsetContact
from .search import search
from .slots import FLANGE_ANGLE, NPATCH, NSLOT, SLOT_PATCH, SLOT_SIDE, slot_index, slot_name, slot_names
from .surfaces import SplinePack, apply_rail_state, rigid_expansion

#: ContactPoint, WheelsetContact and ContactBatch (contact.results) are re-exported: the pipeline's results
__all__ = ["ContactConfig", "WheelsetContactModel", "WheelsetKinematics", "ContactPoint", "WheelsetContact",
           "ContactBatch", "ContactWarm", "evaluate_wheelset", "evaluate_many", "evaluate_arrays", "NPATCH",
           "NSLOT", "SLOT_SIDE", "SLOT_PATCH", "FLANGE_ANGLE", "slot_index", "slot_name", "slot_names"]

#: Hertz model: patch of each candidate set (0 tread set, 1 flange set); patches NSETS..NPATCH-1 stay inactive
NSETS = 2


@dataclass(frozen=True)
class ContactConfig:
    """Wheel-rail contact configuration (TOML table, load with ``railcore.strict.from_mapping``)."""

    wheel_profile: str = param("S1002", "-", "wheel profile: built-in name 'S1002' or a .prw/.csv path (mm)")
    rail_profile: str = param("UIC60", "-", "rail profile: built-in 'UIC60' (benchmark file, canted 1:40) or a path")
    rail_file_cant: float | None = param(None, "rad", "cant already contained in the rail file (None: atan(1/40) "
                                         "for the built-in UIC60, 0 otherwise)", ge=-0.2, le=0.2)
    wheel_back_offset: float | None = param(None, "m", "tape circle to flange back (None: 0.070 for S1002, else "
                                            "from the profile's flange-side end)", gt=0.0, lt=0.2)
    flange_back_spacing: float = param(1.360, "m", "distance between the flange backs of the wheelset", gt=0.5, lt=3.0)
    nominal_radius: float = param(0.46, "m", "nominal rolling radius r0 at the tape circle", gt=0.1, lt=1.5)
    tread_from: float = param(-0.027, "m", "tread set: wheel profile y >= this (field side positive)", gt=-0.2, lt=0.2)
    flange_to: float = param(-0.022, "m", "flange set: wheel profile y <= this; > tread_from for overlap",
                             gt=-0.2, lt=0.2)
    v_min: float = param(0.1, "m/s", "creepage regularization speed", gt=0.0)
    normal_model: Literal["conformal", "hertz"] = param(
        "conformal", "-", "normal contact model: conformal = semi-Hertzian patches over the whole wheel "
        "(contact.conformal), hertz = one rigid Hertz point per tread and flange set (the paper's model)")
    conformal: ConformalParams = field(default_factory=ConformalParams)
    normal: NormalContactParams = field(default_factory=NormalContactParams)
    polach: PolachParams = field(default_factory=PolachParams)

    def __post_init__(self) -> None:
        if not self.tread_from < self.flange_to:
            raise ConfigError(f"contact.tread_from = {self.tread_from} m must be < contact.flange_to = "
                              f"{self.flange_to} m so that the tread and flange sets overlap.")


@dataclass(frozen=True, eq=False)
class WheelsetContactModel:
    """Frozen contact model of one wheelset type: profiles, splines, geometry and force-law parameters.

    wheels/rails: profiles per side (0 left, 1 right; side-neutral conventions of :mod:`contact.profiles`);
    L (m): tape-circle offset from the wheelset centre; r0 (m) nominal radius; pack: kernel splines.
    """

    config: ContactConfig
    wheels: tuple[WheelProfile, WheelProfile]
    rails: tuple[RailProfile, RailProfile]
    L: float
    r0: float
    pack: SplinePack

    @classmethod
    def from_config(cls, cfg: ContactConfig | None = None, *, wheel: WheelProfile | None = None,
                    rail: RailProfile | None = None) -> WheelsetContactModel:
        """Build from a :class:`ContactConfig` (profiles loaded from its names/paths unless given)."""
        cfg = cfg or ContactConfig()
        w = wheel or load_wheel_profile(cfg.wheel_profile, back_offset=cfg.wheel_back_offset)
        r = rail or load_rail_profile(cfg.rail_profile, file_cant=cfg.rail_file_cant)
        for name, v in (("tread_from", cfg.tread_from), ("flange_to", cfg.flange_to)):
            if not w.y[0] < v < w.y[-1]:
                raise ConfigError(f"contact.{name} = {v} m lies outside the wheel profile "
                                  f"[{w.y[0]:.4f}, {w.y[-1]:.4f}] m ({w.source}).")
        pack = SplinePack.build((w, w), (r, r), cfg.tread_from, cfg.flange_to)
        L = 0.5 * cfg.flange_back_spacing + w.back_offset
        return cls(cfg, (w, w), (r, r), float(L), float(cfg.nominal_radius), pack)


@dataclass(frozen=True, eq=False)
class WheelsetKinematics:
    """Wheelset state: p_S_W (3,) m centre; A_S_W (3,3) body -> world incl. the spin angle; v_S_W (3,) m/s;
    omega_S_W (3,) rad/s; s_hint (m) centreline arc length of the wheelset centre (within ~2 cm is enough)."""

    p_S_W: np.ndarray
    A_S_W: np.ndarray
    v_S_W: np.ndarray
    omega_S_W: np.ndarray
    s_hint: float


@dataclass(frozen=True, eq=False)
class ContactWarm:
    """The Hertz model's warm-start and history state between calls, per wheelset, side and candidate set (0 tread,
    1 flange; its own layout, not the patch slots): q (m,2,2,4) search parameters, valid (m,2,2) int, active
    (m,2,2) bool, v_impact (m,2,2) m/s (eq 16 reference velocity)."""

    q: np.ndarray
    valid: np.ndarray
    active: np.ndarray
    v_impact: np.ndarray
    rigid: tuple | None = None  # cached rigid rail expansions (left, right) about their own s0
    sref: np.ndarray | None = None  # scan memory (m,2,2,NS) of sets without a local minimum
    geometry_id: int = 0  # id() of the TrackGeometry the cached expansions belong to


def _stack_kin(kins) -> tuple[np.ndarray, ...]:
    p = np.array([k.p_S_W for k in kins], float).reshape(-1, 3)
    A = np.array([k.A_S_W for k in kins], float).reshape(-1, 3, 3)
    v = np.array([k.v_S_W for k in kins], float).reshape(-1, 3)
    w = np.array([k.omega_S_W for k in kins], float).reshape(-1, 3)
    s = np.array([k.s_hint for k in kins], float).reshape(-1)
    return p, A, v, w, s


def _section(geometry, p_S: np.ndarray, s_hint: np.ndarray) -> np.ndarray:
    """Centreline arc length (m) of the wheelset centres: projection onto the centreline's normal plane by three
    Newton steps from s_hint (keeps the expansion centred even when the caller's hint is off by metres)."""
    s = np.asarray(s_hint, float).copy()
    for _ in range(3):
        s = np.clip(s, geometry.s_begin, geometry.s_end)
        rc, A_T = geometry.centreline(s)
        s = s + np.einsum("ni,ni->n", p_S - rc, A_T[:, :, 0])
    return np.clip(s, geometry.s_begin, geometry.s_end)


#: a cached rigid rail expansion is reused while the wheelset stays within this distance (m) of its centre
REUSE_DIST = 0.05


def _prepare_expansions(model: WheelsetContactModel, geometry, p_S, s_hint, rail_state, warm):
    """Rail expansions for m wheelsets (cached rigid part of ``warm`` reused within REUSE_DIST): (exps, rigid)."""
    q0, exps, rigid = _prepare(model, geometry, p_S, s_hint, rail_state, warm)
    return exps, rigid


def _prepare(model: WheelsetContactModel, geometry, p_S, s_hint, rail_state, warm):
    """Rail expansions for m wheelsets (cached rigid part reused within REUSE_DIST) and the warm parameters
    re-referenced to them: returns (q0 (m,2,2,4) or None, exps, rigid)."""
    q0 = None if warm is None else warm.q
    rigid = None if warm is None or warm.geometry_id != id(geometry) else warm.rigid
    dist = np.zeros(p_S.shape[0])
    if rigid is not None:
        # distance of each wheelset centre from the cached section, along the mean rail tangent
        if K.section_offset(p_S, rigid[0].R, rigid[1].R, dist) > REUSE_DIST:
            s0 = rigid[0].s0 + dist
            rigid = None
            dist[:] = 0.0
    else:
        s0 = _section(geometry, p_S, s_hint)
    if rigid is None:
        if q0 is not None and warm.rigid is not None and warm.geometry_id == id(geometry):
            q0 = q0.copy()
            q0[..., 0] += (warm.rigid[0].s0 - s0)[:, None, None]
        rigid = tuple(rigid_expansion(geometry, side, s0) for side in (0, 1))
    # the flexible-track state is asked for at the wheels' current sections, not at the cached ones
    exps = tuple(apply_rail_state(rigid[side], side, rail_state,
                                  None if rail_state is None else rigid[side].s_rail + dist) for side in (0, 1))
    return q0, exps, rigid


def geometry_search(model: WheelsetContactModel, geometry, p_S: np.ndarray, A_S: np.ndarray, s_hint: np.ndarray,
                    rail_state=None, warm: ContactWarm | None = None, v_S=None, w_S=None):
    """Search only (no forces), for m wheelsets: returns (out (m,2,2,NO), q, expansions, rigid expansions,
    scan memory)."""
    q0, exps, rigid = _prepare(model, geometry, p_S, s_hint, rail_state, warm)
    wv = None if warm is None else warm.valid
    # the scan memory holds poses in the rail frames of the warm state's geometry
    sref = None if (warm is None or warm.sref is None or warm.geometry_id != id(geometry)) else warm.sref
    out, q, sref = search(model.pack, p_S, A_S, model.L, model.r0, exps, q0, wv, v_S=v_S, w_S=w_S, sref=sref)
    return out, q, exps, rigid, sref


def evaluate_many(model: WheelsetContactModel, geometry, kins, rail_state=None,
                  warm: ContactWarm | None = None) -> tuple[ContactBatch, ContactWarm]:
    """Contact of m wheelsets at once (kins: sequence of :class:`WheelsetKinematics`); see the module docstring.

    ``rail_state(side, s_rail) -> RailSectionState | None`` gives the flexible-track section motion (None: rigid).
    ``warm``: the ContactWarm returned by the previous call for the same wheelsets (None: cold start).
    """
    p_S, A_S, v_S, w_S, s_hint = _stack_kin(kins)
    return evaluate_arrays(model, geometry, p_S, A_S, v_S, w_S, s_hint, rail_state, warm)


def _forces(cfg: ContactConfig, pen, A_rel, B_rel, vrel, omn, V, pen_dot, v_imp):
    """Force laws of :mod:`contact.forces` for n points -> (N, Fx, Fy, a, b, nu_x, nu_y, phi), each (n,)."""
    if _polach_numba.AVAILABLE and cfg.polach.backend != "numpy":
        # the fused numba loop of contact.forces.contact_forces without its argument normalization
        out = np.empty((10, pen.shape[0]))
        _polach_numba.fused(pen, pen_dot, A_rel, B_rel, vrel, omn, V, v_imp,
                            _packed(cfg.normal, cfg.polach, cfg.v_min), out)
        return out[0], out[1], out[2], out[3], out[4], out[7], out[8], out[9]
    fc = contact_forces(pen, A_rel, B_rel, vrel, omn, V, cfg.normal, cfg.polach, delta_dot=pen_dot,
                        v_impact=v_imp, v_min=cfg.v_min)
    return fc.f_n, fc.F_x, fc.F_y, fc.a, fc.b, fc.nu_x, fc.nu_y, fc.phi


def evaluate_arrays(model: WheelsetContactModel, geometry, p_S, A_S, v_S, w_S, s_hint, rail_state=None,
                    warm: ContactWarm | None = None, *, fused: bool = True) -> tuple[ContactBatch, ContactWarm]:
    """:func:`evaluate_many` on stacked arrays (the fast entry): p_S_W, v_S_W, omega_S_W (m,3), A_S_W (m,3,3),
    s_hint (m,), all float64. ``fused``: use the one-call numba pipeline when available (else, or with
    fused=False, the composition of the numpy-level functions, which is the tested reference)."""
    p_S = np.ascontiguousarray(p_S, dtype=float).reshape(-1, 3)
    m = p_S.shape[0]
    A_S = np.ascontiguousarray(A_S, dtype=float).reshape(m, 3, 3)
    v_S = np.ascontiguousarray(v_S, dtype=float).reshape(m, 3)
    w_S = np.ascontiguousarray(w_S, dtype=float).reshape(m, 3)
    s_hint = np.asarray(s_hint, dtype=float).reshape(m)
    if model.config.normal_model == "conformal":
        from . import conformal

        return conformal.evaluate(model, geometry, p_S, A_S, v_S, w_S, s_hint, rail_state, warm)
    if warm is not None and warm.q.shape[0] != m:
        raise ValueError(f"warm state is for {warm.q.shape[0]} wheelsets, got {m}")
    if fused and _pipeline_nb.AVAILABLE and model.config.polach.backend != "numpy":
        return _evaluate_fused(model, geometry, p_S, A_S, v_S, w_S, s_hint, rail_state, warm)
    out, q, exps, rigid, sref = geometry_search(model, geometry, p_S, A_S, s_hint, rail_state, warm, v_S, w_S)
    o = out.reshape(4 * m, K.NO)
    act = o[:, K.O_ACT] > 0.5
    oz = o * act[:, None]                      # inactive slots: all zeros
    pen_dot = oz[:, K.O_PENDOT]
    prev_act = np.zeros(4 * m, bool) if warm is None else warm.active.reshape(-1)
    prev_v = np.zeros(4 * m) if warm is None else warm.v_impact.reshape(-1)
    v_imp = impact_velocity(prev_act, act, pen_dot, prev_v)
    # relative curvatures from the kernel (contact.hertz.relative_curvatures with aligned principal axes);
    # inactive slots get a harmless unit curvature
    A_rel = np.where(act, oz[:, K.O_A], 1.0)
    B_rel = np.where(act, oz[:, K.O_B], 1.0)
    N, Fx, Fy, a, b, nu_x, nu_y, phi = _forces(model.config, oz[:, K.O_PEN], A_rel, B_rel,
                                                np.ascontiguousarray(oz[:, K.O_VREL:K.O_VREL + 3]),
                                                np.ascontiguousarray(oz[:, K.O_OMN]),
                                                np.ascontiguousarray(o[:, K.O_VREF]), pen_dot, v_imp)
    f_n = np.empty((4 * m, 3))
    f_t = np.empty((4 * m, 3))
    force = np.empty((m, 3))
    moment = np.empty((m, 3))
    s_rail = np.empty(4 * m)
    K.assemble(oz, N, Fx, Fy, p_S, q.reshape(-1, 4), exps[0].s_rail, exps[1].s_rail, exps[0].R, exps[1].R, f_n,
               f_t, force, moment, s_rail)
    batch = _batch(m, oz, act, N, Fx, Fy, a, b, nu_x, nu_y, phi, f_n, f_t, force, moment, s_rail)
    new_warm = ContactWarm(q=q, valid=(o[:, K.O_OK] > 0.5).astype(np.int64).reshape(m, 2, 2),
                           active=act.reshape(m, 2, 2), v_impact=v_imp.reshape(m, 2, 2), rigid=rigid, sref=sref,
                           geometry_id=id(geometry))
    return batch, new_warm


#: columns of the kernel output holding A_contact_W[i, j] (columns t1, t2, n): one gather instead of a stack
_AC_COLS = np.array([[K.O_T1 + i, K.O_T2 + i, K.O_N + i] for i in range(3)])


def _slots(x: np.ndarray, m: int) -> np.ndarray:
    """Kernel rows (4m, ...) ordered (wheelset, side, set) -> patch slots (m, NSLOT, ...): set j of side s goes to
    slot s NPATCH + j (patch j), the slots without a set stay zero (inactive)."""
    tail = x.shape[1:]
    out = np.zeros((m, 2, NPATCH) + tail, dtype=x.dtype)
    out[:, :, :NSETS] = x.reshape((m, 2, NSETS) + tail)
    return out.reshape((m, NSLOT) + tail)


def _batch(m, oz, act, N, Fx, Fy, a, b, nu_x, nu_y, phi, f_n, f_t, force, moment, s_rail) -> ContactBatch:
    """ContactBatch in the patch-slot layout from the Hertz kernels' rows (4m = wheelset, side, set); the totals
    force, moment (m,3) are the kernels' own (the empty patch slots add nothing). The fields are views of two
    slotted copies (the kernel output ``oz`` and the force results packed side by side): two gathers per call."""
    o = _slots(oz, m)                                      # (m, NSLOT, NO)
    n = oz.shape[0]
    pk = np.empty((n, 16))
    for j, x in enumerate((s_rail, a, b, nu_x, nu_y, phi, N, Fx, Fy)):
        pk[:, j] = x
    pk[:, 10:13] = f_n
    pk[:, 13:16] = f_t
    pk[:, 9] = act
    q = _slots(pk, m)                                      # (m, NSLOT, 16)
    return ContactBatch(
        active=q[:, :, 9] > 0.5, s_rail=q[:, :, 0], p_wheel_W=o[:, :, K.O_PW:K.O_PW + 3],
        p_rail_W=o[:, :, K.O_PR:K.O_PR + 3], A_contact_W=o[:, :, _AC_COLS], u_wheel=o[:, :, K.O_YW],
        u_rail=o[:, :, K.O_YR], penetration=o[:, :, K.O_PEN], a=q[:, :, 1], b=q[:, :, 2], nu_x=q[:, :, 3],
        nu_y=q[:, :, 4], phi=q[:, :, 5], contact_angle=o[:, :, K.O_ANGLE], rolling_radius=o[:, :, K.O_RHO],
        N=q[:, :, 6], f_normal_W=q[:, :, 10:13], f_tangent_W=q[:, :, 13:16], f_tangent_C=q[:, :, 7:9],
        force_W=force, moment_W=moment, n_exp=np.where(q[:, :, 9] > 0.5, 1.5, 0.0))


def _evaluate_fused(model, geometry, p_S, A_S, v_S, w_S, s_hint, rail_state, warm):
    m = p_S.shape[0]
    q0, exps, rigid = _prepare(model, geometry, p_S, s_hint, rail_state, warm)
    q = np.zeros((4 * m, 4)) if q0 is None else np.array(q0, float).reshape(4 * m, 4)
    if warm is None:
        wv = np.zeros(4 * m, dtype=np.int64)
        sref = np.zeros((4 * m, K.NS))
        prev_act = np.zeros(4 * m, dtype=np.bool_)
        prev_v = np.zeros(4 * m)
    else:
        wv = np.ascontiguousarray(warm.valid, dtype=np.int64).reshape(4 * m)
        same = warm.sref is not None and warm.geometry_id == id(geometry)
        sref = np.array(warm.sref, float).reshape(4 * m, K.NS) if same else np.zeros((4 * m, K.NS))
        prev_act = np.ascontiguousarray(warm.active).reshape(4 * m)
        prev_v = np.ascontiguousarray(warm.v_impact, dtype=float).reshape(4 * m)
    cfg = model.config
    out, fo, f_n, f_t, force, moment, s_rail, v_imp = _pipeline_nb.run(
        model, p_S, A_S, v_S, w_S, exps, q, wv, sref, prev_act, prev_v, _packed(cfg.normal, cfg.polach, cfg.v_min))
    act = out[:, K.O_ACT] > 0.5
    batch = _batch(m, out, act, fo[0], fo[1], fo[2], fo[3], fo[4], fo[7], fo[8], fo[9], f_n, f_t, force, moment,
                   s_rail)
    new_warm = ContactWarm(q=q.reshape(m, 2, 2, 4), valid=(out[:, K.O_OK] > 0.5).astype(np.int64).reshape(m, 2, 2),
                           active=act.reshape(m, 2, 2), v_impact=v_imp.reshape(m, 2, 2), rigid=rigid,
                           sref=sref.reshape(m, 2, 2, K.NS), geometry_id=id(geometry))
    return batch, new_warm


def evaluate_wheelset(model: WheelsetContactModel, geometry, kin: WheelsetKinematics, rail_state=None,
                      warm: ContactWarm | None = None) -> tuple[WheelsetContact, ContactWarm]:
    """Contact of one wheelset: :func:`evaluate_many` for a single one, as a :class:`WheelsetContact`."""
    batch, w = evaluate_many(model, geometry, [kin], rail_state, warm)
    return batch.wheelset(0), w
