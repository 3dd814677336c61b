"""Adapters from the real participants to the coupling interfaces of :mod:`cosim.participants`.

* :class:`VehicleAdapter` wraps ``vehicle_mbs.simulation.VehicleSimulation`` running in ``FlexibleTrack`` mode:
  the rail state it reads comes from the current :class:`~cosim.fields.RailStateField` (None = rigid rails, used
  by the extraction mode). Its :data:`N_SLOTS` = 4 wheelsets x NSLOT contact slots (the patch layout of
  :mod:`contact.slots`: per wheelset slot j on side j // NPATCH holding patch j % NPATCH; ``wheel = 2 *
  wheelset + side``) are the contact points of :class:`~cosim.signals.ContactLoads` (``patch`` = the patch index
  on its wheel); the vehicle evaluates contact once per step (at the pose predicted for the step's middle,
  ``solver.contact_sampling``) and holds it over the step (zero-order hold); a sample is labelled with its step's
  start, so the load samples of a macro step [t_k, t_k+1] sit at t_k, t_k + dt, ..., t_k+1 - dt. With
  ``sample_every`` = N > 1 (the extraction's ``[cosim] extract_interval``) a sample labelled t is the MEAN over
  the N steps t, t + dt, ..., t + (N-1) dt, not the sample of one step (anti-aliasing, :func:`mean_sample`).
* :class:`TrackAdapter` wraps ``track_fe.loads.simulation.TrackSimulation`` (equations 20 and 22 per contact point,
  trapezoidal steps of the track step, equation 10 at the stations).
* :class:`RealCase` is the picklable scenario handed to both processes; :func:`make_vehicle` / :func:`make_track`
  are the factories for :func:`cosim.runner.run_two_process`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from contact.slots import NSLOT, SLOT_PATCH, SLOT_SIDE

from .config import CosimConfig
from .errors import CosimError
from .fields import LoadField, RailStateField
from .signals import ContactLoads, RailStates, Stations

__all__ = ["RealCase", "VehicleAdapter", "TrackAdapter", "make_vehicle", "make_coupled_vehicle", "make_track",
           "FieldProvider", "static_rail_field", "case_from_scenario"]

#: contact slots of the car: 4 wheelsets x NSLOT (contact.slots)
N_SLOTS = 4 * NSLOT
_SLOT_SIDE = np.tile(SLOT_SIDE, 4)
_SLOT_WHEEL = np.repeat(np.arange(4) * 2, NSLOT) + _SLOT_SIDE
_SLOT_PATCH = np.tile(SLOT_PATCH, 4)


def mean_sample(samples: list[tuple]) -> tuple:
    """One load sample from the per-step samples ``(s_rail (n,), p_rail_W (n,3), f_W (n,3), active (n,)
    [, c_W (n,3,3), v_ref_W (n,3) [, k_W (n,3,3), u_ref_W (n,3)]])`` of an interval (anti-aliasing of the
    decimated extraction).

    Rule, per contact point: ``active`` = active at any step; the force ``f_W`` and the damper ``c_W`` = their
    means over all steps (an inactive step counts as zero, so the interval's impulse is kept; the stiffness
    ``k_W`` likewise); the position of the moving point load (``s_rail``, ``p_rail_W``), ``v_ref_W`` and
    ``u_ref_W`` = the means over its active steps weighted by |f_W| (:func:`vehicle_mbs.outputs.weighted_mean`:
    exact for one active step). One sample is returned as is."""
    if len(samples) == 1:
        return samples[0]
    from vehicle_mbs.outputs import weighted_mean

    cols = [np.stack([x[i] for x in samples]) for i in range(len(samples[0]))]
    act = cols[3]
    n = act.shape[0]
    f = np.where(act[..., None], cols[2], 0.0)
    wgt = np.sqrt((f * f).sum(axis=-1))
    out = [weighted_mean(cols[0], wgt, act), weighted_mean(cols[1], wgt, act), f.sum(axis=0) / n, act.any(axis=0)]
    for j in (4, 6):  # the dampers and the stiffness Jacobians (and their references), when present
        if len(cols) > j:
            out += [np.where(act[..., None, None], cols[j], 0.0).sum(axis=0) / n, weighted_mean(cols[j + 1], wgt, act)]
    return tuple(out)


@dataclass(frozen=True)
class RealCase:
    """Everything both processes need, as plain data: the scenario ``doc`` (TOML mapping), ``base_dir`` for its
    relative paths and the parsed ``[cosim]`` config. The scenario hash of the handshake is taken over this."""

    doc: dict
    base_dir: str
    cosim: CosimConfig = field(default_factory=CosimConfig)


def case_from_scenario(scenario) -> RealCase:
    """RealCase from a ``scenarios.config.Scenario``, a scenario TOML path or a RealCase."""
    if isinstance(scenario, RealCase):
        return scenario
    from railcore.strict import load_toml

    from .config import cosim_section_from_mapping

    if isinstance(scenario, (str, Path)):
        path = Path(scenario)
        doc = load_toml(path)
    else:
        path, doc = Path(scenario.path), scenario.raw
    return RealCase(doc, str(path.parent.resolve()), cosim_section_from_mapping(doc.get("cosim", {})))


@dataclass(frozen=True)
class _RailSection:
    """Rail state handed to the contact model; carries every field name in use (track_fe, vehicle, contact)."""

    side: int
    s_rail: float
    u_W: np.ndarray
    theta_W: np.ndarray
    du_W: np.ndarray
    dtheta_W: np.ndarray

    u_dot_W = property(lambda self: self.du_W)
    theta_dot_W = property(lambda self: self.dtheta_W)
    v_W = property(lambda self: self.du_W)
    omega_W = property(lambda self: self.dtheta_W)


class FieldProvider:
    """``RailStateProvider`` of ``vehicle_mbs.track.FlexibleTrack`` reading the current field (None: rigid)."""

    def __init__(self):
        self.field: RailStateField | None = None
        #: the vehicle's interface model (``[cosim.coupling] interface_model``): ``delta(side, s_rail (n,), t) ->
        #: (du (n,3) m, dv (n,3) m/s)`` added to the field's rail displacement and velocity, or None
        self.delta = None

    def is_undeformed(self) -> bool:
        """No field (the rigid-track extraction, the first settling round): every rail state is None."""
        return self.field is None

    def rail_state(self, side: int, s_rail: float, t: float):
        if self.field is None:
            return None
        u, th, du, dth = self.field.at_one(side, s_rail, t)
        if self.delta is not None:
            a, b = self.delta(int(side), np.array([float(s_rail)]), t)
            u, du = u + a[0], du + b[0]
        return _RailSection(side, float(s_rail), u, th, du, dth)

    def rail_states(self, side: int, s_rail: np.ndarray, t: float):
        """(u_W, theta_W, du_W, dtheta_W), each (n,3), at the n points ``s_rail`` of rail ``side``: bitwise the
        values of :meth:`rail_state` (RailStateField.at_side), without an object per point (zeros if no field)."""
        field = self.field
        if field is None:
            z = np.zeros((s_rail.shape[0], 3))
            return z, z, z, z
        out = field.at_side(int(side), s_rail, t)
        if self.delta is not None:
            a, b = self.delta(int(side), np.asarray(s_rail, dtype=float), t)
            return out[0] + a, out[1], out[2] + b, out[3]
        return out[0], out[1], out[2], out[3]


def _zz_only(H: np.ndarray) -> np.ndarray:
    """(L,3,3) with every entry but [:, 2, 2] zero (the vertical response to the vertical force)."""
    out = np.zeros_like(np.asarray(H, dtype=float))
    out[:, 2, 2] = np.asarray(H, dtype=float)[:, 2, 2]
    return out


def static_rail_field(track: TrackAdapter, stations: Stations) -> RailStateField:
    """The started ``track``'s static state (the rail deflection under the loads given to ``start``, velocities
    zero) at ``stations``, as a time-constant :class:`~cosim.fields.RailStateField` (what the coupled run's first
    macro step reads)."""
    r = track.rail_state(stations)
    z = np.zeros_like(r.u_W)
    return RailStateField(None, RailStates(r.t, r.side, r.s_rail, r.u_W, r.theta_W, z, z), "constant")


def _track_config(case: RealCase):
    from track_fe.config import track_config_from_mapping

    return track_config_from_mapping(case.doc["track"], "track", base_dir=Path(case.base_dir))


def build_vehicle_simulation(case: RealCase, provider=None):
    """``VehicleSimulation`` of the scenario's [vehicle] table on its track (FlexibleTrack with ``provider``)."""
    from vehicle_mbs.config import load_vehicle_config, scenario_vehicle_overrides
    from vehicle_mbs.simulation import VehicleSimulation
    from vehicle_mbs.track import FlexibleTrack

    vfile, veh = scenario_vehicle_overrides(case.doc.get("vehicle", {}))
    vpath = Path(vfile)
    if not vpath.is_absolute() and (Path(case.base_dir) / vpath).is_file():
        vpath = Path(case.base_dir) / vpath
    cfg = load_vehicle_config(vpath, veh)
    geo = _track_config(case).build_geometry()
    return VehicleSimulation(cfg, geo, FlexibleTrack(geo, provider or FieldProvider()))


class VehicleAdapter:
    """:class:`~cosim.participants.VehicleParticipant` over a ``VehicleSimulation`` (see the module docstring)."""

    def __init__(self, sim, provider: FieldProvider, half_width: float = 0.5, spacing: float = 0.1,
                 static_track: TrackAdapter | None = None):
        """``static_track``: settle on the flexible track (the coupled start): fixed-point rounds of the car's
        settling and ``static_track.start`` (static equilibrium) under the settled loads
        (``VehicleSimulation.settle_coupled``), so that the track's ``start(initial_loads())`` on the other side
        is the state the car settled on. Without it the car settles on rigid rails (extraction)."""
        self.sim, self.provider = sim, provider
        self.half_width, self.spacing = half_width, spacing
        self.sample_every = 1  # advance() returns one load sample per N vehicle steps (extract decimates)
        self._acc: list = []  # the open sampling interval: [t of its first step, per-step samples...]
        #: without dampers and with numba the open interval's samples are running sums instead of a list of
        #: per-step samples (vehicle_mbs.outputs.LoadSampleAccumulator: one compiled call per step, the rule of
        #: mean_sample, bit for bit)
        from vehicle_mbs.outputs import FAST_RECORDS, LoadSampleAccumulator

        self._sums = LoadSampleAccumulator(N_SLOTS) if FAST_RECORDS else None
        #: send each contact point's rail-velocity damper (contact.rail_damping) and the rail point velocity the
        #: contact used with the loads, so that the track integrates the velocity-dependent forces implicitly
        self.dampers = False
        #: also send each contact point's stiffness Jacobian k_W = -d f_rail / d u_rail (the patch's tangent
        #: normal stiffness n_exp N / delta along its normal) and the rail point displacement u_ref_W the contact
        #: used, so that the track integrates the stiff part of the contact implicitly ([cosim.coupling]
        #: interface_jacobians; needs :attr:`dampers`)
        self.jacobians = False
        self._centroids = None
        #: the local model of the rail under each wheel (``[cosim.coupling] interface_model``,
        #: :mod:`cosim.interface_model`), set from the track's kernel by :meth:`set_interface_kernel`
        self.interface = None
        self._held = None  # the rail state field of the last macro step (interface model)
        self._wheel_s = None  # (2, 4) rail arc lengths of the wheelsets per side (m), for the model's wheels
        self.settle_info: dict = {}
        if not sim.settled:
            if static_track is None:
                self.settle_info = sim.settle()
            else:
                def update_rail(_sim) -> None:
                    static_track.start(self.initial_loads())
                    # settling moves the wheelsets by far less than the stations' half width
                    provider.field = static_rail_field(static_track, self.stations(0.0))

                try:
                    self.settle_info = sim.settle_coupled(update_rail)
                finally:
                    provider.field = None

    @property
    def t(self) -> float:
        return float(self.sim.t)

    @property
    def dt(self) -> float:
        return float(self.sim.dt)

    def _sample(self, batch, t: float = 0.0) -> tuple:
        """(s_rail (N_SLOTS,), p_rail_W (N_SLOTS,3), f_W (N_SLOTS,3) on the rail, active (N_SLOTS,)) of a contact
        batch, plus with :attr:`dampers` (c_W (N_SLOTS,3,3), v_ref_W (N_SLOTS,3)) evaluated at run time ``t`` (s)
        of the batch."""
        if batch is None:
            out = (np.zeros(N_SLOTS), np.zeros((N_SLOTS, 3)), np.zeros((N_SLOTS, 3)), np.zeros(N_SLOTS, bool))
            extra = 2 if self.dampers else 0
            extra += 2 if self.dampers and self.jacobians else 0
            return out + tuple(np.zeros((N_SLOTS, 3, 3)) if i % 2 == 0 else np.zeros((N_SLOTS, 3))
                               for i in range(extra))
        act = np.array(batch.active, dtype=bool).reshape(N_SLOTS)
        fn = np.asarray(batch.f_normal_W, dtype=float).reshape(N_SLOTS, 3)
        ft = np.asarray(batch.f_tangent_W, dtype=float).reshape(N_SLOTS, 3)
        f = np.where(act[:, None], -(fn + ft), 0.0)
        s = np.array(batch.s_rail, dtype=float).reshape(N_SLOTS)
        p = np.array(batch.p_rail_W, dtype=float).reshape(N_SLOTS, 3)
        if not self.dampers:
            return s, p, f, act
        return (s, p, f, act) + self._dampers(batch, s, p, act, t)

    def _dampers(self, batch, s, p, act, t: float) -> tuple[np.ndarray, ...]:
        """c_W (N_SLOTS,3,3) N s/m = -d f_rail / d v_rail of every active point (contact.rail_damping) and v_ref_W
        (N_SLOTS,3) m/s, the rail material point velocity the contact was evaluated with: v + omega x (p - r_c) of the
        rail state field at (side, s_rail, t), r_c the displaced section centroid (equation 20's reference).

        With :attr:`jacobians` also k_W (N_SLOTS,3,3) N/m = -d f_rail / d u_rail = k_n n n^T, the patch's tangent
        normal stiffness ``k_n = n_exp N / delta`` (:func:`vehicle_mbs.outputs.patch_normal_stiffness`: Hertz
        1.5, the conformal patch its own exponent) along its unit normal n (the direction of the normal force),
        and u_ref_W (N_SLOTS,3) m = u + theta x (p - r_c), the rail material point displacement; then the field is
        read at the time the contact read it (the step's middle with ``solver.contact_sampling = "midpoint"``)
        for both references. Tangential terms (the creep forces' dependence on the rail position through N and
        the contact geometry) are left out: the creep forces' stiff part is their velocity dependence, in c_W."""
        from contact.rail_damping import rail_damping_W

        c, v = np.zeros((N_SLOTS, 3, 3)), np.zeros((N_SLOTS, 3))
        jac = self.jacobians
        k, u_ref = (np.zeros((N_SLOTS, 3, 3)), np.zeros((N_SLOTS, 3))) if jac else (None, None)
        idx = np.flatnonzero(act)
        if idx.size == 0:
            return (c, v, k, u_ref) if jac else (c, v)
        cfg = self.sim.wheel_rail.model.config
        fl = lambda x: np.asarray(x).reshape((N_SLOTS,) + np.shape(x)[2:])[idx]  # noqa: E731
        c[idx] = rail_damping_W(fl(batch.N), fl(batch.a), fl(batch.b), fl(batch.nu_x), fl(batch.nu_y),
                                fl(batch.phi), fl(batch.A_contact_W), float(self.sim.speed_ref), cfg.polach,
                                cfg.normal, v_min=cfg.v_min)
        if jac:
            from vehicle_mbs.outputs import patch_normal_stiffness

            kn = patch_normal_stiffness(batch).reshape(N_SLOTS)[idx]  # n_exp N / delta
            fn = fl(batch.f_normal_W)
            N = np.sqrt((fn * fn).sum(axis=-1))
            nrm = fn / np.where(N > 0.0, N, 1.0)[:, None]
            k[idx] = kn[:, None, None] * nrm[:, :, None] * nrm[:, None, :]
        field = self.provider.field
        if field is not None:
            side = _SLOT_SIDE[idx]
            s_i = np.asarray(s, dtype=float)[idx]
            # the time the contact read the rail (VehicleSimulation._prestep: the step's middle when midpoint)
            t_q = t + (0.5 * self.dt if jac and getattr(self.sim, "midpoint", False) else 0.0)
            st = np.empty((idx.size, 4, 3))  # per rail one query (RailStateField.at_side: bitwise at_one's values)
            for sd in (0, 1):
                m = side == sd
                if m.any():
                    # the provider's state: the field's, plus the interface model's motion when there is one
                    st[m] = np.stack(self.provider.rail_states(sd, s_i[m], t_q)).transpose(1, 0, 2)
            u, th, du, dth = st[:, 0], st[:, 1], st[:, 2], st[:, 3]
            if self._centroids is None:
                from track_fe.geometry.centroid_table import CentroidTable

                g = self.sim.geometry
                rng = [(float(g.s_rail(sd, g.s_begin)[0]), float(g.s_rail(sd, g.s_end)[0])) for sd in (0, 1)]
                self._centroids = CentroidTable(g, rng)
            arm = p[idx] - (self._centroids(side, s[idx]) + u)
            v[idx] = du + np.cross(dth, arm)
            if jac:
                u_ref[idx] = u + np.cross(th, arm)
        return (c, v, k, u_ref) if jac else (c, v)

    def _loads(self, ts, samples) -> ContactLoads:
        arrs = [np.stack([x[i] for x in samples]) for i in range(len(samples[0]))]
        damp = {"c_W": arrs[4], "v_ref_W": arrs[5]} if len(arrs) >= 6 else {}
        if len(arrs) == 8:
            damp["k_W"], damp["u_ref_W"] = arrs[6], arrs[7]
        return ContactLoads(np.asarray(ts, float), _SLOT_SIDE, _SLOT_WHEEL, *arrs[:4], patch=_SLOT_PATCH, **damp)

    def initial_loads(self) -> ContactLoads:
        """Loads of the settled car (normal forces only: creep is undefined at rest) at the current time."""
        batch = self.sim.last_batch
        smp = self._sample(batch, self.t)
        s, p, f, a = smp[:4]
        if batch is not None:
            from vehicle_mbs.outputs import points_to_records

            rec = points_to_records(batch).reshape(-1)
            f = np.where(a[:, None], -rec["f_normal_W"], 0.0)
        # at rest no damper acts (v_ref = v_rail = 0); its c_W is kept so that every sample has the same arrays
        return self._loads([self.t], [(s, p, f, a) + tuple(smp[4:])])

    # ------------------------------------------------------------------------------ the interface model
    def set_interface_kernel(self, H: np.ndarray, Hv: np.ndarray, dt_track: float,
                             directions: str = "vertical") -> None:
        """Start the local model of the rail under each wheel (:mod:`cosim.interface_model`) from the track's
        impulse response at a contact point ``H, Hv (L,3,3)`` (m/N, m/(s N), one lag per track step ``dt_track``
        s, which must be the vehicle step) and the settled loads (as if they had always acted). ``directions``
        "vertical": only the world-z response to the z force is kept (the model then moves the rail vertically
        only); "all": the full 3x3 response."""
        from .interface_model import InterfaceModel

        if directions == "vertical":
            H, Hv = _zz_only(H), _zz_only(Hv)
        elif directions != "all":
            raise CosimError(f"interface_directions = {directions!r}: use 'vertical' or 'all'")

        if abs(float(dt_track) - self.dt) > 1e-9 * self.dt:
            raise CosimError(f"interface_model: the track step {float(dt_track):g} s must equal the vehicle step "
                             f"{self.dt:g} s (cosim.track_dt, vehicle.solver.dt)")
        model = InterfaceModel(H, Hv, 8)
        F, K, C = self._wheel_sums(self.initial_loads())
        model.start(F)
        model.K, model.C = K, C
        model.remember(self.t)
        self.interface = model
        self._update_wheel_s()
        self.provider.delta = self._model_delta

    @staticmethod
    def _wheel_sums(loads: ContactLoads, i: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per wheel (8) the force on the rail (8,3) N, contact stiffness and damper (8,3,3) N/m, N s/m: the sums
        over its patches of sample ``i`` (inactive patches carry zeros)."""
        F, K, C = np.zeros((8, 3)), np.zeros((8, 3, 3)), np.zeros((8, 3, 3))
        act = loads.active[i]
        np.add.at(F, loads.wheel, np.where(act[:, None], loads.f_W[i], 0.0))
        if loads.k_W is not None:
            np.add.at(K, loads.wheel, np.where(act[:, None, None], loads.k_W[i], 0.0))
        if loads.c_W is not None:
            np.add.at(C, loads.wheel, np.where(act[:, None, None], loads.c_W[i], 0.0))
        return F, K, C

    def _wheel_rail(self, field: RailStateField, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The field's rail centroid displacement and velocity (8,3) (m, m/s) abreast of each wheel at ``t``."""
        u, v = np.zeros((8, 3)), np.zeros((8, 3))
        for sd in (0, 1):
            out = field.at_side(sd, self._wheel_s[sd], t)
            u[sd::2], v[sd::2] = out[0], out[2]
        return u, v

    def _update_wheel_s(self) -> None:
        s_ws = np.asarray(self.sim.s[3:], float)
        self._wheel_s = np.stack([np.asarray(self.sim.s_rail(sd, s_ws), float) for sd in (0, 1)])

    def _model_delta(self, side: int, s_rail: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The interface model's rail motion since the last exchange at the points ``s_rail (n,)`` of rail
        ``side``: that of the nearest wheel on the rail (wheelsets are 2.5 m apart, a wheel's points cm)."""
        du, dv = self.interface.predict(t)
        ws = np.argmin(np.abs(s_rail[:, None] - self._wheel_s[side][None, :]), axis=1)
        wheel = 2 * ws + side
        return du[wheel], dv[wheel]

    def stations(self, horizon: float) -> Stations:
        sim = self.sim
        s_ws = np.asarray(sim.s[3:], float)
        ahead = abs(float(sim.speed_ref)) * horizon
        offs = np.arange(-self.half_width, self.half_width + ahead + 0.5 * self.spacing, self.spacing)
        sides, ss = [], []
        for side in (0, 1):
            s_rail = np.asarray(sim.s_rail(side, s_ws), float)
            for c in s_rail:
                ss.append(c + offs)
                sides.append(np.full(offs.size, side))
        return Stations(np.concatenate(sides), np.concatenate(ss))

    def advance(self, t_end: float, rail: RailStateField | None) -> ContactLoads:
        """Step the car to ``t_end`` (s) on ``rail``; one load sample per ``sample_every`` = N steps: labelled with
        the run-clock time t = k dt of its first step (k a multiple of N), the mean over the steps t ... t + (N-1)
        dt (:func:`mean_sample`; N = 1: the loads applied over the step starting at t). An interval left open at
        ``t_end`` is completed by the next call. A :class:`vehicle_mbs.simulation.Derailment` is re-raised with the
        samples completed up to the stop as its ``partial_loads`` (None if there were none)."""
        self.provider.field = rail
        t0, dt = self.t, self.dt
        m = self.sample_every
        model = self.interface
        if model is not None:
            if m != 1 or not self.jacobians:
                raise CosimError("interface_model needs one load sample per vehicle step and the stiffness Jacobians")
            # ``rail`` holds the track's state at its time (now; a macro step ago when pipelined): the model's
            # motion counts from its own state then
            second = getattr(rail, "second", None)
            self._update_wheel_s()
            old, ref_old = self._held, (model.ref, model.refv)
            model.mark_exchange(None if second is None else float(second.t))
            if old is not None and rail is not None:
                # the seen rail at the wheels jumps by the change of (held state - model reference)
                b_old, b_new = self._wheel_rail(old, t0), self._wheel_rail(rail, t0)
                model.exchange_jump(b_new[0] - b_old[0] - (model.ref - ref_old[0]),
                                    b_new[1] - b_old[1] - (model.refv - ref_old[1]))
            self._held = rail
        ts, samples, n = [], [], [0]
        acc = self._acc

        def on_step(sim) -> None:
            t = t0 + n[0] * dt
            n[0] += 1
            if m == 1:
                ts.append(t)
                smp = self._sample(sim.last_batch, t)
                samples.append(smp)
                if model is not None:
                    F, K, C = np.zeros((8, 3)), np.zeros((8, 3, 3)), np.zeros((8, 3, 3))
                    np.add.at(F, _SLOT_WHEEL, smp[2])
                    np.add.at(C, _SLOT_WHEEL, smp[4])
                    np.add.at(K, _SLOT_WHEEL, smp[6])
                    if model._pred is None:  # no contact read the rail this step (no active point)
                        model.predict(t + (0.5 * dt if getattr(self.sim, "midpoint", False) else 0.0))
                    model.commit(F, K, C)
                return
            sums = self._sums if not self.dampers else None
            if round(t / dt) % m == 0:
                acc[:] = [t]
                if sums is not None:
                    sums.reset()
            if acc:
                if sums is not None:
                    sums.add(sim.last_batch)
                    full = sums.n == m
                else:
                    acc.append(self._sample(sim.last_batch, t))
                    full = len(acc) == m + 1
                if full:
                    ts.append(acc[0])
                    samples.append(sums.finish() if sums is not None else mean_sample(acc[1:]))
                    acc.clear()

        try:
            self.sim.advance(t_end, on_step=on_step)
        except Exception as exc:
            from vehicle_mbs.simulation import Derailment

            if isinstance(exc, Derailment):
                # the steps before the stop are kept with the exception (extract logs them)
                exc.partial_loads = self._loads(ts, samples) if ts else None
            raise
        if not ts:
            raise CosimError(f"vehicle: advance to {t_end} s from {t0} s gave no load sample (dt = {dt} s, "
                             f"{n[0]} steps, a sample every {m} steps)")
        if model is not None:
            model.remember(self.t)
        return self._loads(ts, samples)

    def checkpoint(self):
        return (self.sim.checkpoint(), list(self._acc), None if self._sums is None else self._sums.state(),
                None if self.interface is None else self.interface.state())

    def restore(self, cp) -> None:
        self.sim.restore(cp[0])
        self._acc[:] = cp[1]
        if self._sums is not None and cp[2] is not None:
            self._sums.set_state(cp[2])
        if self.interface is not None and cp[3] is not None:
            self.interface.set_state(cp[3])

    def observe(self) -> dict[str, np.ndarray]:
        """The last vehicle record (interval means, vehicle_mbs.outputs): body states, wheel Q, Y, Y/Q and flange
        flag (8,), and per contact slot (N_SLOTS,) its side, patch, flange flag, contact angle and point data."""
        last = self.sim.last
        if last is None:
            return {}
        b, w, p = last.bodies, last.wheels, last.points
        return {"t_record": np.array([last.t]), "speed": np.array([last.speed]), "p_W": b["p_W"], "A_W": b["A_W"],
                "v_W": b["v_W"],
                "omega_W": b["omega_W"], "s": b["s"], "Q": w["Q"], "Y": w["Y"], "YQ": w["YQ"],
                "wheel_flange": w["flange"],
                "point_active": p["active"].ravel(), "point_side": p["side"].ravel(), "point_patch": p["patch"].ravel(),
                "point_flange": p["flange"].ravel(), "point_contact_angle": p["contact_angle"].ravel(),
                "point_penetration": p["penetration"].ravel(),
                "point_a": p["a"].ravel(), "point_b": p["b"].ravel(), "point_nu_x": p["nu_x"].ravel(),
                "point_nu_y": p["nu_y"].ravel(), "point_phi": p["phi"].ravel(),
                "point_f_normal_W": p["f_normal_W"].reshape(-1, 3),
                "point_f_tangent_W": p["f_tangent_W"].reshape(-1, 3)}


class TrackAdapter:
    """:class:`~cosim.participants.TrackParticipant` over ``track_fe.loads.simulation.TrackSimulation`` (the mapping of
    docs/interfaces.md): equation 20 per contact point about its own section's centroid (irregularities
    included) and equation 22 into nodal loads, trapezoidal steps of ``sim.dt`` (every macro step must be a
    multiple of it), equation 10 with rates at the stations, bitwise checkpoint/restore (incl. the active region)."""

    def __init__(self, sim):
        self.sim = sim
        self.dt = float(sim.dt)
        self.geometry, self.model = sim.geometry, sim.model
        self.obs_s = np.asarray(sim.observation_points, float)
        self._side = None

    @property
    def t(self) -> float:
        return float(self.sim.t)

    def start(self, loads: ContactLoads) -> None:
        from track_fe.loads.rail_loads import RailLoads

        self._side = loads.side
        self.sim.start(RailLoads(loads.side, loads.s_rail[-1], loads.p_contact_W[-1], loads.f_W[-1],
                                 loads.active[-1]), t0=float(loads.t[-1]))

    def advance(self, t_end: float, loads: LoadField) -> None:
        from track_fe.loads.rail_loads import RailLoads

        side = self._side
        try:
            self.sim.steps_until(t_end)
        except ValueError as exc:
            raise CosimError(f"track: {exc}; the macro step must be a multiple of the track step {self.dt:g} s "
                             "(cosim.track_dt, cosim.coupling.macro_step)") from None
        def at(t: float) -> RailLoads:
            damp = loads.dampers_at(t)
            stiff = loads.stiffness_at(t)
            return RailLoads.trusted(side, *loads.arrays_at(t), *(damp if damp is not None else (None, None)),
                                     *(stiff if stiff is not None else (None, None)))

        self.sim.step_to(t_end, at)

    def interface_kernel(self, loads: ContactLoads, taps: int) -> dict[str, np.ndarray]:
        """The bare track's discrete impulse response at a contact point, for the vehicle's interface model
        (:mod:`cosim.interface_model`): ``interface_kernel_u``, ``interface_kernel_v`` (taps,3,3) = the rail material
        point displacement (m/N) and velocity (m/(s N)) at the point j = 0 ... taps - 1 track steps after the step
        whose end load is a unit force along each axis (column) there, the track otherwise unloaded and at rest;
        ``interface_kernel_dt`` (1,) s the track step. The point: the first active point of the last sample of
        ``loads`` (a wheel's tread patch), which stands for every wheel (the track is uniform along the line; the
        wheel's place in the sleeper bay is not followed). Costs 3 x taps track steps; the track must be
        started afresh afterwards (:meth:`start`)."""
        from track_fe.loads.rail_loads import RailLoads

        act = np.flatnonzero(loads.active[-1])
        if act.size == 0:
            raise CosimError("interface_kernel: no active contact point in the loads")
        i = int(act[0])
        side, s = np.array([loads.side[i]]), np.array([loads.s_rail[-1, i]])
        p = loads.p_contact_W[-1, i][None]
        sim = self.sim
        arm = p[0] - sim.centroid(side, s)[0]
        on = np.ones(1, bool)
        zero = RailLoads.trusted(side, s, p, np.zeros((1, 3)), on)
        H, Hv = np.zeros((taps, 3, 3)), np.zeros((taps, 3, 3))
        for d in range(3):
            f = np.zeros((1, 3))
            f[0, d] = 1.0
            unit = RailLoads.trusted(side, s, p, f, on)
            sim.start(zero, t0=0.0)
            for j in range(taps):
                sim.step(unit if j == 0 else zero)
                st = sim.rail_state(int(side[0]), float(s[0]))
                H[j, :, d] = st.u_W + np.cross(st.theta_W, arm)
                Hv[j, :, d] = st.v_W + np.cross(st.omega_W, arm)
        return {"interface_kernel_u": H, "interface_kernel_v": Hv, "interface_kernel_dt": np.array([self.dt])}

    def rail_state(self, stations: Stations) -> RailStates:
        r = self.sim.rail_state(stations.side, stations.s_rail)
        return RailStates(self.t, stations.side, stations.s_rail, r.u_W, r.theta_W, r.v_W, r.omega_W)

    def checkpoint(self):
        return self.sim.checkpoint()

    def restore(self, cp) -> None:
        self.sim.restore(cp)

    def observe(self) -> dict[str, np.ndarray]:
        """Rail displacements at the observation points: ``s_obs (p,)`` m, ``u_W_left``/``u_W_right`` (p,3) m,
        ``vertical``/``lateral`` (p,2) m (world z and z x xi_r, index 1 the side)."""
        if not self.obs_s.size or self.sim.state is None:
            return {}
        ob = self.sim.observe()
        return {"s_obs": self.obs_s, "u_W_left": ob["u_W"][:, 0], "u_W_right": ob["u_W"][:, 1],
                "vertical": ob["vertical"], "lateral": ob["lateral"]}


def build_track(case: RealCase, dt: float | None = None) -> TrackAdapter:
    """``track_fe.loads.simulation.TrackSimulation`` of the scenario's [track] table (track step ``dt``, else
    ``cosim.track_dt``, else ``[track.integration] dt``)."""
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.simulation import TrackSimulation

    tcfg = _track_config(case)
    icfg = tcfg.integration if tcfg.integration is not None else IntegrationConfig()
    icfg = dataclasses.replace(icfg, dt=dt or case.cosim.track_dt or icfg.dt)
    return TrackAdapter(TrackSimulation(tcfg, icfg, observation_points=case.cosim.observation_points))


def make_vehicle(scenario: Any, coupled: bool = False) -> VehicleAdapter:
    """Factory ``cosim.adapters:make_vehicle`` (scenario: RealCase, Scenario or path): the car settled on rigid
    rails, or (``coupled``) on the scenario's FE track (a static track_fe solve in this process, see
    :class:`VehicleAdapter`; the track participant's ``start`` repeats it under the same loads)."""
    case = case_from_scenario(scenario)
    provider = FieldProvider()
    sim = build_vehicle_simulation(case, provider)
    static = build_track(case) if coupled else None
    veh = VehicleAdapter(sim, provider, case.cosim.station_half_width, case.cosim.station_spacing, static)
    veh.dampers = bool(coupled and case.cosim.coupling.contact_dampers)
    veh.jacobians = bool(veh.dampers and case.cosim.coupling.interface_jacobians)
    return veh


def make_coupled_vehicle(scenario: Any) -> VehicleAdapter:
    """Factory ``cosim.adapters:make_coupled_vehicle``: :func:`make_vehicle` with ``coupled=True``."""
    return make_vehicle(scenario, coupled=True)


def make_track(scenario: Any) -> TrackAdapter:
    """Factory ``cosim.adapters:make_track``."""
    return build_track(case_from_scenario(scenario))
