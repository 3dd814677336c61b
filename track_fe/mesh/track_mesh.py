"""Automatic FE mesh of a railway track (paper section 2.3, equations 1-9, Figures 4-5).

Cross-section local numbering (Figure 5b): rail nodes 1 (left) and 2 (right); sleeper nodes 3..8 from the left
end to the right end (4 and 7 under the rails, 5 and 6 the inner ballast supports); boundary nodes 9..12 fixed,
vertically below 4, 5, 6, 7. Sleepers sit at ``s = sleeper_phase + k * sleeper_spacing`` (centreline arc length,
m); between two sleepers only rail nodes 1 and 2 are generated (``rail_elements_per_span - 1`` of them).
The rails start and end at the first and last sleeper (e.g. 0 .. 1460.4 m on the 1460.8 m case-study line), where
the absorbing boundaries sit.
Node kind 13 marks the fixed end nodes of the absorbing boundaries (equation 8).

Global numbering follows the arc length, cross-section by cross-section (rail nodes first), which keeps the
bandwidth of the global matrices small (measured in :mod:`track_fe.model.assembly`); fixed nodes carry no DOFs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from railcore.strict import ConfigError
from track_fe.elements.matrices import beam_frame
from track_fe.mesh.structure import TrackStructure

__all__ = ["TrackMesh", "build_mesh", "ELEMENT_TYPES", "BEAM_PROP_COLUMNS", "NODE_BOUNDARY_END"]

#: element type codes used in ``beam_type`` / ``spring_type`` and the VTK/NPZ exports
ELEMENT_TYPES = {0: "rail", 1: "sleeper", 2: "pad", 3: "ballast_below", 4: "ballast_between", 5: "absorbing"}
#: columns of ``TrackMesh.beam_props``
BEAM_PROP_COLUMNS = ("E", "G", "A", "J", "I_yy", "I_zz", "rho", "rayleigh_alpha", "rayleigh_beta")
NODE_BOUNDARY_END = 13
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TrackMesh:
    """Frozen FE track mesh; all positions in W (m), stiffness N/m | N m/rad, damping N s/m | N m s/rad, mass kg.

    Nodes: ``nodes_W (n,3)``, ``node_kind (n,)`` local number 1-12 (13 = absorbing-boundary end node),
    ``node_s (n,)`` centreline arc length of the node's cross-section, ``fixed (n,)``, ``lumped_mass (n,)``.
    Beams: ``beam_nodes (nb,2)``, ``beam_orient_W (nb,3)`` orientation node k, ``beam_type (nb,)`` 0 rail /
    1 sleeper, ``beam_side (nb,)`` 0 left / 1 right / -1 sleeper, ``beam_prop (nb,)`` row of ``beam_props
    (np,9)`` (columns :data:`BEAM_PROP_COLUMNS`). Springs: ``spring_nodes (ns,2)``, ``spring_orient_W (ns,3)``,
    ``spring_A_W (ns,3,3)`` element frame (columns xi=longitudinal, eta=lateral, zeta=vertical) -> W,
    ``spring_k, spring_c (ns,6)`` (xi, eta, zeta translational, then torsional), ``spring_type`` 2-5.
    Rail element table per side (sorted by rail arc length): ``rail_elem[side] (ne,)`` beam ids,
    ``rail_s_i, rail_s_j (2,ne)`` rail arc length of nodes i and j (m), ``rail_A_e_W (2,ne,3,3)`` element frames,
    ``rail_L (2,ne)`` chord lengths (m).
    """

    nodes_W: np.ndarray
    node_kind: np.ndarray
    node_s: np.ndarray
    fixed: np.ndarray
    lumped_mass: np.ndarray
    beam_nodes: np.ndarray
    beam_orient_W: np.ndarray
    beam_type: np.ndarray
    beam_side: np.ndarray
    beam_prop: np.ndarray
    beam_props: np.ndarray
    spring_nodes: np.ndarray
    spring_orient_W: np.ndarray
    spring_A_W: np.ndarray
    spring_k: np.ndarray
    spring_c: np.ndarray
    spring_type: np.ndarray
    rail_elem: np.ndarray
    rail_s_i: np.ndarray
    rail_s_j: np.ndarray
    rail_A_e_W: np.ndarray
    rail_L: np.ndarray
    sleeper_s: np.ndarray
    D: float
    info: dict = field(default_factory=dict, compare=False)

    @property
    def n_nodes(self) -> int:
        return int(self.nodes_W.shape[0])

    def rail_nodes(self, side: int) -> np.ndarray:
        """Global node ids of one rail (0 left, 1 right), in order of arc length."""
        e = self.rail_elem[side]
        return np.concatenate([self.beam_nodes[e, 0], self.beam_nodes[e[-1:], 1]])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frame_from_axis_and_up(long_W: np.ndarray) -> np.ndarray:
    """(n,3,3) frame with xi along ``long_W`` and zeta = world z orthogonalized (horizontal-ish elements)."""
    x = _unit(long_W)
    z = _Z[None, :] - np.sum(_Z[None, :] * x, axis=1)[:, None] * x
    z = _unit(z)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def _frame_vertical(lat_W: np.ndarray) -> np.ndarray:
    """(n,3,3) frame with zeta = world z and eta = ``lat_W`` made horizontal (ballast below the sleepers)."""
    y = lat_W - np.outer(lat_W @ _Z, _Z)
    y = _unit(y)
    z = np.broadcast_to(_Z, y.shape)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def sleeper_stations(structure: TrackStructure, s_min: float, s_max: float) -> np.ndarray:
    """Centreline arc lengths (m) of the sleepers inside [max(s_min, s_start), min(s_max, s_end)]."""
    m = structure.mesh
    lo = s_min if m.s_start is None else max(s_min, m.s_start)
    hi = s_max if m.s_end is None else min(s_max, m.s_end)
    tol = 1e-9 * max(1.0, abs(hi))
    k0 = int(np.ceil((lo - m.sleeper_phase - tol) / m.sleeper_spacing))
    k1 = int(np.floor((hi - m.sleeper_phase + tol) / m.sleeper_spacing))
    if k1 - k0 < 1:
        raise ConfigError(
            f"track.mesh: the window [{lo}, {hi}] m holds fewer than two sleepers at spacing "
            f"{m.sleeper_spacing} m; enlarge s_start..s_end or reduce mesh.sleeper_spacing."
        )
    return m.sleeper_phase + m.sleeper_spacing * np.arange(k0, k1 + 1)


def build_mesh(structure: TrackStructure, geometry) -> TrackMesh:
    """Generate the track mesh from the structure configuration and a ``TrackGeometry``-like object.

    ``geometry`` needs ``s_begin``, ``length``, ``D``, ``centreline(s) -> (r_c_W, A_track_W)`` and
    ``rail(side, s, irregular=False) -> RailPose`` (fields ``s_rail``, ``r_centroid_W``, ``A_rail_W``);
    irregularities are never meshed (section 2.3.5: they enter through equation 11 in the contact model).
    Node positions by equations 1 and 3, orientation nodes by equations 2, 4, 5, 6, 7, 9, end nodes by eq. 8.
    """
    mp = structure.mesh
    sg = structure.sleeper_geometry
    b = mp.orientation_offset
    s0 = float(getattr(geometry, "s_begin", 0.0))
    s_sl = sleeper_stations(structure, s0, s0 + float(geometry.length))
    n_sl = s_sl.size
    ne = mp.rail_elements_per_span
    # all rail stations: sleepers and the unsupported points between them
    frac = np.arange(ne) / ne
    s_st = np.concatenate([(s_sl[:-1, None] + frac[None, :] * np.diff(s_sl)[:, None]).ravel(), s_sl[-1:]])
    n_st = s_st.size
    is_sl = np.zeros(n_st, bool)
    is_sl[::ne] = True
    D = float(geometry.D)

    poses = [geometry.rail(side, s_st, irregular=False) for side in (0, 1)]
    r_rail = [np.asarray(p.r_centroid_W, float).reshape(n_st, 3) for p in poses]
    A_rail = [np.asarray(p.A_rail_W, float).reshape(n_st, 3, 3) for p in poses]
    s_rail = [np.asarray(p.s_rail, float).reshape(n_st) for p in poses]
    r_c, A_c = geometry.centreline(s_sl)
    r_c = np.asarray(r_c, float).reshape(n_sl, 3)
    A_c = np.asarray(A_c, float).reshape(n_sl, 3, 3)
    xi_c, eta_c, zeta_c = A_c[:, :, 0], A_c[:, :, 1], A_c[:, :, 2]

    # ---- node numbering: station by station, 12 nodes at sleepers, 2 between; end nodes appended ----
    per = np.where(is_sl, 12, 2)
    first = np.concatenate([[0], np.cumsum(per)[:-1]])
    n_sec_nodes = int(per.sum())
    n_end = 12 if structure.absorbing.enabled else 0
    n_nodes = n_sec_nodes + n_end
    nodes = np.zeros((n_nodes, 3))
    kind = np.zeros(n_nodes, np.int64)
    node_s = np.zeros(n_nodes)
    fixed = np.zeros(n_nodes, bool)
    mass = np.zeros(n_nodes)

    rail_id = np.stack([first, first + 1])  # (2, n_st) global ids of nodes 1 and 2
    for side in (0, 1):
        nodes[rail_id[side]] = r_rail[side]  # equation 1
        kind[rail_id[side]] = side + 1
        node_s[rail_id[side]] = s_st
    f_sl = first[is_sl]
    sl_id = f_sl[:, None] + np.arange(12)[None, :]  # (n_sl, 12): local node L -> column L-1
    r1, r2 = r_rail[0][is_sl], r_rail[1][is_sl]
    z_l, z_r = A_rail[0][is_sl][:, :, 2], A_rail[1][is_sl][:, :, 2]
    L1 = D if sg.L1 is None else sg.L1
    if not sg.L > L1:
        raise ConfigError(f"track.sleeper_geometry.L = {sg.L} m must exceed the rail-seat distance L1 = {L1:.4f} m.")
    if not 2 * sg.L2 < L1:
        raise ConfigError(f"track.sleeper_geometry.L2 = {sg.L2} m must be below L1/2 = {L1 / 2:.4f} m.")
    l = sg.l_eff
    over = 0.5 * (sg.L - L1)
    r4 = r1 - z_l * l  # equation 3
    r7 = r2 - z_r * l
    pos = {1: r1, 2: r2, 4: r4, 7: r7, 3: r4 + eta_c * over, 5: r4 - eta_c * sg.L2, 6: r7 + eta_c * sg.L2,
           8: r7 - eta_c * over}
    z_b = np.min(np.stack([pos[m][:, 2] for m in (4, 5, 6, 7)]), axis=0) - mp.ballast_depth
    for m, top in zip((9, 10, 11, 12), (4, 5, 6, 7)):
        pos[m] = np.column_stack([pos[top][:, :2], z_b])  # directly below, levelled (Figure 5b)
    for m in range(1, 13):
        nodes[sl_id[:, m - 1]] = pos[m]
        kind[sl_id[:, m - 1]] = m
        node_s[sl_id[:, m - 1]] = s_sl
    fixed[sl_id[:, 8:12].ravel()] = True

    # ---- beams: rails (equation 2), sleepers (equation 4) ----
    rail_vars, rail_pidx = structure.component_at("rail", 0.5 * (s_st[:-1] + s_st[1:]))
    sl_vars, sl_pidx = structure.component_at("sleeper", s_sl)
    props = np.array([[getattr(p, c) for c in BEAM_PROP_COLUMNS] for p in rail_vars + sl_vars])
    bn, bo, bt, bs, bp = [], [], [], [], []
    for side in (0, 1):
        ids = rail_id[side]
        zr = A_rail[side][:, :, 2]
        bn.append(np.column_stack([ids[:-1], ids[1:]]))
        # equation 2 as printed: the mean of the two zeta_r, not normalized
        bo.append(0.5 * (r_rail[side][:-1] + r_rail[side][1:]) + b * 0.5 * (zr[:-1] + zr[1:]))
        bt.append(np.zeros(n_st - 1, np.int64))
        bs.append(np.full(n_st - 1, side))
        bp.append(rail_pidx)
    n_rail_beams = 2 * (n_st - 1)
    chain = np.array([3, 4, 5, 6, 7, 8]) - 1
    sb = np.stack([sl_id[:, chain[:-1]], sl_id[:, chain[1:]]], axis=-1).reshape(-1, 2)
    bn.append(sb)
    bo.append(np.repeat(r_c + b * zeta_c, 5, axis=0))
    bt.append(np.ones(5 * n_sl, np.int64))
    bs.append(np.full(5 * n_sl, -1))
    bp.append(np.repeat(sl_pidx + len(rail_vars), 5))
    beam_nodes, beam_orient = np.concatenate(bn), np.concatenate(bo)
    beam_type, beam_side, beam_prop = np.concatenate(bt), np.concatenate(bs), np.concatenate(bp)

    # ---- springs ----
    sn, so, sa, sk, sc, sty = [], [], [], [], [], []

    def add(nodes_ij, orient, A, k6, c6, code):
        sn.append(nodes_ij), so.append(orient), sa.append(A), sk.append(k6), sc.append(c6)
        sty.append(np.full(len(nodes_ij), code))

    pad_vars, pad_idx = structure.component_at("pad", s_sl)
    pk = np.array([p.k6() for p in pad_vars])[pad_idx]
    pc = np.array([p.c6() for p in pad_vars])[pad_idx]
    pm = np.array([p.lumped_mass for p in pad_vars])[pad_idx]
    for side, (i_loc, j_loc) in enumerate(((1, 4), (2, 7))):
        ri, rj = pos[i_loc], pos[j_loc]
        A_r = A_rail[side][is_sl]
        add(np.column_stack([sl_id[:, i_loc - 1], sl_id[:, j_loc - 1]]), 0.5 * (ri + rj) + b * A_r[:, :, 1],
            A_r, pk, pc, 2)  # equation 5
        mass[sl_id[:, i_loc - 1]] += pm
    bb_vars, bb_idx = structure.component_at("ballast_below", s_sl)
    bk = np.array([p.k6() for p in bb_vars])[bb_idx]
    bc = np.array([p.c6() for p in bb_vars])[bb_idx]
    bm = np.array([p.lumped_mass for p in bb_vars])[bb_idx]
    A_bb = _frame_vertical(eta_c)
    orient_bb = 0.5 * (pos[5] + pos[10]) + b * eta_c  # equation 7, one per section
    for top, bot in zip((4, 5, 6, 7), (9, 10, 11, 12)):
        add(np.column_stack([sl_id[:, bot - 1], sl_id[:, top - 1]]), orient_bb, A_bb, bk, bc, 3)
        mass[sl_id[:, top - 1]] += bm
    bw_vars, bw_idx = structure.component_at("ballast_between", 0.5 * (s_sl[:-1] + s_sl[1:]))
    wk = np.array([p.k6() for p in bw_vars])[bw_idx]
    wc = np.array([p.c6() for p in bw_vars])[bw_idx]
    for m in (4, 5, 6, 7):
        ri, rj = pos[m][:-1], pos[m][1:]
        add(np.column_stack([sl_id[:-1, m - 1], sl_id[1:, m - 1]]), 0.5 * (ri + rj) + b * _Z,
            _frame_from_axis_and_up(rj - ri), wk, wc, 4)  # equation 6

    if structure.absorbing.enabled:
        _absorbing(structure, pos, sl_id, xi_c, rail_vars[rail_pidx[0]], rail_vars[rail_pidx[-1]],
                   bw_vars[bw_idx[0]], bw_vars[bw_idx[-1]], n_sec_nodes, nodes, kind, node_s, fixed, s_sl, add)

    spring_nodes = np.concatenate(sn)
    spring_A = np.concatenate(sa)

    # ---- rail element table per side, sorted by rail arc length ----
    rail_elem = np.stack([np.arange(n_st - 1), np.arange(n_st - 1) + (n_st - 1)])
    si = np.stack([s_rail[0][:-1], s_rail[1][:-1]])
    sj = np.stack([s_rail[0][1:], s_rail[1][1:]])
    if np.any(~(sj > si)):
        raise ConfigError("track geometry: rail arc length does not increase along the track (check the geometry).")

    rb = beam_nodes[:n_rail_beams]
    A_e = beam_frame(nodes[rb[:, 0]], nodes[rb[:, 1]], beam_orient[:n_rail_beams]).reshape(2, n_st - 1, 3, 3)
    L_e = np.linalg.norm(nodes[rb[:, 1]] - nodes[rb[:, 0]], axis=1).reshape(2, n_st - 1)

    return TrackMesh(
        nodes_W=nodes, node_kind=kind, node_s=node_s, fixed=fixed, lumped_mass=mass,
        beam_nodes=beam_nodes, beam_orient_W=beam_orient, beam_type=beam_type, beam_side=beam_side,
        beam_prop=beam_prop, beam_props=props,
        spring_nodes=spring_nodes, spring_orient_W=np.concatenate(so), spring_A_W=spring_A,
        spring_k=np.concatenate(sk), spring_c=np.concatenate(sc), spring_type=np.concatenate(sty),
        rail_elem=rail_elem, rail_s_i=si, rail_s_j=sj, rail_A_e_W=A_e, rail_L=L_e, sleeper_s=s_sl, D=D,
        info={"n_sleepers": int(n_sl), "n_stations": int(n_st), "l": float(l), "L1": float(L1),
              "rail_elements_per_span": int(ne)},
    )


def _absorbing(structure, pos, sl_id, xi_c, rail_first, rail_last, bw_first, bw_last, n0, nodes, kind, node_s,
               fixed, s_sl, add) -> None:
    """Absorbing boundaries (equations 8-9): end nodes ``r_i -/+ b xi_c`` for i = 1, 2, 4, 5, 6, 7, fixed."""
    ab = structure.absorbing
    b = structure.mesh.orientation_offset
    locals_ = (1, 2, 4, 5, 6, 7)
    for end, (row, sign, rp, bw) in enumerate(((0, -1.0, rail_first, bw_first), (-1, 1.0, rail_last, bw_last))):
        k_rail, c_rail = rail_end_impedance(rp, ab.reference_frequency)
        if ab.rail_k6 is not None:
            k_rail = np.asarray(ab.rail_k6, float)
        if ab.rail_c6 is not None:
            c_rail = np.asarray(ab.rail_c6, float)
        k_sl = bw.k6() if ab.sleeper_k6 is None else np.asarray(ab.sleeper_k6, float)
        c_sl = bw.c6() if ab.sleeper_c6 is None else np.asarray(ab.sleeper_c6, float)
        for q, m in enumerate(locals_):
            nid = n0 + 6 * end + q
            r_in = pos[m][row]
            r_out = r_in + sign * ab.length * xi_c[row]  # equation 8 (b = ab.length)
            nodes[nid], kind[nid], node_s[nid], fixed[nid] = r_out, NODE_BOUNDARY_END, s_sl[row], True
            pair = np.array([[sl_id[row, m - 1], nid]] if sign > 0 else [[nid, sl_id[row, m - 1]]])
            A = _frame_from_axis_and_up((xi_c[row])[None, :])
            k6, c6 = (k_rail, c_rail) if m in (1, 2) else (k_sl, c_sl)
            add(pair, (0.5 * (r_in + r_out) + b * _Z)[None, :], A, k6[None, :], c6[None, :], 5)  # equation 9


def rail_end_impedance(rail, f_ref: float) -> tuple[np.ndarray, np.ndarray]:
    """Lysmer-type dashpots at a rail end: ``c_axial = rho A sqrt(E/rho)``, lateral/vertical
    ``c = rho A (E I / (rho A))^(1/4) sqrt(2 pi f_ref)`` (I_zz lateral, I_yy vertical), no springs or torsion.
    Returns k6 (zeros) and c6 (N s/m) in the (long, lat, vert) frame."""
    rhoA = rail.rho * rail.A
    w = 2 * np.pi * f_ref
    c_ax = rhoA * np.sqrt(rail.E / rail.rho)
    c_lat = rhoA * (rail.E * rail.I_zz / rhoA) ** 0.25 * np.sqrt(w)
    c_ver = rhoA * (rail.E * rail.I_yy / rhoA) ** 0.25 * np.sqrt(w)
    return np.zeros(6), np.array([c_ax, c_lat, c_ver, 0.0, 0.0, 0.0])
