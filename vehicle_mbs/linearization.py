"""Per-step linearization of the stiff wheel-rail forces for explicit integration (see vehicle_mbs.model).

The contact forces are evaluated once per step and frozen (zero-order hold). Two stiff parts would make that
unstable and are linearized inside the step, where exudyn's explicit RK integrates them with the bodies:

* normal contact: per wheel a ground spring with the tangent Hertz stiffness K_c = sum 1.5 N / delta n n^T,
  reset to zero force at every step start, plus a frozen correction of its O(h) ground-damper bias (with mid-step
  sampling, VehicleSimulation's default, the spring is centred at the predicted mean position of the step instead
  (:func:`vehicle_mbs.step_forces.mid_step_rates`) and the correction is left out: its mean over the step is then
  ~zero, so the frozen loads the vehicle records are the forces applied; tests/test_vehicle_momentum.py). The
  spring has no stiffness along the track (:func:`spring_normals`, and what exudyn gets is projected again as the
  track turns, :meth:`ContactLinearization.apply_springs`): the rail is uniform along it, and a ground spring
  stiff along the rolling direction turned the rolling speed into a spurious force;
* spin creep: per wheelset a bogie -> wheelset torsional damper d = sum f11 r^2 / V about the axle, with a
  velocity offset equal to the spin rate at the step start.

:func:`check_step_size` refuses steps the remaining explicit creep coupling cannot take.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from contact.slots import NPATCH
from railcore.strict import ConfigError

from . import _prestep_nb
from .config import VehicleConfig

__all__ = ["cross3", "Centreline", "F_CREEP_REF", "check_step_size", "creep_constants", "creep_tables",
           "spring_normals", "spring_terms", "spin_terms", "rail_velocities", "ContactLinearization"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcasting); several times faster than np.cross on small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out



class Centreline:
    """Fast linear lookup of r_c and A_T on a fine table (ds = 0.05 m: chord error < 1e-6 m on R = 300 m)."""

    def __init__(self, geometry: Any, ds: float = 0.05):
        lo = float(getattr(geometry, "s_begin", 0.0))
        hi = lo + float(geometry.length) if not hasattr(geometry, "s_end") else float(geometry.s_end)
        n = max(2, int(math.ceil((hi - lo) / ds)) + 1)
        self.s = np.linspace(lo, hi, n)
        self.ds = self.s[1] - self.s[0]
        self.lo, self.hi = lo, hi
        r, A = geometry.centreline(self.s)
        self.r = np.asarray(r)
        self.A = np.asarray(A)
        self.dr = np.diff(self.r, axis=0)
        self.dA = np.diff(self.A, axis=0)
        self.n_max = len(self.s) - 2

    def __call__(self, s: np.ndarray):
        u = (s - self.lo) * (1.0 / self.ds)
        i = u.astype(np.intp)
        np.clip(i, 0, self.n_max, out=i)
        f = u - i
        return self.r[i] + f[:, None] * self.dr[i], self.A[i] + f[:, None, None] * self.dA[i]


#: creep coefficient used for the step-size check (N): G a b C_ij at a static wheel load of 50-80 kN
F_CREEP_REF = 1.0e7


def check_step_size(config: VehicleConfig) -> None:
    """Refuse a step the explicit creep coupling cannot take (ConfigError naming solver.dt).

    Frozen lateral and yaw creep forces relax at lambda_lat = 2 f / (V m_ws) and lambda_yaw = 2 f e^2 / (V Izz)
    and need dt lambda < 2; the spin-creep remainder left by the capped torsional damper needs
    dt 2 f r0^2 / (V Iyy) < 2.8 (f = F_CREEP_REF, e = half the contact distance; found by runs at 5, 10 and
    16.7 m/s: 1.9 and 2.3 are stable, 3.8 is not). All rates grow as 1 / V."""
    v = config.vehicle
    ws = v.wheelset
    V = config.run.speed
    e = 0.5 * ws.flange_back_spacing + 0.070
    lam_lat = 2 * F_CREEP_REF / (V * ws.mass)
    lam_yaw = 2 * F_CREEP_REF * e * e / (V * ws.Izz)
    lam_spin = 2 * F_CREEP_REF * ws.wheel_radius**2 / (V * ws.Iyy)
    dt_max = min(2.0 / max(lam_lat, lam_yaw), 2.8 / lam_spin)
    if config.solver.dt > dt_max:
        raise ConfigError(
            f"solver.dt = {config.solver.dt:g} s is too large for run.speed = {V:g} m/s: the explicit creep "
            f"coupling is stable only for dt <= {dt_max:.3g} s at this speed (creep relaxation rates grow as 1/V). "
            f"Reduce solver.dt or raise the speed.")


def creep_tables(config: VehicleConfig):
    """Shear modulus G (Pa), the Kalker C11 table (log(a / b) nodes (61,), C11 values (61,)) and the creep
    regularization speed (m/s) for the spin damper; C11(a, b) = interp(log(a / b), nodes, values)."""
    G, nu, v_min = 8.0e10, 0.28, 0.1
    lg = np.linspace(-3.0, 3.0, 61)  # log(a / b); tabulated once, interpolated every step
    try:
        from .contact_setup import contact_config

        cc = contact_config(config.vehicle, config.contact)
        G, nu, v_min = cc.polach.G, cc.polach.nu, cc.v_min
        from contact.kalker import kalker_coefficients

        tab = np.asarray(kalker_coefficients(np.exp(lg), np.ones_like(lg), nu)[0], dtype=float)
    except ImportError:  # contact package absent: Kalker C11 ~ 4.5 for round contacts (tests with the double)
        tab = np.full(lg.shape, 4.5)
    return G, lg, tab, v_min


def creep_constants(config: VehicleConfig):
    """Shear modulus G (Pa), C11(a, b) (Kalker, -) and the creep regularization speed (m/s) for the spin damper."""
    G, lg, tab, v_min = creep_tables(config)

    def c11(a, b):
        return np.interp(np.log(a / b), lg, tab)

    return G, c11, v_min


def stiffness_penetration(batch) -> np.ndarray:
    """Penetrations (4,NSLOT) m for the springs' stiffness 1.5 N / delta: a batch of the conformal model carries
    each patch's own exponent n = d ln N / d ln delta (``n_exp``; ~1.1-1.3 on a flat, conformal flange arc, where
    Hertz's 1.5 over-stiffened the springs and biased the 0.5 ms step by ~3 %, benchmarks/bench_vehicle.py), whose
    tangent n N / delta equals 1.5 N / (1.5 delta / n); Hertz patches (n = 1.5, or no n_exp) keep delta bitwise."""
    pen = np.asarray(batch.penetration, dtype=float)
    ne = getattr(batch, "n_exp", None)
    if ne is None:
        return pen
    ne = np.asarray(ne, dtype=float)
    hertz = (ne == 1.5) | ~(ne > 0.0)
    return np.where(hertz, pen, pen * 1.5 / np.where(hertz, 1.5, ne))


def spring_normals(fn: np.ndarray, xi_W: np.ndarray | None) -> np.ndarray:
    """The patches' normal forces fn (4,NSLOT,3) N without their components along the track tangents xi_W (4,3)
    (unit, W) at the wheelsets: fn - (fn . xi) xi; fn itself if xi_W is None. What the linearization springs use.

    The rail is uniform along the track (to O(x_lead / R) ~ 1e-4 in a curve), so a displacement of a wheelset
    along it leaves every penetration unchanged: the true tangent stiffness k n n^T has no xi column. The strip
    model's normal is the wheel's, in its axle plane: on a wheelset yawed by psi against the track it leans
    -psi n_y along xi (~6 mrad on the leading flanging wheel in R = 300 m). A ground spring with that normal took
    the rolling speed for a penetration rate V n_xi ~ 0.1 m/s: a +-K V n_xi h/2 force ramp over every step
    (+-20 kN at 0.5 ms) whose response within the step left a mean force ~K^2 V n_xi h^3 / (24 m_ws) (~0.5 kN
    per flanging wheel at 0.5 ms) that the frozen loads, and so the records, do not contain (issue 14: the
    curving balance 4-6 % off at 0.5 ms; tests/test_vehicle_momentum.py). The stiffness lost is k n_xi^2 ~ 4e-5 k."""
    fn = np.asarray(fn, dtype=float)
    if xi_W is None:
        return fn
    xi = np.asarray(xi_W, dtype=float)[:, None, :]                   # (4, 1, 3)
    return fn - (fn * xi).sum(axis=-1, keepdims=True) * xi


def spring_terms(p, A, v, w, act, pen, fn, pw, v_rail, K_set, marker_local2, h, k_cap):
    """The numpy reference of the contact linearization springs (:meth:`ContactLinearization.update_springs`).

    Returns (K_new (8,3,3) N/m: K_set with the rows in upd replaced, upd (8,) bool: stiffness changed by > 2 %
    (or to zero), pts (8,3) m: the springs' offsets = axle points now, F_c (4,3) N, M_c (4,3) N m: the frozen
    bias correction per wheelset). Contact arrays in the patch slots of :mod:`contact.slots`: act, pen (4,NSLOT),
    fn, pw (4,NSLOT,3); ``v_rail`` (4,NSLOT,3) m/s rail velocity at the contact points or None (rigid)."""
    N = np.sqrt((fn * fn).sum(axis=-1))
    ok = act & (pen > 1e-9) & (N > 0.0)
    k = np.zeros_like(N)
    k[ok] = 1.5 * N[ok] / pen[ok]
    n = fn / np.where(N > 0, N, 1.0)[..., None]
    kn = k[..., None] * n                                             # (4, NSLOT, 3)
    kn8, n8 = kn.reshape(8, NPATCH, 3), n.reshape(8, NPATCH, 3)
    # per wheel the sum over its patches, in patch order
    Kw = kn8[:, 0, :, None] * n8[:, 0, None, :] + kn8[:, 1, :, None] * n8[:, 1, None, :]  # (8, 3, 3)
    for j in range(2, NPATCH):
        Kw = Kw + kn8[:, j, :, None] * n8[:, j, None, :]
    # the springs are integrated by the explicit RK: keep h omega <= 2 (RK4 limit 2.8) on a wheelset
    tr = Kw[:, 0, 0] + Kw[:, 1, 1] + Kw[:, 2, 2]
    scale = np.minimum(1.0, k_cap / np.maximum(tr, 1e-30))
    Kw *= scale[:, None, None]
    arm = (A[3:, None, :, :] @ marker_local2[None, :, :, None])[..., 0]  # (4, 2, 3) axle pts - CG
    pts = (p[3:, None, :] + arm).reshape(8, 3)
    K_new = np.array(K_set, dtype=float, copy=True)
    Kf, Ks = Kw.reshape(8, 9), K_new.reshape(8, 9)
    dK = np.abs(Kf - Ks).max(axis=1)
    upd = (dK > 0.02 * np.maximum(np.abs(Ks).max(axis=1), 1e-30)) | ((dK > 0) & ~Kf.any(axis=1))
    K_new[upd] = Kw[upd]
    # frozen bias correction (ContactLinearization.update_springs)
    v_a = v[3:, None, :] + cross3(w[3:, None, :], arm)                 # (4, 2, 3)
    Fw = (K_new.reshape(4, 2, 3, 3) @ v_a[..., None])[..., 0]
    v_rel = -(v[3:, None, :] + cross3(w[3:, None, :], pw - p[3:, None, :]))  # v_rail - v_wheel (rigid)
    if v_rail is not None:
        v_rel = v_rel + np.where(ok[..., None], v_rail, 0.0)
    ddelta = (n * v_rel).sum(axis=-1)                                 # (4, NSLOT)
    kd = (kn * (ddelta * np.repeat(scale.reshape(4, 2), NPATCH, axis=1))[..., None]).reshape(4, 2, NPATCH, 3)
    Fk = Fw
    for j in range(NPATCH):
        Fk = Fk + kd[:, :, j]
    Fw = 0.5 * h * Fk
    return K_new, upd, pts, Fw.sum(axis=1), cross3(arm, Fw).sum(axis=1)


def rail_velocities(batch, rail_state):
    """Rail velocities v_W (4,NSLOT,3) m/s at the contact points the springs use (active, penetrating, loaded),
    from the flexible-track ``rail_state(side, s_rail)`` callable; None on a rigid track (rail_state None)."""
    if rail_state is None:
        return None
    from contact.surfaces import section_states

    act = np.asarray(batch.active, dtype=bool)
    pen = np.asarray(batch.penetration, dtype=float)
    fn = np.asarray(batch.f_normal_W, dtype=float)
    N = np.sqrt((fn * fn).sum(axis=-1))
    ok = act & (pen > 1e-9) & (N > 0.0)
    s_r = np.asarray(batch.s_rail, dtype=float)
    out = np.zeros(fn.shape)
    for side in (0, 1):  # one query per rail (contact.surfaces.section_states)
        kk, j = np.nonzero(ok[:, NPATCH * side:NPATCH * (side + 1)])
        if kk.size:
            out[kk, NPATCH * side + j] = section_states(rail_state, side, s_r[kk, NPATCH * side + j])[2]
    return out


def spin_terms(A, v, w, act, a, b, rolling_radius, G, c11, v_min, r0, d_cap, settling):
    """The numpy reference of the spin creep dampers: damping d (4,) N m s = sum f11 r^2 / V (capped, 0 while
    settling) and velocity offset om_rel (4,) rad/s = the wheelset's spin relative to its bogie now."""
    rr = np.where(act, rolling_radius, 0.0)
    rr = np.where(rr > 0, rr, r0)
    ok = act & (a > 0) & (b > 0)
    f11 = np.where(ok, G * a * b * c11(np.where(ok, a, 1.0), np.where(ok, b, 1.0)), 0.0)
    ib = np.array([1, 1, 2, 2])
    axle = A[ib][:, :, 1]                                             # (4, 3) bogie y axes
    om_rel = np.einsum("ki,ki->k", w[3:] - w[ib], axle)
    if settling:
        d = np.zeros(4)
    else:
        V = np.maximum(np.abs(np.einsum("ki,ki->k", v[3:], A[ib][:, :, 0])), v_min)  # bogie x
        d = np.minimum((f11 * rr**2).sum(axis=1) / V, d_cap)  # h d / Iyy <= 1.5 (explicit RK)
    return d, om_rel


class ContactLinearization:
    """The linearization springs and spin dampers of a built model (``BuiltModel``), updated every step."""

    def __init__(self, built: Any, config: VehicleConfig, dt: float):
        v = config.vehicle
        self.mbs = built.mbs
        self.springs = built.contact_springs
        self.spin_dampers = built.spin_dampers
        self.dt = dt
        self.r0 = v.wheelset.wheel_radius
        self._marker_local2 = built.contact_marker_local[:2]  # the same two axle points on every wheelset
        self._K6 = np.zeros((6, 6))
        self._off8 = np.zeros((8, 6))  # the springs' 6-component offsets (translations set every step)
        self._K_set = np.zeros((8, 3, 3))  # stiffness last sent to each spring (updated on > 2 % change)
        self._K_sent = np.zeros((8, 3, 3))  # what exudyn has: K_set, or P K_set P (apply_springs with xi_W)
        self._G, self._lg, self._c11_tab, self._v_min = creep_tables(config)
        lg, tab = self._lg, self._c11_tab
        self._c11 = lambda a, b: np.interp(np.log(a / b), lg, tab)
        self._d_set = [0.0] * 4  # damping last sent to each spin damper (built with 0)
        self._m_ws, self._Iyy = v.wheelset.mass, v.wheelset.Iyy
        #: the track-turn projection of :meth:`apply_springs` in one compiled call (False: the numpy loop)
        self.fast = _prestep_nb.AVAILABLE
        self._send = np.zeros(8, dtype=np.bool_)
        self.set_step(dt)

    def set_step(self, dt: float) -> None:
        """The integrator step h (s) the springs and dampers are sized for (settling and running differ)."""
        self.dt = dt
        self._k_cap = 4.0 * self._m_ws / dt**2
        self._d_cap = 1.5 * self._Iyy / dt  # well inside the RK4 real-axis limit 2.785

    def state(self) -> np.ndarray:
        """Stiffnesses of the springs (8, 3, 3) N/m, for checkpoints: the kept K_set and what exudyn has (2, 8, 3,
        3)."""
        return np.stack([self._K_set, self._K_sent])

    def set_state(self, K_state: np.ndarray) -> None:
        K_state = np.asarray(K_state, dtype=float)
        if K_state.ndim == 3:  # a K_set alone (exudyn has it as it is)
            K_state = np.stack([K_state, K_state])
        self._K_set = np.array(K_state[0], copy=True)
        self._K_sent = np.array(K_state[1], copy=True)
        for w, obj in enumerate(self.springs):
            self._K6[:3, :3] = self._K_sent[w]
            self.mbs.SetObjectParameter(obj, "stiffness", self._K6)

    def update_springs(self, p, A, v, w, batch, rail_state):
        """Tangent contact stiffness K_c = sum 1.5 N / delta n n^T per wheel (W), zero force at the step start.

        A spring reset to the step-start position acts over the step like a ground-fixed damper K h / 2: its mean
        force is -K v_a h / 2 (v_a: velocity of the spring's axle point), which in steady rolling is spurious
        (v_a . n ~ 1 mm/s from the contact geometry, times 1e9 N/m: ~1 kN per wheelset in curves). Returned is
        the frozen correction per wheelset, force (4,3) N and moment (4,3) N m about the CG:
        F_c = K v_a h / 2 + sum_j k_j n_j ddelta_j h / 2, ddelta_j = n_j . (v_rail - v_wheel) at the contact point
        (the true first-order change of the contact force over the step), so only the physical part remains."""
        act = np.asarray(batch.active, dtype=bool)
        K_new, upd, pts, Fc, Tc = spring_terms(
            p, A, v, w, act, stiffness_penetration(batch), np.asarray(batch.f_normal_W, dtype=float),
            np.asarray(batch.p_wheel_W, dtype=float), rail_velocities(batch, rail_state), self._K_set,
            self._marker_local2, self.dt, self._k_cap)
        self.apply_springs(upd, K_new, pts)
        return Fc, Tc

    def apply_springs(self, upd, K_new, pts, xi_W: np.ndarray | None = None) -> None:
        """Send new stiffnesses (rows ``upd`` of K_new (8,3,3) N/m) and the offsets pts (8,3) m to exudyn.

        Only changed stiffnesses are sent (a 6x6 matrix costs ~8 us per call); the offsets move every step.
        ``xi_W`` (4,3) the track tangents at the wheelsets now: what exudyn gets is P K P, P = I - xi xi^T, sent
        again whenever the track has turned under the stiffness last sent (every step in a curve, never on a
        straight): a stiffness kept for a few steps (the 2 % rule above) would otherwise regain a xi column
        ~K dtheta, which the rolling speed V turns into the spurious force ramp of :func:`spring_normals`."""
        mbs, springs, K6, off = self.mbs, self.springs, self._K6, self._off8
        if upd.any():
            for wh in np.flatnonzero(upd):
                self._K_set[wh] = K_new[wh]
                if xi_W is None:
                    self._K_sent[wh] = K_new[wh]
                    K6[:3, :3] = K_new[wh]
                    mbs.SetObjectParameter(springs[wh], "stiffness", K6)
        if xi_W is not None and self.fast:  # the same in one compiled call (vehicle_mbs._prestep_nb)
            send = self._send
            _prestep_nb.project_springs(self._K_set, self._K_sent, np.asarray(xi_W, dtype=float), upd, send)
            if send.any():
                sent = self._K_sent
                for wh in np.flatnonzero(send).tolist():
                    K6[:3, :3] = sent[wh]
                    mbs.SetObjectParameter(springs[wh], "stiffness", K6)
        elif xi_W is not None:
            Ks, sent = self._K_set, self._K_sent
            xi8 = np.repeat(np.asarray(xi_W, dtype=float), 2, axis=0)           # (8, 3) per wheel
            col = np.abs(np.einsum("wij,wj->wi", sent, xi8)).max(axis=1)        # xi column left in exudyn
            big = np.abs(sent.reshape(8, 9)).max(axis=1)
            for wh in np.flatnonzero(upd | (col > 1e-7 * big)):
                x = xi8[wh]
                Kx = Ks[wh] @ x
                # P K P = K - (K x) x^T - x (x^T K) + (x^T K x) x x^T  (K symmetric)
                Kp = Ks[wh] - np.outer(Kx, x) - np.outer(x, Kx) + float(x @ Kx) * np.outer(x, x)
                sent[wh] = Kp
                K6[:3, :3] = Kp
                mbs.SetObjectParameter(springs[wh], "stiffness", K6)
        off[:, :3] = pts  # rotations stay 0
        rows = off.tolist()  # exudyn converts lists faster than array rows (~1.1 against ~2.6 us per call)
        for wh in range(8):
            mbs.SetObjectParameter(springs[wh], "offset", rows[wh])

    def update_spin_dampers(self, A, v, w, batch, settling: bool) -> None:
        """d = sum f11 r^2 / V per wheelset (Kalker C11 at full adhesion), zero torque at the step start."""
        d, om_rel = spin_terms(A, v, w, np.asarray(batch.active, dtype=bool), np.asarray(batch.a, dtype=float),
                               np.asarray(batch.b, dtype=float), np.asarray(batch.rolling_radius, dtype=float),
                               self._G, self._c11, self._v_min, self.r0, self._d_cap, settling)
        self.apply_spin_dampers(d, om_rel)

    def apply_spin_dampers(self, d, om_rel) -> None:
        """Send damping d (4,) N m s and velocity offsets om_rel (4,) rad/s to exudyn; the damping only where it
        differs from the value last sent (it stays 0 all through settling; ~4 us per call saved)."""
        mbs, last = self.mbs, self._d_set
        for k in range(4):
            obj = self.spin_dampers[k]
            dk = float(d[k])
            if dk != last[k]:
                mbs.SetObjectParameter(obj, "damping", dk)
                last[k] = dk
            mbs.SetObjectParameter(obj, "velocityOffset", float(om_rel[k]))
