"""``VehicleSimulation``: the car on a track, macro-step friendly (settle, advance, checkpoint, restore).

Time stepping: exudyn explicit Lie-group Runge-Kutta (``solver.integrator``, default RK44) with a fixed step
``dt``. Wheel-rail contact, bump stops, the speed controller and the settling dashpots are evaluated once per
step in the pre-step user function and held constant over the step (zero-order hold); the stiff parts are
linearized inside the step (:mod:`vehicle_mbs.linearization`). Where the loads are evaluated
(``solver.contact_sampling``): by default ("midpoint") at the pose predicted for the middle of the step from the
step-start velocities and the last step's accelerations, the step's mean position p + v h/2 + a h^2/6 and the
rotation by omega h/2 + alpha h^2/8 (:func:`vehicle_mbs.step_forces.mid_step_rates`,
:func:`~vehicle_mbs.step_forces.advance_pose`; the loads themselves: :class:`vehicle_mbs.step_forces.StepForces`),
with the linearization springs centred there, so that what they add over the step averages to ~zero and the
recorded frozen loads are the applied forces (tests/test_vehicle_momentum.py); sampled at the step start
("start", the earlier scheme) the frozen loads lag the motion by h/2. Stability of that explicit coupling: the
stiffest contact modes are the Hertz vertical mode of a wheelset (~180 Hz, h omega < 2 needs h < 1.7 ms) and the
longitudinal creep relaxation of the wheel spin,
lambda = (2 f11 / V) (r0^2 / Iyy + 1 / m_ws) ~ 2500 1/s at 60 km/h (h lambda < 2 needs h < 0.8 ms). Accuracy is
stricter where the flange is in contact: at the conformal S1002/UIC60 flange root the contact angle changes fast
with the wheelset's motion, and an h/2 lag of the contact normal acts as a negative damping of order
k_geo h / 2 there: with start sampling, steps of 0.25-0.5 ms drive a ~180 Hz roll oscillation of the leading
wheelset in the R = 300 m curves and even 0.1 ms overshoots the wheel-load peaks; midpoint sampling removes the
lag. The default dt = 0.5 ms is what the accuracy study of benchmarks/bench_vehicle.py (transition and curve)
justifies for flange contact with the conformal contact model (the rigid-point Hertz model needs 0.1 ms; the
figures: README "Known limitations", benchmarks/README.md).

Speed: a PI controller pushes the car body along the track tangent at its arc length,
F = M_tot (k_p e + k_i int e dt) + M_tot g sin(grade), e = V_ref - xi_c . v_cb (feed-forward for the grade).

Per-step work in Python: exudyn's two coordinate vectors and seven rotation matrices are read (bit for bit the
per-node outputs, :meth:`VehicleSimulation.read_states`), one compiled call turns them into the body states, the
centreline arc lengths and the mid-step poses (:func:`vehicle_mbs._prestep_nb.step_state`, with the mid-step
rates), the contact package is called on stacked arrays, one compiled call gives every frozen load and
linearization parameter (:func:`vehicle_mbs._prestep_nb.prestep_forces`, with the springs' track-tangent
projection), one more the stiffnesses to send as the track turns (:func:`vehicle_mbs._prestep_nb.project_springs`),
exudyn gets only the loads and damping values that changed, and one compiled call adds the step to the open
record's running sums (:class:`vehicle_mbs.outputs.IntervalAccumulator`). ``benchmarks/bench_vehicle.py --split``
prints the CPU time of each of these parts (figures: benchmarks/README.md).
With ``fast_forces = False`` or ``RAILCOSIM_NUMBA=0`` the numpy composition runs instead
(bit for bit the arithmetic of the earlier per-op code; the kernels agree with it to round-off, the states and
records bit for bit). What is left per step besides exudyn's integration and the contact are those exudyn calls
(~35 per step: 2 coordinate reads, 7 rotation matrices, 8 spring offsets, 4 + 4 spin-damper values, ~9 load
vectors) and the Python glue between them; settling runs the same path (without the mid-step poses and records).
tests/test_vehicle_fastpath.py, test_vehicle_step_state.py and test_vehicle_records_nb.py check all of this.

Records (:attr:`VehicleSimulation.recorder`, :meth:`VehicleSimulation.results`): one per ``solver.record_every``
steps, holding the MEAN of the contact points and wheel loads over those steps and the body states at the first
of them (the recording rule of :mod:`vehicle_mbs.outputs`; sampling one step in N aliased the contact switching).

Start from static equilibrium (:meth:`VehicleSimulation.settle`): the car is placed in its nominal layout on
the track at ``run.s_start`` (suspension preloaded for that layout), then integrated at zero speed with normal
contact forces only (creep forces are undefined at rest), the wheelsets held in track-frame x, y and yaw at
their placed positions by stiff ground springs (what static friction does for a car standing in a curve), and
world-fixed dashpots on every body (damping ratio ``settle_damping_ratio`` at 1 Hz) until the bodies are at rest; then
every body gets the running speed along
the track, the wheelsets spin at V / r0, the dashpots are removed and the run clock starts at t = 0.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from contact.slots import NPATCH, NSLOT

from . import _prestep_nb
from .config import VehicleConfig, validate_against_track
from .linearization import Centreline, ContactLinearization, check_step_size
from .model import GRAVITY, build_model, nominal_layout
from .outputs import (
    BODY_DTYPE,
    IntervalAccumulator,
    Recorder,
    StepOutput,
    interval_means,
    points_to_records,
    rail_loads,
)
from .step_forces import StepForces, advance_pose, mid_step_rates
from .track import RigidTrack
from .wheelrail import Kinematics

__all__ = ["VehicleSimulation", "Derailment", "Checkpoint", "check_step_size", "advance_pose"]


class Derailment(RuntimeError):
    """The run was stopped because a wheel derailed; ``info`` says which wheel, when, where and why."""

    def __init__(self, message: str, info: dict):
        super().__init__(message)
        self.info = info


@dataclass(frozen=True)
class Checkpoint:
    """Everything needed to continue exactly from a point in time (deep copies)."""

    system_state: list
    t_exu: float
    mode: str
    s: np.ndarray
    ctrl_integral: float
    wheel_rail_state: Any
    timers: np.ndarray
    n_records: int
    step: int
    t_offset: float
    K_set: np.ndarray
    pending: tuple = ()  # the open recording interval: (head, steps, running sums) of VehicleSimulation
    vw_prev: tuple | None = None  # body velocities (v, w) at the last step's start (the mid-step prediction)


class VehicleSimulation:
    """The car on ``geometry`` in ``track_mode`` (default :class:`RigidTrack`).

    ``wheel_rail`` defaults to the ``contact`` package (:func:`vehicle_mbs.wheelrail.make_wheel_rail`).
    Bad input raises ``ConfigError`` before anything is built.
    """

    def __init__(self, config: VehicleConfig, geometry: Any, track_mode: Any = None, wheel_rail: Any = None):
        validate_against_track(config, geometry)
        check_step_size(config)
        self.config = config
        self.vehicle = v = config.vehicle
        self.geometry = geometry
        self.track = track_mode if track_mode is not None else RigidTrack(geometry)
        if wheel_rail is None:
            from .wheelrail import make_wheel_rail

            wheel_rail = make_wheel_rail(v, geometry, config.contact)
        self.wheel_rail = wheel_rail
        sp = config.solver
        self.dt = sp.dt
        self.speed_ref = config.run.speed
        self._cl = Centreline(geometry)
        self.x_nom, self.h_nom = nominal_layout(v)
        self.s = config.run.s_start + self.x_nom
        pos, rot = self._placement(self.s)
        self.m = build_model(v, pos, rot)
        self.M_total = v.total_mass
        m, I = self.m.masses, self.m.inertias
        w_s = 2 * math.pi * 1.0
        self._c_lin = 2 * sp.settle_damping_ratio * m * w_s
        self._c_rot = 2 * sp.settle_damping_ratio * I * w_s
        self.yq_limit = sp.derailment.yq_limit or v.nadal_limit
        self.mode = "settle"
        self.settled = False
        self.ctrl_integral = 0.0
        self.t_exu = 0.0
        self.t_offset = 0.0
        self.step = 0
        self._timers = np.zeros((2, 8))  # contact-loss time, Y/Q-over-limit time per wheel (s)
        self.recorder = Recorder()
        self.derailment: Derailment | None = None
        self.last: StepOutput | None = None
        self._last_batch: Any = None
        # the open recording interval (outputs.py "Recording rule"): the body sample at its start and the per-step
        # (contact batch, track frames at the wheelsets) seen so far (references: neither is modified later)
        self._rec_head: tuple | None = None
        self._rec_steps: list = []
        self._rec_acc = IntervalAccumulator()  # the same interval as running sums (fast path)
        self._vw_prev: tuple | None = None  # (v, w) (7,3) at the last step's start (mid-step prediction)
        self._step_callback: Callable | None = None
        self.timing = {"contact": 0.0, "prestep": 0.0, "total": 0.0, "steps": 0}
        # the step of the phase: settling (quasi-static) may take a larger one than the run
        self._h_settle = max(self.dt, sp.settle_dt)
        self._h = self._h_settle
        self.lin = ContactLinearization(self.m, config, self._h)
        #: the frozen loads of a step (contact resultants, spring bias correction, bump stops, settling dashpots)
        self.forces = StepForces(v, self.lin, self.x_nom, self.h_nom, self._c_lin, self._c_rot)
        #: use the compiled force kernel and centreline lookup (False: the numpy composition, the reference; the
        #: two agree to round-off, tested to 1e-12 relative per evaluation)
        self.fast_forces = _prestep_nb.AVAILABLE
        self._init_solver()
        mbs = self.m.mbs
        # node reference positions (m): GetNodeOutput(Position) of the rotation-vector nodes is reference +
        # ODE2 coordinates, so reading the coordinate vector once per step gives the same numbers
        self._ref_pos = np.array([np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), dtype=float)[:3]
                                  for n in self.m.nodes])
        self._i_pos = self.m.ode2_index[:, :3].copy()
        self._i_rot = self.m.ode2_index[:, 3:].copy()
        self._ode2_blocks = (mbs.systemData.ODE2Size() == 42
                             and np.array_equal(self.m.ode2_index, np.arange(42).reshape(7, 6)))
        self._loads_set = np.full((2, 7, 3), np.nan)  # load vectors last sent to exudyn (NaN: unknown)
        self._wr_arrays = hasattr(self.wheel_rail, "evaluate_arrays")
        #: evaluate the frozen loads at the predicted mid-step pose (solver.contact_sampling = "midpoint")
        self.midpoint = sp.contact_sampling == "midpoint"

    # ------------------------------------------------------------------ placement
    def _placement(self, s: np.ndarray):
        """Body CG positions (7,3) and rotations (7,3,3) of the nominal layout on the track at arc lengths s.

        Wheelsets sit on the track at their s (frame = track frame); each bogie on the chord of its two wheelsets
        and the car body on the chord of the two bogie centres (what a rigid frame does in a curve), at their CG
        heights along the mean track normal. This leaves only small residuals for the settling phase."""
        g = self.geometry
        _, A_T = g.centreline(s)
        A_T = np.asarray(A_T)
        top = 0.5 * (np.asarray(g.rail(0, s).r_head_W) + np.asarray(g.rail(1, s).r_head_W))
        base = top.copy()
        zeta = A_T[:, :, 2].copy()
        rot = A_T.copy()
        base[1], base[2] = 0.5 * (top[3] + top[4]), 0.5 * (top[5] + top[6])
        zeta[1], zeta[2] = 0.5 * (zeta[3] + zeta[4]), 0.5 * (zeta[5] + zeta[6])
        chords = {1: top[3] - top[4], 2: top[5] - top[6]}
        base[0] = 0.5 * (base[1] + base[2])
        zeta[0] = 0.5 * (zeta[1] + zeta[2])
        chords[0] = base[1] - base[2]
        for i, c in chords.items():
            x = c / np.linalg.norm(c)
            y = np.cross(zeta[i], x)
            y /= np.linalg.norm(y)
            z = np.cross(x, y)
            zeta[i] = z
            rot[i] = np.column_stack([x, y, z])
        pos = base + zeta * self.h_nom[:, None]
        return pos, rot

    # ------------------------------------------------------------------ exudyn solver
    def _init_solver(self) -> None:
        import exudyn as exu

        self._exu = exu
        mbs = self.m.mbs
        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.verboseMode = 0
        ti.startTime = 0.0
        ti.endTime = self.dt
        ti.numberOfSteps = 1
        ti.explicit.useLieGroupIntegration = True
        ti.explicit.computeEndOfStepAccelerations = False
        ss.solutionSettings.writeSolutionToFile = False
        ss.solutionSettings.writeInitialValues = False
        ss.displayComputationTime = False
        ss.displayStatistics = False
        ti.solverType = getattr(exu.DynamicSolverType, self.config.solver.integrator)
        self.ss = ss
        mbs.SetPreStepUserFunction(self._prestep)
        self.solver = exu.MainSolverExplicit()
        self.solver.InitializeSolver(mbs, ss)
        O = exu.OutputVariableType
        self._ov = (O.Position, O.RotationMatrix, O.Velocity, O.AngularVelocity)

    def _solve_steps(self, n: int) -> None:
        if n <= 0:
            return
        mbs, ss = self.m.mbs, self.ss
        ti = ss.timeIntegration
        ti.startTime = self.t_exu
        ti.endTime = self.t_exu + n * self._h
        ti.numberOfSteps = n
        self.solver.InitializeSolverInitialConditions(mbs, ss)
        self.solver.SolveSteps(mbs, ss)
        state = mbs.systemData.GetSystemState()
        mbs.systemData.SetSystemState(systemStateList=state, configuration=self._exu.ConfigurationType.Initial)
        done = self.step_count_since(n)
        self.t_exu = ti.startTime + done * self._h

    def step_count_since(self, n: int) -> int:
        """Steps done in the last solve (fewer than n if a derailment stopped it)."""
        return n if self.derailment is None else max(0, self._steps_in_solve)

    # ------------------------------------------------------------------ state access
    def read_states(self):
        """Body states now: p (7,3) m, A (7,3,3), v (7,3) m/s, omega (7,3) rad/s (all W).

        The same numbers as :meth:`read_states_nodes` (per-node outputs, 28 calls) from 2 coordinate-vector
        reads and 7 rotation matrices: for exudyn's rotation-vector nodes p = reference + q, v = q_t, and the
        ODE2 velocities of the rotation are the body-frame angular velocity, omega_W = A omega_local, summed
        in exudyn's order (tests/test_vehicle_fastpath.py checks bitwise equality)."""
        mbs = self.m.mbs
        sd = mbs.systemData
        cur = self._exu.ConfigurationType.Current
        q = sd.GetODE2Coordinates(cur)  # positional: pybind's keyword matching costs ~2 us per call
        qt = sd.GetODE2Coordinates_t(cur)
        R = self._ov[1]
        A = np.concatenate([mbs.GetNodeOutput(n, R) for n in self.m.nodes]).reshape(7, 3, 3)
        if self._ode2_blocks:  # node i owns coordinates 6 i ... 6 i + 5: views instead of gathers
            q6, qt6 = q.reshape(7, 6), qt.reshape(7, 6)
            p = self._ref_pos + q6[:, :3]
            v = qt6[:, :3]
            wl = qt6[:, 3:]
        else:
            p = self._ref_pos + q[self._i_pos]
            v = qt[self._i_pos]
            wl = qt[self._i_rot]
        w = A[:, :, 0] * wl[:, 0, None] + A[:, :, 1] * wl[:, 1, None] + A[:, :, 2] * wl[:, 2, None]
        return p, A, v, w

    def read_states_nodes(self):
        """:meth:`read_states` from exudyn's per-node outputs (the reference)."""
        mbs = self.m.mbs
        P, R, V, W = self._ov
        p = np.empty((7, 3))
        A = np.empty((7, 3, 3))
        v = np.empty((7, 3))
        w = np.empty((7, 3))
        for i, n in enumerate(self.m.nodes):
            p[i] = mbs.GetNodeOutput(n, P)
            A[i] = np.reshape(mbs.GetNodeOutput(n, R), (3, 3))
            v[i] = mbs.GetNodeOutput(n, V)
            w[i] = mbs.GetNodeOutput(n, W)
        return p, A, v, w

    def _step_state(self, tau: float, vw_prev: tuple | None = None):
        """:meth:`read_states`, :meth:`_update_s` and :func:`advance_pose` (for tau > 0 s) in one compiled call
        (:func:`vehicle_mbs._prestep_nb.step_state`, the same arithmetic): returns p, A, v, w, A_T (the track
        frames at the old s) and the poses p_c, A_c, s_c at which the loads are evaluated; updates :attr:`s`.
        ``vw_prev``: the body velocities (v, w) (7,3) at the last step's start: the poses are then predicted with
        :func:`mid_step_rates` (else with the constant rates v, w)."""
        mbs = self.m.mbs
        sd = mbs.systemData
        cur = self._exu.ConfigurationType.Current
        q = sd.GetODE2Coordinates(cur)
        qt = sd.GetODE2Coordinates_t(cur)
        R = self._ov[1]
        A_flat = np.concatenate([mbs.GetNodeOutput(n, R) for n in self.m.nodes])
        e = np.empty
        p, A, v, w, r_T, A_T = e((7, 3)), e((7, 3, 3)), e((7, 3)), e((7, 3)), e((7, 3)), e((7, 3, 3))
        s_new, p_c, A_c, s_c = e(7), e((7, 3)), e((7, 3, 3)), e(7)
        cl = self._cl
        _prestep_nb.step_state(q, qt, A_flat, self._ref_pos, self._i_pos, self._i_rot, self.s, cl.lo, 1.0 / cl.ds,
                               cl.n_max, cl.r, cl.A, cl.dr, cl.dA, tau, p, A, v, w, r_T, A_T, s_new, p_c, A_c, s_c,
                               *(vw_prev if vw_prev is not None else (v, w)), 0.0 if vw_prev is None else 1.0)
        self.s = s_new
        return p, A, v, w, A_T, p_c, A_c, s_c

    def _update_s(self, p: np.ndarray):
        """One Newton step of the projection of the CGs on the centreline; returns r_c, A_T at the old s (the
        bodies move ~1 cm per step, the frames change by < 1e-4 rad over that)."""
        cl = self._cl
        if self.fast_forces:  # the same arithmetic in one compiled call (vehicle_mbs._prestep_nb)
            n = self.s.shape[0]
            r, A, s_new = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty(n)
            _prestep_nb.centreline_update(self.s, p, cl.lo, 1.0 / cl.ds, cl.n_max, cl.r, cl.A, cl.dr, cl.dA, r, A,
                                          s_new)
            self.s = s_new
            return r, A
        r, A = cl(self.s)
        self.s = self.s + np.einsum("ni,ni->n", A[:, :, 0], p - r)
        return r, A

    @property
    def t(self) -> float:
        """Run time (s) since the end of settling (negative during settling)."""
        return self.t_exu - self.t_offset

    # ------------------------------------------------------------------ forces per step
    def _prestep(self, mbs, t_exudyn: float) -> bool:
        import time

        t0 = time.perf_counter()
        # exudyn passes the time at the END of the step about to be taken; the state is the one at its start
        t = t_exudyn - self._h
        settling = self.mode == "settle"
        # the loads frozen over the step [t, t + h] are evaluated at the pose predicted for its middle (solver.
        # contact_sampling = "midpoint"): sampled at the step start they lag the motion by h / 2, which acts as
        # a negative damping of the stiff flange-contact geometry (module docstring)
        mid = self.midpoint and not settling
        tau = 0.5 * self._h if mid else 0.0
        # with the accelerations of the last step (mid): the mean position and the mid-step orientation, where the
        # linearization springs centred there add ~nothing to the frozen loads on average (mid_step_rates)
        if self.fast_forces:  # states, centreline and mid-step poses in one compiled call
            p, A, v, w, A_T, p_c, A_c, s_c = self._step_state(tau, self._vw_prev if mid else None)
            if mid:
                self._vw_prev = (v, w)  # fresh arrays of this step, never modified
        else:
            p, A, v, w = self.read_states()
            _, A_T = self._update_s(p)
            p_c, A_c, s_c = advance_pose(p, A, v, w, A_T, self.s, tau) if mid else (p, A, self.s)
            if mid:
                if self._vw_prev is not None:
                    v_e, w_e = mid_step_rates(v, w, self._vw_prev)
                    p_c, A_c, s_c = advance_pose(p, A, v_e, w_e, A_T, self.s, tau)
                self._vw_prev = (v.copy(), w.copy())
        # the track mode is asked while settling too, for the rail as it is at the start of the run (t = 0): a
        # FlexibleTrack provider holding the static rail deflection lets the car settle on the deflected track
        # (the coupled start, settle_coupled)
        rs = self.track.rail_state_at(0.0 if settling else t - self.t_offset + tau)
        t1 = time.perf_counter()
        if self._wr_arrays:  # the contact package on stacked arrays (no per-wheelset objects)
            batch = self.wheel_rail.evaluate_arrays(p_c[3:], A_c[3:], v[3:], w[3:], s_c[3:], rs, t + tau)
        else:
            kins = [Kinematics(p_c[i], A_c[i], v[i], w[i], float(s_c[i])) for i in range(3, 7)]
            batch = self.wheel_rail.evaluate(kins, rs, t + tau)
        self.timing["contact"] += time.perf_counter() - t1
        self._last_batch = batch
        FT, upd, K_new, pts, d, om_rel = self._force_terms(p_c, A_c, v, w, batch, rs, settling, self.fast_forces,
                                                           h_bias=0.0 if mid else None, xi_W=A_T[3:, :, 0])
        F = FT[0]
        self.lin.apply_springs(upd, K_new, pts, None if settling else A_T[3:, :, 0])
        self.lin.apply_spin_dampers(d, om_rel)
        if not settling:
            tc = A_T[0][:, 0]
            speed = float(tc @ v[0])
            e = self.speed_ref - speed
            self.ctrl_integral += e * self.dt
            sp = self.config.solver
            Fc = self.M_total * (sp.speed_gain * e + sp.speed_integral_gain * self.ctrl_integral + GRAVITY * tc[2])
            F[0] += Fc * tc
        self._set_loads(FT)
        ok = True
        if not settling:
            # the record of an interval of record_every steps is the mean over its steps (outputs.py)
            n_rec = self.config.solver.record_every
            # one step per record: the batch as it is (points_to_records), not a mean
            acc = self._rec_acc if self.fast_forces and n_rec > 1 else None
            if self.step % n_rec == 0:
                self._rec_head = (t - self.t_offset, p, A, v, w, A_T[0], self.s.copy())
                self._rec_steps = []
                if acc is not None:
                    acc.reset()
            if self._rec_head is not None:
                if acc is not None:  # running sums, one compiled call (vehicle_mbs._records_nb)
                    acc.add(batch, A_T[3:])
                    done = acc.n == n_rec
                else:
                    self._rec_steps.append((batch, A_T[3:]))
                    done = len(self._rec_steps) == n_rec
                if done:
                    out = self._make_output()
                    self.last = out
                    self.recorder.add(out)
                    ok = self._check_derailment(out)
            if self._step_callback is not None:
                self._step_callback(self)
            self.step += 1
        self._steps_in_solve += 1
        self.timing["prestep"] += time.perf_counter() - t0
        self.timing["steps"] += 1
        return ok

    def _force_terms(self, p, A, v, w, batch, rs, settling: bool, fast: bool, h_bias: float | None = None,
                     xi_W: np.ndarray | None = None):
        """:meth:`vehicle_mbs.step_forces.StepForces.terms` of this car (the frozen loads and linearization
        parameters of one step, without side effects)."""
        return self.forces.terms(p, A, v, w, batch, rs, settling, fast, h_bias, xi_W)

    def _set_loads(self, FT: np.ndarray) -> None:
        """Send the loads FT (2,7,3) (forces N, torques N m) that changed since the last step (as lists: exudyn
        converts them ~4x faster than arrays; the bogies' loads are zero while the bump stops are open)."""
        last = self._loads_set
        kind, body = np.nonzero((FT != last).any(axis=2))
        if kind.size:
            mbs = self.m.mbs
            rows = FT.tolist()
            handles = (self.m.load_force, self.m.load_torque)
            for j, i in zip(kind.tolist(), body.tolist()):
                mbs.SetLoadParameter(handles[j][i], "loadVector", rows[j][i])
            last[:] = FT

    def _make_output(self) -> StepOutput:
        """The record of the interval just completed: the body states sampled at its start, the point records and
        wheel loads as the means over its steps (:func:`vehicle_mbs.outputs.interval_points`,
        :func:`~vehicle_mbs.outputs.interval_wheel_loads`)."""
        t, p, A, v, w, A_T0, s = self._rec_head
        steps = self._rec_steps
        self._rec_head, self._rec_steps = None, []
        bodies = np.zeros(7, dtype=BODY_DTYPE)
        bodies["p_W"], bodies["A_W"], bodies["v_W"], bodies["omega_W"], bodies["s"] = p, A, v, w, s
        speed = float(A_T0[:, 0] @ v[0])
        if not steps:  # the running sums of the fast path (_records_nb), the same rule
            rec, wheels = self._rec_acc.finish(
                lambda: np.column_stack([self.s_rail(0, s[3:]), self.s_rail(1, s[3:])]))
            return StepOutput(t, speed, bodies, wheels, rec, [])
        frames = np.stack([f for _, f in steps])
        batches = [b for b, _ in steps]
        act = np.asarray(batches[0].active, dtype=bool)
        for b in batches[1:]:
            act = act | np.asarray(b.active, dtype=bool)
        if act.reshape(4, 2, NPATCH).any(axis=2).all():
            s_rail = np.zeros((4, 2))  # not used: every wheel has a contact patch with its own s_rail
        else:
            s_ws = s[3:]
            s_rail = np.column_stack([self.s_rail(0, s_ws), self.s_rail(1, s_ws)])
        rec, wheels = interval_means(batches, frames, s_rail)
        return StepOutput(t, speed, bodies, wheels, rec, [])

    @property
    def last_batch(self) -> Any:
        """The contact batch of the last evaluated step (``contact`` package patches, 4 wheelsets x NSLOT slots;
        None before the first step); :func:`vehicle_mbs.outputs.points_to_records` turns it into record arrays."""
        return self._last_batch

    def s_rail(self, side: int, s: np.ndarray) -> np.ndarray:
        """Rail arc length (m) of rail ``side`` (0 left, 1 right) abreast of centreline arc lengths ``s (n,)`` m."""
        g = self.geometry
        if hasattr(g, "s_rail"):
            return np.asarray(g.s_rail(side, s), dtype=float).reshape(-1)
        return np.asarray(g.rail(side, s).s_rail, dtype=float).reshape(-1)

    def _check_derailment(self, out: StepOutput) -> bool:
        dtr = self.dt * self.config.solver.record_every
        der = self.config.solver.derailment
        wh = out.wheels
        lost = wh["n_active"] == 0
        self._timers[0] = np.where(lost, self._timers[0] + dtr, 0.0)
        over = wh["YQ"] > self.yq_limit
        self._timers[1] = np.where(over, self._timers[1] + dtr, 0.0)
        if not ((self._timers[0] > der.max_contact_loss_time).any() or (self._timers[1] > der.yq_time).any()):
            return True
        names = [f"wheelset {k + 1} {'left' if sd == 0 else 'right'}" for k in range(4) for sd in (0, 1)]
        for i in range(8):
            why = None
            if self._timers[0, i] > der.max_contact_loss_time:
                why = f"no wheel-rail contact for {self._timers[0, i]:.3f} s (> {der.max_contact_loss_time} s)"
            elif self._timers[1, i] > der.yq_time:
                why = (f"flange climb: Y/Q = {wh['YQ'][i]:.2f} above the limit {self.yq_limit:.2f} for "
                       f"{self._timers[1, i]:.3f} s")
            if why:
                s_w = float(out.bodies["s"][3 + i // 2])
                info = {"t": out.t, "s": s_w, "wheel": names[i], "reason": why}
                self.derailment = Derailment(
                    f"derailment at t = {out.t:.3f} s, s = {s_w:.2f} m, {names[i]}: {why}. The run was stopped; "
                    f"the outputs computed so far are kept.", info)
                return False
        return True

    # ------------------------------------------------------------------ public API
    def settle(self, max_time: float | None = None, tol: float = 1e-4, start_running: bool = True) -> dict:
        """Damped static settling at zero speed, then start the run at the running speed (module doc).

        The rails are where the track mode puts them (a ``FlexibleTrack`` provider is asked while settling).
        ``start_running=False`` stays in the settling phase (call again to settle further, e.g. on a changed
        rail state). Returns a summary: settling time (s) and the residual maximum body speed (m/s) at the end."""
        if self.settled:
            return {"time": 0.0, "residual_speed": 0.0}
        T = self.config.solver.settle_time if max_time is None else max_time
        h = self._h
        n_chunk = max(1, int(round(0.1 / h)))
        n_total = int(round(T / h))
        done = 0
        vmax = 0.0
        while done < n_total:
            n = min(n_chunk, n_total - done)
            self._steps_in_solve = 0
            self._solve_steps(n)
            done += n
            _, _, v, _ = self.read_states()
            vmax = float(np.abs(v).max())
            if done * h >= 0.3 and vmax < tol:
                break
        if start_running:
            self._start_running()
        return {"time": done * h, "residual_speed": vmax}

    def settle_coupled(self, update_rail: Callable[[VehicleSimulation], None], max_rounds: int = 6,
                       load_tol: float = 2e-3, max_time: float | None = None, tol: float = 1e-4) -> dict:
        """Static equilibrium of the car on a flexible track by fixed-point iteration, then start the run.

        Round k settles the car (:meth:`settle` without starting) on the rail state of the track mode, giving the
        wheel loads Q_k (normal forces of the last settling step, N); ``update_rail(self)`` then makes the track
        mode's provider hold the static rail deflection under these loads (:attr:`last_batch`). The track is
        linear and its deflection depends almost only on the total load, so the map Q_k -> Q_k+1 contracts fast;
        the iteration stops when max |Q_k - Q_k-1| <= load_tol max |Q_k| (after at least two rounds, the first on
        the provider's state as given, normally rigid rails). Returns rounds, per-round relative load change,
        settling time (s) and residual body speed (m/s)."""
        if self.settled:
            return {"rounds": 0, "changes": [], "time": 0.0, "residual_speed": 0.0}
        Q_prev, changes, total, info = None, [], 0.0, {}
        for k in range(max_rounds):  # noqa: B007 (k, the last round, is reported after the loop)
            info = self.settle(max_time, tol, start_running=False)
            total += info["time"]
            Q = self._normal_wheel_loads()
            if Q_prev is not None:
                changes.append(float(np.abs(Q - Q_prev).max() / max(np.abs(Q).max(), 1e-12)))
                if changes[-1] <= load_tol:
                    break
            update_rail(self)
            Q_prev = Q
        self._start_running()
        return {"rounds": k + 1, "changes": changes, "time": total, "residual_speed": info.get("residual_speed", 0.0)}

    def _normal_wheel_loads(self) -> np.ndarray:
        """Normal contact force magnitude per contact slot (4 NSLOT,) N of the last evaluated step."""
        b = self._last_batch
        if b is None:
            return np.zeros(4 * NSLOT)
        return np.where(np.asarray(b.active, dtype=bool), np.asarray(b.N, dtype=float), 0.0).reshape(-1)

    def _start_running(self) -> None:
        self._h = self.dt  # the run's step from here on (settling may have used a larger one)
        self.lin.set_step(self.dt)
        exu = self._exu
        mbs = self.m.mbs
        p, A, _, _ = self.read_states()
        _, A_T = self._update_s(p)
        kap = np.asarray(self.geometry.kappa(self.s), dtype=float).reshape(-1)
        V = self.speed_ref
        qt = np.array(mbs.systemData.GetODE2Coordinates_t(configuration=exu.ConfigurationType.Current))
        r0 = self.vehicle.wheelset.wheel_radius
        for i in range(7):
            vel = V * A_T[i][:, 0]
            om = V * kap[i] * A_T[i][:, 2]
            if i >= 3:
                om = om + (V / r0) * A[i][:, 1]
            idx = self.m.ode2_index[i]
            qt[idx[:3]] = vel
            qt[idx[3:]] = A[i].T @ om
        for cfg in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial):
            mbs.systemData.SetODE2Coordinates_t(coordinates=qt.tolist(), configuration=cfg)
        for obj in self.m.holds:
            mbs.SetObjectParameter(obj, "activeConnector", False)
        self.mode = "run"
        self.settled = True
        self.t_offset = self.t_exu
        self.ctrl_integral = 0.0
        self.step = 0
        self._vw_prev = None

    def advance(self, t_end: float, on_step: Callable | None = None) -> StepOutput | None:
        """Integrate to run time ``t_end`` (s) (settling first if not done). Returns the last step's output.

        ``on_step(sim)`` is called after every step (co-simulation hooks). Raises :class:`Derailment` when a
        wheel derails; everything computed until then stays in :attr:`recorder`."""
        if self.derailment is not None:
            raise self.derailment
        if not self.settled:
            self.settle()
        n = int(round((t_end - self.t) / self.dt))
        self._step_callback = on_step
        self._steps_in_solve = 0
        try:
            self._solve_steps(n)
        finally:
            self._step_callback = None
        if self.derailment is not None:
            raise self.derailment
        return self.last

    def current_rail_loads(self) -> list:
        """RailLoad per active contact point of the last evaluated step (force ON THE RAIL, N)."""
        if self._last_batch is None:
            return []
        return rail_loads(points_to_records(self._last_batch))

    def results(self) -> dict[str, np.ndarray]:
        """Recorded outputs: t (n,), speed (n,), bodies (n,7), wheels (n,8), points (n,4,NSLOT) record arrays
        (each record the mean over its recording interval, :mod:`vehicle_mbs.outputs`)."""
        return self.recorder.arrays()

    def checkpoint(self) -> Checkpoint:
        """Deep copy of the system state coordinates, controller, contact warm starts and recorder length."""
        st = [np.array(x, copy=True) for x in self.m.mbs.systemData.GetSystemState()]
        return Checkpoint(st, self.t_exu, self.mode, self.s.copy(), self.ctrl_integral,
                          self.wheel_rail.get_state(), self._timers.copy(), len(self.recorder), self.step,
                          self.t_offset,
                          self.lin.state(), (self._rec_head, tuple(self._rec_steps), self._rec_acc.state()),
                          None if self._vw_prev is None else tuple(x.copy() for x in self._vw_prev))

    def restore(self, cp: Checkpoint) -> None:
        """Return exactly to ``cp`` (outputs recorded after it are dropped)."""
        exu = self._exu
        st = [np.array(x, copy=True) for x in cp.system_state]
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            self.m.mbs.systemData.SetSystemState(systemStateList=st, configuration=cfg)
        self.t_exu = cp.t_exu
        self.mode = cp.mode
        self.settled = cp.mode == "run"
        self.s = cp.s.copy()
        self.ctrl_integral = cp.ctrl_integral
        self.wheel_rail.set_state(copy.deepcopy(cp.wheel_rail_state))
        self._timers = cp.timers.copy()
        self._loads_set[:] = np.nan
        self.recorder.truncate(cp.n_records)
        # the open recording interval's entries are never modified, so sharing them with the checkpoint is safe
        self._rec_head, steps, acc = cp.pending if cp.pending else (None, (), None)
        self._rec_steps = list(steps)
        if acc is not None:
            self._rec_acc.set_state(acc)
        self._vw_prev = None if cp.vw_prev is None else tuple(x.copy() for x in cp.vw_prev)
        self.step = cp.step
        self.t_offset = cp.t_offset
        self._h = self.dt if cp.mode == "run" else self._h_settle
        self.lin.set_step(self._h)
        self.lin.set_state(cp.K_set)
        for obj in self.m.holds:
            self.m.mbs.SetObjectParameter(obj, "activeConnector", cp.mode == "settle")
        self.derailment = None
