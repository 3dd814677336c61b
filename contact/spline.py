"""Cubic-spline parameterization of a profile curve by (chord) arc length, with fast vectorized evaluation.

A profile ``(y_i, z_i)`` is interpolated by two not-a-knot cubic splines ``y(u)``, ``z(u)`` (scipy
``CubicSpline``) over the cumulative chord length ``u`` (m), which stays well conditioned on vertical parts
(flange back, gauge face) where ``z(y)`` would not. The piecewise-polynomial coefficients are kept as plain arrays
(``breaks (n,)``, ``cy, cz (4, n-1)`` in scipy's layout ``sum_k c[k, i] (u - u_i)^(3-k)``) so the contact kernels
can evaluate them without scipy (and under numba).

Profile curvature (signed, 1/m) at parameter u: ``kappa = (y' z'' - z' y'') / (y'^2 + z'^2)^(3/2)``, positive
where the curve turns counter-clockwise in the (y, z) plane, i.e. for a head/tread that bulges towards +z when u
runs towards +y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

__all__ = ["ProfileSpline", "eval_pp"]


def eval_pp(breaks: np.ndarray, c: np.ndarray, u: np.ndarray, der: int = 0) -> np.ndarray:
    """Evaluate a piecewise cubic (or its ``der``-th derivative, der <= 3) at u (any shape); extrapolates linearly
    in the end polynomials (callers clamp u)."""
    u = np.asarray(u, dtype=float)
    i = np.clip(np.searchsorted(breaks, u, side="right") - 1, 0, len(breaks) - 2)
    t = u - breaks[i]
    a3, a2, a1, a0 = c[0, i], c[1, i], c[2, i], c[3, i]
    if der == 0:
        return ((a3 * t + a2) * t + a1) * t + a0
    if der == 1:
        return (3 * a3 * t + 2 * a2) * t + a1
    if der == 2:
        return 6 * a3 * t + 2 * a2
    return 6 * a3 + 0 * t


@dataclass(frozen=True)
class ProfileSpline:
    """Arc-length cubic spline of a profile: breaks (n,) m, cy/cz (4, n-1) coefficients; u0, u1 the range (m)."""

    breaks: np.ndarray
    cy: np.ndarray
    cz: np.ndarray

    @property
    def u0(self) -> float:
        return float(self.breaks[0])

    @property
    def u1(self) -> float:
        return float(self.breaks[-1])

    @classmethod
    def from_points(cls, y: np.ndarray, z: np.ndarray, min_dist: float = 5e-5) -> ProfileSpline:
        """Spline through the points (m); points closer than ``min_dist`` (m) to the last kept one are dropped
        (dense, rounded file points would otherwise make the curvature noisy)."""
        y = np.asarray(y, float)
        z = np.asarray(z, float)
        keep = [0]
        for k in range(1, len(y)):
            if np.hypot(y[k] - y[keep[-1]], z[k] - z[keep[-1]]) >= min_dist:
                keep.append(k)
        if keep[-1] != len(y) - 1:
            keep[-1] = len(y) - 1
        y, z = y[keep], z[keep]
        u = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(y), np.diff(z)))])
        sy = CubicSpline(u, y)
        sz = CubicSpline(u, z)
        return cls(np.ascontiguousarray(u), np.ascontiguousarray(sy.c), np.ascontiguousarray(sz.c))

    def y(self, u, der: int = 0) -> np.ndarray:
        """Lateral coordinate y(u) (m) or its derivative."""
        return eval_pp(self.breaks, self.cy, u, der)

    def z(self, u, der: int = 0) -> np.ndarray:
        """Height coordinate z(u) (m) or its derivative."""
        return eval_pp(self.breaks, self.cz, u, der)

    def curvature(self, u) -> np.ndarray:
        """Signed profile curvature (1/m) at u (see module docstring)."""
        y1, z1, y2, z2 = self.y(u, 1), self.z(u, 1), self.y(u, 2), self.z(u, 2)
        return (y1 * z2 - z1 * y2) / (y1 * y1 + z1 * z1) ** 1.5

    def slope_angle(self, u) -> np.ndarray:
        """Angle of the tangent (rad), atan2(z', y')."""
        return np.arctan2(self.z(u, 1), self.y(u, 1))

    def u_at_y(self, y_target, lo: float | None = None, hi: float | None = None) -> np.ndarray:
        """Parameter u (m) where y(u) = y_target on a part of the curve where y(u) is monotonic increasing
        (bisection on a fine table then two Newton steps)."""
        lo = self.u0 if lo is None else lo
        hi = self.u1 if hi is None else hi
        uu = np.linspace(lo, hi, 4001)
        yy = self.y(uu)
        yt = np.asarray(y_target, float)
        j = np.clip(np.searchsorted(yy, yt) - 1, 0, len(uu) - 2)
        f = (yt - yy[j]) / np.where(yy[j + 1] != yy[j], yy[j + 1] - yy[j], 1.0)
        u = uu[j] + np.clip(f, 0, 1) * (uu[j + 1] - uu[j])
        for _ in range(2):
            u = np.clip(u - (self.y(u) - yt) / self.y(u, 1), lo, hi)
        return u
