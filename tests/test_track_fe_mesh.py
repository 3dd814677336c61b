"""Mesh generator against equations 1-9 evaluated by hand on closed-form straight and canted-curve geometries."""

import numpy as np
import pytest
from track_fe_testgeom import ArcGeometry

from track_fe.mesh.structure import MeshParameters, TrackStructure
from track_fe.mesh.track_mesh import NODE_BOUNDARY_END, build_mesh

D, DROP, INC = 1.74, 0.09, np.arctan(1 / 20)


def hand_frames(s, kappa, h):
    """Track frame and rail frames at centreline arc length s, written from docs/interfaces.md."""
    th, phi = kappa * s, np.arcsin(h / D)
    xi = np.array([np.cos(th), np.sin(th), 0.0])
    e0 = np.array([-np.sin(th), np.cos(th), 0.0])
    z0 = np.array([0.0, 0.0, 1.0])
    eta = np.cos(phi) * e0 + np.sin(phi) * z0
    zeta = -np.sin(phi) * e0 + np.cos(phi) * z0
    r_c = np.array([s, 0, 0.0]) if kappa == 0 else np.array([np.sin(th) / kappa, (1 - np.cos(th)) / kappa, 0.0])
    rails = []
    for sign, a in ((1, INC), (-1, -INC)):
        r = r_c + sign * D / 2 * eta - DROP * zeta
        eta_r = np.cos(a) * eta + np.sin(a) * zeta
        zeta_r = -np.sin(a) * eta + np.cos(a) * zeta
        rails.append((r, eta_r, zeta_r))
    return r_c, xi, eta, zeta, rails


@pytest.mark.parametrize("kappa, h", [(0.0, 0.0), (1 / 300.0, 0.100), (-1 / 150.0, 0.150)])
def test_nodes_and_orientation_nodes_follow_equations_1_to_9(kappa, h):
    st = TrackStructure(mesh=MeshParameters(rail_elements_per_span=3, orientation_offset=0.7, ballast_depth=0.3))
    geo = ArcGeometry(length=6.0, kappa=kappa, h=h, D=D, inclination=INC, centroid_drop=DROP)
    m = build_mesh(st, geo)
    sg = st.sleeper_geometry
    l, L, L1, L2, b = sg.l_eff, sg.L, D, sg.L2, 0.7
    assert m.sleeper_s.tolist() == pytest.approx(np.arange(11) * 0.6)
    for k, s in enumerate(m.sleeper_s):
        sec = np.flatnonzero((m.node_s == s) & (m.node_kind <= 12))
        assert sorted(m.node_kind[sec]) == list(range(1, 13))
        r = {int(m.node_kind[i]): m.nodes_W[i] for i in sec}
        gid = {int(m.node_kind[i]): int(i) for i in sec}
        r_c, xi, eta, zeta, ((r1, eta_l, zeta_l), (r2, eta_rr, zeta_rr)) = hand_frames(s, kappa, h)
        np.testing.assert_allclose(r[1], r1, atol=1e-12)  # eq 1
        np.testing.assert_allclose(r[2], r2, atol=1e-12)
        r4, r7 = r1 - zeta_l * l, r2 - zeta_rr * l  # eq 3
        exp = {4: r4, 7: r7, 3: r4 + eta * (L - L1) / 2, 5: r4 - eta * L2, 6: r7 + eta * L2, 8: r7 - eta * (L - L1) / 2}
        for q, v in exp.items():
            np.testing.assert_allclose(r[q], v, atol=1e-12, err_msg=f"node {q}")
        zb = min(exp[q][2] for q in (4, 5, 6, 7)) - 0.3
        for q, top in zip((9, 10, 11, 12), (4, 5, 6, 7)):
            np.testing.assert_allclose(r[q], [exp[top][0], exp[top][1], zb], atol=1e-12)
            assert m.fixed[gid[q]]
        assert not any(m.fixed[gid[q]] for q in range(1, 9))
        # sleeper beams 3-4-5-6-7-8 with orientation node eq 4
        sb = np.flatnonzero((m.beam_type == 1) & np.isin(m.beam_nodes[:, 0], sec))
        assert [tuple(m.node_kind[m.beam_nodes[e]]) for e in sb] == [(3, 4), (4, 5), (5, 6), (6, 7), (7, 8)]
        for e in sb:
            np.testing.assert_allclose(m.beam_orient_W[e], r_c + b * zeta, atol=1e-12)
        # pads 1-4 and 2-7, eq 5; frame = rail frame
        for (i, j), eta_r in (((1, 4), eta_l), ((2, 7), eta_rr)):
            e = np.flatnonzero((m.spring_type == 2) & (m.spring_nodes[:, 0] == gid[i]))
            assert e.size == 1 and m.spring_nodes[e[0], 1] == gid[j]
            np.testing.assert_allclose(m.spring_orient_W[e[0]], 0.5 * (r[i] + r[j]) + b * eta_r, atol=1e-12)
            np.testing.assert_allclose(m.spring_A_W[e[0]][:, 1], eta_r, atol=1e-12)
        # ballast below: eq 7 orientation node, frame vertical
        e = np.flatnonzero((m.spring_type == 3) & np.isin(m.spring_nodes[:, 1], sec))
        assert e.size == 4
        for q in e:
            np.testing.assert_allclose(m.spring_orient_W[q], 0.5 * (r[5] + r[10]) + b * eta, atol=1e-12)
            np.testing.assert_allclose(m.spring_A_W[q][:, 2], [0, 0, 1], atol=1e-12)
        # ballast between sleeper k-1 and k: eq 6
        if k > 0:
            e = np.flatnonzero((m.spring_type == 4) & np.isin(m.spring_nodes[:, 1], sec))
            assert sorted(m.node_kind[m.spring_nodes[e, 1]]) == [4, 5, 6, 7]
            for q in e:
                ri, rj = m.nodes_W[m.spring_nodes[q]]
                np.testing.assert_allclose(m.spring_orient_W[q], 0.5 * (ri + rj) + b * np.array([0, 0, 1.0]),
                                           atol=1e-12)
    # rail beams: eq 2 orientation nodes; rail-only nodes between sleepers
    for side in (0, 1):
        e = m.rail_elem[side]
        assert e.size == 30
        for q in e[[0, 7, 29]]:
            i, j = m.beam_nodes[q]
            s_i, s_j = m.node_s[i], m.node_s[j]
            _, _, _, _, ra = hand_frames(s_i, kappa, h)
            _, _, _, _, rb = hand_frames(s_j, kappa, h)
            np.testing.assert_allclose(m.nodes_W[i], ra[side][0], atol=1e-12)
            zk = 0.5 * (ra[side][2] + rb[side][2])
            np.testing.assert_allclose(m.beam_orient_W[q], 0.5 * (ra[side][0] + rb[side][0]) + b * zk, atol=1e-12)
        assert np.all(np.diff(m.rail_s_i[side]) > 0) and np.all(m.rail_s_j[side] > m.rail_s_i[side])
    # absorbing boundary end nodes: eq 8 (r_i -/+ b xi_c), fixed; eq 9 orientation nodes
    ends = np.flatnonzero(m.node_kind == NODE_BOUNDARY_END)
    assert ends.size == 12 and m.fixed[ends].all()
    ab = np.flatnonzero(m.spring_type == 5)
    assert ab.size == 12
    for q in ab:
        i, j = m.spring_nodes[q]
        inner, outer = (j, i) if m.node_kind[i] == NODE_BOUNDARY_END else (i, j)
        assert m.node_kind[inner] in (1, 2, 4, 5, 6, 7)
        s = m.node_s[inner]
        _, xi, *_ = hand_frames(s, kappa, h)
        sign = -1 if s == 0 else 1
        np.testing.assert_allclose(m.nodes_W[outer], m.nodes_W[inner] + sign * st.absorbing.length * xi, atol=1e-12)
        np.testing.assert_allclose(m.spring_orient_W[q], 0.5 * (m.nodes_W[i] + m.nodes_W[j])
                                   + b * np.array([0, 0, 1.0]), atol=1e-12)


def test_counts_and_lumped_masses():
    st = TrackStructure()
    m = build_mesh(st, ArcGeometry(length=30.0))
    n_sl = 51
    assert m.info["n_sleepers"] == n_sl
    # 12 nodes per sleeper, 2 per unsupported station, 12 end nodes
    assert m.n_nodes == 12 * n_sl + 2 * (n_sl - 1) + 12
    assert m.lumped_mass.sum() == pytest.approx(n_sl * (2 * 2.5 + 4 * 226.41))
    assert (m.spring_type == 2).sum() == 2 * n_sl and (m.spring_type == 3).sum() == 4 * n_sl
    assert (m.spring_type == 4).sum() == 4 * (n_sl - 1)
    np.testing.assert_allclose(m.spring_k[m.spring_type == 2][0], [5e7, 5e7, 2.5e8, 4.69e5, 8.33e5, 2.6e5])


def test_property_sections_vary_with_arc_length():
    from railcore.strict import from_mapping

    st = from_mapping(TrackStructure, {"sections": [
        {"s_from": 3.0, "s_to": 6.0, "component": "pad", "values": {"k_vert": 1.0e8}},
        {"s_from": 0.0, "s_to": 1.0, "component": "rail", "values": {"E": 1.0e11}},
    ]})
    m = build_mesh(st, ArcGeometry(length=9.0))
    pads = np.flatnonzero(m.spring_type == 2)
    s = m.node_s[m.spring_nodes[pads, 0]]
    kv = m.spring_k[pads, 2]
    assert np.all(kv[(s >= 3) & (s < 6)] == 1e8) and np.all(kv[(s < 3) | (s >= 6)] == 2.5e8)
    rails = m.rail_elem[0]
    s_mid = 0.5 * (m.node_s[m.beam_nodes[rails, 0]] + m.node_s[m.beam_nodes[rails, 1]])
    E = m.beam_props[m.beam_prop[rails], 0]
    assert np.all(E[s_mid < 1.0] == 1e11) and np.all(E[s_mid > 1.0] == 2.1e11)
