"""Exports of the FE track: VTK (.vtu via meshio, .pvd time series), a compact NPZ, and PNG pictures.

* :func:`write_mesh_vtu`: every beam and spring as a VTK line cell; cell data ``element_type`` (codes of
  :data:`track_fe.mesh.track_mesh.ELEMENT_TYPES`), ``side``, the beam properties (E, G, A, J, I_yy, I_zz, rho,
  rayleigh_alpha, rayleigh_beta; 0 on springs) and the spring properties k_* and c_* (0 on beams); point data
  ``node_kind``, ``fixed``, ``lumped_mass``, ``s`` and optionally a displacement.
* :func:`write_rail_series`: the rails' displacement over time as ``.vtu`` frames and a ParaView ``.pvd``
  collection (point data ``displacement``, use "Warp By Vector").
* :func:`export_npz` / :func:`load_npz`: nodes, elements, element types, orientation points and frames,
  properties, lumped masses and fixed flags, enough for another FE code to rebuild the same model
  (conventions in the file's ``readme`` entry).
* :func:`plot_mesh_png`: the mesh like the paper's Figure 6 (top view and a 3D close-up).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from railcore.safe_files import open_replacing, replacing, save_figure, write_new_text
from track_fe.mesh.track_mesh import BEAM_PROP_COLUMNS, ELEMENT_TYPES, TrackMesh

__all__ = ["write_mesh_vtu", "write_rail_series", "export_npz", "load_npz", "plot_mesh_png", "NPZ_README"]

SPRING_COLUMNS = ("k_long", "k_lat", "k_vert", "kr_long", "kr_lat", "kr_vert",
                  "c_long", "c_lat", "c_vert", "cr_long", "cr_lat", "cr_vert")

NPZ_README = (
    "railcosim track mesh. Units SI (m, N, kg, s, rad). World frame W: z up. 6 DOFs per node: ux, uy, uz, rx, ry, rz "
    "in W. fixed[n] = all 6 DOFs of node n are zero. lumped_mass[n] (kg) on the 3 translations of node n. "
    "Beams: beam_nodes (nb,2) i, j; beam_orient_W (nb,3) orientation node k: local x = (r_j - r_i)/|.|, local z = "
    "part of (r_k - r_i) orthogonal to x (normalized), y = z cross x; beam_props[beam_prop] columns beam_prop_columns; "
    "3D Euler-Bernoulli, consistent mass (rotary inertia of twisting rho (I_yy + I_zz)), I_yy bends in the local x-z "
    "plane, I_zz in x-y; Rayleigh C = alpha M + beta K per beam. Springs: spring_nodes (ns,2), spring_A_W (ns,3,3) "
    "spring frame -> W (columns xi, eta, zeta), spring_k/spring_c (ns,6) along xi, eta, zeta then about xi, eta, zeta: "
    "K = [[K6, -K6], [-K6, K6]], K6 = diag(A diag(k[:3]) A^T, A diag(k[3:]) A^T) (zero-length bushing); same for C."
)


def _cell_data(mesh: TrackMesh) -> dict[str, np.ndarray]:
    nb, ns = mesh.beam_nodes.shape[0], mesh.spring_nodes.shape[0]
    data: dict[str, np.ndarray] = {
        "element_type": np.concatenate([mesh.beam_type, mesh.spring_type]).astype(np.int32),
        "side": np.concatenate([mesh.beam_side, np.full(ns, -1)]).astype(np.int32),
    }
    P = mesh.beam_props[mesh.beam_prop]
    for c, name in enumerate(BEAM_PROP_COLUMNS):
        data[name] = np.concatenate([P[:, c], np.zeros(ns)])
    KC = np.concatenate([mesh.spring_k, mesh.spring_c], axis=1)
    for c, name in enumerate(SPRING_COLUMNS):
        data[name] = np.concatenate([np.zeros(nb), KC[:, c]])
    return data


def write_mesh_vtu(mesh: TrackMesh, path: str | Path, displacement: np.ndarray | None = None) -> Path:
    """Write the mesh as an unstructured grid of line cells (.vtu). ``displacement (n_nodes,3)`` m is optional."""
    import meshio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cells = np.concatenate([mesh.beam_nodes, mesh.spring_nodes]).astype(np.int64)
    point_data = {
        "node_kind": mesh.node_kind.astype(np.int32),
        "fixed": mesh.fixed.astype(np.int32),
        "lumped_mass": mesh.lumped_mass,
        "s": mesh.node_s,
    }
    if displacement is not None:
        point_data["displacement"] = np.asarray(displacement, dtype=float)
    cd = {k: [v] for k, v in _cell_data(mesh).items()}
    with replacing(path) as tmp:  # never through a symbolic link, never half-written
        meshio.write(tmp, meshio.Mesh(mesh.nodes_W, [("line", cells)], point_data=point_data, cell_data=cd),
                     file_format="vtu")
    return path


def write_rail_series(mesh: TrackMesh, times: np.ndarray, frames, vtk_dir: str | Path, pvd_path: str | Path,
                      ranges=None) -> Path:
    """Rail displacement time series: ``frames[k] (2, m_k, 3)`` m (left, right rail) at ``times (k,)`` s.

    ``ranges[k] = (a, b)``: the frame holds the rail nodes ``a:b`` (in arc-length order, same for both rails) of
    :meth:`TrackMesh.rail_nodes`; None = all rail nodes. Each frame is a .vtu of both rails (points at the
    undeformed rail nodes, line cells, point data ``displacement`` and ``side``); the .pvd lists them with their
    times for ParaView. Points and displacements are written in float32 (what ParaView renders in; 3e-5 m at
    500 m from the origin, relative 6e-8 of a displacement) and LZMA-compressed (vtkLZMADataCompressor): 2.2x
    smaller than float64 with zlib.
    """
    import meshio

    vtk_dir, pvd_path = Path(vtk_dir), Path(pvd_path)
    vtk_dir.mkdir(parents=True, exist_ok=True)
    nodes = [mesh.rail_nodes(0), mesh.rail_nodes(1)]
    entries = []
    for k, (t, fr) in enumerate(zip(times, frames)):
        a, b = (0, nodes[0].size) if ranges is None else ranges[k]
        n = b - a
        pts = np.concatenate([mesh.nodes_W[nodes[0][a:b]], mesh.nodes_W[nodes[1][a:b]]])
        lines = np.concatenate([np.column_stack([np.arange(n - 1), np.arange(1, n)]),
                                n + np.column_stack([np.arange(n - 1), np.arange(1, n)])])
        side = np.concatenate([np.zeros(n, np.int32), np.ones(n, np.int32)])
        name = f"rail_{k:05d}.vtu"
        disp = np.concatenate([fr[0], fr[1]])
        mesh_k = meshio.Mesh(pts.astype(np.float32), [("line", lines)],
                             point_data={"displacement": disp.astype(np.float32), "side": side})
        with replacing(vtk_dir / name) as tmp:
            meshio.write(tmp, mesh_k, file_format="vtu", compression="lzma")
        rel = ((vtk_dir / name).relative_to(pvd_path.parent) if vtk_dir.is_relative_to(pvd_path.parent)
               else vtk_dir / name)
        entries.append(f'    <DataSet timestep="{float(t):.6g}" group="" part="0" file="{rel.as_posix()}"/>')
    write_new_text(pvd_path, '<?xml version="1.0"?>\n'
                   '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                   "  <Collection>\n" + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n")
    return pvd_path


def export_npz(mesh: TrackMesh, path: str | Path) -> Path:
    """Compact, self-describing mesh export (numpy .npz, see :data:`NPZ_README`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = dict(
        readme=np.array(NPZ_README),
        nodes_W=mesh.nodes_W, node_kind=mesh.node_kind, node_s=mesh.node_s, fixed=mesh.fixed,
        lumped_mass=mesh.lumped_mass,
        beam_nodes=mesh.beam_nodes, beam_orient_W=mesh.beam_orient_W, beam_type=mesh.beam_type,
        beam_side=mesh.beam_side, beam_prop=mesh.beam_prop, beam_props=mesh.beam_props,
        beam_prop_columns=np.array(BEAM_PROP_COLUMNS),
        spring_nodes=mesh.spring_nodes, spring_orient_W=mesh.spring_orient_W, spring_A_W=mesh.spring_A_W,
        spring_k=mesh.spring_k, spring_c=mesh.spring_c, spring_type=mesh.spring_type,
        element_types=np.array(json.dumps(ELEMENT_TYPES)),
        rail_elem=mesh.rail_elem, rail_s_i=mesh.rail_s_i, rail_s_j=mesh.rail_s_j,
        sleeper_s=mesh.sleeper_s, D=np.array(mesh.D),
    )
    with open_replacing(path, "wb") as fh:  # exactly this name (numpy appends .npz to a path without it)
        np.savez_compressed(fh, **arrays)
    return path


def load_npz(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of an :func:`export_npz` file as a plain dict."""
    with np.load(Path(path), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


_COLORS = {0: "tab:red", 1: "tab:brown", 2: "tab:blue", 3: "tab:green", 4: "tab:olive", 5: "tab:purple"}


def plot_mesh_png(mesh: TrackMesh, path: str | Path, closeup: tuple[float, float] | None = None,
                  title: str = "FE track mesh") -> Path:
    """Top view of the whole mesh and a 3D close-up of ``closeup = (s_from, s_to)`` m (default: the 6 m around
    the largest change of cross-level), in the spirit of the paper's Figure 6."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    segs = np.concatenate([mesh.nodes_W[mesh.beam_nodes], mesh.nodes_W[mesh.spring_nodes]])  # (ne,2,3)
    types = np.concatenate([mesh.beam_type, mesh.spring_type])
    if closeup is None:
        rail_z = mesh.nodes_W[mesh.rail_nodes(0), 2] - mesh.nodes_W[mesh.rail_nodes(1), 2]
        s_r = mesh.node_s[mesh.rail_nodes(0)]
        k = int(np.argmax(np.abs(np.gradient(rail_z, s_r)))) if s_r.size > 2 else 0
        closeup = (s_r[k] - 3.0, s_r[k] + 3.0)
    fig = plt.figure(figsize=(13, 6))
    ax = fig.add_subplot(1, 2, 1)
    sel = np.isin(types, (0, 1))
    ax.add_collection(LineCollection(segs[sel][:, :, :2], colors=[_COLORS[t] for t in types[sel]], linewidths=0.4))
    ax.autoscale(), ax.set_aspect("equal"), ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_title(f"{title}: top view (rails and sleepers)")
    s_mid = segs.mean(axis=1)
    node_s_mid = 0.5 * (mesh.node_s[np.concatenate([mesh.beam_nodes, mesh.spring_nodes])[:, 0]]
                        + mesh.node_s[np.concatenate([mesh.beam_nodes, mesh.spring_nodes])[:, 1]])
    win = (node_s_mid >= closeup[0]) & (node_s_mid <= closeup[1])
    c = s_mid[win].mean(axis=0) if win.any() else s_mid.mean(axis=0)
    box = segs[win] if win.any() else segs
    ax.plot([box[..., 0].min(), box[..., 0].max(), box[..., 0].max(), box[..., 0].min(), box[..., 0].min()],
            [box[..., 1].min(), box[..., 1].min(), box[..., 1].max(), box[..., 1].max(), box[..., 1].min()],
            "k-", lw=1.0)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.add_collection(Line3DCollection(segs[win] - c, colors=[_COLORS[t] for t in types[win]], linewidths=0.8))
    r = max(np.ptp(box[..., 0]), np.ptp(box[..., 1]), 1.0) / 2
    ax3.set_xlim(-r, r), ax3.set_ylim(-r, r), ax3.set_zlim(-r / 2, r / 2)
    ax3.set_title(f"close-up s = {closeup[0]:.1f}..{closeup[1]:.1f} m (centred)")
    from matplotlib.lines import Line2D

    ax3.legend(handles=[Line2D([], [], color=_COLORS[t], label=n) for t, n in ELEMENT_TYPES.items()],
               loc="upper left", fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)
    return path

