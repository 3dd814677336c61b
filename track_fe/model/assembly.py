"""Global sparse M, C, K of the track (paper equation 19) and the rail element lookup.

DOFs: 6 per free node (ux, uy, uz, rx, ry, rz in W; m, rad); fixed nodes (boundary nodes 9-12 and the
absorbing-boundary end nodes) are eliminated. Damping: Rayleigh ``C_e = alpha M_e + beta K_e`` per beam
element with its material's coefficients (lumped masses and springs are not Rayleigh-damped) plus the
spring-damper matrices. Assembly is vectorized: element matrices in batches, one COO -> CSR conversion.

Numbering: ``"arc"`` (default) follows the mesh's node order, i.e. the arc length cross-section by
cross-section; ``"rcm"`` applies scipy's reverse Cuthill-McKee to the node graph. :attr:`TrackModel.bandwidth`
reports the measured half bandwidth max |i - j| over the non-zeros.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from track_fe.elements.matrices import beam_matrices, spring_damper_matrices
from track_fe.mesh.track_mesh import BEAM_PROP_COLUMNS, TrackMesh

__all__ = ["TrackModel", "build_model", "element_matrices", "assemble", "dof_numbering", "half_bandwidth"]

_P = {name: i for i, name in enumerate(BEAM_PROP_COLUMNS)}


def element_matrices(mesh: TrackMesh) -> dict[str, np.ndarray]:
    """World-frame element matrices: ``beam_K, beam_M, beam_C (nb,12,12)``, ``spring_K, spring_C (ns,12,12)``."""
    bn = mesh.beam_nodes
    P = mesh.beam_props[mesh.beam_prop]
    K_b, M_b = beam_matrices(
        mesh.nodes_W[bn[:, 0]], mesh.nodes_W[bn[:, 1]], mesh.beam_orient_W,
        P[:, _P["E"]], P[:, _P["G"]], P[:, _P["A"]], P[:, _P["J"]], P[:, _P["I_yy"]], P[:, _P["I_zz"]],
        P[:, _P["rho"]],
    )
    C_b = P[:, _P["rayleigh_alpha"], None, None] * M_b + P[:, _P["rayleigh_beta"], None, None] * K_b
    K_s, C_s = spring_damper_matrices(mesh.spring_A_W, mesh.spring_k, mesh.spring_c)
    return {"beam_K": K_b, "beam_M": M_b, "beam_C": C_b, "spring_K": K_s, "spring_C": C_s}


def dof_numbering(mesh: TrackMesh, numbering: Literal["arc", "rcm"] = "arc") -> np.ndarray:
    """(n_nodes, 6) global free-DOF index per node and component, -1 for fixed nodes."""
    free_nodes = np.flatnonzero(~mesh.fixed)
    if numbering == "rcm":
        pairs = np.concatenate([mesh.beam_nodes, mesh.spring_nodes])
        pairs = pairs[~mesh.fixed[pairs].any(axis=1)]
        pos = -np.ones(mesh.n_nodes, np.int64)
        pos[free_nodes] = np.arange(free_nodes.size)
        a, b = pos[pairs[:, 0]], pos[pairs[:, 1]]
        n = free_nodes.size
        G = sp.coo_matrix((np.ones(2 * a.size), (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
        order = reverse_cuthill_mckee(G, symmetric_mode=True)
        free_nodes = free_nodes[order]
    elif numbering != "arc":
        raise ValueError(f"numbering must be 'arc' or 'rcm', got {numbering!r}")
    dof_map = -np.ones((mesh.n_nodes, 6), np.int64)
    dof_map[free_nodes] = 6 * np.arange(free_nodes.size)[:, None] + np.arange(6)[None, :]
    return dof_map


def _coo(idx: np.ndarray, blocks: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, cols, values of element blocks (m,d,d) with global indices idx (m,d); drops fixed (-1) entries."""
    d = idx.shape[1]
    rows = np.repeat(idx, d, axis=1).ravel()
    cols = np.tile(idx, (1, d)).ravel()
    vals = blocks.reshape(-1)
    keep = (rows >= 0) & (cols >= 0) & (vals != 0.0)
    return rows[keep], cols[keep], vals[keep]


def assemble(mesh: TrackMesh, dof_map: np.ndarray, mats: dict[str, np.ndarray] | None = None,
             parts: tuple[str, ...] = ("beam", "spring", "lumped")
             ) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Global (M, C, K) CSR over the free DOFs from the chosen ``parts`` (beams, springs, lumped masses)."""
    mats = element_matrices(mesh) if mats is None else mats
    n = int(dof_map.max()) + 1
    bidx = dof_map[mesh.beam_nodes].reshape(-1, 12)
    sidx = dof_map[mesh.spring_nodes].reshape(-1, 12)
    out = []
    for name in ("M", "C", "K"):
        r, c, v = [], [], []
        if "beam" in parts:
            rr, cc, vv = _coo(bidx, mats[f"beam_{name}"], n)
            r.append(rr), c.append(cc), v.append(vv)
        if "spring" in parts and name in ("K", "C") and len(sidx):
            rr, cc, vv = _coo(sidx, mats[f"spring_{name}"], n)
            r.append(rr), c.append(cc), v.append(vv)
        if "lumped" in parts and name == "M":
            nodes = np.flatnonzero((mesh.lumped_mass > 0) & ~mesh.fixed)
            dd = dof_map[nodes][:, :3].ravel()
            r.append(dd), c.append(dd), v.append(np.repeat(mesh.lumped_mass[nodes], 3))
        A = sp.coo_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(n, n)).tocsr()
        A.sum_duplicates()
        # exact symmetry (element round-off) so that Cholesky-type solvers accept the matrices
        out.append(((A + A.T) * 0.5).tocsr())
    return out[0], out[1], out[2]


def half_bandwidth(A: sp.spmatrix) -> int:
    """max |i - j| over the stored entries of A."""
    A = A.tocoo()
    return int(np.max(np.abs(A.row - A.col))) if A.nnz else 0


@dataclass(frozen=True)
class TrackModel:
    """Assembled track: ``M, C, K`` (CSR, n_free x n_free; kg | N s/m | N/m and the rotational counterparts).

    ``dof_map (n_nodes, 6)`` free-DOF index per node (-1 fixed), ``free_dofs`` the full-vector indices
    ``6 * node + component`` of the free DOFs in free-DOF order, ``rail_dofs (2, ne, 12)`` the free DOFs of the
    rail elements in the mesh's per-side rail table order.
    """

    mesh: TrackMesh
    M: sp.csr_matrix
    C: sp.csr_matrix
    K: sp.csr_matrix
    dof_map: np.ndarray
    free_dofs: np.ndarray
    rail_dofs: np.ndarray
    bandwidth: int
    numbering: str
    info: dict = field(default_factory=dict, compare=False)

    @property
    def n_dofs(self) -> int:
        return int(self.K.shape[0])

    def node_dofs(self, node: int) -> np.ndarray:
        """The 6 free-DOF indices of ``node`` (-1 where fixed)."""
        return self.dof_map[node]

    def locate(self, side: int, s_rail):
        """Rail element and natural coordinate xi = (s_r - s_i)/(s_j - s_i) under rail arc length s_rail (m).

        O(log n) by binary search on the rail element table. ``s_rail`` scalar -> (int, float); array -> arrays.
        Points beyond the rail ends are clamped to the end elements with xi outside [0, 1]; check
        :meth:`on_rail` first if that matters.
        """
        si = self.mesh.rail_s_i[side]
        sj = self.mesh.rail_s_j[side]
        s = np.asarray(s_rail, dtype=float)
        e = np.clip(np.searchsorted(si, s, side="right") - 1, 0, si.size - 1)
        xi = (s - si[e]) / (sj[e] - si[e])
        if s.ndim == 0:
            return int(e), float(xi)
        return e, xi

    def on_rail(self, side: int, s_rail) -> np.ndarray:
        """True where s_rail (m) lies on the meshed rail [s_i of the first, s_j of the last element]."""
        s = np.asarray(s_rail, dtype=float)
        return (s >= self.mesh.rail_s_i[side, 0]) & (s <= self.mesh.rail_s_j[side, -1])

    def full_vector(self, u_free: np.ndarray) -> np.ndarray:
        """(n_nodes, 6) nodal values (fixed nodes zero) from a free-DOF vector (n_free,)."""
        out = np.zeros(self.dof_map.shape)
        mask = self.dof_map >= 0
        out[mask] = np.asarray(u_free)[self.dof_map[mask]]
        return out


def build_model(mesh: TrackMesh, numbering: Literal["arc", "rcm"] = "arc") -> TrackModel:
    """Assemble the :class:`TrackModel` of a mesh (vectorized COO assembly, fixed DOFs eliminated)."""
    dof_map = dof_numbering(mesh, numbering)
    M, C, K = assemble(mesh, dof_map)
    nodes = np.flatnonzero(dof_map[:, 0] >= 0)
    order = np.argsort(dof_map[nodes, 0])
    free_dofs = (6 * nodes[order][:, None] + np.arange(6)[None, :]).ravel()
    rb = mesh.beam_nodes[mesh.rail_elem]  # (2, ne, 2)
    rail_dofs = dof_map[rb].reshape(2, -1, 12)
    return TrackModel(mesh=mesh, M=M, C=C, K=K, dof_map=dof_map, free_dofs=free_dofs, rail_dofs=rail_dofs,
                      bandwidth=half_bandwidth(K), numbering=numbering,
                      info={"n_dofs": int(K.shape[0]), "nnz_K": int(K.nnz)})
