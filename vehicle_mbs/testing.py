"""Test doubles for the vehicle's own tests: a closed-form geometry and a linear placeholder wheel-rail force.

These are *not* used by the delivered vehicle (which takes ``track_fe.geometry.track_geometry.TrackGeometry`` and the
``contact`` package); they let the vehicle's tests check the multibody parts against closed-form oracles on
their own: a conical wheel of equivalent conicity ``lam`` rolling on a flat rail top (Klingel), linear Kalker
creep forces with saturation at mu N, Hertz normal force K delta^1.5, a linear flange spring beyond the play.

``ArcGeometry`` duck-types the ``TrackGeometry`` API of docs/interfaces.md (``centreline``, ``rail``,
``kappa``, ``cross_level``, ``grade``, ``length``, ``gauge``, ``D``, ``inclination``) for a track of constant
curvature ``kappa`` (0 = straight) and constant cross-level ``h``, starting at the origin heading +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from contact.results import ContactPoint

__all__ = ["ArcGeometry", "SimpleRailPose", "PlaceholderWheelRail"]


def _rotation(a: np.ndarray, axis: int) -> np.ndarray:
    """Rotations by the angles ``a`` (rad, any shape) about the coordinate axis ``axis`` (0 x, 2 z): (..., 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    i, j = [k for k in range(3) if k != axis]
    out = np.zeros(np.shape(a) + (3, 3))
    out[..., axis, axis] = 1.0
    out[..., i, i], out[..., i, j], out[..., j, i], out[..., j, j] = c, -s, s, c
    return out


@dataclass(frozen=True)
class SimpleRailPose:
    """Same fields as ``track_fe.geometry.track_geometry.RailPose`` (arrays over the n queried s)."""

    s_rail: np.ndarray
    r_head_W: np.ndarray
    r_centroid_W: np.ndarray
    A_rail_W: np.ndarray
    dr_ds_W: np.ndarray


@dataclass(frozen=True)
class ArcGeometry:
    """Constant-curvature track (kappa in 1/m, > 0 left), constant cross-level h (m, > 0 raises the left rail)."""

    kappa_value: float = 0.0
    h_value: float = 0.0
    length: float = 2000.0
    gauge: float = 1.435
    head_half_offset: float = 0.035981
    inclination: float = math.atan(1 / 40)
    centroid_depth: float = 0.09105

    @property
    def D(self) -> float:
        """Distance between the rail reference axes (m): gauge plus two gauge-face offsets."""
        return self.gauge + 2 * self.head_half_offset

    def kappa(self, s):
        return np.full(np.shape(s), self.kappa_value)

    def cross_level(self, s):
        return np.full(np.shape(s), self.h_value)

    def grade(self, s):
        return np.zeros(np.shape(s))

    def centreline(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        k = self.kappa_value
        th = k * s
        if abs(k) < 1e-12:
            r = np.stack([s, np.zeros_like(s), np.zeros_like(s)], axis=-1)
        else:
            r = np.stack([np.sin(th) / k, (1 - np.cos(th)) / k, np.zeros_like(s)], axis=-1)
        phi = math.asin(self.h_value / self.D)
        A = _rotation(th, 2) @ _rotation(np.full_like(s, phi), 0)
        return r, A

    def rail(self, side: int, s, *, irregular: bool = True) -> SimpleRailPose:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        r_c, A = self.centreline(s)
        sign = 1.0 if side == 0 else -1.0
        y = sign * self.D / 2
        r_head = r_c + A[..., :, 1] * y
        # rail top turned towards the track centre: left rail rolled by +incl about xi, right by -incl
        A_r = A @ _rotation(np.full_like(s, sign * self.inclination), 0)
        r_cent = r_head - A_r[..., :, 2] * self.centroid_depth
        s_rail = s * (1 - self.kappa_value * y)
        dr = A[..., :, 0] * (1 - self.kappa_value * y)
        return SimpleRailPose(s_rail, r_head, r_cent, A_r, dr)


@dataclass
class PlaceholderWheelRail:
    """Linear conical wheel on a flat rail top. ``evaluate(geometry, kin, rail_state) -> list of
    contact.results.ContactPoint``: per wheel ``patch`` 0 the tread point and 1 the flange spring (its force is
    lateral: contact angle pi/2); forces ON THE WHEEL (N); no rolling radius (0) nor contact geometry (u, a, b 0).

    Rolling radius r = r0 + lam * (sigma * y) (sigma = +1 left wheel), contact at lateral +-e from the wheelset
    centre; normal Hertz N = K delta^1.5 (1 + c_h d(delta)/dt) along the track normal; creep forces
    F = -f N^(2/3)-scaled (nu_x, nu_y) saturated at mu N; flange: k_flange (sigma y - play) laterally.
    """

    r0: float = 0.46
    e: float = 0.75
    lam: float = 0.15
    K_hertz: float = 1.0e11
    c_hertz: float = 0.05
    f_creep: float = 8.0e6
    N_ref: float = 7.8e4
    mu: float = 0.36
    play: float = 0.0075
    k_flange: float = 3.0e7
    tangential: bool = True
    speed_floor: float = 1.0
    _last: dict = field(default_factory=dict)

    def evaluate(self, geometry, kin, rail_state=None):
        r_c, A_T = geometry.centreline(kin.s_hint)
        r_c, A_T = r_c[0], A_T[0]
        t1, t2, n = A_T[:, 0], A_T[:, 1], A_T[:, 2]
        y = float(t2 @ (kin.p_S_W - r_c))
        V = max(abs(float(kin.v_S_W @ t1)), self.speed_floor)
        pts = []
        for side, sigma in ((0, 1.0), (1, -1.0)):
            pose = geometry.rail(side, kin.s_hint)
            r_head = pose.r_head_W[0].copy()
            v_rail = np.zeros(3)
            if rail_state is not None:
                st = rail_state(side, float(pose.s_rail[0]))
                if st is not None:
                    r_head = r_head + st.u_W
                    v_rail = np.asarray(st.du_W, dtype=float)
            r = self.r0 + self.lam * sigma * y
            arm = kin.A_S_W @ np.array([0.0, sigma * self.e, 0.0])
            p_w = kin.p_S_W + arm - r * n
            delta = float(n @ (r_head - p_w))
            v_w = kin.v_S_W + np.cross(kin.omega_S_W, p_w - kin.p_S_W)
            v_rel = v_w - v_rail
            fN = np.zeros(3)
            fT = np.zeros(3)
            nux = float(v_rel @ t1) / V
            nuy = float(v_rel @ t2) / V
            if delta > 0:
                Nmag = self.K_hertz * delta**1.5 * max(0.0, 1.0 - self.c_hertz * float(n @ v_rel) / 0.01)
                fN = Nmag * n
                if self.tangential and Nmag > 0:
                    f = self.f_creep * (Nmag / self.N_ref) ** (2.0 / 3.0)
                    F = -f * np.array([nux, nuy])
                    mag = math.hypot(*F)
                    if mag > self.mu * Nmag:
                        F *= self.mu * Nmag / mag
                    fT = F[0] * t1 + F[1] * t2
            p_r = p_w + delta * n
            pts.append(_point(delta > 0, 0, side, float(pose.s_rail[0]), p_w, p_r, np.column_stack([t1, t2, n]),
                              max(delta, 0.0), fN, fT, nux, nuy, 0.0))
            over = sigma * y - self.play
            fl = np.zeros(3)
            if over > 0:
                fl = -sigma * self.k_flange * over * t2
            pts.append(_point(over > 0, 1, side, float(pose.s_rail[0]), p_w + 0.0 * n, p_r,
                              np.column_stack([t1, t2, n]), max(over, 0.0), fl, np.zeros(3), 0.0, 0.0, 0.5 * math.pi))
        return pts


def _point(active, patch, side, s_rail, p_w, p_r, A_C, pen, f_n, f_t, nu_x, nu_y, angle) -> ContactPoint:
    """A placeholder contact point (forces ON THE WHEEL, N; f_t (3,) along t1, t2 of A_C (3,3))."""
    return ContactPoint(active=bool(active), patch=patch, side=side, s_rail=s_rail, p_wheel_W=p_w, p_rail_W=p_r,
                        A_contact_W=A_C, u_wheel=0.0, u_rail=0.0, penetration=pen, a=0.0, b=0.0, nu_x=nu_x,
                        nu_y=nu_y, phi=0.0, f_normal_W=f_n, f_tangent_W=f_t, contact_angle=angle,
                        rolling_radius=0.0, normal_force=float(np.linalg.norm(f_n)),
                        f_tangent_C=np.array([f_t @ A_C[:, 0], f_t @ A_C[:, 1]]))
