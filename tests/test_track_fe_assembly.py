"""Assembled track model: invariants and closed-form references.

* K, M symmetric; K positive definite with the boundary nodes fixed (smallest eigenvalue > 0), a free rail has
  exactly six zero eigenvalues (rigid-body modes);
* total translational mass = sum(rho A L) of all beams + lumped masses (independent sum);
* rail element lookup equals a brute-force scan;
* straight track, symmetric loads: mirror-symmetric static response (1e-9 relative);
* a curve of radius 1e8 m (kappa L = 1.2e-7) gives the straight track's static response (1e-6 relative);
* static deflection under one wheel load per rail against the Winkler beam, with the foundation modulus
  k_f = k_seat / a, k_seat = (1/k_pad + 1/(2 k_ballast))^-1 per rail seat (pad in series with the two ballast
  springs under that half of a rigid sleeper), beta = (k_f / (4 E I))^(1/4), w0 = P beta / (2 k_f):
  within 1 % at a sleeper, 2.5 % mid-span (the discrete support of a = 0.6 m, beta a = 0.92).
"""

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
from track_fe_testgeom import ArcGeometry

from track_fe.dynamics.newmark import static_solve
from track_fe.loads.transfer import LoadAssembler, rail_section_state
from track_fe.mesh.structure import SLEEPER_DEFAULTS, BeamProperties, MeshParameters, TrackStructure
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import assemble, build_model, dof_numbering


@pytest.fixture(scope="module")
def small():
    mesh = build_mesh(TrackStructure(), ArcGeometry(length=3.0, kappa=1 / 100, h=0.1))
    return build_model(mesh)


def test_symmetric_and_positive_definite(small):
    for A in (small.K, small.M, small.C):
        assert abs(A - A.T).max() <= 1e-12 * abs(A).max()
    lam = np.linalg.eigvalsh(small.K.toarray())
    assert lam[0] > 1e-9 * lam[-1]  # fixed boundary nodes: no rigid-body mode left
    mu = np.linalg.eigvalsh(small.M.toarray())
    assert mu[0] > 0


def test_free_rail_has_six_rigid_body_modes():
    mesh = build_mesh(TrackStructure(), ArcGeometry(length=2.4, kappa=1 / 80, h=0.1))
    rb = mesh.rail_elem[0]
    nodes = mesh.rail_nodes(0)
    sub = dataclasses.replace(
        mesh, beam_nodes=mesh.beam_nodes[rb], beam_orient_W=mesh.beam_orient_W[rb], beam_prop=mesh.beam_prop[rb],
        beam_type=mesh.beam_type[rb], beam_side=mesh.beam_side[rb], spring_nodes=np.zeros((0, 2), int),
        spring_A_W=np.zeros((0, 3, 3)), spring_k=np.zeros((0, 6)), spring_c=np.zeros((0, 6)),
        fixed=~np.isin(np.arange(mesh.n_nodes), nodes), lumped_mass=np.zeros(mesh.n_nodes))
    M, C, K = assemble(sub, dof_numbering(sub), parts=("beam",))
    lam = np.linalg.eigvalsh(K.toarray())
    assert np.sum(np.abs(lam) < 1e-8 * lam[-1]) == 6
    assert lam[6] > 1e-6 * lam[-1]


def test_total_mass(small):
    m = small.mesh
    L = np.linalg.norm(m.nodes_W[m.beam_nodes[:, 1]] - m.nodes_W[m.beam_nodes[:, 0]], axis=1)
    P = m.beam_props[m.beam_prop]
    expected = np.sum(P[:, 6] * P[:, 2] * L) + m.lumped_mass[~m.fixed].sum()
    for c in range(3):
        e = np.zeros(small.n_dofs)
        e[small.dof_map[~m.fixed][:, c]] = 1.0
        assert e @ (small.M @ e) == pytest.approx(expected, rel=1e-12)


def test_locate_matches_brute_force():
    model = build_model(build_mesh(TrackStructure(mesh=MeshParameters(rail_elements_per_span=3)),
                                   ArcGeometry(length=30.0, kappa=-1 / 150, h=0.08)))
    rng = np.random.default_rng(1)
    for side in (0, 1):
        si, sj = model.mesh.rail_s_i[side], model.mesh.rail_s_j[side]
        s = rng.uniform(si[0], sj[-1], 500)
        e, xi = model.locate(side, s)
        brute = np.array([np.flatnonzero((si <= v) & (v < sj))[0] for v in s])
        np.testing.assert_array_equal(e, brute)
        np.testing.assert_allclose(xi, (s - si[brute]) / (sj[brute] - si[brute]))
        assert 0 <= xi.min() and xi.max() < 1
        e0, x0 = model.locate(side, float(sj[-1]))
        assert e0 == si.size - 1 and x0 == pytest.approx(1.0)


def _static(model, s0, P=1.0e5, lateral=0.0):
    la = LoadAssembler(model)
    f = la.vector_from_equivalent([0, 1], [s0, s0], [[0, lateral, -P], [0, -lateral, -P]], np.zeros((2, 3)))
    return static_solve(model.K, f, solver="splu")


def test_left_right_symmetry_on_straight_track():
    model = build_model(build_mesh(TrackStructure(), ArcGeometry(length=12.0)))
    u = model.full_vector(_static(model, 6.15, lateral=2.0e4))  # symmetric: lateral loads mirror too
    X = model.mesh.nodes_W
    mirror = X * np.array([1, -1, 1])
    # node pairing by position
    key = {tuple(np.round(x, 9)): i for i, x in enumerate(X)}
    pair = np.array([key[tuple(np.round(x, 9))] for x in mirror])
    expect = u[pair] * np.array([1, -1, 1, -1, 1, -1])
    assert np.abs(u - expect).max() <= 1e-9 * np.abs(u).max()


def test_huge_radius_curve_matches_straight():
    st = TrackStructure()
    a = build_model(build_mesh(st, ArcGeometry(length=12.0)))
    b = build_model(build_mesh(st, ArcGeometry(length=12.0, kappa=1e-8)))
    ua, ub = a.full_vector(_static(a, 6.0)), b.full_vector(_static(b, 6.0))
    assert np.abs(ua - ub).max() <= 1e-6 * np.abs(ua).max()


def test_static_deflection_against_winkler():
    rigid = BeamProperties(**dict(SLEEPER_DEFAULTS, E=3.1e13, G=1.5e13))
    st = TrackStructure(sleeper=rigid)
    # the interlocking springs between sleepers carry no vertical load in a Winkler foundation
    st = dataclasses.replace(st, ballast_between=dataclasses.replace(st.ballast_between, k_vert=0.0))
    model = build_model(build_mesh(st, ArcGeometry(length=60.0)))
    P = 1.0e5
    k_seat = 1 / (1 / st.pad.k_vert + 1 / (2 * st.ballast_below.k_vert))
    k_f = k_seat / st.mesh.sleeper_spacing
    EI = st.rail.E * st.rail.I_yy
    beta = (k_f / (4 * EI)) ** 0.25
    w0 = P * beta / (2 * k_f)
    for s0, tol in ((30.0, 0.01), (30.3, 0.025)):
        u = _static(model, s0, P)
        w = rail_section_state(model, 0, s0, u).u_W[2]
        assert -w == pytest.approx(w0, rel=tol)


def test_bandwidth_is_small_with_arc_length_numbering():
    mesh = build_mesh(TrackStructure(), ArcGeometry(length=30.0, kappa=1 / 300))
    arc, rcm = build_model(mesh, "arc"), build_model(mesh, "rcm")
    # one cross-section (8 free sleeper-section nodes + rail nodes of a span) times 6 DOFs
    assert arc.bandwidth <= 6 * 11
    assert arc.bandwidth <= rcm.bandwidth
    assert sp.linalg.norm(arc.K) == pytest.approx(sp.linalg.norm(rcm.K))
