"""Wheel loads on the FE rails (paper section 3.3, equations 20-22) and the rail state under a wheel (equations 10-11).

* Equation 20: the contact forces ``f`` (N, ON the rail, W) at points ``p`` on the rail surface become the
  equivalent force ``f_e = sum f`` and transport moment ``n_e = sum s~ f`` at the rail centroid, with
  ``s = p - r_centroid`` in W.
* Equation 21 (simplified loading): ``f_e = A f_simplified``, ``n_e = 0`` with
  ``A = [xi, zeta'~ xi, zeta']`` (zeta' = world vertical), ``f_simplified = [0, f_eta', f_zeta']``.
* Equation 22: nodal forces of the rail element through the beam shape functions
  (``track_fe.elements.shape.nodal_loads``), accumulated into the global free-DOF load vector with one ``np.add.at``.
* Equation 10: section displacement/rotation at any rail arc length (``track_fe.elements.shape.section_state``);
  equation 11: the rail head position including elastic displacement and irregularities.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from track_fe.elements.shape import nodal_loads, section_state

__all__ = [
    "RailLoad",
    "RailSectionState",
    "skew",
    "equivalent_load",
    "simplified_frame",
    "simplified_force_W",
    "LoadAssembler",
    "rail_section_state",
    "deformed_rail",
]


@dataclass(frozen=True)
class RailLoad:
    """One contact point: rail ``side`` (0 left, 1 right), rail arc length ``s_rail`` (m), point on the rail surface
    ``p_contact_W (3,)`` (m) and the force ON THE RAIL ``f_W (3,)`` (N)."""

    side: int
    s_rail: float
    p_contact_W: np.ndarray
    f_W: np.ndarray


@dataclass(frozen=True)
class RailSectionState:
    """Equation 10 at the rail centroid of ``side`` at ``s_rail`` (m): displacement ``u_W`` (m), small rotation
    ``theta_W`` (rad), velocity ``v_W`` (m/s) and angular velocity ``omega_W`` (rad/s); (3,) or (m,3)."""

    side: int
    s_rail: np.ndarray
    u_W: np.ndarray
    theta_W: np.ndarray
    v_W: np.ndarray
    omega_W: np.ndarray


def skew(v: np.ndarray) -> np.ndarray:
    """Skew matrix ``v~`` (3,3) or (m,3,3) with ``v~ w = v x w``."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def equivalent_load(r_centroid_W, p_W, f_W) -> tuple[np.ndarray, np.ndarray]:
    """Equation 20: ``f_e = sum_k f_k``, ``n_e = sum_k (p_k - r_centroid) x f_k``.

    Args: r_centroid_W (3,) m; p_W (k,3) contact points (m); f_W (k,3) forces on the rail (N).
    Returns f_e (3,) N and n_e (3,) N m.
    """
    p = np.atleast_2d(np.asarray(p_W, dtype=float))
    f = np.atleast_2d(np.asarray(f_W, dtype=float))
    s = p - np.asarray(r_centroid_W, dtype=float)
    return f.sum(axis=0), np.einsum("kij,kj->i", skew(s), f)


def simplified_frame(xi_W, zeta_prime_W=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Equation 21 frame ``A = [xi, zeta'~ xi, zeta']`` (3,3) or (m,3,3), columns in W.

    ``xi_W`` is the rail tangent, ``zeta'`` the vertical (world z). The lateral column ``zeta' x xi`` is
    normalized (with grade, |zeta' x xi| = cos(grade angle)); it points to the left of the running direction.
    """
    xi = np.asarray(xi_W, dtype=float)
    zp = np.broadcast_to(np.asarray(zeta_prime_W, dtype=float), xi.shape)
    lat = np.cross(zp, xi)
    lat = lat / np.linalg.norm(lat, axis=-1, keepdims=True)
    return np.stack([xi, lat, zp], axis=-1)


def simplified_force_W(xi_W, f_eta, f_zeta) -> np.ndarray:
    """``f_e = A [0, f_eta', f_zeta']`` (equation 21) in W (N), (3,) or (m,3). Signed components ON THE RAIL:
    f_zeta' < 0 presses the rail down, f_eta' > 0 pushes it to the left."""
    A = simplified_frame(xi_W)
    f = np.stack(np.broadcast_arrays(np.zeros_like(np.asarray(f_eta, float)), f_eta, f_zeta), axis=-1)
    return np.einsum("...ij,...j->...i", A, f)


class LoadAssembler:
    """Equation 22 into the global free-DOF load vector of a :class:`track_fe.model.assembly.TrackModel`.

    ``geometry`` (optional ``TrackGeometry``) gives the exact rail centroid for the moment arms of equation 20;
    without it the centroid is interpolated along the element chord (error < L^2 kappa / 8, 4e-5 m at
    L = 0.3 m, R = 300 m).
    """

    def __init__(self, model, geometry=None):
        self.model = model
        self.geometry = geometry
        self.n = model.n_dofs

    def centroid(self, side: int, s_rail: np.ndarray) -> np.ndarray:
        """(m,3) undeformed rail centroid positions (m) at rail arc lengths s_rail (m)."""
        s_rail = np.atleast_1d(np.asarray(s_rail, dtype=float))
        if self.geometry is not None and hasattr(self.geometry, "s_from_rail"):
            s_c = self.geometry.s_from_rail(side, s_rail)
            return np.asarray(self.geometry.rail(side, s_c, irregular=False).r_centroid_W).reshape(-1, 3)
        mesh = self.model.mesh
        e, xi = self.model.locate(side, s_rail)
        ij = mesh.beam_nodes[mesh.rail_elem[side][e]]
        ri, rj = mesh.nodes_W[ij[:, 0]], mesh.nodes_W[ij[:, 1]]
        return ri + xi[:, None] * (rj - ri)

    def vector_from_equivalent(self, side, s_rail, f_e_W, n_e_W, out: np.ndarray | None = None) -> np.ndarray:
        """Global load vector (n_free,) of equivalent loads ``f_e (m,3)`` N and ``n_e (m,3)`` N m at the rail
        centroid of rail ``side`` (int or (m,)) at ``s_rail (m,)`` m (equation 22). Loads off the rail are ignored."""
        s_rail = np.atleast_1d(np.asarray(s_rail, dtype=float))
        side = np.broadcast_to(np.asarray(side), s_rail.shape)
        f_e = np.atleast_2d(np.asarray(f_e_W, dtype=float))
        n_e = np.atleast_2d(np.asarray(n_e_W, dtype=float))
        f = np.zeros(self.n) if out is None else out
        mesh = self.model.mesh
        L, A, dofs, sel_all, xis = [], [], [], [], []
        for sd in (0, 1):
            sel = np.flatnonzero((side == sd) & self.model.on_rail(sd, s_rail))
            if sel.size == 0:
                continue
            e, xi = self.model.locate(sd, s_rail[sel])
            L.append(mesh.rail_L[sd, e]), A.append(mesh.rail_A_e_W[sd, e]), dofs.append(self.model.rail_dofs[sd, e])
            sel_all.append(sel), xis.append(xi)
        if not sel_all:
            return f
        sel = np.concatenate(sel_all)
        # one batched call of the shape functions for both rails (equation 22)
        q = nodal_loads(np.concatenate(xis), np.concatenate(L), np.concatenate(A), f_e[sel], n_e[sel])  # (m,12)
        dofs = np.concatenate(dofs)
        keep = dofs >= 0
        np.add.at(f, dofs[keep], q[keep])
        return f

    def vector(self, loads: Sequence[RailLoad], out: np.ndarray | None = None) -> np.ndarray:
        """Global load vector (n_free,) of contact points (equations 20 and 22); each point is reduced to the rail
        centroid of its own section, so summing the points of one wheel reproduces equation 20 exactly."""
        f = np.zeros(self.n) if out is None else out
        if not loads:
            return f
        side = np.array([ld.side for ld in loads])
        s = np.array([ld.s_rail for ld in loads], dtype=float)
        p = np.array([ld.p_contact_W for ld in loads], dtype=float).reshape(-1, 3)
        fw = np.array([ld.f_W for ld in loads], dtype=float).reshape(-1, 3)
        r_c = np.zeros_like(p)
        for sd in (0, 1):
            sel = side == sd
            if sel.any():
                r_c[sel] = self.centroid(sd, s[sel])
        n_e = np.cross(p - r_c, fw)
        return self.vector_from_equivalent(side, s, fw, n_e, out=f)


def rail_section_state(model, side: int, s_rail, u, v=None) -> RailSectionState:
    """Equation 10: rail centroid displacement/rotation (and rates) at rail arc lengths ``s_rail`` (m).

    Args: u, v (n_free,) free-DOF displacements (m, rad) and velocities (m/s, rad/s; default zero).
    """
    s = np.atleast_1d(np.asarray(s_rail, dtype=float))
    e, xi = model.locate(side, s)
    dofs = model.rail_dofs[side, e]  # (m,12)
    mesh = model.mesh
    L, A = mesh.rail_L[side, e], mesh.rail_A_e_W[side, e]

    def gather(x):
        x = np.asarray(x, dtype=float)
        q = np.where(dofs >= 0, x[np.maximum(dofs, 0)], 0.0)
        return section_state(xi, L, A, q[:, :6], q[:, 6:])

    uu, th = gather(u)
    vv, om = gather(v) if v is not None else (np.zeros_like(uu), np.zeros_like(th))
    if np.ndim(s_rail) == 0:
        return RailSectionState(side, float(s[0]), uu[0], th[0], vv[0], om[0])
    return RailSectionState(side, s, uu, th, vv, om)


def deformed_rail(geometry, model, side: int, s, u, v=None, *, irregular: bool = True):
    """Equation 11: the rail head at centreline arc lengths ``s`` (m) with elastic displacement and irregularities.

    ``r_head = r_head_design_irr + u + theta x (r_head - r_centroid)``, ``A = (I + theta~) A_rail_W``
    (docs/interfaces.md). Returns (r_head_W (m,3) m, A_rail_W (m,3,3), RailPose, RailSectionState).
    """
    pose = geometry.rail(side, s, irregular=irregular)
    st = rail_section_state(model, side, np.atleast_1d(pose.s_rail), u, v)
    arm = np.asarray(pose.r_head_W) - np.asarray(pose.r_centroid_W)
    r = np.asarray(pose.r_head_W) + st.u_W + np.cross(st.theta_W, arm)
    A = (np.eye(3)[None] + skew(st.theta_W)) @ np.asarray(pose.A_rail_W)
    return r, A, pose, st
