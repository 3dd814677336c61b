"""Hertz theory of the elliptical wheel-rail contact patch (normal problem).

Geometry of the gap
-------------------
Near the contact point the undeformed gap between wheel and rail is ``h(x, y) = A x^2 + B y^2`` with ``x`` along
``t1`` (rolling direction) and ``y`` along ``t2`` (lateral) of the contact frame ``_C``. ``A, B`` (1/m) are the
principal *relative* curvatures (Johnson, *Contact Mechanics*, 1985, section 4.1)::

    A + B = 1/2 (k_w1 + k_w2 + k_r1 + k_r2)
    B - A = 1/2 sqrt((k_w1 - k_w2)^2 + (k_r1 - k_r2)^2 + 2 (k_w1 - k_w2)(k_r1 - k_r2) cos(2 psi))

where ``k_w1, k_w2`` are the wheel's principal curvatures (1 = rolling direction, 2 = profile direction), ``k_r1,
k_r2`` the rail's, convex positive, and ``psi`` the angle between the wheel's and the rail's first principal
directions. :func:`relative_curvatures` evaluates this as the eigenvalues of the relative curvature tensor
``1/2 (K_w + R(psi) K_r R(psi)^T)`` and returns ``A`` as the one whose principal direction is closer to ``t1``.

Hertz solution (Johnson 1985, sections 3.6 and 4.2)
-------------------------------------------------------------
Pressure ``p = p0 sqrt(1 - x^2/a^2 - y^2/b^2)``. With ``a_M >= b_m`` the major/minor semi-axes,
``g = b_m/a_M``, ``m = e^2 = 1 - g^2`` (the *parameter* of ``scipy.special.ellipk(m)``, ``ellipe(m)``; not the
modulus ``k = e``), and the contact modulus ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2``:

* shape:  ``B_M / A_m = [E(m)/g^2 - K(m)] / [K(m) - E(m)]``  (``A_m <= B_M`` the smaller/larger relative curvature;
  the major axis lies along the direction of the smaller curvature),
* size:   ``a_M^3 = 3 N [K(m) - E(m)] / (2 pi m A_m E*)``,
* approach: ``delta = 3 N K(m) / (2 pi a_M E*)``,
* peak pressure: ``p0 = 3 N / (2 pi a b)``,
* hence ``N = K_H delta^1.5`` with ``K_H = (2 pi E* a_M N^(-1/3) / (3 K(m)))^1.5`` (N/m^1.5), the Hertz constant of
  equation 16 of the paper.

For numerical robustness at ``g -> 1`` (``K - E -> 0``) the implementation uses the exact Carlson forms
``K - E = (m/3) R_D(0, 1-m, 1)`` and ``E - (1-m) K = (m (1-m)/3) R_D(0, 1, 1-m)`` (DLMF 19.25.1), so that
``B_M/A_m = R_D(0, 1, g^2) / R_D(0, g^2, 1)`` and ``a_M^3 = N R_D(0, g^2, 1) / (2 pi A_m E*)``; both reduce to the
sphere ``a^3 = 3 N R / (4 E*)`` at ``A = B = 1/(2R)`` (``R_D(0,1,1) = 3 pi / 4``).
The shape relation is inverted once at import on a uniform ln(ratio) grid; calls use a cubic lookup (rel. error < 1e-9).

Near-conformal contact (flange root on gauge corner)
----------------------------------------------------
Where the concave flange root (S1002: R 13 mm) meets the convex gauge corner (UIC60: R 13 mm) the lateral relative
curvature ``B = 1/2 (k_w2 + k_r2)`` is the difference of two nearly equal curvatures and can be ~0 or negative.
Hertz's half-space solution then predicts an ellipse whose major axis grows without bound (``a_M ~ B^(-1/3)``) and
a Hertz constant ``K ~ B^(-1/2)``: with the smaller curvature floored at ``max/1e6`` this gave ``K ~ 3e13 N/m^1.5``
(21 MN at 0.08 mm), 100-300 times a physical wheel-rail value, and a numerically stiff, unstable flange contact.
Such a patch is not Hertzian: it would be longer than the curved arc of the profiles, the half-space assumption
fails, and Kalker's creep tables end at ``a/b = 0.1`` or ``10``. Multibody wheel-rail codes (e.g. the equivalent
ellipse of Piotrowski & Kik, VSD 46 (2008), and the ellipse-ratio limits of the Kalker-table based codes) therefore
bound the ellipse shape. Here the force laws floor the smaller relative curvature at
``max(A, B) / CURVATURE_RATIO_LIMIT`` (36.54, the ratio at which ``g = b_m/a_M = 0.1``), so ``0.1 <= a/b <= 10`` and
``K`` stays in the physical range (about 1e10..5e11 N/m^1.5) while contacts with a ratio inside the limit, which is
every tread contact, are unchanged. :func:`ellipse_shape` itself keeps the full table range ``RATIO_MAX``.

All functions are vectorized over contact points (numpy arrays of shape (n,)); SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ellipkm1, elliprd

__all__ = [
    "HertzContact",
    "relative_curvatures",
    "contact_modulus",
    "ellipse_shape",
    "hertz_contact",
    "hertz_constant",
    "hertz_from_penetration",
    "RATIO_MAX",
    "AXIS_RATIO_MIN",
    "CURVATURE_RATIO_LIMIT",
]

# Shape table. The relation ratio(g) = R_D(0,1,g^2)/R_D(0,g^2,1) is inverted once, at import, on a uniform grid
# of ln(ratio) in [0, ln RATIO_MAX] (Newton on the exact Carlson form); at run time a 4-point Lagrange cubic on that
# grid (error O(h^4) ~ 1e-10) avoids per-call root finding, which keeps a call at a few microseconds.
RATIO_MAX = 1.0e6
"""Largest curvature ratio max(A,B)/min(A,B) handled; the smaller curvature is floored at max(A,B)/RATIO_MAX."""
AXIS_RATIO_MIN = 0.1
"""Smallest semi-axis ratio minor/major = g of the ellipse used for forces (-): the range 0.1 <= a/b <= 10 of
Kalker's creep-coefficient tables (contact.kalker) and of the validity of Hertz theory for wheel-rail contact."""
CURVATURE_RATIO_LIMIT = float(elliprd(0.0, 1.0, AXIS_RATIO_MIN**2) / elliprd(0.0, AXIS_RATIO_MIN**2, 1.0))
"""Curvature ratio max(A,B)/min(A,B) = 36.54 that gives g = AXIS_RATIO_MIN (the Hertz shape relation). The force
laws (hertz_constant, hertz_contact, hertz_from_penetration and the numba kernels) floor the smaller relative
curvature at max(A,B)/CURVATURE_RATIO_LIMIT: see 'Near-conformal contact' in the module docstring."""
_N_TAB = 4001
_LR_H = np.log(RATIO_MAX) / (_N_TAB - 1)


def _ln_ratio(lg):
    g2 = np.exp(2.0 * lg)
    return np.log(elliprd(0.0, 1.0, g2)) - np.log(elliprd(0.0, g2, 1.0))


def _build_table():
    lr = np.arange(_N_TAB + 3, dtype=float) * _LR_H - _LR_H  # one guard node each side, two at the end
    lr_pos = np.maximum(lr, 1e-12)
    lg = -0.5 * lr_pos  # starting guess (large-ratio asymptote is steeper; Newton converges either way)
    lg = np.maximum(lg, -30.0)
    for _ in range(60):
        h = 1e-7
        f = _ln_ratio(lg) - lr_pos
        df = (_ln_ratio(lg + h) - _ln_ratio(lg - h)) / (2 * h)
        step = f / df
        lg = np.minimum(lg - step, -1e-13)
        if np.max(np.abs(step)) < 1e-14:
            break
    # g = 1 is the circle; the guard node at lr = -h mirrors the analytic continuation closely enough
    # (only its weight near lr = 0 matters, and the functions are analytic in lr there).
    lg[0] = -lg[2]
    lg[1] = 0.0
    g2 = np.exp(2.0 * lg)
    ln_rd = np.log(elliprd(0.0, g2, 1.0))
    ln_k = np.log(ellipkm1(g2))
    return np.stack([lg, ln_rd, ln_k], axis=1)


_TABLE = _build_table()  # rows: lr = (i - 1) h, columns: ln g, ln R_D(0, g^2, 1), ln K(m = 1 - g^2)


_OFFSETS = np.arange(4)


def _lookup(lr):
    """4-point Lagrange cubic of the table at ln(ratio) = lr (array (n,)), returns (n, 3)."""
    t = np.clip(lr / _LR_H, 0.0, _N_TAB - 1.0 - 1e-9)
    i = t.astype(np.intp)
    u = t - i
    um1 = u - 1.0
    up1 = u + 1.0
    um2 = u - 2.0
    a = u * um1
    b = up1 * um2
    w = np.stack([a * um2 * (-1.0 / 6.0), b * um1 * 0.5, b * u * -0.5, a * up1 * (1.0 / 6.0)], axis=-1)
    return np.einsum("nk,nkc->nc", w, _TABLE[i[:, None] + _OFFSETS])


@dataclass(frozen=True)
class HertzContact:
    """Hertz contact ellipse per contact point; all arrays of shape (n,).

    a  : semi-axis along the rolling direction t1 (m)
    b  : semi-axis along the lateral direction t2 (m)
    K  : Hertz constant in N = K delta^1.5 (N/m^1.5)
    p0 : maximum contact pressure 3N/(2 pi a b) (Pa)
    e  : eccentricity sqrt(1 - (minor/major)^2) of the ellipse (-)
    """

    a: np.ndarray
    b: np.ndarray
    K: np.ndarray
    p0: np.ndarray
    e: np.ndarray


def relative_curvatures(k_w1, k_w2, k_r1, k_r2, angle) -> tuple[np.ndarray, np.ndarray]:
    """Principal relative curvatures ``(A, B)`` (1/m) of the gap ``h = A x^2 + B y^2``.

    k_w1, k_w2 : wheel principal curvatures (1/m), 1 = rolling direction (t1), 2 = profile direction (t2); convex > 0
    k_r1, k_r2 : rail principal curvatures (1/m), 1 = longitudinal, 2 = profile; convex > 0 (concave < 0)
    angle      : angle psi between the wheel's and the rail's first principal directions (rad)

    Returns ``A`` (the eigenvalue of ``1/2 (K_w + R K_r R^T)`` whose direction is closer to t1) and ``B``, arrays of
    shape (n,). ``A + B = 1/2 sum k`` and ``|B - A|`` follow Johnson (1985) section 4.1 (see module docstring).
    """
    if np.ndim(angle) == 0 and angle == 0.0:
        # aligned principal directions (the usual wheel-rail case): the tensor is diagonal, A = h11, B = h22
        A = 0.5 * (np.asarray(k_w1, dtype=float) + k_r1)
        B = 0.5 * (np.asarray(k_w2, dtype=float) + k_r2)
        return np.broadcast_arrays(A, B)
    k_w1, k_w2, k_r1, k_r2, angle = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                          for v in (k_w1, k_w2, k_r1, k_r2, angle)))
    c, s = np.cos(angle), np.sin(angle)
    h11 = 0.5 * (k_w1 + k_r1 * c * c + k_r2 * s * s)
    h22 = 0.5 * (k_w2 + k_r1 * s * s + k_r2 * c * c)
    h12 = 0.5 * (k_r1 - k_r2) * c * s
    mean = 0.5 * (h11 + h22)
    half = np.sqrt((0.5 * (h11 - h22)) ** 2 + h12 * h12)
    # The eigenvector of the eigenvalue on the h11 side of the mean is the one closer to t1.
    sign = np.where(h11 <= h22, -1.0, 1.0)
    return mean + sign * half, mean - sign * half


def contact_modulus(E1, nu1, E2, nu2) -> np.ndarray:
    """Contact modulus ``E*`` (Pa): ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2`` (Johnson 1985, section 4.2)."""
    if all(type(v) is float for v in (E1, nu1, E2, nu2)):  # fast scalar path (no numpy overhead)
        return 1.0 / ((1.0 - nu1 * nu1) / E1 + (1.0 - nu2 * nu2) / E2)
    return 1.0 / ((1.0 - np.square(nu1)) / np.asarray(E1, dtype=float)
                  + (1.0 - np.square(nu2)) / np.asarray(E2, dtype=float))


def ellipse_shape(A, B, ratio_max: float = RATIO_MAX
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve the Hertz shape relation ``B_M/A_m = R_D(0,1,g^2)/R_D(0,g^2,1)`` for the axis ratio.

    A, B : relative curvatures (1/m), shape (n,); non-positive or extreme values are floored at
           ``max(A, B) / ratio_max`` (a conformal or concave contact is outside Hertz theory).
    ratio_max : largest curvature ratio max/min used (-), at most RATIO_MAX; the force laws pass
           CURVATURE_RATIO_LIMIT (g >= 0.1).

    Returns ``(g, A_m, rd, k_m, along_t1)``: ``g = minor/major`` (-), ``A_m`` the smaller curvature used (1/m),
    ``rd = R_D(0, g^2, 1)``, ``k_m = K(m = 1 - g^2)`` and a boolean array, True where the major axis lies along t1
    (``A <= B``).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    big = np.maximum(np.maximum(A, B), 1e-300)
    small = np.maximum(np.minimum(A, B), big * (1.0 / min(ratio_max, RATIO_MAX)))
    vals = _lookup(np.atleast_1d(np.log(big / small))).reshape(np.shape(big) + (3,))
    g = np.minimum(np.exp(vals[..., 0]), 1.0)
    return g, small, np.exp(vals[..., 1]), np.exp(vals[..., 2]), A <= B


def _geometry(A, B, E_star):
    """Shared part: minor/major ratio, major semi-axis per N^(1/3) and the Hertz constant."""
    g, small, rd, k_m, along_t1 = ellipse_shape(A, B, CURVATURE_RATIO_LIMIT)
    major_per_n13 = np.cbrt(rd / (2.0 * np.pi * small * E_star))  # m / N^(1/3)
    K_h = (2.0 * np.pi * E_star * major_per_n13 / (3.0 * k_m)) ** 1.5
    return g, major_per_n13, K_h, along_t1


def _fast(A, B, L, from_delta, E_star, backend):
    """numba kernel (contact._polach_numba) when available and not disabled; None means: use numpy."""
    if backend == "numpy":
        return None
    from . import _polach_numba

    if not _polach_numba.AVAILABLE:
        if backend == "numba":
            raise RuntimeError("backend='numba' requested but numba is not available (pip install railcosim[fast])")
        return None
    if np.ndim(E_star) != 0:
        return None  # per-point materials: numpy path
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    L = np.asarray(L, dtype=np.float64)
    if not (A.ndim == 1 and A.shape == B.shape == L.shape):
        A, B, L = np.broadcast_arrays(A, B, L)
    shape = A.shape
    A, B, L = (np.ascontiguousarray(x).reshape(-1) for x in (A, B, L))
    out = _polach_numba.hertz(A, B, L, from_delta, float(E_star))
    if len(shape) == 1:
        return HertzContact(out[0], out[1], out[2], out[3], out[4])
    return HertzContact(*(row.reshape(shape) for row in out))


def hertz_constant(A, B, E1, nu1, E2, nu2) -> np.ndarray:
    """Hertz constant ``K`` (N/m^1.5) of ``N = K delta^1.5`` (paper eq. 16), shape (n,).

    ``K = (2 pi E* a_M N^(-1/3) / (3 K(m)))^1.5`` from ``delta = 3 N K(m) / (2 pi a_M E*)`` (module docstring).
    A, B in 1/m; E1, E2 in Pa; nu1, nu2 (-).
    """
    E_star = contact_modulus(E1, nu1, E2, nu2)
    fast = _fast(A, B, A, False, E_star, None)  # load unused for K; A passed as a same-shape dummy
    if fast is not None:
        return fast.K
    return _geometry(A, B, E_star)[2]


def _build(N, g, major_per_n13, K_h, along_t1) -> HertzContact:
    N = np.maximum(np.asarray(N, dtype=float), 0.0)
    major = major_per_n13 * np.cbrt(N)
    minor = g * major
    a = np.where(along_t1, major, minor)
    b = np.where(along_t1, minor, major)
    area = np.pi * a * b
    p0 = np.divide(1.5 * N, area, out=np.zeros_like(area), where=area > 0.0)
    e = np.sqrt(np.maximum(1.0 - g * g, 0.0))
    return HertzContact(a=a, b=b, K=np.broadcast_to(K_h, a.shape).copy(), p0=p0, e=np.broadcast_to(e, a.shape).copy())


def hertz_contact(N, A, B, E1, nu1, E2, nu2, *, backend: str | None = None) -> HertzContact:
    """Hertz ellipse for the normal load ``N`` (N, shape (n,); N <= 0 gives a = b = p0 = 0).

    A, B (1/m) relative curvatures along t1 and t2 (:func:`relative_curvatures`); E1, E2 (Pa), nu1, nu2 (-) of
    wheel and rail. Equations in the module docstring; ``p0 = 3 N / (2 pi a b)``.
    backend: None (numba kernel if available, else numpy), "numpy" or "numba".
    """
    E_star = contact_modulus(E1, nu1, E2, nu2)
    fast = _fast(A, B, N, False, E_star, backend)
    if fast is not None:
        return fast
    g, major_per_n13, K_h, along_t1 = _geometry(A, B, E_star)
    return _build(N, g, major_per_n13, K_h, along_t1)


def hertz_from_penetration(delta, A, B, E1, nu1, E2, nu2, *, backend: str | None = None) -> HertzContact:
    """Hertz ellipse for a given approach ``delta`` (m, shape (n,)): the static load ``N = K delta^1.5`` is used.

    delta <= 0 gives a = b = p0 = 0 (no contact). Other arguments as :func:`hertz_contact`.
    """
    E_star = contact_modulus(E1, nu1, E2, nu2)
    fast = _fast(A, B, delta, True, E_star, backend)
    if fast is not None:
        return fast
    g, major_per_n13, K_h, along_t1 = _geometry(A, B, E_star)
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    return _build(K_h * d * np.sqrt(d), g, major_per_n13, K_h, along_t1)
