"""Pure kernels of the track geometry (see :mod:`track_fe.geometry.track_geometry` for the model and the conventions).

* :func:`_frame`: A0 Rx(psi), A0 = Rz(theta) Ry(-asin g), the track/rail frame (n,3,3);
* :func:`_omega`: its body angular velocity per unit arc length (dA/ds = A skew(omega));
* :func:`_hermite5`: quintic Hermite coefficients from value, slope and curvature at both interval ends;
* ``_GL_X, _GL_W``: 8-point Gauss-Legendre nodes and weights on [0, 1].
"""

from __future__ import annotations

import numpy as np

__all__ = ["_frame", "_omega", "_hermite5", "_GL_X", "_GL_W"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def _frame(theta, g, psi):
    """A0 Rx(psi) with A0 = Rz(theta) Ry(-asin g): (n,3,3), columns xi, eta, zeta."""
    ct, st = np.cos(theta), np.sin(theta)
    cb = np.sqrt(1.0 - g * g)
    cp, sp = np.cos(psi), np.sin(psi)
    A = np.empty(theta.shape + (3, 3))
    A[..., 0, 0], A[..., 1, 0], A[..., 2, 0] = ct * cb, st * cb, g
    # eta0 = (-st, ct, 0), zeta0 = (-ct g, -st g, cb)
    A[..., 0, 1] = -cp * st - sp * ct * g
    A[..., 1, 1] = cp * ct - sp * st * g
    A[..., 2, 1] = sp * cb
    A[..., 0, 2] = sp * st - cp * ct * g
    A[..., 1, 2] = -sp * ct - cp * st * g
    A[..., 2, 2] = cp * cb
    return A


def _omega(kappa, g, gp, psi, psip):
    """Body angular velocity (per unit s, rad/m) of A0 Rx(psi): components (x, y, z) in that frame, (n,) each."""
    cb = np.sqrt(1.0 - g * g)
    bp = gp / cb
    cp, sp = np.cos(psi), np.sin(psi)
    return g * kappa + psip, -cp * bp + sp * cb * kappa, sp * bp + cp * cb * kappa


def _hermite5(p0, d0, dd0, p1, d1, dd1, h):
    """Quintic Hermite coefficients in u = (s - s0)/h, arrays (..., 3) -> (..., 6, 3)."""
    h = h[:, None]
    dp = p1 - p0
    c = [p0, h * d0, 0.5 * h * h * dd0,
         10 * dp - (6 * d0 + 4 * d1) * h - (1.5 * dd0 - 0.5 * dd1) * h * h,
         -15 * dp + (8 * d0 + 7 * d1) * h + (1.5 * dd0 - dd1) * h * h,
         6 * dp - 3 * (d0 + d1) * h - 0.5 * (dd0 - dd1) * h * h]
    return np.stack(c, axis=1)
