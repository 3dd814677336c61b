"""Parametric wheel and rail surfaces (paper section 3.2, Figure 7) and their packing for the search kernels.

Wheel (surface of revolution, wheelset frame ``_S``): the profile ``(y_w(u_w), z_w(u_w))`` of
:class:`contact.profiles.WheelProfile` is placed at lateral position ``sig_w (L + y_w)`` along the axle ``e_y``
(``sig_w = +1`` left wheel, -1 right; ``L`` = tape-circle offset from the wheelset centre = flange-back spacing/2 +
back_offset) and swept about the axle by the angle ``s_w`` (rad, 0 = lowest point)::

    r_w(s_w, u_w) = p_S + sig_w (L + y_w) e_y + (r0 + z_w) (sin s_w e_x - cos s_w e_z)

``(e_x, e_y, e_z)`` is the *non-spinning* axle frame (:func:`axle_frame`): the surface is axisymmetric, so the spin
angle only enters through the material velocity, and ``s_w`` stays near 0 from step to step (good warm starts).

Rail (profile swept along the track): at centreline arc length ``s`` the rail pose of
``track_fe.geometry.track_geometry.TrackGeometry.rail`` (head origin ``r_head_W``, frame ``A_rail_W`` including cant,
inclination
and irregularities) plus the caller's elastic section motion (docs/interfaces.md)::

    r_head = r_head + u + theta x (r_head - r_centroid),  A = (I + skew(theta)) A_rail
    r_r(s, u_r) = r_head(s) + A(s) (0, sig_r y_r(u_r), z_r(u_r)),   sig_r = +1 left rail, -1 right

Inside the search the pose is expanded to second order about the section ``s0`` of the wheel (three poses at
``s0 - h, s0, s0 + h``), valid for the few centimetres by which a contact point leads or lags the wheel centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railcore.numba_opt import AVAILABLE as _NB_AVAILABLE
from railcore.numba_opt import njit as _njit
from railcore.strict import ConfigError

from .profiles import RailProfile, WheelProfile
from .spline import ProfileSpline

__all__ = ["SplinePack", "axle_frame", "RailExpansion", "rail_expansion", "rigid_expansion", "apply_rail_state",
           "STENCIL_H", "wheel_point"]

#: half-width (m) of the three-pose stencil of the rail expansion
STENCIL_H = 0.05


@dataclass(frozen=True)
class SplinePack:
    """All profile splines of a wheelset model concatenated for the kernels.

    B (m,) breaks (m), CY, CZ (4, m) coefficients (a dummy zero column after each spline's last break);
    ranges (4, 2) int: break index range [i0, i1) of wheel side 0, wheel side 1, rail side 0, rail side 1;
    tread (2, 2) and flange (2, 2): parameter ranges (u_lo, u_hi) (m) of the two wheel sets per side;
    splines: the ProfileSpline objects; RV (2, nv, 2): rail polylines (side-neutral y, z) for the scan bound.
    """

    B: np.ndarray
    CY: np.ndarray
    CZ: np.ndarray
    ranges: np.ndarray
    tread: np.ndarray
    flange: np.ndarray
    splines: tuple
    RV: np.ndarray

    @classmethod
    def build(cls, wheels: tuple[WheelProfile, WheelProfile], rails: tuple[RailProfile, RailProfile],
              tread_from: float, flange_to: float) -> SplinePack:
        """Pack the splines. ``tread_from`` (m): the tread set spans y_w >= tread_from; ``flange_to`` (m): the
        flange set spans y_w <= flange_to; ``tread_from < flange_to`` makes them overlap."""
        sps = [ProfileSpline.from_points(p.y, p.z) for p in (*wheels, *rails)]
        B, CY, CZ, ranges = [], [], [], []
        off = 0
        for sp in sps:
            n = len(sp.breaks)
            B.append(sp.breaks)
            CY.append(np.c_[sp.cy, np.zeros(4)])
            CZ.append(np.c_[sp.cz, np.zeros(4)])
            ranges.append((off, off + n))
            off += n
        tread = np.zeros((2, 2))
        flange = np.zeros((2, 2))
        for k in range(2):
            sp = sps[k]
            tread[k] = (float(sp.u_at_y(tread_from)), sp.u1)
            flange[k] = (sp.u0, float(sp.u_at_y(flange_to)))
        # rail polylines (side-neutral y, z) at ~0.8 mm spacing for the scan's clearance bound; the kernel
        # windows them by y, so they must be sorted by y (the rail profile's y increases along u)
        RV = []
        for sp in sps[2:]:
            u = np.linspace(sp.u0, sp.u1, int(np.ceil((sp.u1 - sp.u0) / 0.8e-3)) + 1)
            RV.append(np.c_[sp.y(u), sp.z(u)])
        for r in RV:
            if np.any(np.diff(r[:, 0]) < 0):
                raise ConfigError("rail profile: y must increase along the profile (sorted points, no overhang).")
        nv = max(len(r) for r in RV)
        RV = np.stack([np.r_[r, np.repeat(r[-1:], nv - len(r), axis=0)] for r in RV])
        return cls(np.ascontiguousarray(np.concatenate(B)), np.ascontiguousarray(np.concatenate(CY, axis=1)),
                   np.ascontiguousarray(np.concatenate(CZ, axis=1)), np.array(ranges, dtype=np.int64), tread,
                   flange, tuple(sps), np.ascontiguousarray(RV))


def axle_frame(A_S_W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-spinning axle frame (e_x, e_y, e_z), each (..., 3) in W, from wheelset rotations A_S_W (..., 3, 3):
    e_y is the axle (second column), e_x = normalize(e_y x z_W) is horizontal and forward, e_z = e_x x e_y."""
    ey = A_S_W[..., :, 1]
    ex = np.stack([ey[..., 1], -ey[..., 0], np.zeros_like(ey[..., 0])], axis=-1)  # e_y x (0,0,1)
    ex = ex / np.linalg.norm(ex, axis=-1, keepdims=True)
    ez = np.cross(ex, ey)
    return ex, ey, ez


@dataclass(frozen=True)
class RailExpansion:
    """Second-order expansion of the (elastically displaced) rail pose about s0 for n sections.

    s0 (n,) m, R (3, n, 3): head position and its first/second derivative w.r.t. s; A (3, n, 3, 3) likewise for the
    rail frame; centroid (n, 3) m at s0; s_rail (n,) m; v_u (n, 3) m/s and w_theta (n, 3) rad/s the section's
    translational and angular velocity (zero for a rigid track).
    """

    s0: np.ndarray
    R: np.ndarray
    A: np.ndarray
    centroid: np.ndarray
    s_rail: np.ndarray
    v_u: np.ndarray
    w_theta: np.ndarray


def rail_expansion(geometry, side: int, s0: np.ndarray, rail_state=None, h: float = STENCIL_H) -> RailExpansion:
    """Rail ``side`` expanded about sections s0 (n,) (m) with one vectorized ``geometry.rail`` call, then the
    elastic section motion applied (:func:`apply_rail_state`)."""
    return apply_rail_state(rigid_expansion(geometry, side, s0, h), side, rail_state)


def rigid_expansion(geometry, side: int, s0: np.ndarray, h: float = STENCIL_H) -> RailExpansion:
    """Expansion of the rigid (design + irregularities) rail pose about s0 (n,) from poses at s0 - h, s0, s0 + h."""
    s0 = np.atleast_1d(np.asarray(s0, float))
    n = len(s0)
    pose = geometry.rail(side, np.concatenate([s0 - h, s0, s0 + h]))
    r = pose.r_head_W.reshape(3, n, 3)
    A = pose.A_rail_W.reshape(3, n, 3, 3)
    cen = pose.r_centroid_W.reshape(3, n, 3)
    s_rail = np.asarray(pose.s_rail).reshape(3, n)[1]
    R = np.stack([r[1], (r[2] - r[0]) / (2 * h), (r[2] - 2 * r[1] + r[0]) / (h * h)])
    AA = np.stack([A[1], (A[2] - A[0]) / (2 * h), (A[2] - 2 * A[1] + A[0]) / (h * h)])
    return RailExpansion(s0, R, AA, cen[1], s_rail, np.zeros((n, 3)), np.zeros((n, 3)))


def apply_rail_state(e: RailExpansion, side: int, rail_state=None, s_rail_eval=None) -> RailExpansion:
    """Add the section motion ``rail_state(side, s_rail) -> RailSectionState | None`` (``track_fe.loads.transfer``: u_W,
    theta_W and the rates v_W, omega_W at the rail centroid; docs/interfaces.md), held constant over the expansion:
    ``r = r + u + theta x (r - r_centroid)``, ``A = (I + skew(theta)) A``, derivatives rotated alike.
    ``s_rail_eval`` (n,) m: rail arc lengths at which to ask for the state (default: the expansion sections; the
    pipeline passes the wheels' current sections when it reuses an expansion)."""
    if rail_state is None:
        return e
    s_eval = e.s_rail if s_rail_eval is None else np.asarray(s_rail_eval, float)
    u, th, v_u, w_th = section_states(rail_state, side, s_eval)
    R, AA, cen = e.R, e.A, e.centroid
    if u.any() or th.any():
        R, AA, cen = section_motion(R, AA, cen, u, th)
    return RailExpansion(e.s0, R, AA, cen, e.s_rail, v_u, w_th)


def section_states(rail_state, side: int, s_rail: np.ndarray):
    """(u_W, theta_W, v_W, omega_W), each (n,3) (m, rad, m/s, rad/s; zeros where the callable gives None or
    leaves a field out) of rail ``side`` at the n arc lengths ``s_rail`` (m) from the ``rail_state(side, s)``
    callable: in one call of its ``many(side, s_rail)`` if it has one (vehicle_mbs.track.RailStateQuery), else
    point by point."""
    many = getattr(rail_state, "many", None)
    if many is not None:
        return many(side, s_rail)
    n = len(s_rail)
    out = np.zeros((4, n, 3))
    for k in range(n):
        st = rail_state(side, float(s_rail[k]))
        if st is None:
            continue
        for i, name in enumerate(("u_W", "theta_W", "v_W", "omega_W")):
            out[i, k] = np.ravel(getattr(st, name, 0.0))
    return out[0], out[1], out[2], out[3]


def section_motion(R: np.ndarray, AA: np.ndarray, cen: np.ndarray, u: np.ndarray, th: np.ndarray,
                   fast: bool | None = None):
    """The expansion R (3,n,3) m, AA (3,n,3,3), centroids cen (n,3) m moved by the section displacement u (n,3)
    m and small rotation th (n,3) rad about the centroid (equation 11): R0 + u + th x (R0 - cen), the s-derivatives
    R1, R2 and every column of A and its derivatives turned by (I + [th]x), cen + u. ``fast`` (default: numba
    available): one compiled call (:func:`_section_motion_nb`, the same operations in the same order) instead of
    the numpy composition."""
    if fast is None:
        fast = _NB_AVAILABLE
    if fast:
        R_o, AA_o, cen_o = np.empty_like(R), np.empty_like(AA), np.empty_like(cen)
        _section_motion_nb(R, AA, cen, u, th, R_o, AA_o, cen_o)
        return R_o, AA_o, cen_o
    R_o = np.stack([R[0] + u + _cross(th, R[0] - cen), R[1] + _cross(th, R[1]), R[2] + _cross(th, R[2])])
    # (I + [theta]x) A for the pose and its two s-derivatives: A + theta x (each column of A)
    AA_o = AA + _cross(th[None, :, None, :], np.swapaxes(AA, -1, -2)).swapaxes(-1, -2)
    return R_o, AA_o, cen + u


@_njit
def _section_motion_nb(R, AA, cen, u, th, R_o, AA_o, cen_o):
    """:func:`section_motion`'s numpy composition as scalar loops (bitwise the same arithmetic)."""
    n = R.shape[1]
    for k in range(n):
        t0, t1, t2 = th[k, 0], th[k, 1], th[k, 2]
        for d in range(3):
            if d == 0:
                b0, b1, b2 = R[0, k, 0] - cen[k, 0], R[0, k, 1] - cen[k, 1], R[0, k, 2] - cen[k, 2]
                R_o[0, k, 0] = R[0, k, 0] + u[k, 0] + (t1 * b2 - t2 * b1)
                R_o[0, k, 1] = R[0, k, 1] + u[k, 1] + (t2 * b0 - t0 * b2)
                R_o[0, k, 2] = R[0, k, 2] + u[k, 2] + (t0 * b1 - t1 * b0)
            else:
                b0, b1, b2 = R[d, k, 0], R[d, k, 1], R[d, k, 2]
                R_o[d, k, 0] = b0 + (t1 * b2 - t2 * b1)
                R_o[d, k, 1] = b1 + (t2 * b0 - t0 * b2)
                R_o[d, k, 2] = b2 + (t0 * b1 - t1 * b0)
            for j in range(3):
                b0, b1, b2 = AA[d, k, 0, j], AA[d, k, 1, j], AA[d, k, 2, j]
                AA_o[d, k, 0, j] = b0 + (t1 * b2 - t2 * b1)
                AA_o[d, k, 1, j] = b1 + (t2 * b0 - t0 * b2)
                AA_o[d, k, 2, j] = b2 + (t0 * b1 - t1 * b0)
        for i in range(3):
            cen_o[k, i] = cen[k, i] + u[k, i]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcasting; np.cross costs ~10x more on these small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def wheel_point(p_S_W: np.ndarray, A_S_W: np.ndarray, side: int, L: float, r0: float, sp: ProfileSpline,
                s_w, u_w) -> np.ndarray:
    """Point (..., 3) m of the wheel surface of ``side`` at (s_w (rad), u_w (m)); see the module docstring."""
    ex, ey, ez = axle_frame(np.asarray(A_S_W, float))
    sig = 1.0 if side == 0 else -1.0
    s_w = np.asarray(s_w, float)[..., None]
    yw, zw = sp.y(u_w)[..., None], sp.z(u_w)[..., None]
    return p_S_W + sig * (L + yw) * ey + (r0 + zw) * (np.sin(s_w) * ex - np.cos(s_w) * ez)
