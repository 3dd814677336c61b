"""Creepages of a wheel-rail contact point (Kalker's definition).

In the contact frame ``_C`` (t1 rolling direction, t2 lateral, n normal from the rail into the wheel; right-handed),
with ``v_rel_C = v_wheel - v_rail`` the velocity of the wheel's material point relative to the rail's material point
at the contact point (m/s), ``omega_rel_n = (omega_wheel - omega_rail) . n`` (rad/s) and ``V`` the reference rolling
speed (m/s, e.g. the forward speed of the wheelset; signed)::

    nu_x = v_rel_C[:, 0] / V_eff         (-)    longitudinal creepage
    nu_y = v_rel_C[:, 1] / V_eff         (-)    lateral creepage
    phi  = omega_rel_n / V_eff_signed    (1/m)  spin creepage

``V_eff = max(|V|, v_min)`` regularizes standstill (no division by zero; creepages stay finite and the Polach law
saturates). The translational creepages use ``|V|`` so that a creep force always opposes the slip velocity; the spin
uses ``V_eff_signed = sign(V) V_eff`` (sign(0) = +1), because the spin-lateral coupling of Kalker's theory (C23)
depends on which edge of the patch leads: running backwards is the same as turning the frame by 180 deg about n.

Sign convention of the forces: the tangential force ON THE WHEEL opposes the creepage,
``F_x = -G a b C11 nu_x`` in the linear limit (see :mod:`contact.kalker`, :mod:`contact.polach`).
The normal component of ``v_rel_C`` is ignored here (it is the penetration rate of :mod:`contact.normal`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["creepages", "DEFAULT_V_MIN"]

DEFAULT_V_MIN = 0.1
"""Default regularization speed (m/s) below which |V| is replaced by it."""


def creepages(v_rel_C, omega_rel_n, V, *, v_min: float = DEFAULT_V_MIN) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Creepages ``(nu_x, nu_y, phi)`` from the relative motion at the contact points.

    v_rel_C     : (n, 3) wheel-minus-rail velocity of the material points at the contact point, in the contact frame
    (m/s)
    omega_rel_n : (n,) wheel-minus-rail angular velocity about the contact normal n (rad/s)
    V           : (n,) or scalar reference rolling speed (m/s), signed
    v_min       : regularization speed (m/s, > 0)

    Returns ``nu_x (n,)`` (-), ``nu_y (n,)`` (-), ``phi (n,)`` (1/m). Pure rolling (``v_rel_C = 0``,
    ``omega_rel_n = 0``) gives exactly zero. See the module docstring for the equations.
    """
    if not v_min > 0.0:
        raise ValueError(f"v_min = {v_min!r} m/s must be > 0")
    v_rel_C = np.asarray(v_rel_C, dtype=float)
    V = np.asarray(V, dtype=float)
    v_eff = np.maximum(np.abs(V), v_min)
    inv = 1.0 / v_eff
    inv_signed = np.where(V < 0.0, -inv, inv)
    return v_rel_C[..., 0] * inv, v_rel_C[..., 1] * inv, np.asarray(omega_rel_n, dtype=float) * inv_signed
