"""Exports: the NPZ holds enough to rebuild the model (K rebuilt here by an independent textbook assembly
matches track_fe's to 1e-12 relative), the VTU reads back with its cell data, the PVD references its frames,
and ``railcosim mesh`` writes every product for the sharp-curves scenario (Figure 6)."""

import json
import re
from pathlib import Path

import meshio
import numpy as np
from track_fe_testgeom import ArcGeometry

from scenarios.cli import main
from track_fe.io.export import export_npz, load_npz, write_mesh_vtu, write_rail_series
from track_fe.mesh.structure import TrackStructure
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model

ROOT = Path(__file__).resolve().parents[1]


def textbook_beam_K(L, E, G, A, J, Iy, Iz):
    """12x12 local Euler-Bernoulli stiffness (Przemieniecki), DOFs u, v, w, rx, ry, rz per node."""
    k = np.zeros((12, 12))
    k[0, 0] = k[6, 6] = E * A / L
    k[0, 6] = -E * A / L
    k[3, 3] = k[9, 9] = G * J / L
    k[3, 9] = -G * J / L
    a = E * Iz / L**3
    k[1, 1] = k[7, 7] = 12 * a
    k[1, 7] = -12 * a
    k[1, 5] = k[1, 11] = 6 * a * L
    k[5, 7] = k[7, 11] = -6 * a * L
    k[5, 5] = k[11, 11] = 4 * a * L**2
    k[5, 11] = 2 * a * L**2
    b = E * Iy / L**3
    k[2, 2] = k[8, 8] = 12 * b
    k[2, 8] = -12 * b
    k[2, 4] = k[2, 10] = -6 * b * L
    k[4, 8] = k[8, 10] = 6 * b * L
    k[4, 4] = k[10, 10] = 4 * b * L**2
    k[4, 10] = 2 * b * L**2
    return np.triu(k) + np.triu(k, 1).T


def rebuild_K_from_npz(z):
    """Independent dense assembly following only the NPZ readme."""
    free = np.flatnonzero(~z["fixed"])
    pos = -np.ones(len(z["fixed"]), int)
    pos[free] = np.arange(free.size)
    n = 6 * free.size
    K = np.zeros((n, n))
    cols = list(z["beam_prop_columns"])
    X = z["nodes_W"]

    def scatter(i, j, ke):
        idx = np.concatenate([6 * pos[i] + np.arange(6) if pos[i] >= 0 else -np.ones(6, int),
                              6 * pos[j] + np.arange(6) if pos[j] >= 0 else -np.ones(6, int)])
        ok = idx >= 0
        K[np.ix_(idx[ok], idx[ok])] += ke[np.ix_(ok, ok)]

    for e, (i, j) in enumerate(z["beam_nodes"]):
        p = dict(zip(cols, z["beam_props"][z["beam_prop"][e]]))
        d = X[j] - X[i]
        L = np.linalg.norm(d)
        x = d / L
        zz = z["beam_orient_W"][e] - X[i]
        zz = zz - (zz @ x) * x
        zz /= np.linalg.norm(zz)
        y = np.cross(zz, x)
        R = np.column_stack([x, y, zz])
        T = np.kron(np.eye(4), R.T)  # global -> local
        scatter(i, j, T.T @ textbook_beam_K(L, p["E"], p["G"], p["A"], p["J"], p["I_yy"], p["I_zz"]) @ T)
    for e, (i, j) in enumerate(z["spring_nodes"]):
        A, k = z["spring_A_W"][e], z["spring_k"][e]
        K6 = np.zeros((6, 6))
        K6[:3, :3] = A @ np.diag(k[:3]) @ A.T
        K6[3:, 3:] = A @ np.diag(k[3:]) @ A.T
        scatter(i, j, np.block([[K6, -K6], [-K6, K6]]))
    return K, free


def test_npz_rebuilds_the_same_stiffness(tmp_path):
    mesh = build_mesh(TrackStructure(), ArcGeometry(length=2.4, kappa=-1 / 60, h=0.1))
    model = build_model(mesh)
    z = load_npz(export_npz(mesh, tmp_path / "m.npz"))
    assert "6 DOFs per node" in str(z["readme"])
    K, free = rebuild_K_from_npz(z)
    perm = model.dof_map[free].ravel()
    Kp = np.zeros_like(K)
    Kp[np.ix_(perm, perm)] = K
    ref = model.K.toarray()
    assert np.abs(Kp - ref).max() <= 1e-12 * np.abs(ref).max()
    assert json.loads(str(z["element_types"]))["2"] == "pad"
    np.testing.assert_allclose(z["lumped_mass"], mesh.lumped_mass)


def test_vtu_and_pvd_read_back(tmp_path):
    mesh = build_mesh(TrackStructure(), ArcGeometry(length=3.0, kappa=1 / 100, h=0.1))
    u = np.random.default_rng(0).normal(size=(mesh.n_nodes, 3)) * 1e-3
    m = meshio.read(write_mesh_vtu(mesh, tmp_path / "m.vtu", u))
    n_el = mesh.beam_nodes.shape[0] + mesh.spring_nodes.shape[0]
    assert m.cells[0].data.shape == (n_el, 2)
    np.testing.assert_allclose(m.points, mesh.nodes_W)
    np.testing.assert_allclose(m.point_data["displacement"], u)
    et = m.cell_data["element_type"][0]
    assert sorted(set(et.tolist())) == [0, 1, 2, 3, 4, 5]
    assert np.all(m.cell_data["E"][0][et == 0] == 2.1e11) and np.all(m.cell_data["k_vert"][0][et == 2] == 2.5e8)
    n_rail = [mesh.rail_nodes(s).size for s in (0, 1)]
    frames = np.random.default_rng(1).normal(size=(3, 2, n_rail[0], 3))
    pvd = write_rail_series(mesh, np.array([0.0, 0.1, 0.2]), frames, tmp_path / "vtk", tmp_path / "r.pvd")
    files = re.findall(r'file="([^"]+)"', pvd.read_text())
    assert len(files) == 3
    last = meshio.read(tmp_path / files[-1])
    # float32 values (exactly the roundings), LZMA-compressed
    want = np.concatenate([frames[2, 0], frames[2, 1]]).astype(np.float32)
    assert last.point_data["displacement"].dtype == np.float32
    np.testing.assert_array_equal(last.point_data["displacement"], want)
    nodes = np.concatenate([mesh.nodes_W[mesh.rail_nodes(0)], mesh.nodes_W[mesh.rail_nodes(1)]])
    np.testing.assert_array_equal(last.points, nodes.astype(np.float32))
    assert 'compressor="vtkLZMADataCompressor"' in (tmp_path / files[-1]).read_text(errors="replace")


def test_cli_mesh_sharp_curves(tmp_path, capsys):
    out = tmp_path / "mesh"
    assert main(["mesh", str(ROOT / "scenarios" / "sharp-curves.toml"), "--out", str(out), "--table-ds", "2"]) == 0
    for name in ("mesh.vtu", "mesh.npz", "table1.csv", "geometry.png", "mesh.png", "mesh_summary.json"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "mesh_summary.json").read_text())
    assert summary["n_free_dofs"] > 30000 and summary["half_bandwidth"] <= 66
