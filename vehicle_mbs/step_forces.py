"""The frozen loads of one vehicle step, as functions of the body states and the contact batch (no exudyn).

:class:`StepForces` gives what the pre-step of :class:`vehicle_mbs.simulation.VehicleSimulation` hands to exudyn
for the step: the forces and torques on the seven bodies (contact resultants, the linearization springs' bias
correction, bump stops, settling dashpots; W, at the CGs), the springs' new stiffnesses and offsets and the spin
dampers' values; one compiled call (:mod:`vehicle_mbs._prestep_nb`) or the numpy composition of
:mod:`vehicle_mbs.linearization` it is tested against (tests/test_vehicle_fastpath.py). :func:`advance_pose`
predicts the poses at which the loads are evaluated (mid-step sampling, ``solver.contact_sampling``).
"""

from __future__ import annotations

import math

import numpy as np

from contact.slots import NSLOT

from . import _prestep_nb
from .linearization import cross3, rail_velocities, spin_terms, spring_normals, spring_terms, stiffness_penetration
from .wheelrail import wheelset_resultants

__all__ = ["StepForces", "advance_pose", "mid_step_rates"]


def advance_pose(p, A, v, w, A_T, s, tau, fast: bool = False):
    """Poses predicted tau (s) ahead at constant velocities.

    p (n,3) m, A (n,3,3) body -> W, v (n,3) m/s, w (n,3) rad/s (W), A_T (n,3,3) track frames at the arc lengths
    s (n,) m. Returns p + tau v, exp(tau [w]x) A (Rodrigues: the exact rotation at constant omega_W) and
    s + tau xi_T . v (the arc length, to first order). ``fast``: one call of the compiled
    :func:`vehicle_mbs._prestep_nb.advance_pose` (this numpy composition is its reference). The contact keeps the
    step-start velocities: turning them with the track frame made the steady-curving bias of the net lateral
    force larger (10.9 % instead of 9.3 % at 0.5 ms in test_vehicle_dynamics' R = 1200 m curve)."""
    if fast:
        n = p.shape[0]
        p_c, A_c, s_c = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty(n)
        _prestep_nb.advance_pose(p, A, v, w, A_T, s, tau, p_c, A_c, s_c)
        return p_c, A_c, s_c
    th = w * tau
    ang = np.sqrt((th * th).sum(axis=1))
    k = th / np.where(ang > 0, ang, 1.0)[:, None]
    K = np.zeros((len(p), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    sn, cs = np.sin(ang)[:, None, None], np.cos(ang)[:, None, None]
    R = np.eye(3) + sn * K + (1 - cs) * (K @ K)
    return p + tau * v, R @ A, s + tau * (A_T[:, :, 0] * v).sum(axis=1)


def mid_step_rates(v, w, vw_prev):
    """The rates (v_e, w_e) (n,3) m/s, rad/s for :func:`advance_pose` with tau = h/2 that predict, from the
    step-start velocities v, w (n,3) (W) and those of the previous step's start ``vw_prev`` = (v, w) (None: no
    previous step, the constant-rate prediction), the mean position over the step and the mid-step orientation:
    with a = (v - v_prev) / h and alpha = (w - w_prev) / h, p + v h/2 + a h^2/6 (the mean of p + v t + a t^2/2
    over [0, h]) = p + (h/2) (v + a h/3), and the rotation by w h/2 + alpha h^2/8 = (h/2) (w + alpha h/4) (to
    second order the pose at t = h/2; on a wheelset spinning at w_s under a track yaw rate Omega the
    constant-rate rotation leaves the axle's direction off by Omega w_s h^2/8, and alpha h^2/6 would leave
    -Omega w_s h^2/24). The linearization springs are centred there: their mean force over the step, which the
    recorded frozen loads lack, was h^2 (a h^2/6 ~ 40 nm at 0.5 ms in R = 300 m, times ~1e9 N/m)."""
    if vw_prev is None:
        return v, w
    return v + (1.0 / 3.0) * (v - vw_prev[0]), w + 0.25 * (w - vw_prev[1])


class StepForces:
    """The frozen-load evaluation of one car: ``vehicle`` (VehicleParams), ``lin`` its
    :class:`~vehicle_mbs.linearization.ContactLinearization` (read at every call: step, caps, springs last sent),
    x_nom, h_nom (7,) m the nominal body positions along and heights above the track, c_lin (7,) N s/m and
    c_rot (7,3) N m s the settling dashpots."""

    def __init__(self, vehicle, lin, x_nom, h_nom, c_lin, c_rot):
        self.vehicle = vehicle
        self.lin = lin
        self.x_nom, self.h_nom = x_nom, h_nom
        self._c_lin, self._c_rot = c_lin, c_rot
        # constant inputs of the compiled kernel, built once
        bs = vehicle.bump_stop
        hs = vehicle.layout.secondary_height
        self._bs_car = np.array([[x_nom[ib], 0.0, hs - h_nom[0]] for ib in (1, 2)])
        self._bs_bogie = np.array([[0.0, 0.0, hs - h_nom[ib]] for ib in (1, 2)])
        self._prm = np.zeros(_prestep_nb.NPRM)
        self._prm[_prestep_nb.P_BSK] = bs.stiffness
        self._prm[_prestep_nb.P_BSC] = bs.clearance
        self._no_rail_v = np.zeros((4, NSLOT, 3))
        self._no_xi = np.zeros((4, 3))
        self._HERTZ_EXP = np.full((4, NSLOT), 1.5)  # a batch without n_exp: Hertz patches

    def terms(self, p, A, v, w, batch, rs, settling: bool, fast: bool, h_bias: float | None = None,
              xi_W: np.ndarray | None = None):
        """The frozen loads and linearization parameters of one step, without side effects.

        Returns FT (2,7,3): forces F = FT[0] N and torques T = FT[1] N m on the bodies (W, at the CGs: contact
        resultants, spring bias correction, bump stops, settling dashpots; the speed controller is added by the
        caller), upd (8,) bool and K_new (8,3,3) N/m spring stiffnesses to send,
        pts (8,3) m spring offsets, d (4,) N m s and om_rel (4,) rad/s spin dampers. ``fast``: one call of the
        compiled kernel :func:`vehicle_mbs._prestep_nb.prestep_forces`; else the numpy composition
        (:meth:`numpy`), the reference it is tested against. ``h_bias`` (s): the step of the springs' bias
        correction (default the integrator's; 0 with mid-step sampling, whose springs are centred mid-step).
        ``xi_W`` (4,3): the track tangents at the wheelsets, whose components the springs' normals lose
        (:func:`~vehicle_mbs.linearization.spring_normals`; not while settling, where the normal forces also make
        the resultants)."""
        hb = self.lin.dt if h_bias is None else h_bias
        fn = np.asarray(batch.f_normal_W, np.float64)
        if not fast:
            return self.numpy(p, A, v, w, batch, rs, settling, hb, fn if settling else spring_normals(fn, xi_W))
        lin = self.lin
        act = np.asarray(batch.active, dtype=bool)
        v_rail = rail_velocities(batch, rs)
        prm = self._prm
        prm[_prestep_nb.P_H] = hb
        prm[_prestep_nb.P_KCAP] = lin._k_cap
        prm[_prestep_nb.P_DCAP] = lin._d_cap
        prm[_prestep_nb.P_G] = lin._G
        prm[_prestep_nb.P_VMIN] = lin._v_min
        prm[_prestep_nb.P_R0] = lin.r0
        prm[_prestep_nb.P_SETTLE] = 1.0 if settling else 0.0
        prm[_prestep_nb.P_RAILV] = 0.0 if v_rail is None else 1.0
        prm[_prestep_nb.P_XI] = 0.0 if xi_W is None else 1.0  # the kernel drops fn's track-tangent components
        K_new = lin._K_set.copy()
        upd = np.empty(8, dtype=np.bool_)
        pts = np.empty((8, 3))
        d = np.empty(4)
        om_rel = np.empty(4)
        FT = np.empty((2, 7, 3))
        ne = getattr(batch, "n_exp", None)  # the conformal patches' load exponents (stiffness_penetration)
        f8 = np.float64  # any PointBatch-like (lists, float32) -> what the kernel is compiled for; no copy if so
        _prestep_nb.prestep_forces(
            p, A, v, w, act, np.asarray(batch.penetration, f8), self._HERTZ_EXP if ne is None else np.asarray(ne, f8),
            fn,
            np.asarray(batch.p_wheel_W, f8), self._no_rail_v if v_rail is None else v_rail, np.asarray(batch.a, f8),
            np.asarray(batch.b, f8), np.asarray(batch.rolling_radius, f8), np.asarray(batch.force_W, f8),
            np.asarray(batch.moment_W, f8), lin._marker_local2, lin._lg, lin._c11_tab, self._bs_car, self._bs_bogie,
            self._c_lin, self._c_rot, prm, K_new, upd, pts, d, om_rel, FT[0], FT[1],
            self._no_xi if xi_W is None else np.asarray(xi_W, f8))
        return FT, upd, K_new, pts, d, om_rel

    def numpy(self, p, A, v, w, batch, rs, settling: bool, h_bias: float, fn_spring: np.ndarray | None = None):
        """:meth:`terms` as the composition of the numpy functions (the reference of the kernel); ``fn_spring``
        (4,NSLOT,3) N the normal forces the springs use (default the batch's)."""
        lin = self.lin
        act = np.asarray(batch.active, dtype=bool)
        FT = np.zeros((2, 7, 3))
        F, T = FT[0], FT[1]
        Fw, Mw = wheelset_resultants(batch, p[3:], normal_only=settling)
        F[3:] += Fw
        T[3:] += Mw
        K_new, upd, pts, Fc, Tc = spring_terms(
            p, A, v, w, act, stiffness_penetration(batch),
            np.asarray(batch.f_normal_W, dtype=float) if fn_spring is None else fn_spring,
            np.asarray(batch.p_wheel_W, dtype=float), rail_velocities(batch, rs), lin._K_set, lin._marker_local2,
            h_bias, lin._k_cap)
        F[3:] += Fc
        T[3:] += Tc
        d, om_rel = spin_terms(A, v, w, act, np.asarray(batch.a, dtype=float), np.asarray(batch.b, dtype=float),
                               np.asarray(batch.rolling_radius, dtype=float), lin._G, lin._c11, lin._v_min, lin.r0,
                               lin._d_cap, settling)
        self.bump_stops(p, A, F, T)
        if settling:
            F -= self._c_lin[:, None] * v
            for i in range(7):
                T[i] -= A[i] @ (self._c_rot[i] * (A[i].T @ w[i]))
        return FT, upd, K_new, pts, d, om_rel

    def bump_stops(self, p, A, F, T) -> None:
        """Add the lateral bump-stop forces car body <-> bogies (stiffness beyond the clearance, along the car body's
        y axis) to F, T (7,3) N, N m at the CGs, for positions p (7,3) m and rotations A (7,3,3)."""
        bs = self.vehicle.bump_stop
        if bs.stiffness <= 0:
            return
        hs = self.vehicle.layout.secondary_height
        for ib in (1, 2):
            Pc = p[0] + A[0] @ np.array([self.x_nom[ib], 0.0, hs - self.h_nom[0]])
            Pb = p[ib] + A[ib] @ np.array([0.0, 0.0, hs - self.h_nom[ib]])
            ey = A[0][:, 1]
            d = float(ey @ (Pb - Pc))
            if abs(d) > bs.clearance:
                f = -bs.stiffness * (abs(d) - bs.clearance) * math.copysign(1.0, d) * ey
                F[ib] += f
                T[ib] += cross3(Pb - p[ib], f)
                F[0] -= f
                T[0] -= cross3(Pc - p[0], f)
