"""A single free wheelset rolling on the track (verification: Klingel's kinematic oscillation, contact checks).

One exudyn rigid body (rotation-vector node, explicit Lie-group RK) loaded by a constant vertical axle load and
the wheel-rail forces of :class:`vehicle_mbs.wheelrail.WheelRail` (the contact package by default), with the
same per-step contact linearization as the car (:mod:`vehicle_mbs.model`): a ground spring per wheel with the
tangent Hertz stiffness and a torsional damper about the axle with the spin-creep damping, both zero at the
step start. No suspension: lateral and yaw motion are governed by the creep forces alone, so at low speed the
wheelset follows Klingel's kinematic sine wave of wavelength L = 2 pi sqrt(r0 e / lambda).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .wheelrail import Kinematics

__all__ = ["FreeWheelsetResult", "run_free_wheelset"]


@dataclass(frozen=True)
class FreeWheelsetResult:
    """Time series: t (n,) s, s (n,) m centreline arc length, y (n,) m lateral offset (left +), yaw (n,) rad,
    spin (n,) rad/s, v (n,) m/s forward speed, n_active (n,) active contact points."""

    t: np.ndarray
    s: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    spin: np.ndarray
    v: np.ndarray
    n_active: np.ndarray


def run_free_wheelset(wheel_rail: Any, geometry: Any, *, mass: float, inertia: tuple[float, float, float],
                      r0: float, e_contact: float, speed: float, y0: float, axle_load: float, t_end: float,
                      s0: float = 5.0, dt: float = 5e-4, integrator: str = "RK44",
                      lateral_load: float = 0.0) -> FreeWheelsetResult:
    """Roll one wheelset from ``s0`` (m) at ``speed`` (m/s) with lateral offset ``y0`` (m) for ``t_end`` (s).

    ``axle_load`` (N): total downward load on the wheelset including its own weight (2 x static wheel load);
    ``e_contact`` (m): lateral position of the wheel axle points used for the contact springs;
    ``lateral_load`` (N): constant force on the axle along the track's lateral axis (left positive), e.g. to
    push the wheelset into flange contact."""
    import exudyn as exu
    from exudyn.itemInterface import (
        LoadForceVector,
        LoadTorqueVector,
        MarkerBodyRigid,
        ObjectGround,
        RigidBodySpringDamper,
        TorsionalSpringDamper,
        VLoadForceVector,
        VLoadTorqueVector,
        VRigidBodySpringDamper,
        VTorsionalSpringDamper,
    )
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    r_c, A_T = geometry.centreline(np.array([s0]))
    A0 = np.asarray(A_T[0])
    top = 0.5 * (geometry.rail(0, np.array([s0])).r_head_W[0] + geometry.rail(1, np.array([s0])).r_head_W[0])
    p0 = top + A0[:, 2] * r0 + A0[:, 1] * y0
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    d = mbs.CreateRigidBody(inertia=RigidBodyInertia(mass, np.diag(inertia)), referencePosition=list(p0),
                            referenceRotationMatrix=A0, initialVelocity=list(speed * A0[:, 0]),
                            initialAngularVelocity=list(speed / r0 * A0[:, 1]),
                            gravity=[0.0, 0.0, 0.0], nodeType=exu.NodeType.RotationRotationVector,
                            returnDict=True, show=False)
    node, body = d["nodeNumber"], d["bodyNumber"]
    ground = mbs.AddObject(ObjectGround())
    mg = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    mc = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    lf = mbs.AddLoad(LoadForceVector(markerNumber=mc, loadVector=[0.0, 0.0, 0.0], visualization=VLoadForceVector(
        show=False)))
    lt = mbs.AddLoad(LoadTorqueVector(markerNumber=mc, loadVector=[0.0, 0.0, 0.0],
                                      visualization=VLoadTorqueVector(show=False)))
    springs, locs = [], []
    for sigma in (1.0, -1.0):
        loc = [0.0, sigma * e_contact, 0.0]
        m1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=loc))
        springs.append(mbs.AddObject(RigidBodySpringDamper(
            markerNumbers=[mg, m1], stiffness=np.zeros((6, 6)).tolist(), damping=np.zeros((6, 6)).tolist(),
            useIntrinsicFormulation=False, visualization=VRigidBodySpringDamper(show=False))))
        locs.append(np.array(loc))
    R_axle = A0 @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    spin_d = mbs.AddObject(TorsionalSpringDamper(
        markerNumbers=[mg, mc], damping=0.0, rotationMarker0=R_axle.tolist(),
        rotationMarker1=[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
        visualization=VTorsionalSpringDamper(show=False)))
    O = exu.OutputVariableType
    state = {"s": float(s0)}
    rec: dict[str, list] = {k: [] for k in ("t", "s", "y", "yaw", "spin", "v", "n_active")}
    k_cap = 4.0 * mass / dt**2
    d_cap = 1.5 * inertia[1] / dt
    G, C11 = 8.0e10, 4.5
    K6 = np.zeros((6, 6))
    off = np.zeros(6)
    load = np.array([0.0, 0.0, -axle_load]) + lateral_load * A0[:, 1]

    def pre(mbs_, t_exu):
        p = np.asarray(mbs_.GetNodeOutput(node, O.Position))
        A = np.reshape(mbs_.GetNodeOutput(node, O.RotationMatrix), (3, 3))
        v = np.asarray(mbs_.GetNodeOutput(node, O.Velocity))
        w = np.asarray(mbs_.GetNodeOutput(node, O.AngularVelocity))
        rc, At = geometry.centreline(np.array([state["s"]]))
        state["s"] += float(At[0][:, 0] @ (p - rc[0]))
        rc, At = geometry.centreline(np.array([state["s"]]))
        At = At[0]
        b = wheel_rail.evaluate([Kinematics(p, A, v, w, state["s"])], None, t_exu)
        mbs_.SetLoadParameter(lf, "loadVector", np.asarray(b.force_W[0]) + load)
        mbs_.SetLoadParameter(lt, "loadVector", np.asarray(b.moment_W[0]))
        act = np.asarray(b.active[0], bool)
        N = np.linalg.norm(b.f_normal_W[0], axis=-1)
        pen = np.asarray(b.penetration[0])
        ok = act & (pen > 1e-9) & (N > 0)
        kk = np.where(ok, 1.5 * N / np.where(ok, pen, 1.0), 0.0)
        n = np.asarray(b.f_normal_W[0]) / np.where(N > 0, N, 1.0)[:, None]
        for side in (0, 1):
            Kw = sum(kk[j] * np.outer(n[j], n[j]) for j in (2 * side, 2 * side + 1))
            tr = float(np.trace(Kw))
            K6[:3, :3] = Kw * min(1.0, k_cap / max(tr, 1e-30))
            off[:3] = p + A @ locs[side]
            mbs_.SetObjectParameter(springs[side], "stiffness", K6)
            mbs_.SetObjectParameter(springs[side], "offset", off)
        a_s, b_s = np.asarray(b.a[0]), np.asarray(b.b[0])
        rr = np.where(act, np.asarray(b.rolling_radius[0]), r0)
        V = max(abs(float(v @ At[:, 0])), 0.1)
        dd = float(np.sum(np.where(act, G * a_s * b_s * C11 * rr**2, 0.0))) / V
        axle = At[:, 1]
        mbs_.SetObjectParameter(spin_d, "damping", min(dd, d_cap))
        mbs_.SetObjectParameter(spin_d, "velocityOffset", float(w @ axle))
        yaw = math.atan2(-(A[:, 1] @ At[:, 0]), A[:, 1] @ At[:, 1])
        for key, val in (("t", t_exu - dt), ("s", state["s"]), ("y", float((p - rc[0]) @ At[:, 1])), ("yaw", yaw),
                         ("spin", float(w @ A[:, 1])), ("v", float(v @ At[:, 0])), ("n_active", int(act.sum()))):
            rec[key].append(val)
        return True

    mbs.SetPreStepUserFunction(pre)
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps = int(round(t_end / dt))
    ti.endTime = ti.numberOfSteps * dt
    ti.verboseMode = 0
    ti.explicit.useLieGroupIntegration = True
    ti.explicit.computeEndOfStepAccelerations = False
    ss.solutionSettings.writeSolutionToFile = False
    ss.displayStatistics = False
    ss.displayComputationTime = False
    exu.SolveDynamic(mbs, ss, solverType=getattr(exu.DynamicSolverType, integrator))
    return FreeWheelsetResult(**{k: np.asarray(v) for k, v in rec.items()})
