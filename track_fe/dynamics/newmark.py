"""Implicit Newmark trapezoidal rule (average acceleration, beta = 1/4, gamma = 1/2) for ``M a + C v + K u = f``
(paper equation 19), with the effective matrix factorized once.

Update from t_n to t_{n+1} = t_n + dt (all arrays of n_free):

    K_eff = K + (2/dt) C + (4/dt^2) M
    K_eff u_{n+1} = f_{n+1} + M (4/dt^2 u_n + 4/dt v_n + a_n) + C (2/dt u_n + v_n)
    a_{n+1} = 4/dt^2 (u_{n+1} - u_n) - 4/dt v_n - a_n
    v_{n+1} = v_n + dt/2 (a_n + a_{n+1})

Unconditionally stable, second order, no numerical damping; for undamped free vibration the energy
``v^T M v / 2 + u^T K u / 2`` is conserved exactly (to round-off). Its only error is a frequency (period)
error: a mode of angular frequency omega is integrated at ``omega_num`` with
``omega_num dt = 2 atan(omega dt / 2)`` (:func:`frequency_error`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from track_fe.dynamics.contact_damping import InfluenceCache, damper_matvec, woodbury_solve
from track_fe.model.solvers import Factorization, factorize

__all__ = ["NewmarkState", "Newmark", "initial_acceleration", "static_solve", "frequency_error", "multirate_report",
           "energy"]


@dataclass(frozen=True)
class NewmarkState:
    """State at time ``t`` (s): displacements ``u`` (m, rad), velocities ``v`` (m/s, rad/s) and accelerations
    ``a`` (m/s^2, rad/s^2), each (n_free,) over the model's free DOFs."""

    t: float
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @staticmethod
    def zeros(n: int, t: float = 0.0) -> NewmarkState:
        """The state at rest, (n,) zeros, at time t (s)."""
        z = np.zeros(n)
        return NewmarkState(t, z, z.copy(), z.copy())


def _mats(M, C, K):
    M = sp.csr_matrix(M)
    K = sp.csr_matrix(K)
    C = sp.csr_matrix(M.shape) if C is None else sp.csr_matrix(C)
    return M, C, K


class Newmark:
    """Trapezoidal-rule integrator with a fixed step ``dt`` (s).

    ``Newmark(M, C, K, dt, solver="auto")`` or ``Newmark(model, dt)`` for any object with attributes M, C, K
    (e.g. ``track_fe.model.assembly.TrackModel``). ``solver`` is a :func:`track_fe.model.solvers.factorize` backend
    name. ``step`` is pure: it never modifies its input state.
    """

    beta = 0.25
    gamma = 0.5

    def __init__(self, M, C=None, K=None, dt: float | None = None, *, solver: str = "auto"):
        if hasattr(M, "M") and hasattr(M, "K"):
            model = M
            dt = C if dt is None else dt
            M, C, K = model.M, getattr(model, "C", None), model.K
        if dt is None or not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"Newmark: time step dt must be a finite positive number of seconds, got {dt!r}")
        self.M, self.C, self.K = _mats(M, C, K)
        self.dt = float(dt)
        self.c0 = 4.0 / self.dt**2
        self.c1 = 2.0 / self.dt
        self.c2 = 4.0 / self.dt
        self.K_eff = (self.K + self.c1 * self.C + self.c0 * self.M).tocsr()
        self.factor: Factorization = factorize(self.K_eff, solver)

    @property
    def n(self) -> int:
        return self.M.shape[0]

    def rhs(self, state: NewmarkState, f_next: np.ndarray) -> np.ndarray:
        """Effective load of the step (n,): ``f_{n+1} + M (c0 u + c2 v + a) + C (c1 u + v)``."""
        u, v, a = state.u, state.v, state.a
        return f_next + self.M @ (self.c0 * u + self.c2 * v + a) + self.C @ (self.c1 * u + v)

    def finish(self, state: NewmarkState, u_next: np.ndarray) -> NewmarkState:
        """Velocities and accelerations at t + dt from the solved displacements (the Newmark update)."""
        a_next = self.c0 * (u_next - state.u) - self.c2 * state.v - state.a
        v_next = state.v + 0.5 * self.dt * (state.a + a_next)
        return NewmarkState(state.t + self.dt, u_next, v_next, a_next)

    def step(self, state: NewmarkState, f_next: np.ndarray, damper=None) -> NewmarkState:
        """Advance one step: the state at ``state.t + dt`` under the load ``f_next`` (n,) (N, N m) at that time.

        ``damper``: :class:`track_fe.dynamics.contact_damping.PointDampers` integrated implicitly: the load at t + dt is
        ``f_next - D_c v_{n+1}`` with ``v_{n+1} = c1 (u_{n+1} - u_n) - v_n``, so
        ``(K_eff + c1 D_c) u_{n+1} = rhs + D_c (c1 u_n + v_n)`` (Sherman-Morrison-Woodbury on the kept factor).
        With the interface stiffness ``damper.K`` the load is ``f_next - D_c v_{n+1} - K_c u_{n+1}`` and the
        matrix ``K_eff + c1 D_c + K_c`` (the same update, :meth:`PointDampers.implicit`)."""
        b = self.rhs(state, np.asarray(f_next, dtype=float))
        if damper is None or damper.c == 0:
            return self.finish(state, self.factor(b))

        cache = getattr(self, "_influence", None)
        if cache is None:
            cache = self._influence = InfluenceCache(self.factor, self.n)
        b = b + damper_matvec(damper, cache, self.c1 * state.u + state.v)
        return self.finish(state, woodbury_solve(b, damper.implicit(self.c1), cache, self.c1))

    def initial_state(self, f0: np.ndarray, u0: np.ndarray | None = None, v0: np.ndarray | None = None,
                      t0: float = 0.0, solver: str = "auto") -> NewmarkState:
        """Consistent initial state: given u0, v0 (default rest) and f0, a0 from :func:`initial_acceleration`."""
        n = self.n
        u0 = np.zeros(n) if u0 is None else np.asarray(u0, float)
        v0 = np.zeros(n) if v0 is None else np.asarray(v0, float)
        a0 = initial_acceleration(self.M, self.C, self.K, u0, v0, f0, solver=solver)
        return NewmarkState(t0, u0, v0, a0)


def initial_acceleration(M, C, K, u0, v0, f0, solver: str = "auto") -> np.ndarray:
    """``a0 = M^{-1} (f0 - C v0 - K u0)`` (n,), the acceleration consistent with equation 19 at t0."""
    M, C, K = _mats(M, C, K)
    r = np.asarray(f0, float) - C @ v0 - K @ u0
    return factorize(M, solver)(r)


def static_solve(K, f, solver: str = "auto") -> np.ndarray:
    """Static displacements ``u = K^{-1} f`` (n,) or (n, k) for SPD K (fixed DOFs already eliminated)."""
    return factorize(sp.csr_matrix(K), solver)(np.asarray(f, float))


def frequency_error(omega, dt: float) -> np.ndarray:
    """Relative frequency error ``(omega_num - omega) / omega`` (-, negative: the rule lengthens periods) of the
    trapezoidal rule, ``omega_num = (2/dt) atan(omega dt / 2)``; omega in rad/s, dt in s. E.g. 1 % at
    ``omega dt = 0.35`` (about 18 steps per period)."""
    w = np.asarray(omega, dtype=float)
    return (2.0 / dt) * np.arctan(0.5 * w * dt) / w - 1.0


def multirate_report(dt_vehicle: float, dt_track: float, f_hz=(10.0, 50.0, 100.0, 200.0, 500.0, 1000.0)) -> dict:
    """Trapezoidal-rule frequency errors (omega_num dt = 2 atan(omega dt / 2)) of the vehicle and track steps (s)
    at frequencies f_hz (Hz): ``{"f_hz": [...], "err_vehicle": [...], "err_track": [...], "ratio": m}`` with the
    relative errors (-, negative = period lengthening) and m = dt_track / dt_vehicle."""
    w = 2 * np.pi * np.asarray(f_hz, float)
    return {
        "f_hz": list(map(float, f_hz)),
        "err_vehicle": frequency_error(w, dt_vehicle).tolist(),
        "err_track": frequency_error(w, dt_track).tolist(),
        "ratio": dt_track / dt_vehicle,
    }


def energy(M, K, state: NewmarkState) -> float:
    """Mechanical energy ``v^T M v / 2 + u^T K u / 2`` (J) of a state."""
    return 0.5 * float(state.v @ (M @ state.v)) + 0.5 * float(state.u @ (K @ state.u))
