"""The results of the contact pipeline (:mod:`contact.wheelset`): one patch (:class:`ContactPoint`), the slots of
one wheelset with their resultant (:class:`WheelsetContact`), and m wheelsets as arrays (:class:`ContactBatch`, what
the vehicle reads). Slot layout: :mod:`contact.slots`; forces ON THE WHEEL (N), moments about the wheelset centre
(N m), vectors in W."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .slots import FLANGE_ANGLE, NSLOT, SLOT_PATCH, SLOT_SIDE

__all__ = ["ContactPoint", "WheelsetContact", "ContactBatch"]


@dataclass(frozen=True)
class ContactPoint:
    """One wheel-rail contact patch (docs/interfaces.md; for the Hertz model its rigid contact point). Units: m,
    rad, N; vectors (3,) in W.

    patch: index 0 .. NPATCH-1 of the patch on its wheel (Hertz: 0 tread set, 1 flange set); side 0 left / 1
    right; ``is_flange``: classified as flange contact (contact_angle > :data:`contact.slots.FLANGE_ANGLE`); A_contact_W
    (3,3) columns t1, t2, n (n from rail into
    wheel); u_wheel (m) wheel profile lateral coordinate (from the tape circle, field side positive); u_rail (m)
    rail profile lateral coordinate (from the crown, field side positive); nu_x, nu_y (-), phi (1/m);
    contact_angle (rad) of n in the axle's lateral plane, positive towards the track centre (flange side);
    rolling_radius (m); normal_force (N); f_tangent_C (2,) N along t1, t2; forces ON THE WHEEL.
    """

    active: bool
    patch: int
    side: int
    s_rail: float
    p_wheel_W: np.ndarray
    p_rail_W: np.ndarray
    A_contact_W: np.ndarray
    u_wheel: float
    u_rail: float
    penetration: float
    a: float
    b: float
    nu_x: float
    nu_y: float
    phi: float
    f_normal_W: np.ndarray
    f_tangent_W: np.ndarray
    contact_angle: float
    rolling_radius: float
    normal_force: float
    f_tangent_C: np.ndarray

    @property
    def is_flange(self) -> bool:
        """Active and classified as flange contact (contact_angle > FLANGE_ANGLE, :mod:`contact.slots`)."""
        return bool(self.active and self.contact_angle > FLANGE_ANGLE)


@dataclass(frozen=True)
class WheelsetContact:
    """The NSLOT contact slots of one wheelset (:func:`contact.slots.slot_name`; inactive ones included) and the
    resultant ON the wheelset: force_W (3,) N and moment_W (3,) N m about the wheelset centre."""

    points: tuple[ContactPoint, ...]
    force_W: np.ndarray
    moment_W: np.ndarray

    @property
    def active_points(self) -> tuple[ContactPoint, ...]:
        return tuple(p for p in self.points if p.active)


@dataclass(frozen=True, eq=False)
class ContactBatch:
    """Results for m wheelsets as arrays (slot axis of length NSLOT, :mod:`contact.slots`). Shapes:
    active (m,NSLOT) bool; s_rail, penetration, a, b, nu_x, nu_y, phi, contact_angle, rolling_radius, u_wheel,
    u_rail, N (m,NSLOT); p_wheel_W, p_rail_W, f_normal_W, f_tangent_W (m,NSLOT,3); A_contact_W (m,NSLOT,3,3);
    f_tangent_C (m,NSLOT,2); force_W, moment_W (m,3) totals ON each wheelset about its centre; n_exp (m,NSLOT)
    the patches' stiffness exponents d ln N / d ln delta (1.5 Hertz, 0 inactive)."""

    active: np.ndarray
    s_rail: np.ndarray
    p_wheel_W: np.ndarray
    p_rail_W: np.ndarray
    A_contact_W: np.ndarray
    u_wheel: np.ndarray
    u_rail: np.ndarray
    penetration: np.ndarray
    a: np.ndarray
    b: np.ndarray
    nu_x: np.ndarray
    nu_y: np.ndarray
    phi: np.ndarray
    contact_angle: np.ndarray
    rolling_radius: np.ndarray
    N: np.ndarray
    f_normal_W: np.ndarray
    f_tangent_W: np.ndarray
    f_tangent_C: np.ndarray
    force_W: np.ndarray
    moment_W: np.ndarray
    #: (m,NSLOT) d ln N / d ln delta of each patch's elastic normal load (Hertz 1.5, the conformal patches their
    #: own, contact.conformal; 0 where inactive); None from batch-like test doubles means Hertz
    n_exp: np.ndarray | None = None

    def wheelset(self, i: int) -> WheelsetContact:
        """The i-th wheelset's result as :class:`WheelsetContact` objects."""
        pts = []
        for k in range(NSLOT):
            pts.append(ContactPoint(
                active=bool(self.active[i, k]), patch=int(SLOT_PATCH[k]), side=int(SLOT_SIDE[k]),
                s_rail=float(self.s_rail[i, k]), p_wheel_W=self.p_wheel_W[i, k], p_rail_W=self.p_rail_W[i, k],
                A_contact_W=self.A_contact_W[i, k], u_wheel=float(self.u_wheel[i, k]),
                u_rail=float(self.u_rail[i, k]), penetration=float(self.penetration[i, k]),
                a=float(self.a[i, k]), b=float(self.b[i, k]), nu_x=float(self.nu_x[i, k]),
                nu_y=float(self.nu_y[i, k]), phi=float(self.phi[i, k]), f_normal_W=self.f_normal_W[i, k],
                f_tangent_W=self.f_tangent_W[i, k], contact_angle=float(self.contact_angle[i, k]),
                rolling_radius=float(self.rolling_radius[i, k]), normal_force=float(self.N[i, k]),
                f_tangent_C=self.f_tangent_C[i, k]))
        return WheelsetContact(tuple(pts), self.force_W[i], self.moment_W[i])
