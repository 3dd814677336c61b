"""A two-mass toy co-simulation with a closed-form (monolithic) reference, for testing the coupling machinery.

Vehicle side: mass m1 (height z1, up positive) under gravity, on a linear contact spring/damper to the rail:
    F = k_c (z2 + r(t) - z1) + c_c (dz2 + dr(t) - dz1)        (force on the wheel, up; r(t) = a sin(w t))
    m1 ddz1 = F - m1 g
Track side: rail mass m2 on a support spring/damper, loaded by the force on the rail f = -F:
    m2 ddz2 = -k2 z2 - c2 dz2 + f
Both start at rest at z = 0. The split is the same as in the real problem (the contact law lives in the vehicle,
the rail state crosses the interface), and the monolithic 4-state linear ODE integrated by scipy at tight tolerance
is the oracle. Each side integrates with classical RK4 at its own small step, so the coupling error dominates.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from .fields import LoadField, RailStateField
from .signals import ContactLoads, RailStates, Stations

__all__ = ["ToyParams", "ToyVehicle", "ToyTrack", "monolithic", "make_vehicle", "make_track"]


@dataclass(frozen=True)
class ToyParams:
    m1: float = 500.0       # kg
    m2: float = 150.0       # kg
    k_c: float = 1.0e8      # N/m
    c_c: float = 1.0e3      # N s/m
    k2: float = 5.0e7       # N/m
    c2: float = 2.0e4       # N s/m
    g: float = 9.81         # m/s^2
    a: float = 2.0e-4       # m irregularity amplitude
    w: float = 300.0        # rad/s irregularity circular frequency
    dt_vehicle: float = 2.0e-5  # s
    dt_track: float = 2.0e-5    # s
    track_delay: float = 0.0    # s of sleep per track macro step (to make runs slow enough to kill in tests)

    def r(self, t):
        return self.a * np.sin(self.w * t), self.a * self.w * np.cos(self.w * t)


def _rk4_step(acc, t: float, z: float, v: float, h: float) -> tuple[float, float]:
    """One classical Runge-Kutta step of ``z' = v, v' = acc(t, z, v)`` from ``t`` over ``h`` (s): the new
    position (m) and velocity (m/s)."""
    k1z, k1v = v, acc(t, z, v)
    k2z, k2v = v + 0.5 * h * k1v, acc(t + 0.5 * h, z + 0.5 * h * k1z, v + 0.5 * h * k1v)
    k3z, k3v = v + 0.5 * h * k2v, acc(t + 0.5 * h, z + 0.5 * h * k2z, v + 0.5 * h * k2v)
    k4z, k4v = v + h * k3v, acc(t + h, z + h * k3z, v + h * k3v)
    return z + h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z), v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)


class Events:
    """Thread-safe call log shared by the toy participants (for the step-order tests)."""

    def __init__(self):
        self.items: list[tuple] = []
        self._lock = threading.Lock()

    def add(self, *item) -> None:
        with self._lock:
            self.items.append(item)


@dataclass
class ToyVehicle:
    p: ToyParams = field(default_factory=ToyParams)
    events: Events | None = None
    t: float = 0.0
    z: float = 0.0
    v: float = 0.0
    #: send the interface Jacobians with every load sample: k_W = k_c, c_W = c_c (N/m, N s/m, = -d f / d z2 and
    #: -d f / d dz2 of the force on the rail) and the rail state u_ref_W, v_ref_W the force was evaluated with
    jacobians: bool = False
    #: the track's condensed compliance G (m/N) of the rail under the contact (with the contact stiffness),
    #: set by the Gauss-Seidel scheme from the RAIL_STATE reply (None: not used); see :meth:`_rail_seen`
    compliance: float | None = None
    #: (t, g) at the macro-step ends: the track's input g = f_rail + k_W u_ref_W (N) of the last load sample
    g_hist: list = field(default_factory=list)

    @property
    def dt(self) -> float:
        return self.p.dt_vehicle

    @staticmethod
    def _rail(t, rail: RailStateField | None) -> tuple[float, float]:
        if rail is None:
            return 0.0, 0.0
        u, _, du, _ = rail.at([0], [0.0], t)
        return float(u[0, 2]), float(du[0, 2])

    def _rail_seen(self, t, z, v, rail: RailStateField | None) -> tuple[float, float]:
        """Rail state (z2 m, dz2 m/s) the contact uses at t with the wheel at z (m), dz1 = v (m/s).

        Without :attr:`compliance`: the exchanged field. With it (the vehicle side of the interface Jacobians):
        ``z2 = z2_field + G (g - g_pred(t))``, the rail's response to the track's input g = f_rail + k z2 +
        c dz2 = -k_c (r - z1) - c_c (dr - dz1) (N; independent of the rail state for the linear contact law)
        beyond the input the field was computed from, g_pred linear through the last two macro-step ends (the
        field's own extrapolation rule)."""
        z2, v2 = self._rail(t, rail)
        G, h = self.compliance, self.g_hist
        if G is None or rail is None or not h:
            return z2, v2
        if len(h) >= 2:
            (ta, ga), (tb, gb) = h[-2], h[-1]
            g_pred = gb + (gb - ga) * (t - tb) / (tb - ta)
        else:
            g_pred = h[-1][1]
        r, dr = self.p.r(t)
        return z2 + G * (-self.p.k_c * (r - z) - self.p.c_c * (dr - v) - g_pred), v2

    def _force(self, t, z, v, rail: RailStateField | None) -> float:
        z2, v2 = self._rail_seen(t, z, v, rail)
        r, dr = self.p.r(t)
        return self.p.k_c * (z2 + r - z) + self.p.c_c * (v2 + dr - v)

    def _loads(self, ts, fs, refs=None) -> ContactLoads:
        """Loads (m,1) on the rail from the wheel forces ``fs``; with :attr:`jacobians` also the interface
        Jacobians at the rail states ``refs`` [(z2, dz2)] the forces were evaluated with."""
        m = len(ts)
        f = np.zeros((m, 1, 3))
        f[:, 0, 2] = -np.asarray(fs)
        jac = {}
        if self.jacobians:
            k, c, ur, vr = np.zeros((m, 1, 3, 3)), np.zeros((m, 1, 3, 3)), np.zeros((m, 1, 3)), np.zeros((m, 1, 3))
            k[:, 0, 2, 2], c[:, 0, 2, 2] = self.p.k_c, self.p.c_c
            ur[:, 0, 2] = [x[0] for x in refs]
            vr[:, 0, 2] = [x[1] for x in refs]
            jac = {"k_W": k, "u_ref_W": ur, "c_W": c, "v_ref_W": vr}
        return ContactLoads(np.asarray(ts), [0], [0], np.zeros((m, 1)), np.zeros((m, 1, 3)), f, np.ones((m, 1), bool),
                            **jac)

    def initial_loads(self) -> ContactLoads:
        return self._loads([self.t], [self._force(self.t, self.z, self.v, None)], [(0.0, 0.0)])

    def stations(self, horizon: float) -> Stations:
        return Stations([0], [0.0])

    def advance(self, t_end: float, rail: RailStateField | None) -> ContactLoads:
        if self.events is not None:
            self.events.add("vehicle", "advance", t_end, None if rail is None else rail.second.t)
        p, t0 = self.p, self.t
        n = round((t_end - t0) / p.dt_vehicle)
        h = (t_end - t0) / n
        acc = lambda t, z, v: (self._force(t, z, v, rail) - p.m1 * p.g) / p.m1  # noqa: E731
        ts, fs, refs = [], [], []
        z, v = self.z, self.v
        for j in range(n):
            t = t0 + j * h
            z, v = _rk4_step(acc, t, z, v, h)
            tn = t_end if j == n - 1 else t0 + (j + 1) * h
            ts.append(tn)
            fs.append(self._force(tn, z, v, rail))
            if self.jacobians:
                refs.append(self._rail_seen(tn, z, v, rail))
        self.t, self.z, self.v = t_end, z, v
        out = self._loads(ts, fs, refs)
        if self.jacobians:
            g = out.f_W[-1, 0, 2] + self.p.k_c * out.u_ref_W[-1, 0, 2] + self.p.c_c * out.v_ref_W[-1, 0, 2]
            self.g_hist = self.g_hist[-1:] + [(ts[-1], float(g))]
        return out

    def set_compliance(self, compliance_W: np.ndarray) -> None:
        """The track's condensed compliance at the contact point (1,3,3) m/N (its zz entry is used)."""
        self.compliance = float(np.asarray(compliance_W).reshape(-1, 3, 3)[0, 2, 2])

    def checkpoint(self):
        if self.events is not None:
            self.events.add("vehicle", "checkpoint", self.t)
        return (self.t, self.z, self.v, list(self.g_hist))

    def restore(self, cp) -> None:
        if self.events is not None:
            self.events.add("vehicle", "restore", cp[0])
        self.t, self.z, self.v = cp[:3]
        self.g_hist = list(cp[3])

    def observe(self) -> dict[str, np.ndarray]:
        return {"z1": np.array([self.z]), "dz1": np.array([self.v])}


@dataclass
class ToyTrack:
    p: ToyParams = field(default_factory=ToyParams)
    events: Events | None = None
    t: float = 0.0
    z: float = 0.0
    v: float = 0.0

    def start(self, loads: ContactLoads) -> None:
        self.t = float(loads.t[-1])

    def advance(self, t_end: float, loads: LoadField) -> None:
        if self.events is not None:
            self.events.add("track", "advance", t_end, float(loads.h.t[-1]))
        p, t0 = self.p, self.t
        if p.track_delay:
            import time

            time.sleep(p.track_delay)
        n = max(1, round((t_end - t0) / p.dt_track))
        h = (t_end - t0) / n
        f = lambda t: float(loads.arrays_at(t)[2][:, 2].sum())  # noqa: E731
        acc = lambda t, z, v: (-p.k2 * z - p.c2 * v + f(t)) / p.m2  # noqa: E731
        if loads.h.k_W is not None:
            # the interface Jacobians: the force on the rail f + k (u_ref - z2) + c (v_ref - dz2), its rail-state
            # part integrated with the rail (here inside the RK4 stages; the FE track: in its Newmark step)
            def acc(t, z, v):
                k, ur = loads.stiffness_at(t)
                c, vr = loads.dampers_at(t)
                fz = f(t) + float((k[:, 2, 2] * (ur[:, 2] - z)).sum() + (c[:, 2, 2] * (vr[:, 2] - v)).sum())
                return (-p.k2 * z - p.c2 * v + fz) / p.m2
        z, v = self.z, self.v
        for j in range(n):
            t = t0 + j * h
            z, v = _rk4_step(acc, t, z, v, h)
        self.t, self.z, self.v = t_end, z, v

    def compliance(self, loads: ContactLoads) -> np.ndarray | None:
        """Condensed compliance (1,3,3) m/N of the rail at the contact point with the contact stiffness of the
        last load sample: the static ``1 / (k2 + k_W)`` vertically (None without stiffness Jacobians)."""
        if loads.k_W is None:
            return None
        G = np.zeros((1, 3, 3))
        G[0, 2, 2] = 1.0 / (self.p.k2 + float(loads.k_W[-1, 0, 2, 2]))
        return G

    def rail_state(self, stations: Stations) -> RailStates:
        k = stations.side.shape[0]
        u, du = np.zeros((k, 3)), np.zeros((k, 3))
        u[:, 2], du[:, 2] = self.z, self.v
        return RailStates(self.t, stations.side, stations.s_rail, u, np.zeros((k, 3)), du, np.zeros((k, 3)))

    def checkpoint(self):
        if self.events is not None:
            self.events.add("track", "checkpoint", self.t)
        return (self.t, self.z, self.v)

    def restore(self, cp) -> None:
        if self.events is not None:
            self.events.add("track", "restore", cp[0])
        self.t, self.z, self.v = cp

    def observe(self) -> dict[str, np.ndarray]:
        return {"z2": np.array([self.z]), "dz2": np.array([self.v])}


def monolithic(p: ToyParams, t_eval: np.ndarray) -> np.ndarray:
    """(len(t_eval), 4) states [z1, dz1, z2, dz2] of the uncoupled-free (monolithic) ODE, scipy DOP853 rtol 1e-12."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        z1, v1, z2, v2 = y
        r, dr = p.r(t)
        F = p.k_c * (z2 + r - z1) + p.c_c * (v2 + dr - v1)
        return [v1, (F - p.m1 * p.g) / p.m1, v2, (-p.k2 * z2 - p.c2 * v2 - F) / p.m2]

    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), [0.0, 0.0, 0.0, 0.0], method="DOP853", t_eval=t_eval,
                    rtol=1e-12, atol=1e-15, max_step=1e-4)
    return sol.y.T


def make_vehicle(scenario) -> ToyVehicle:
    """Factory used by :func:`cosim.modes.run_coupled` (``scenario``: ToyParams or None)."""
    return ToyVehicle(scenario if isinstance(scenario, ToyParams) else ToyParams())


def make_track(scenario) -> ToyTrack:
    return ToyTrack(scenario if isinstance(scenario, ToyParams) else ToyParams())
