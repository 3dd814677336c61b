"""Coupling schemes: explicit Gauss-Seidel, explicit Jacobi and implicit (iterated) macro steps.

The vehicle side drives (:func:`drive_vehicle`), the track side serves (:func:`serve_track`); each talks to the
other only through a :class:`~cosim.transport.Channel`, so the same code runs in one process (in-process transport,
track in a thread) or in two processes over zenoh. Macro step H = n * dt_vehicle; t_k = t_0 + k H.

Step k -> k+1 (R = rail state at the vehicle's stations, L = contact loads):

* ``gauss-seidel`` (vehicle then track): vehicle advances with R extrapolated from R_{k-1}, R_k; sends L_{k+1}
  (all vehicle-step samples); track advances with L interpolated between L_k and L_{k+1} (held constant after
  the last sample: the vehicle evaluates contact once per step and holds it over the step); sends R_{k+1}.
* ``jacobi`` (both at once, one process each = both cores busy): vehicle advances with R extrapolated from
  R_{k-1}, R_k while the track advances with L extrapolated from L_{k-1}, L_k; then they swap L_{k+1}, R_{k+1}.
* ``implicit``: both checkpoint; iterate i = 0, 1, ...: vehicle restores, advances with R interpolated between R_k
  and the guess R^i_{k+1} (R^0 extrapolated), sends L^i; track restores, advances with L interpolated between L_k and
  L^i, returns R~^i. Residual r = R~^i - R^i; converged when |du| / max(|u~|, abs_floor) < tol (displacements
  only, 2-norm); else the guess is updated by Aitken or IQN-ILS (:mod:`cosim.accel`).

Accuracy and stability against the macro step (measured on the toy two-mass system of :mod:`cosim.toy`, see
cosim/README.md): with linear extrapolation both explicit schemes are second-order accurate in H (Gauss-Seidel
with a smaller constant, it interpolates the loads), first order with constant extrapolation; they are only
conditionally stable: the explicit schemes diverge once H exceeds a fraction of the period of the stiffest coupled
mode (wheel on rail-pad mode of the real system, a few kHz), Jacobi earlier than Gauss-Seidel. The implicit scheme
is stable for any H and differs from the monolithic solution only by the linear-in-time interpolation inside the
step (second order); its cost is the number of iterations (IQN-ILS: typically 2-4 at tol = 1e-6).

Interface Jacobians (``interface_jacobians``, cosim/README.md): the loads carry the contact stiffness ``k_W`` and
the rail displacement ``u_ref_W`` they were evaluated with, which the track integrates implicitly (the stiff
rail-on-contact mode leaves the exchange); with Gauss-Seidel the track's reply also carries its condensed
compliance at the contact (``obs.compliance_W``), handed to a vehicle that has ``set_compliance`` (the toy; not
the real car yet). Both explicit schemes keep their order (second with linear extrapolation). With
``interface_model`` the track's first reply carries its impulse response at a contact point, and the vehicle
integrates a local model of the rail under each wheel with it (:mod:`cosim.interface_model`), corrected by every
reply. ``pipelined``: Gauss-Seidel's messages with the vehicle one macro step ahead (it advances step k+1 on the
track's state of t_{k-1} while the track integrates the loads of step k; both compute at once); it diverges on the
real car (cosim/README.md). ``load_timing = "end"``: the track applies each load sample at the end of its vehicle
step (the vehicle labels it with the start).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from railcore.strict import ConfigError, param

from .accel import make_accelerator
from .errors import CosimError, CosimTimeout, PeerLostError
from .fields import LoadField, RailStateField
from .protocol import Kind, loads_message, parse_loads, parse_rail_state, rail_state_message
from .signals import ContactLoads, RailStates
from .transport import Channel

__all__ = ["CouplingSettings", "CouplingResult", "drive_vehicle", "serve_track", "macro_steps", "n_macro"]


@dataclass(frozen=True)
class CouplingSettings:
    """Coupling scheme settings (TOML table ``[cosim]``)."""

    scheme: Literal["gauss-seidel", "jacobi", "implicit", "pipelined"] = param(
        "gauss-seidel", "-", "coupling scheme (pipelined: Gauss-Seidel's messages with the vehicle one macro step "
        "ahead of the track, both computing at once; needs interface_jacobians, cosim/README.md)")
    macro_step: float = param(1e-3, "s", "macro (exchange) step, an integer multiple of the vehicle step", gt=0.0)
    duration: float = param(1.0, "s", "simulated time of the coupled run after the start", gt=0.0)
    extrapolation: Literal["constant", "linear"] = param("linear", "-", "explicit predictor of the peer's signal")
    acceleration: Literal["none", "constant", "aitken", "iqn-ils"] = param("iqn-ils", "-", "implicit update")
    omega0: float = param(0.5, "-", "initial / constant relaxation factor", gt=0.0, le=1.0)
    reuse: int = param(0, "-", "IQN-ILS: macro steps whose secant pairs are reused", ge=0)
    tol: float = param(1e-6, "-", "implicit: relative residual of the interface rail displacement", gt=0.0)
    abs_floor: float = param(1e-9, "m", "implicit: displacement norm below which the residual is absolute", gt=0.0)
    max_iter: int = param(30, "-", "implicit: iterations per macro step", ge=1)
    on_no_convergence: Literal["warn", "error"] = param("warn", "-", "what to do after max_iter iterations")
    timeout: float = param(60.0, "s", "longest wait for the peer's next message", gt=0.0)
    connect_timeout: float = param(60.0, "s", "longest wait for the peer to appear and answer the handshake",
                                   gt=0.0)
    substep_loads: bool = param(True, "-", "send the loads of every vehicle step (else only the macro-step end)")
    contact_dampers: bool = param(True, "-", "send each contact point's rail-velocity damper (creep tangent and "
                                  "hysteresis, contact.rail_damping) so that the track integrates the velocity-"
                                  "dependent part of the forces implicitly; false: zero-order-hold forces, which "
                                  "drive a ~3 kHz limit cycle of the creep forces on the light rail at 0.1 ms")
    interface_jacobians: bool = param(False, "-", "also send each contact point's stiffness Jacobian (tangent "
                                      "normal patch stiffness n_exp N / delta along its normal) and the rail "
                                      "displacement it used, so that the track integrates the stiff contact "
                                      "implicitly (the rail-on-contact mode leaves the exchange: Gauss-Seidel "
                                      "at 0.5 ms without iterations, with extrapolation = \"constant\" on the "
                                      "real car, cosim/README.md); needs contact_dampers")
    load_timing: Literal["start", "end"] = param("start", "-", "when the track applies a vehicle step's load "
                                                 "sample: \"end\" of that vehicle step (as a macro step of one "
                                                 "vehicle step does, for every macro step), or \"start\" (the "
                                                 "sample's label: at macro steps of n > 1 vehicle steps the first "
                                                 "sample of each macro step is skipped and the others applied one "
                                                 "vehicle step earlier than at n = 1)")
    interface_model: bool = param(False, "-", "Gauss-Seidel with interface_jacobians: the vehicle integrates a "
                                  "local model of the rail under each wheel (the track's discrete impulse response "
                                  "at a contact point, sent once at the start, with the wheel's contact stiffness "
                                  "and dampers implicit in each vehicle step), so that within the macro step the "
                                  "wheel sees the rail yield; the exchanged rail state corrects what the model "
                                  "misses (cosim/README.md, \"Interface Jacobians\")")
    interface_directions: Literal["vertical", "all"] = param(
        "all", "-", "interface_model: the rail directions the model carries (all: the 3x3 response at the contact "
        "point; vertical: world z only, which left the flange-contact episodes of the curve as they were)")
    interface_increment: bool = param(False, "-", "interface_model: predict each step's force with the last "
                                      "step's wheel-driven increment too (true drove the lateral creep forces into "
                                      "an oscillation on the real car; false: only the rail's own motion enters)")
    interface_dampers: bool = param(True, "-", "interface_model: the wheels' contact dampers c_W act on the model's "
                                    "rail velocity implicitly (false: the contact stiffness k_W only)")
    interface_taps: int = param(100, "-", "interface_model: length of the impulse response kept, in track steps",
                                ge=1, le=2000)

    def __post_init__(self) -> None:
        if self.load_timing == "end" and not self.substep_loads:
            raise ConfigError("cosim.coupling.load_timing = \"end\" needs substep_loads = true (the track takes the "
                              "vehicle step from the spacing of the load samples)")
        if self.interface_model and not (self.interface_jacobians and self.scheme in ("gauss-seidel", "pipelined")):
            raise ConfigError("cosim.coupling.interface_model = true needs interface_jacobians = true and scheme = "
                              f"\"gauss-seidel\" or \"pipelined\" (got interface_jacobians = "
                              f"{self.interface_jacobians}, scheme = {self.scheme!r}): the vehicle's model of the "
                              "rail is the other half of the track's stiffness Jacobians, corrected by the track's "
                              "reply to the loads the vehicle sent")
        if self.scheme == "pipelined" and not self.interface_jacobians:
            raise ConfigError("cosim.coupling.scheme = \"pipelined\" needs interface_jacobians = true (and "
                              "interface_model = true to be accurate): the vehicle runs a macro step ahead of the "
                              "track's latest state")

    def setup(self) -> dict[str, Any]:
        """What both sides must agree on at the handshake."""
        d = asdict(self)
        for k in ("timeout", "connect_timeout", "on_no_convergence"):
            d.pop(k)
        return d


def macro_steps(settings: CouplingSettings, dt_vehicle: float) -> tuple[int, int]:
    """(vehicle steps per macro step, number of macro steps); ConfigError if H is not a multiple of dt."""
    ratio = settings.macro_step / dt_vehicle
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"cosim.macro_step = {settings.macro_step:g} s must be an integer multiple of the vehicle "
                          f"step {dt_vehicle:g} s (ratio {ratio:.6g}); set it to e.g. {max(n, 1) * dt_vehicle:g} s")
    return n, n_macro(settings)


def n_macro(settings: CouplingSettings) -> int:
    """Number of macro steps: duration / macro_step rounded up (to the nearest if within 1e-9)."""
    steps = settings.duration / settings.macro_step
    return int(round(steps) if abs(steps - round(steps)) < 1e-9 * max(1.0, steps) else math.ceil(steps))


@dataclass
class CouplingResult:
    """Summary of a coupled run (vehicle side)."""

    steps: int = 0
    t_end: float = 0.0
    iterations: list[int] = field(default_factory=list)
    residuals: list[float] = field(default_factory=list)
    wall: dict[str, float] = field(default_factory=lambda: {"vehicle": 0.0, "track": 0.0, "exchange": 0.0,
                                                            "logging": 0.0, "total": 0.0})
    rail_states: list[RailStates] = field(default_factory=list)
    #: messages the vehicle's transport dropped unread, by reason (zenoh: unauthenticated, bad-mac, replayed, ...)
    rejected: dict[str, int] = field(default_factory=dict)


def _residual(x_new: RailStates, x_old: RailStates, floor: float) -> float:
    du = np.linalg.norm((x_new.u_W - x_old.u_W).ravel())
    return float(du / max(float(np.linalg.norm(x_new.u_W.ravel())), floor))


def _progress(enabled: bool, total: float, desc: str, vehicle=None):
    """The run's progress bar (:mod:`cosim.progress`: simulated time, the car's position, wall s per simulated s,
    ETA) or None."""
    from .progress import sim_progress

    sim = getattr(vehicle, "sim", None)
    position = (lambda: float(sim.s[0])) if sim is not None and hasattr(sim, "s") else None
    return sim_progress(enabled, total, desc, position)


def drive_vehicle(vehicle, channel: Channel, settings: CouplingSettings, scen_hash: str, recorder=None,
                  progress: bool = False, keep_states: bool = False) -> CouplingResult:
    """Run the vehicle side of a coupled simulation to ``settings.duration``; returns a :class:`CouplingResult`.

    ``recorder`` (optional, e.g. :class:`cosim.log.CosimRecorder`) gets ``record_step(**data)`` once per macro
    step. Any failure is reported to the peer (ERROR message) before it is re-raised."""
    wall0 = time.perf_counter()
    res = CouplingResult()
    try:
        _, n_steps = macro_steps(settings, vehicle.dt)
        channel.handshake(scen_hash, settings.setup(), settings.connect_timeout)
        H, t0 = settings.macro_step, float(vehicle.t)
        # the stations must cover the wheels while the data are used: the next step (Gauss-Seidel, implicit), the
        # step after it (Jacobi); implicit stations are also interpolated from the previous sample (predictor)
        horizon = H if settings.scheme == "gauss-seidel" else 2 * H
        pipelined = settings.scheme == "pipelined"
        loads = vehicle.initial_loads()
        stations = vehicle.stations(horizon)
        channel.send(loads_message(loads, stations, 0))
        r_prev, obs0 = None, None
        r_last, obs0 = parse_rail_state(channel.expect(Kind.RAIL_STATE, 0, 0))
        # the vehicle side of the interface Jacobians (Gauss-Seidel: the track's reply answers the loads of the
        # same step, so the rail's response to the vehicle's input beyond the extrapolated one is consistent)
        take_g = settings.interface_jacobians and settings.scheme == "gauss-seidel" and \
            hasattr(vehicle, "set_compliance")
        if take_g and "compliance_W" in obs0:
            vehicle.set_compliance(obs0["compliance_W"])
        if settings.interface_model:
            if "interface_kernel_u" not in obs0 or not hasattr(vehicle, "set_interface_kernel"):
                raise CosimError("interface_model = true: the track sent no interface kernel, or the vehicle "
                                 f"({type(vehicle).__name__}) has no interface model")
            vehicle.set_interface_kernel(obs0["interface_kernel_u"], obs0["interface_kernel_v"],
                                         float(obs0["interface_kernel_dt"][0]), settings.interface_directions)
            vehicle.interface.increment = settings.interface_increment
            vehicle.interface.dampers = settings.interface_dampers
        res.wall["startup"] = time.perf_counter() - wall0  # handshake + the track's start (static solve)
        accel = make_accelerator(settings.acceleration, settings.omega0, settings.reuse) \
            if settings.scheme == "implicit" else None
        bar = _progress(progress, n_steps * H, f"cosim {settings.scheme}", vehicle)
        for k in range(n_steps):
            t_next = t0 + (k + 1) * H
            w = {"vehicle": 0.0, "exchange": 0.0, "track": 0.0}
            residual_hist: list[float] = []
            if pipelined:
                # the vehicle runs one macro step ahead: it advances on the track's state of the step before (held,
                # plus its interface model's motion since then) while the track integrates the loads it sent last;
                # then it sends these loads and takes the track's answer to the previous ones
                c = time.perf_counter()
                out = vehicle.advance(t_next, RailStateField(None, r_last, "constant"))
                w["vehicle"] += time.perf_counter() - c
                send = out if settings.substep_loads else out.sample(-1)
                st_used = vehicle.stations(horizon)
                c = time.perf_counter()
                channel.send(loads_message(send, st_used, k + 1))
                if k > 0:
                    msg = channel.expect(Kind.RAIL_STATE, k, 0)
                    r_new, obs = parse_rail_state(msg)
                    w["track"] += float(msg.meta.get("wall_track", 0.0))
                else:  # the track's start state again (its observations without the start's interface kernel)
                    r_new, obs = r_last, {n: v for n, v in obs0.items() if not n.startswith("interface_kernel")}
                if k == n_steps - 1:  # the last answer: the track's state at the end of the run
                    msg = channel.expect(Kind.RAIL_STATE, k + 1, 0)
                    r_new, obs = parse_rail_state(msg)
                    w["track"] += float(msg.meta.get("wall_track", 0.0))
                w["exchange"] += time.perf_counter() - c
                iters = 1
            elif settings.scheme != "implicit":
                field_ = RailStateField(r_prev, r_last, settings.extrapolation)
                c = time.perf_counter()
                out = vehicle.advance(t_next, field_)
                w["vehicle"] += time.perf_counter() - c
                send = out if settings.substep_loads else out.sample(-1)
                st_used = vehicle.stations(horizon)
                c = time.perf_counter()
                channel.send(loads_message(send, st_used, k + 1))
                msg = channel.expect(Kind.RAIL_STATE, k + 1, 0)
                w["exchange"] += time.perf_counter() - c
                r_new, obs = parse_rail_state(msg)
                w["track"] += float(msg.meta.get("wall_track", 0.0))
                if take_g and "compliance_W" in obs:
                    vehicle.set_compliance(obs["compliance_W"])
                iters = 1
            else:
                cp = vehicle.checkpoint()
                stations_k = st_used = vehicle.stations(horizon)
                guess = RailStateField(r_prev, r_last, settings.extrapolation, clamp=True).states(
                    stations_k.side, stations_k.s_rail, t_next)
                scale = H
                accel.new_step()
                converged = False
                for it in range(settings.max_iter):
                    if it > 0:
                        vehicle.restore(cp)
                    c = time.perf_counter()
                    out = vehicle.advance(t_next, RailStateField(r_last, guess, "linear"))
                    w["vehicle"] += time.perf_counter() - c
                    send = out if settings.substep_loads else out.sample(-1)
                    c = time.perf_counter()
                    channel.send(loads_message(send, stations_k, k + 1, it))
                    msg = channel.expect(Kind.RAIL_STATE, k + 1, it)
                    w["exchange"] += time.perf_counter() - c
                    w["track"] += float(msg.meta.get("wall_track", 0.0))
                    r_tilde, obs = parse_rail_state(msg)
                    rr = _residual(r_tilde, guess, settings.abs_floor)
                    residual_hist.append(rr)
                    if rr < settings.tol:
                        converged = True
                        break
                    x_new = accel.update(guess.vector(scale), r_tilde.vector(scale))
                    guess = r_tilde.with_vector(x_new, scale)
                iters = it + 1
                r_new = r_tilde
                if not converged:
                    text = (f"implicit coupling did not converge in macro step {k + 1} (t = {t_next:.6f} s): "
                            f"residual {residual_hist[-1]:.3e} after {iters} iterations (tol {settings.tol:g})")
                    if settings.on_no_convergence == "error":
                        raise CosimError(text + "; reduce cosim.macro_step or raise cosim.max_iter")
                    warnings.warn(text, RuntimeWarning, stacklevel=2)
            if settings.scheme not in ("jacobi", "pipelined"):  # there the wait for the peer overlaps its work
                w["exchange"] = max(0.0, w["exchange"] - w["track"])
            r_prev, r_last = r_last, r_new
            res.steps, res.t_end = k + 1, t_next
            res.iterations.append(iters)
            res.residuals.append(residual_hist[-1] if residual_hist else float("nan"))
            if keep_states:
                res.rail_states.append(r_new)
            for key, v in w.items():
                res.wall[key] += v
            if recorder is not None:
                c = time.perf_counter()
                recorder.record_step(step=k + 1, t=t_next, loads=out, stations=st_used, rail=r_new,
                                     track_obs=obs, vehicle_obs=vehicle.observe(), iterations=iters,
                                     residuals=residual_hist, wall=dict(w))
                res.wall["logging"] += time.perf_counter() - c
            if bar is not None:
                bar.update(H)
        if bar is not None:
            bar.close()
        channel.stop(res.t_end)
        try:  # the track's acknowledgement; our results are complete already, so a vanished track is fine here
            channel.expect(Kind.STOP, timeout=min(settings.timeout, 10.0))
        except (PeerLostError, CosimTimeout):
            pass
    except BaseException as exc:
        channel.fail(exc)
        raise
    finally:
        res.wall["total"] = time.perf_counter() - wall0
    return res


def serve_track(track, channel: Channel, settings: CouplingSettings, scen_hash: str, observe: bool = True,
                progress: bool = False) -> int:
    """Run the track side until the vehicle sends STOP; returns the number of macro steps served.

    Every RAIL_STATE reply carries ``meta["wall_track"]`` (s of track work for that message: integration, rail
    state at the stations, observations) and, when
    ``observe``, the track's :meth:`observe` arrays (prefixed ``obs.``) so the vehicle side can log them."""
    try:
        channel.handshake(scen_hash, settings.setup(), settings.connect_timeout)
        H = settings.macro_step
        msg = channel.expect(Kind.LOADS, 0, 0)
        loads0, stations = parse_loads(msg)
        t0 = float(loads0.t[-1])
        c = time.perf_counter()
        kernel = None
        if settings.interface_model:  # before the start: the kernel's runs restart the track
            make_kernel = getattr(track, "interface_kernel", None)
            if make_kernel is None:
                raise CosimError(f"track: interface_model = true, but {type(track).__name__} has no interface_kernel")
            kernel = make_kernel(loads0, settings.interface_taps)
        track.start(loads0)
        wall = time.perf_counter() - c

        compliance = getattr(track, "compliance", None) if settings.interface_jacobians else None

        def reply(step: int, it: int, wall_s: float, loads: ContactLoads | None = None, first: dict | None = None
                  ) -> None:
            # the rail state at the stations (equation 10 with rates) and the observations are track work too:
            # counted in wall_track, so that the vehicle's "exchange" is the transport and codec only
            c = time.perf_counter()
            extra = track.observe() if observe else None
            if first:
                extra = {**(extra or {}), **first}
            if compliance is not None and loads is not None:
                G = compliance(loads)  # the condensed compliance at the contact points (interface Jacobians)
                if G is not None:
                    extra = dict(extra or {})
                    extra["compliance_W"] = G
            rail = track.rail_state(stations)
            wall_s += time.perf_counter() - c
            channel.send(rail_state_message(rail, step, it, extra, {"wall_track": wall_s}))

        vstep = [H]  # the vehicle step (s): the spacing of the load samples of the last LOADS with several

        def offset(loads: ContactLoads) -> float:
            # load_timing = "end": a sample applies at the end of its vehicle step (the label is its start); the
            # vehicle step is the samples' spacing (substep_loads, checked by CouplingSettings)
            if settings.load_timing != "end":
                return 0.0
            if loads.m > 1:
                vstep[0] = float(loads.t[-1] - loads.t[-2])
            return vstep[0]

        reply(0, 0, wall, loads0, kernel)
        accepted_tail: ContactLoads = loads0.sample(-1)  # last load sample of the last accepted step
        prev_tail: ContactLoads | None = None
        step = 0
        if settings.scheme == "jacobi":
            n_steps = n_macro(settings)
            while True:
                if step == n_steps:
                    msg = channel.expect(Kind.STOP)
                    channel.stop(msg.t)
                    return step
                hist = accepted_tail if prev_tail is None or prev_tail.t[-1] >= accepted_tail.t[-1] \
                    else ContactLoads.concat([prev_tail, accepted_tail])
                c = time.perf_counter()
                track.advance(t0 + (step + 1) * H, LoadField(hist, settings.extrapolation, offset(hist)))
                wall = time.perf_counter() - c
                reply(step + 1, 0, wall, accepted_tail)
                msg = channel.recv()
                if msg.kind == Kind.STOP:
                    channel.stop(msg.t)
                    return step + 1
                if msg.kind != Kind.LOADS or msg.step != step + 1:
                    raise CosimError(f"track: expected LOADS of step {step + 1}, got {msg.kind.name} {msg.step}")
                new, stations = parse_loads(msg)
                offset(new)  # remember the vehicle step
                prev_tail, accepted_tail = accepted_tail, new.sample(-1)
                step += 1
        cp = None
        last_loads = None
        while True:
            msg = channel.recv()
            if msg.kind == Kind.STOP:
                channel.stop(msg.t)
                return step
            if msg.kind != Kind.LOADS:
                raise CosimError(f"track: expected LOADS, got {msg.kind.name}")
            new, stations = parse_loads(msg)
            if msg.iter == 0:
                if msg.step != step + 1:
                    raise CosimError(f"track: expected LOADS of step {step + 1}, got step {msg.step}")
                if last_loads is not None:
                    accepted_tail = last_loads.sample(-1)
                step = msg.step
                if settings.scheme == "implicit":
                    cp = track.checkpoint()
            else:
                if settings.scheme != "implicit" or msg.step != step or cp is None:
                    raise CosimError(f"track: unexpected iteration {msg.iter} of step {msg.step} "
                                     f"(scheme {settings.scheme}, current step {step})")
                track.restore(cp)
            last_loads = new
            c = time.perf_counter()
            hist = new if accepted_tail.t[-1] >= new.t[0] else ContactLoads.concat([accepted_tail, new])
            track.advance(t0 + step * H, LoadField(hist, "constant", offset(new)))
            reply(step, msg.iter, time.perf_counter() - c, new)
    except BaseException as exc:
        channel.fail(exc)
        raise
