"""Normal wheel-rail contact force: Hertz with hysteresis damping (paper equation 16).

Equation 16 of the paper reads ``f_n = K (1 + 3(1 - e)/4 * delta_dot / delta_dot_max) delta^1.5``. The law it cites
(Lankarani & Nikravesh, ASME J. Mech. Des. 112 (1990) 369-376; Nonlinear Dynamics 5 (1994) 193-207) is

    f_n = K delta^1.5 (1 + 3 (1 - e^2) / 4 * delta_dot / delta_dot0)                        (LN)

whose hysteresis loop dissipates ``(1 - e^2) m v0^2 / 2`` for an impact at ``v0 = delta_dot0``, i.e. it reproduces
the restitution coefficient ``e``; the derivation assumes e close to 1: integrating a 1-DOF impact gives a rebound
ratio 0.953 for e = 0.95, 0.913 for 0.9, 0.847 for 0.8 and 0.756 for 0.6 (tests/test_contact_normal.py). The printed
``3(1 - e)/4`` dissipates only about
``(1 - e)`` of the energy, which is a restitution of ``~sqrt(e)``, so it is taken as a typo. The default is
``law = "lankarani_nikravesh"``; ``"paper"`` reproduces the printed factor, ``"hunt_crossley"`` uses
``chi = 3 (1 - e) / (2 v0)`` (Hunt & Crossley, J. Appl. Mech. 42 (1975) 440-445, ``f_n = K delta^1.5 (1 + chi
delta_dot)``).

Reference velocity ``v0``: the paper's ``delta_dot_max`` is the approach velocity at the start of the interference
(the maximum of delta_dot during it). In persistent rolling contact it tends to zero and the damping term would blow
up, so ``v0 = max(|v_impact|, v_ref)``: the tracked impact velocity (see :func:`impact_velocity`) clamped from below
by the configurable ``v_ref`` (m/s). With ``v_impact`` omitted, ``v0 = v_ref`` (a constant-coefficient
Hunt-Crossley-type damping ``K delta^1.5 * c(e) delta_dot / v_ref``).

The force never pulls (``f_n >= 0``, the fast-separation branch is clipped to zero), is zero for ``delta <= 0``
and is never NaN for finite input. Arrays of shape (n,), SI units; ``delta > 0`` means interpenetration (m),
``delta_dot > 0`` approach (m/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from railcore.strict import param

__all__ = ["NormalContactParams", "hysteresis_factor", "normal_force", "impact_velocity"]

DampingLaw = Literal["lankarani_nikravesh", "paper", "hunt_crossley"]


@dataclass(frozen=True)
class NormalContactParams:
    """Normal-contact parameters (load with ``railcore.strict.from_mapping``)."""

    restitution: float = param(0.8, "-", "coefficient of restitution e of equation 16", ge=0.0, le=1.0)
    law: DampingLaw = param("lankarani_nikravesh", "-", "hysteresis law: lankarani_nikravesh 3(1-e^2)/4, "
                            "paper 3(1-e)/4 (as printed), hunt_crossley 3(1-e)/2")
    v_ref: float = param(0.1, "m/s", "lower bound of the reference (impact) velocity delta_dot_0 (persistent contact)",
                         gt=0.0)
    E_wheel: float = param(2.1e11, "Pa", "Young's modulus of the wheel", gt=0.0)
    nu_wheel: float = param(0.28, "-", "Poisson ratio of the wheel", ge=0.0, lt=0.5)
    E_rail: float = param(2.1e11, "Pa", "Young's modulus of the rail", gt=0.0)
    nu_rail: float = param(0.28, "-", "Poisson ratio of the rail", ge=0.0, lt=0.5)


def hysteresis_factor(e, law: DampingLaw = "lankarani_nikravesh") -> np.ndarray:
    """Dimensionless damping factor ``c(e)`` of ``f_n = K delta^1.5 (1 + c(e) delta_dot / v0)`` (-)."""
    e = np.asarray(e, dtype=float)
    if law == "lankarani_nikravesh":
        return 0.75 * (1.0 - e * e)
    if law == "paper":
        return 0.75 * (1.0 - e)
    if law == "hunt_crossley":
        return 1.5 * (1.0 - e)
    raise ValueError(f"law = {law!r}: use 'lankarani_nikravesh', 'paper' or 'hunt_crossley'")


def normal_force(delta, delta_dot, K, params: NormalContactParams, v_impact=None) -> np.ndarray:
    """Normal contact force (N, shape (n,)), equation 16 with the law and regularization of the module docstring.

    delta     : (n,) interpenetration (m), > 0 in contact
    delta_dot : (n,) its rate (m/s), > 0 approaching
    K         : (n,) or scalar Hertz constant (N/m^1.5) (:func:`contact.hertz.hertz_constant`)
    params    : :class:`NormalContactParams` (restitution, law, v_ref)
    v_impact  : (n,) approach velocity at the start of the impact (m/s) or None
    """
    delta = np.asarray(delta, dtype=float)
    delta_dot = np.asarray(delta_dot, dtype=float)
    v0 = np.full_like(delta, params.v_ref) if v_impact is None else np.maximum(np.abs(v_impact), params.v_ref)
    d = np.maximum(delta, 0.0)
    f = np.asarray(K, dtype=float) * d * np.sqrt(d) * (1.0 + hysteresis_factor(params.restitution, params.law)
                                                        * delta_dot / v0)
    return np.where(delta > 0.0, np.maximum(f, 0.0), 0.0)


def impact_velocity(active_prev, active, delta_dot, v_prev) -> np.ndarray:
    """Update the per-contact reference velocity ``delta_dot_0`` (m/s, shape (n,)) between time steps.

    At the onset of contact (``active & ~active_prev``) it is the current approach velocity ``max(delta_dot, 0)``;
    during contact the maximum approach velocity seen so far (the paper's ``delta_dot_max``); zero without contact.
    """
    active = np.asarray(active, dtype=bool)
    active_prev = np.asarray(active_prev, dtype=bool)
    approach = np.maximum(np.asarray(delta_dot, dtype=float), 0.0)
    kept = np.maximum(np.asarray(v_prev, dtype=float), approach)
    return np.where(active, np.where(active_prev, kept, approach), 0.0)
