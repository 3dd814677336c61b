"""Linearization of the wheel-rail forces w.r.t. the rail velocity: the contact damper handed to a flexible track.

For a contact point with the creepages ``nu = v_rel_C[:2] / V_eff`` (:mod:`contact.creepage`, ``v_rel = v_wheel -
v_rail``) and the penetration rate ``delta_dot = (v_rail - v_wheel) . n`` (:mod:`contact.normal`), the force ON THE
RAIL, ``f_rail = -(N n + F_x t1 + F_y t2)``, changes with the rail material point velocity v_r (wheel state, spin,
patch and normal load held) as ``d f_rail = -C_W d v_r`` with (all (3,3), N s/m, world frame)

    C_W = T C_t T^T + c_n n n^T,   T = [t1 t2] (3,2),
    C_t = -J / V_eff with its symmetric part clipped to >= 0,   J = d(F_x, F_y) / d(nu_x, nu_y) (2,2)    (R1)
    c_n = hf(e) N / v_ref                                                                          (R2)

J is the tangent of Polach's law (paper equations 17-18, spin included) by central differences of
:func:`contact.polach.polach_forces` at the point's own normal load, semi-axes, creepages and spin: it falls
from Kalker's linear coefficients ``G a b c_ii`` at small creepage to nearly zero in saturation (so a sliding
flange contact hands over almost no damping). c_n is the hysteresis coefficient of equation 16,
``dN/d delta_dot = K delta^1.5 hf / v0``, taken with ``K delta^1.5 ~ N`` and the lower bound ``v0 = v_ref`` of the
reference velocity (exact in persistent rolling contact up to the factor 1 + hf delta_dot / v0). Negative
eigenvalues of the symmetric part (a falling friction law) are clipped and the skew part does no work, so the
damper never feeds energy into the rail.

The track integrates this damper implicitly (:mod:`track_fe.dynamics.contact_damping`); the wheel side of the same creep
forces stays with the vehicle, whose wheelset mass makes the explicit treatment harmless there.
"""

from __future__ import annotations

import numpy as np

from .normal import NormalContactParams, hysteresis_factor
from .polach import PolachParams, polach_forces

__all__ = ["rail_damping_W"]


def rail_damping_W(N, a, b, nu_x, nu_y, phi, A_contact_W, V, polach: PolachParams, normal: NormalContactParams,
                   *, v_min: float = 0.1, d_nu: float = 1e-6) -> np.ndarray:
    """Contact damper ``C_W (n,3,3)`` N s/m of n contact points (module docstring, equations R1-R2).

    N (n,) N normal force (<= 0: no contact, zero damper); a, b (n,) m semi-axes; nu_x, nu_y (n,) creepages;
    phi (n,) 1/m spin; A_contact_W (n,3,3) columns t1, t2, n; V (n,) or scalar m/s rolling speed (its magnitude,
    floored at ``v_min``, is the creepage reference V_eff); d_nu: creepage step of the central differences.
    """
    N = np.atleast_1d(np.asarray(N, float))
    n = N.shape[0]
    if n == 0:
        return np.zeros((0, 3, 3))
    # four perturbed evaluations in one vectorized call: nu_x +- d, nu_y +- d (inputs laid out (4, n))
    X = np.empty((7, 4, n))
    for r, x in enumerate((N, a, b, nu_x, nu_y, phi, V)):
        X[r] = x
    on = N > 0.0
    X[0, :, ~on] = 0.0
    X[3, 0] += d_nu
    X[3, 1] -= d_nu
    X[4, 2] += d_nu
    X[4, 3] -= d_nu
    Fx, Fy = polach_forces(*(X[r].reshape(-1) for r in range(7)), polach)
    Fx, Fy = Fx.reshape(4, n), Fy.reshape(4, n)
    V_eff = np.maximum(np.abs(X[6, 0]), v_min)
    # Jv = -J / V_eff, J = d(F_x, F_y) / d(nu_x, nu_y) by central differences
    Jv = np.empty((n, 2, 2))
    k = -1.0 / (2 * d_nu * V_eff)
    Jv[:, 0, 0] = (Fx[0] - Fx[1]) * k
    Jv[:, 1, 0] = (Fy[0] - Fy[1]) * k
    Jv[:, 0, 1] = (Fx[2] - Fx[3]) * k
    Jv[:, 1, 1] = (Fy[2] - Fy[3]) * k
    JvT = Jv.transpose(0, 2, 1)
    # the skew part (spin coupling C23, direction of saturation) does no work: kept; the symmetric part clipped
    Ct = _clip_psd2(0.5 * (Jv + JvT)) + 0.5 * (Jv - JvT)
    A = np.asarray(A_contact_W, float).reshape(n, 3, 3)
    T = A[:, :, :2]
    nn = A[:, :, 2]
    cn = float(hysteresis_factor(normal.restitution, normal.law)) / normal.v_ref * X[0, 0]
    C = T @ Ct @ T.transpose(0, 2, 1) + cn[:, None, None] * nn[:, :, None] * nn[:, None, :]
    return np.where(on[:, None, None], C, 0.0)


def _clip_psd2(S: np.ndarray) -> np.ndarray:
    """Symmetric (n,2,2) matrices with their negative eigenvalues set to zero (closed form; most are untouched)."""
    a, b, d = S[:, 0, 0], S[:, 0, 1], S[:, 1, 1]
    mean, rad = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
    lo, hi = mean - rad, mean + rad
    bad = lo < 0.0
    if not bad.any():
        return S
    out = S.copy()
    for i in np.flatnonzero(bad):
        if hi[i] <= 0.0:
            out[i] = 0.0
            continue
        # eigenvector of the positive eigenvalue: (b, hi - a), or the axis of the larger diagonal when b = 0
        v = np.array([b[i], hi[i] - a[i]]) if b[i] != 0.0 else (np.array([1.0, 0.0]) if a[i] >= d[i]
                                                                 else np.array([0.0, 1.0]))
        v /= np.linalg.norm(v)
        out[i] = hi[i] * np.outer(v, v)
    return out
