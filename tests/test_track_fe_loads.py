"""Equivalent loads (equations 20-22) and the rail section state (equations 10-11).

Oracles: statics (the nodal loads of any set of contact forces have the applied resultant force and the applied
moment about any point, to round-off), rigid-body motion (equation 10 reproduces a + w x r and w exactly for
Hermite beams), hand-evaluated equations 20-21, and the undeformed rail of the geometry for equation 11.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from track_fe_testgeom import ArcGeometry

from track_fe.loads.transfer import (
    LoadAssembler,
    RailLoad,
    deformed_rail,
    equivalent_load,
    rail_section_state,
    simplified_force_W,
    simplified_frame,
    skew,
)
from track_fe.mesh.structure import TrackStructure
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model

MODEL = build_model(build_mesh(TrackStructure(), ArcGeometry(length=6.0, kappa=1 / 40, h=0.12)))

vec = st.lists(st.floats(-1e5, 1e5, allow_nan=False), min_size=3, max_size=3).map(np.array)


def _resultant(model, f_free, about):
    nodal = model.full_vector(f_free)
    r = model.mesh.nodes_W
    F = nodal[:, :3].sum(axis=0)
    Mom = (np.cross(r - about, nodal[:, :3]) + nodal[:, 3:]).sum(axis=0)
    return F, Mom


@settings(max_examples=60, deadline=None)
@given(side=st.integers(0, 1), frac=st.floats(0.0, 1.0), n=st.integers(1, 3),
       f=st.lists(vec, min_size=3, max_size=3),
       off=st.lists(st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3), min_size=3, max_size=3),
       about=vec)
def test_nodal_loads_have_the_applied_resultant(side, frac, n, f, off, about):
    si, sj = MODEL.mesh.rail_s_i[side], MODEL.mesh.rail_s_j[side]
    s = si[0] + frac * (sj[-1] - si[0])
    la = LoadAssembler(MODEL)  # chord centroid: the exact statics of the beam's line
    r_c = la.centroid(side, [s])[0]
    loads = [RailLoad(side, s, r_c + np.array(off[k]), f[k]) for k in range(n)]
    F, Mom = _resultant(MODEL, la.vector(loads), about / 1e4)
    F_exp = sum(ld.f_W for ld in loads)
    M_exp = sum(np.cross(ld.p_contact_W - about / 1e4, ld.f_W) for ld in loads)
    scale = 1 + sum(np.linalg.norm(ld.f_W) for ld in loads)
    np.testing.assert_allclose(F, F_exp, atol=1e-9 * scale)
    np.testing.assert_allclose(Mom, M_exp, atol=1e-9 * scale * 10)


def test_equation_20_by_hand():
    r_c = np.array([1.0, 2.0, 3.0])
    p = np.array([[1.0, 2.03, 3.08], [1.0, 2.0 - 0.03, 3.02]])
    f = np.array([[0.0, 1.0e3, -5.0e4], [10.0, -2.0e4, -1.0e4]])
    fe, ne = equivalent_load(r_c, p, f)
    np.testing.assert_allclose(fe, [10.0, -1.9e4, -6.0e4])
    s1, s2 = p[0] - r_c, p[1] - r_c
    hand = np.array([s1[1] * f[0, 2] - s1[2] * f[0, 1], s1[2] * f[0, 0] - s1[0] * f[0, 2],
                     s1[0] * f[0, 1] - s1[1] * f[0, 0]])
    hand += np.array([s2[1] * f[1, 2] - s2[2] * f[1, 1], s2[2] * f[1, 0] - s2[0] * f[1, 2],
                      s2[0] * f[1, 1] - s2[1] * f[1, 0]])
    np.testing.assert_allclose(ne, hand)
    np.testing.assert_allclose(skew([1.0, 2.0, 3.0]) @ [4.0, 5.0, 6.0], np.cross([1, 2, 3], [4, 5, 6]))


def test_equation_21_frame():
    th = 0.7
    xi = np.array([np.cos(th), np.sin(th), 0.0])
    A = simplified_frame(xi)
    np.testing.assert_allclose(A[:, 0], xi)
    np.testing.assert_allclose(A[:, 1], [-np.sin(th), np.cos(th), 0.0], atol=1e-15)
    np.testing.assert_allclose(A[:, 2], [0, 0, 1.0])
    f = simplified_force_W(xi, 2.0e3, -5.0e4)
    np.testing.assert_allclose(f, 2.0e3 * A[:, 1] - 5.0e4 * A[:, 2])


@settings(max_examples=30, deadline=None)
@given(a=vec, w=vec, side=st.integers(0, 1), frac=st.floats(0.0, 1.0))
def test_equation_10_reproduces_rigid_motion(a, w, side, frac):
    a, w = a * 1e-8, w * 1e-9
    r = MODEL.mesh.nodes_W
    nodal = np.column_stack([a + np.cross(w, r), np.tile(w, (r.shape[0], 1))])
    u = np.zeros(MODEL.n_dofs)
    mask = MODEL.dof_map >= 0
    u[MODEL.dof_map[mask]] = nodal[mask]
    si, sj = MODEL.mesh.rail_s_i[side], MODEL.mesh.rail_s_j[side]
    s = si[0] + frac * (sj[-1] - si[0])
    st_ = rail_section_state(MODEL, side, s, u, v=2 * u)
    r_c = LoadAssembler(MODEL).centroid(side, [s])[0]
    scale = 1e-8 * (np.abs(a).max() + np.abs(w).max() * 10 + 1e-30)
    np.testing.assert_allclose(st_.u_W, a + np.cross(w, r_c), atol=scale)
    np.testing.assert_allclose(st_.theta_W, w, atol=scale)
    np.testing.assert_allclose(st_.v_W, 2 * (a + np.cross(w, r_c)), atol=2 * scale)


def test_loads_off_the_rail_are_ignored_and_vectorized_equals_loop():
    la = LoadAssembler(MODEL)
    s_end = MODEL.mesh.rail_s_j[0, -1]
    assert not la.vector_from_equivalent([0], [s_end + 1.0], [[0, 0, -1e4]], [[0, 0, 0]]).any()
    rng = np.random.default_rng(3)
    s = rng.uniform(0.2, 5.5, 8)
    sides = np.tile([0, 1], 4)
    f = rng.normal(size=(8, 3)) * 1e4
    n = rng.normal(size=(8, 3)) * 1e2
    one = la.vector_from_equivalent(sides, s, f, n)
    loop = sum(la.vector_from_equivalent([sides[k]], [s[k]], f[k:k + 1], n[k:k + 1]) for k in range(8))
    np.testing.assert_allclose(one, loop, atol=1e-9)


def test_equation_11_deformed_rail():
    geo = ArcGeometry(length=6.0, kappa=1 / 40, h=0.12)
    s = np.array([0.5, 2.25, 4.0])
    zero = np.zeros(MODEL.n_dofs)
    r, A, pose, _ = deformed_rail(geo, MODEL, 1, s, zero, irregular=False)
    np.testing.assert_allclose(r, pose.r_head_W)
    np.testing.assert_allclose(A, pose.A_rail_W)
    # a rigid translation moves the head by the same vector; a small rotation rotates the arm
    w = np.array([0.0, 0.0, 1e-4])
    rn = MODEL.mesh.nodes_W
    nodal = np.column_stack([np.cross(w, rn), np.tile(w, (rn.shape[0], 1))])
    u = np.zeros(MODEL.n_dofs)
    mask = MODEL.dof_map >= 0
    u[MODEL.dof_map[mask]] = nodal[mask]
    r2, A2, pose2, _ = deformed_rail(geo, MODEL, 1, s, u, irregular=False)
    # eq 10 interpolates the straight beam element: the curved rail axis is off the chord by the sagitta L^2 k / 8
    sagitta = MODEL.mesh.rail_L.max() ** 2 / 40 / 8
    np.testing.assert_allclose(r2 - pose2.r_head_W, np.cross(w, pose2.r_head_W), atol=1.2 * 1e-4 * sagitta)
    np.testing.assert_allclose(A2, (np.eye(3) + skew(w)) @ pose2.A_rail_W, atol=1e-15)
