"""Closed-form track geometries for the track_fe mesh/assembly tests (independent of track_fe.geometry.track_geometry).

A straight or constant-curvature centreline with constant cant and rail inclination, written directly from the
conventions of docs/interfaces.md: track frame = heading frame rolled by phi = asin(h / D) about xi; rail frames
= track frame rolled by +inclination (left) / -inclination (right) so that the rail tops turn to the centre;
rail centroids at +-D/2 along eta_c and ``centroid_drop`` below the centreline along zeta_c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose:
    s_rail: np.ndarray
    r_head_W: np.ndarray
    r_centroid_W: np.ndarray
    A_rail_W: np.ndarray


def roll(A: np.ndarray, angle: float) -> np.ndarray:
    """Rotate frames (n,3,3) about their own first axis by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return A @ R


@dataclass(frozen=True)
class ArcGeometry:
    length: float = 60.0
    kappa: float = 0.0  # 1/m, > 0 left
    h: float = 0.0  # cross-level (m), left over right
    D: float = 1.74
    inclination: float = np.arctan(1 / 20)
    centroid_drop: float = 0.09
    s_begin: float = 0.0

    def _heading(self, s):
        s = np.atleast_1d(np.asarray(s, float))
        th = self.kappa * s
        if self.kappa == 0.0:
            r = np.column_stack([s, 0 * s, 0 * s])
        else:
            R = 1 / self.kappa
            r = np.column_stack([R * np.sin(th), R * (1 - np.cos(th)), 0 * s])
        xi = np.column_stack([np.cos(th), np.sin(th), 0 * s])
        eta = np.column_stack([-np.sin(th), np.cos(th), 0 * s])
        z = np.tile([0.0, 0.0, 1.0], (s.size, 1))
        return s, r, np.stack([xi, eta, z], axis=-1)

    def centreline(self, s):
        s, r, A0 = self._heading(s)
        return r, roll(A0, np.arcsin(self.h / self.D))

    def rail(self, side, s, irregular=True):
        s = np.atleast_1d(np.asarray(s, float))
        r_c, A_c = self.centreline(s)
        sign = 1.0 if side == 0 else -1.0
        eta, zeta = A_c[:, :, 1], A_c[:, :, 2]
        r_cent = r_c + sign * 0.5 * self.D * eta - self.centroid_drop * zeta
        A_r = roll(A_c, sign * self.inclination)
        r_head = r_cent + self.centroid_drop * A_r[:, :, 2]
        # horizontal offset of the rail from the centreline -> rail arc length of a parallel curve
        off = sign * 0.5 * self.D * np.cos(np.arcsin(self.h / self.D))
        return Pose(s * (1 - self.kappa * off), r_head, r_cent, A_r)
