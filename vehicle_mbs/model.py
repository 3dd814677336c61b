"""The exudyn multibody model of the two-bogie car: 7 rigid bodies, primary and secondary suspension.

Bodies live in world coordinates with rotation-vector nodes (``NodeType.RotationRotationVector``) integrated by
exudyn's explicit Lie-group integrators: no Euler-angle singularity however far the heading turns (the case
study turns by -48 deg then +59 deg; wheelsets spin without bound).

Suspension elements are ``RigidBodySpringDamper`` connectors (intrinsic formulation) whose markers are fixed
to the bodies: their stiffness acts in the bodies' own frames, so a primary kx != ky stays longitudinal /
lateral in any curve. Per axlebox a primary spring-damper (kx, ky, kz, cx, cy, cz) between bogie and wheelset
at the axle height; per side of each bogie a secondary spring-damper (kx, ky, kz, cx, lateral damper, cz)
between car body and bogie at ``secondary_height``; per bogie a roll spring (anti-roll bar) between car body
and bogie. Spring offsets are preloaded so the nominal layout on level straight track is in static equilibrium
under gravity: primary F = (M_c + 2 M_b) g / 8 per axlebox, secondary F = M_c g / 4 per side.

Contact stiffness under a frozen (zero-order hold) force is unstable: for x'' = -w^2 x_n the one-step map has
determinant 1 + (h w)^2 / 2 > 1. The Hertz contact (~1e9 N/m per wheel, ~180 Hz wheelset bounce and roll, flange
contact laterally) is therefore linearized every step: per wheel a ``RigidBodySpringDamper`` from the ground to
the wheel's axle point with the tangent stiffness K_c = sum_i (1.5 N_i / delta_i) n_i n_i^T (world frame) and an
offset equal to the point's position where the frozen forces were evaluated (the step start, or with the
default ``solver.contact_sampling = "midpoint"`` the position predicted for the middle of the step), so it adds
-K_c (x - x_ref) inside the step; the frozen part that remains is only the (small) change of K_c over the step.
Likewise the longitudinal creep on the wheel spin (relaxation rate 2 f11 r0^2 / (V Iyy) ~ 2000 1/s at 60 km/h)
gets a torsional damper bogie -> wheelset about the axle with d = sum f11 r^2 / V (f11 = G a b C11, Kalker at
full adhesion, an upper bound of the tangent, which keeps the remainder stable) and a velocity offset equal to
the spin rate at the step start.

Forces computed in Python (wheel-rail contact, lateral bump stops, speed controller, settling dashpots) enter
through one ``LoadForceVector`` and one ``LoadTorqueVector`` per body (world frame, at the CG), set once per
step by the pre-step user function (frozen over the step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import VehicleParams

__all__ = ["BODY_NAMES", "BuiltModel", "nominal_layout", "build_model", "GRAVITY"]

GRAVITY = 9.81
#: body order everywhere: 0 car body, 1 front bogie, 2 rear bogie, 3..6 wheelsets front to rear
BODY_NAMES = ("car_body", "bogie_front", "bogie_rear", "wheelset_1", "wheelset_2", "wheelset_3", "wheelset_4")


def nominal_layout(v: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal offsets from the car body centre (m) (7,) and CG heights above rail (m) (7,) of the bodies."""
    a, b = v.layout.bogie_semi_spacing, v.layout.semi_wheelbase
    x = np.array([0.0, a, -a, a + b, a - b, -a + b, -a - b])
    r0 = v.wheelset.wheel_radius
    h = np.array([v.car_body.cg_height, v.bogie.cg_height, v.bogie.cg_height, r0, r0, r0, r0])
    return x, h


@dataclass
class BuiltModel:
    """Handles into the exudyn system (all indices are exudyn indices)."""

    SC: object
    mbs: object
    nodes: list
    bodies: list
    ode2_index: np.ndarray      # (7, 6) indices into the ODE2 coordinate vector per node
    load_force: list
    load_torque: list
    masses: np.ndarray          # (7,) kg
    inertias: np.ndarray        # (7, 3) kg m^2 principal
    contact_springs: list       # (8,) linearized contact springs, wheel w = 2 * wheelset + side
    contact_marker_local: np.ndarray  # (8, 3) m, their points on the wheelset (on the axle axis)
    spin_dampers: list          # (4,) torsional dampers bogie -> wheelset about the axle (spin creep)
    holds: list                 # (4,) settling holds ground -> wheelset (track x, y, yaw), off while running


def _spring_offset_for_force(F_local: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Offset (6,) such that the connector pushes marker 1 with +F_local at zero relative displacement.

    exudyn's RigidBodySpringDamper: force on marker 1 = -K (d - offset) in the joint frame, d = relative
    displacement of marker 1 w.r.t. marker 0 -> at d = 0 the force on marker 1 is K offset.
    """
    off = np.zeros(6)
    for i in range(3):
        if K[i, i] > 0:
            off[i] = F_local[i] / K[i, i]
    return off


def build_model(v: VehicleParams, positions: np.ndarray, rotations: np.ndarray, *, gravity: float = GRAVITY,
                preload_sign: float = 1.0) -> BuiltModel:
    """Build the system with body CGs at ``positions`` (7,3) m and orientations ``rotations`` (7,3,3) (W).

    The suspension markers are placed where the nominal layout puts them in each body's own frame, so the
    model is exactly in equilibrium when the bodies are in the nominal layout on a level straight track.
    """
    import exudyn as exu
    from exudyn.itemInterface import (
        LoadForceVector,
        LoadTorqueVector,
        MarkerBodyRigid,
        RigidBodySpringDamper,
        VLoadForceVector,
        VLoadTorqueVector,
        VRigidBodySpringDamper,
    )
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    x_nom, h_nom = nominal_layout(v)
    par = [v.car_body, v.bogie, v.bogie] + [v.wheelset] * 4
    masses = np.array([p.mass for p in par])
    inertias = np.array([[p.Ixx, p.Iyy, p.Izz] for p in par])
    nodes, bodies = [], []
    for i in range(7):
        d = mbs.CreateRigidBody(
            inertia=RigidBodyInertia(masses[i], np.diag(inertias[i])),
            referencePosition=list(positions[i]), referenceRotationMatrix=np.asarray(rotations[i]),
            gravity=[0.0, 0.0, -gravity], nodeType=exu.NodeType.RotationRotationVector, returnDict=True,
            show=False)
        nodes.append(d["nodeNumber"])
        bodies.append(d["bodyNumber"])

    def marker(i: int, local) -> object:
        return mbs.AddMarker(MarkerBodyRigid(bodyNumber=bodies[i], localPosition=[float(c) for c in local]))

    g = gravity
    # primary: marker 0 on the bogie, marker 1 on the wheelset on its axle axis, at axle height. The force acts
    # in the bogie (marker 0) frame: NOT the intrinsic mid-frame, which would turn with half the wheel spin.
    pr = v.primary
    Kp = np.diag([pr.kx, pr.ky, pr.kz, 0.0, 0.0, 0.0])
    Dp = np.diag([pr.cx, pr.cy, pr.cz, 0.0, 0.0, 0.0])
    F_prim = (v.car_body.mass + 2 * v.bogie.mass) * g / 8.0
    off_p = _spring_offset_for_force(np.array([0.0, 0.0, -preload_sign * F_prim]), Kp)
    yp = v.layout.primary_lateral_semi_spacing
    for w in range(4):
        iw, ib = 3 + w, 1 + w // 2
        for y in (yp, -yp):
            m0 = marker(ib, [x_nom[iw] - x_nom[ib], y, h_nom[iw] - h_nom[ib]])
            m1 = marker(iw, [0.0, y, 0.0])
            mbs.AddObject(RigidBodySpringDamper(markerNumbers=[m0, m1], stiffness=Kp.tolist(), damping=Dp.tolist(),
                                                offset=off_p.tolist(), useIntrinsicFormulation=False,
                                                visualization=VRigidBodySpringDamper(show=False)))
    # secondary per side: marker 0 on the car body, marker 1 on the bogie, at secondary height
    se = v.secondary
    Ks = np.diag([se.kx, se.ky, se.kz, 0.0, 0.0, 0.0])
    Ds = np.diag([se.cx, se.lateral_damper, se.cz, 0.0, 0.0, 0.0])
    F_sec = v.car_body.mass * g / 4.0
    off_s = _spring_offset_for_force(np.array([0.0, 0.0, -preload_sign * F_sec]), Ks)
    ys, hs = v.layout.secondary_lateral_semi_spacing, v.layout.secondary_height
    for ib in (1, 2):
        for y in (ys, -ys):
            m0 = marker(0, [x_nom[ib], y, hs - h_nom[0]])
            m1 = marker(ib, [0.0, y, hs - h_nom[ib]])
            mbs.AddObject(RigidBodySpringDamper(markerNumbers=[m0, m1], stiffness=Ks.tolist(), damping=Ds.tolist(),
                                                offset=off_s.tolist(), useIntrinsicFormulation=True,
                                                visualization=VRigidBodySpringDamper(show=False)))
        if se.anti_roll > 0:
            Kr = np.zeros((6, 6))
            Kr[3, 3] = se.anti_roll
            m0 = marker(0, [x_nom[ib], 0.0, hs - h_nom[0]])
            m1 = marker(ib, [0.0, 0.0, hs - h_nom[ib]])
            mbs.AddObject(RigidBodySpringDamper(markerNumbers=[m0, m1], stiffness=Kr.tolist(),
                                                damping=np.zeros((6, 6)).tolist(), useIntrinsicFormulation=True,
                                                visualization=VRigidBodySpringDamper(show=False)))
    # contact linearization springs, one per wheel (see module doc): ground -> wheel axle point; stiffness and
    # offset are set every step so that they add -K_c (x - x_n) within the step and nothing at its start
    from exudyn.itemInterface import ObjectGround

    ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    mg = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    e_c = 0.5 * v.wheelset.flange_back_spacing + 0.070
    contact_springs, contact_markers_local = [], []
    for w in range(4):
        for sigma in (1.0, -1.0):
            loc = [0.0, sigma * e_c, 0.0]
            m1 = marker(3 + w, loc)
            contact_springs.append(mbs.AddObject(RigidBodySpringDamper(
                markerNumbers=[mg, m1], stiffness=np.zeros((6, 6)).tolist(), damping=np.zeros((6, 6)).tolist(),
                offset=[0.0] * 6, useIntrinsicFormulation=False, visualization=VRigidBodySpringDamper(show=False))))
            contact_markers_local.append(loc)
    # spin creep linearization, one per wheelset: torsional damper bogie -> wheelset about the axle (joint z =
    # body y); damping d = sum f11 r^2 / V and velocityOffset = the relative spin rate at the step start
    from exudyn.itemInterface import TorsionalSpringDamper, VTorsionalSpringDamper

    R_axle = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]  # joint (x, y, z) = body (x, -z, y)
    spin_dampers = []
    for w in range(4):
        iw, ib = 3 + w, 1 + w // 2
        m0 = marker(ib, [x_nom[iw] - x_nom[ib], 0.0, h_nom[iw] - h_nom[ib]])
        m1 = marker(iw, [0.0, 0.0, 0.0])
        spin_dampers.append(mbs.AddObject(TorsionalSpringDamper(
            markerNumbers=[m0, m1], stiffness=0.0, damping=0.0, rotationMarker0=R_axle, rotationMarker1=R_axle,
            visualization=VTorsionalSpringDamper(show=False))))
    # settling holds, one per wheelset: ground -> wheelset centre, stiff in track-frame x, y and yaw at the
    # placed position (static friction holds a car standing in a curve); switched off when the run starts
    holds = []
    k_hold, k_yaw = 1.0e8, 1.0e7
    for w in range(4):
        iw = 3 + w
        A0 = np.asarray(rotations[iw], dtype=float)
        m1 = marker(iw, [0.0, 0.0, 0.0])
        K = np.diag([k_hold, k_hold, 0.0, 0.0, 0.0, k_yaw])
        D = np.diag([2 * np.sqrt(k_hold * masses[iw])] * 2 + [0.0, 0.0, 0.0, 2 * np.sqrt(k_yaw * inertias[iw, 2])])
        off = np.zeros(6)
        off[:3] = A0.T @ np.asarray(positions[iw], dtype=float)
        holds.append(mbs.AddObject(RigidBodySpringDamper(
            markerNumbers=[mg, m1], stiffness=K.tolist(), damping=D.tolist(), offset=off.tolist(),
            rotationMarker0=A0.tolist(), useIntrinsicFormulation=False,
            visualization=VRigidBodySpringDamper(show=False))))
    load_force, load_torque = [], []
    for i in range(7):
        m = marker(i, [0.0, 0.0, 0.0])
        load_force.append(mbs.AddLoad(LoadForceVector(markerNumber=m, loadVector=[0.0, 0.0, 0.0],
                                                      visualization=VLoadForceVector(show=False))))
        load_torque.append(mbs.AddLoad(LoadTorqueVector(markerNumber=m, loadVector=[0.0, 0.0, 0.0],
                                                        visualization=VLoadTorqueVector(show=False))))
    mbs.Assemble()
    idx = np.array([mbs.GetNodeODE2Index(n) for n in nodes])
    ode2_index = idx[:, None] + np.arange(6)[None, :]
    return BuiltModel(SC, mbs, nodes, bodies, ode2_index, load_force, load_torque, masses, inertias,
                      contact_springs, np.array(contact_markers_local), spin_dampers, holds)
