"""Polach's creep-force method (tangential wheel-rail forces), paper equations 17 and 18.

Sources: O. Polach, "A fast wheel-rail forces calculation computer code", Vehicle System Dynamics 33 Suppl.
(IAVSD 1999, published 2000) 728-739, for the method with spin; O. Polach, "Creep forces in simulations of traction
vehicles running on adhesion limit", Wear 258 (2005) 992-1000, for the reduction factors k_A, k_S and the falling
friction. The paper texts were not available here: the equations below are the published ones as quoted in the
project issue and in the literature, cross-checked against two public ports (see steps 2 and 5) and, decisively,
against Kalker's linear theory, which the method must reproduce at small creepage (tests/test_contact_polach.py).

Notation (Polach's): creepages ``s_x = nu_x``, ``s_y = nu_y`` (-), spin ``phi`` (1/m), normal force ``Q`` (N),
semi-axes ``a`` (rolling direction) and ``b`` (m), combined shear modulus ``G`` (Pa), Kalker's coefficients
``C11, C22, C23`` (:mod:`contact.kalker`).

1. Friction (2005): ``mu = mu0 [(1 - A) exp(-B w) + A]`` with the slip velocity ``w = s_C |V|`` (m/s).
2. Spin-modified lateral creepage (2000)::

       s_yC = s_y + phi a   if |s_y + phi a| > |s_y|
       s_yC = s_y           otherwise
       s = sqrt(s_x^2 + s_y^2),   s_C = sqrt(s_x^2 + s_yC^2)

   i.e. spin enlarges the resultant creepage only when it acts in the same sense as the lateral creepage (in
   Kalker's linear theory the C22 and C23 terms then add: the rigid lateral slip is ``s_y + phi x``, largest in
   magnitude at the leading edge ``x = a`` when both act in the same sense). A public C++ port has this condition;
   a public Cython port has it inverted (``<=``), which would let opposing spin *increase* s_C.
3. Gradient of the tangential stress in the area of adhesion (2000; ``C = 3/8 G/a c_jj``)::

       c_jj = sqrt((C11 s_x / s)^2 + (C22 s_y / s)^2)
       eps  = 2/3 C pi a^2 b s_C / (Q mu) = 1/4 G pi a b c_jj s_C / (Q mu)

4. Creep force magnitude (2005; k_A = k_S = 1 gives the 2000 law ``eps/(1+eps^2) + atan(eps)``)::

       F = 2 Q mu / pi [k_A eps / (1 + (k_A eps)^2) + atan(k_S eps)],    k_S <= k_A <= 1

5. Spin (2000)::

       eps_M = 8/3 G b sqrt(a b) C23 s_C / (Q mu [1 + 6.3 (1 - exp(-a/b))])
       delta = (eps_M^2 - 1) / (eps_M^2 + 1)
       K_M   = |eps_M| (delta^3/3 - delta^2/2 + 1/6) - 1/3 sqrt((1 - delta^2)^3)
       F_yS  = -9/16 a Q mu K_M [1 + 6.3 (1 - exp(-a/b))]

   (the implementation uses the identical closed form ``K_M = -2/3 |eps_M| / (1 + eps_M^2)^2``, free of the
   cancellation of the published form at large eps_M). ``eps_M`` uses the total ``s_C``: only then is the
   small-creepage spin force ``F_yS phi / s_C -> G (ab)^1.5 C23 phi`` independent of the longitudinal creepage, as
   Kalker's linear theory requires (tested), and the spin force fades when the whole patch slides. Two public ports
   (a C++ and a Cython one "converted from the FORTRAN original") use ``|s_yC|`` there, which scales the linear spin
   force by ``|s_yC|/s_C`` under longitudinal creepage; that is treated as a porting error.
6. Components (paper eqs. 17, 18), in Polach's sign convention (force along the creepage)::

       F_x = F s_x / s_C,    F_y = F s_y / s_C + F_yS phi / s_C

Output convention of this module: the force ON THE WHEEL opposes the creepage, so the returned values are
``(-F_x, -F_y)``. Small-creepage limit (k_A = k_S = 1): ``F_x -> -G a b C11 nu_x``,
``F_y -> -G a b C22 nu_y - G (ab)^1.5 C23 phi`` (Kalker's linear theory, :mod:`contact.kalker`).
The superposition of step 6 is not bounded by mu Q by construction; scans over a/b = 0.2...10, creepages
1e-5...0.1 and spin up to 100 x the lateral creepage stayed below 0.9995 mu Q, and ``cap_at_friction_limit``
(default) scales the resultant back to mu Q should it ever exceed it (a safeguard, not part of Polach's method).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from railcore.strict import ConfigError, param

from .kalker import kalker_coefficients

__all__ = ["PolachParams", "friction_coefficient", "polach_forces", "tangential_forces", "spin_factor_published"]


@dataclass(frozen=True)
class PolachParams:
    """Parameters of Polach's creep-force law (load with ``railcore.strict.from_mapping``).

    Defaults: the 2000 method (k_A = k_S = 1) with constant friction mu0 = 0.3, steel G and nu.
    For traction studies Polach (2005) tabulates parameter sets for dry and wet rail (of the order k_A ~ 1,
    k_S ~ 0.4, mu0 ~ 0.55, A ~ 0.4, B ~ 0.6 s/m for dry); take the values from the paper, not from here.
    """

    mu0: float = param(0.3, "-", "maximum (static) friction coefficient mu0", gt=0.0, le=2.0)
    A: float = param(1.0, "-", "ratio mu_inf / mu0 of the falling friction law (1 = constant friction)", gt=0.0, le=1.0)
    B: float = param(0.0, "s/m", "exponential friction decrease rate with slip velocity", ge=0.0)
    k_A: float = param(1.0, "-", "Polach 2005 reduction factor in the area of adhesion", gt=0.0, le=1.0)
    k_S: float = param(1.0, "-", "Polach 2005 reduction factor in the area of slip (k_S <= k_A)", gt=0.0, le=1.0)
    G: float = param(8.0e10, "Pa", "combined shear modulus of wheel and rail", gt=0.0)
    nu: float = param(0.28, "-", "Poisson ratio used for Kalker's coefficients", ge=0.0, le=0.5)
    spin: bool = param(True, "-", "include the spin term F_yS of equation 18")
    cap_at_friction_limit: bool = param(True, "-",
                                        "scale the resultant back to mu Q where the spin superposition exceeds it")
    backend: Literal["auto", "numpy", "numba"] = param("auto", "-", "kernel: numba if installed ('auto'), or forced")

    def __post_init__(self) -> None:
        if self.k_S > self.k_A:
            raise ConfigError(
                f"k_S = {self.k_S!r} > k_A = {self.k_A!r}: Polach (2005) requires k_S <= k_A (otherwise the force "
                "exceeds mu Q at large creepage). Lower k_S or raise k_A."
            )


def friction_coefficient(w, mu0: float, A: float, B: float) -> np.ndarray:
    """Falling friction (Polach 2005, eq. 10): ``mu = mu0 [(1 - A) exp(-B w) + A]``; w slip velocity (m/s), (n,)."""
    return mu0 * ((1.0 - A) * np.exp(-B * np.abs(np.asarray(w, dtype=float))) + A)


def spin_factor_published(eps_M) -> np.ndarray:
    """``K_M`` exactly as printed by Polach (2000); used by the tests to check the closed form in
    :func:`polach_forces`."""
    eps_M = np.asarray(eps_M, dtype=float)
    d = (eps_M**2 - 1.0) / (eps_M**2 + 1.0)
    return np.abs(eps_M) * (d**3 / 3.0 - d**2 / 2.0 + 1.0 / 6.0) - np.sqrt((1.0 - d**2) ** 3) / 3.0


_EPS_MAX = 1e30  # eps beyond this is full sliding to machine precision


def _polach_numpy(Q, a, b, nu_x, nu_y, phi, V, C11, C22, C23, p: PolachParams):
    Q = np.asarray(Q, dtype=float)
    active = (Q > 0.0) & (a > 0.0) & (b > 0.0)
    Qs = np.where(active, Q, 1.0)
    a_s = np.where(active, a, 1.0)
    b_s = np.where(active, b, 1.0)
    sx = nu_x
    sy = nu_y
    sy_spin = sy + phi * a_s
    syc = np.where(np.abs(sy_spin) > np.abs(sy), sy_spin, sy) if p.spin else sy
    s = np.hypot(sx, sy)
    sc = np.hypot(sx, syc)
    moving = active & (sc > 0.0)
    s_safe = np.where(s > 0.0, s, 1.0)
    sc_safe = np.where(sc > 0.0, sc, 1.0)
    cjj = np.where(s > 0.0, np.hypot(C11 * sx / s_safe, C22 * sy / s_safe), C22)
    mu = friction_coefficient(sc * np.abs(V), p.mu0, p.A, p.B)
    qmu = Qs * mu
    moving = moving & (qmu > 0.0)  # a subnormal load underflows to zero
    qmu = np.where(moving, qmu, 1.0)
    with np.errstate(over="ignore", divide="ignore"):
        # clamped: a vanishing load (Q -> 0+) must give a vanishing force, not inf/inf
        eps = np.minimum(0.25 * np.pi * p.G * a_s * b_s * cjj * sc / qmu, _EPS_MAX)
    kae = p.k_A * eps
    F = (2.0 / np.pi) * qmu * (kae / (1.0 + kae * kae) + np.arctan(p.k_S * eps))
    fx = F * sx / sc_safe
    fy = F * sy / sc_safe
    if p.spin:
        ks = 1.0 + 6.3 * (1.0 - np.exp(-a_s / b_s))
        with np.errstate(over="ignore", divide="ignore"):
            eps_m = np.minimum((8.0 / 3.0) * p.G * b_s * np.sqrt(a_s * b_s) * C23 * sc / (qmu * ks), _EPS_MAX)
        # -9/16 a Q mu K_M ks with K_M = -2/3 |eps_M| / (1 + eps_M^2)^2
        fys = 0.375 * a_s * qmu * ks * eps_m / (1.0 + eps_m * eps_m) ** 2
        fy = fy + fys * phi / sc_safe
    if p.cap_at_friction_limit:
        mag = np.hypot(fx, fy)
        scale = np.where(mag > qmu, qmu / np.where(mag > 0.0, mag, 1.0), 1.0)
        fx = fx * scale
        fy = fy * scale
    return np.where(moving, -fx, 0.0), np.where(moving, -fy, 0.0)


def polach_forces(Q, a, b, nu_x, nu_y, phi, V, params: PolachParams, *, backend: str | None = None):
    """Tangential creep forces ``(F_x, F_y)`` (N, each (n,)) ON THE WHEEL in the contact frame (t1, t2).

    Q    : (n,) normal force (N); Q <= 0 (no contact) gives zero force
    a, b : (n,) contact semi-axes along t1 and t2 (m)
    nu_x, nu_y : (n,) longitudinal and lateral creepage (-);  phi : (n,) spin creepage (1/m) (:mod:`contact.creepage`)
    V    : (n,) or scalar rolling speed (m/s), only for the slip velocity w of the falling friction law
    params : :class:`PolachParams`;  backend : override ``params.backend`` ('numpy' or 'numba')

    Equations in the module docstring. Never NaN for finite input.
    """
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (Q, a, b, nu_x, nu_y, phi, V)))
    Q, a, b, nu_x, nu_y, phi, V = arrays
    which = backend or params.backend
    if which != "numpy":
        from . import _polach_numba

        if _polach_numba.AVAILABLE:
            return _polach_numba.polach_forces(Q, a, b, nu_x, nu_y, phi, V, params)
        if which == "numba":
            raise RuntimeError("backend='numba' requested but numba is not installed (pip install railcosim[fast])")
    C11, C22, C23, _ = kalker_coefficients(a, b, params.nu)
    return _polach_numpy(Q, a, b, nu_x, nu_y, phi, V, C11, C22, C23, params)


def tangential_forces(Q, a, b, nu_x, nu_y, phi, V, params: PolachParams):
    """Convenience entry for the per-wheelset pipeline: :func:`polach_forces` with ``params.backend``.

    Returns ``(F_x, F_y)`` (N, (n,)): tangential force on the wheel along t1 and t2 of the contact frame.
    """
    return polach_forces(Q, a, b, nu_x, nu_y, phi, V, params)
