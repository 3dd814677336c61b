"""Element-level invariants of track_fe.elements.matrices and track_fe.elements.shape (oracles: rigid-body modes,
symmetry, closed-form single-element results, virtual work reciprocity)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from track_fe.elements.matrices import (
    beam_frame,
    beam_matrices,
    rayleigh_damping_ratio,
    spring_damper_matrices,
    spring_to_ground_matrices,
)
from track_fe.elements.shape import nodal_loads, section_state, shape_matrix_W

RAIL = dict(E=2.1e11, G=8.08e10, A=7.67e-3, J=2.21e-6, I_yy=3.04e-5, I_zz=5.12e-6, rho=7860.0)

coord = st.floats(-5.0, 5.0, allow_nan=False)
vec3 = st.tuples(coord, coord, coord).map(np.array)


def _geom(ri, d, kdir):
    d = np.asarray(d, float)
    if np.linalg.norm(d) < 0.05:
        d = d + np.array([0.3, 0.0, 0.0])
    rj = ri + d
    k = np.asarray(kdir, float)
    if np.linalg.norm(np.cross(k, d)) < 1e-2 * np.linalg.norm(d) * max(np.linalg.norm(k), 1e-9):
        k = k + np.cross(d, [0.3, 0.7, 0.1]) + np.array([0.0, 0.0, 0.5])
        if np.linalg.norm(np.cross(k, d)) < 1e-2 * np.linalg.norm(d) * np.linalg.norm(k):
            k = np.cross(d, [1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 * np.linalg.norm(d) else np.cross(d, [0, 1.0, 0])
    return ri, rj, ri + k


def _rigid_modes(ri, rj):
    """12 x 6 rigid-body motions: 3 translations, 3 small rotations about the origin."""
    R = np.zeros((12, 6))
    for n, r in enumerate((ri, rj)):
        for a in range(3):
            R[6 * n + a, a] = 1.0
            e = np.zeros(3)
            e[a] = 1.0
            R[6 * n : 6 * n + 3, 3 + a] = np.cross(e, r)
            R[6 * n + 3 + a, 3 + a] = 1.0
    return R


@settings(max_examples=40, deadline=None)
@given(vec3, vec3, vec3)
def test_beam_frame_orthonormal_and_towards_k(ri, d, kdir):
    ri, rj, rk = _geom(ri, d, kdir)
    A = beam_frame(ri, rj, rk)
    assert np.allclose(A.T @ A, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(A), 1.0)
    assert np.allclose(A[:, 0], (rj - ri) / np.linalg.norm(rj - ri))
    assert (rk - ri) @ A[:, 2] > 0.0  # z points towards k
    assert abs((rk - ri) @ A[:, 1]) < 1e-9 * (1 + np.linalg.norm(rk - ri))  # k in the x-z plane


@settings(max_examples=30, deadline=None)
@given(vec3, vec3, vec3)
def test_beam_rigid_body_modes_and_symmetry(ri, d, kdir):
    ri, rj, rk = _geom(ri, d, kdir)
    K, M = beam_matrices(ri, rj, rk, **RAIL)
    assert np.allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    R = _rigid_modes(ri, rj)
    assert np.abs(K @ R).max() < 1e-8 * np.abs(K).max() * (1 + np.abs(R).max())
    assert np.linalg.eigvalsh(M).min() > 0.0
    # rank 6 stiffness: exactly six zero eigenvalues
    ev = np.linalg.eigvalsh(K)
    assert np.sum(ev < 1e-9 * ev.max()) == 6
    # translational rigid-body kinetic energy = total mass
    L = np.linalg.norm(rj - ri)
    for a in range(3):
        assert np.isclose(R[:, a] @ M @ R[:, a], RAIL["rho"] * RAIL["A"] * L, rtol=1e-12)


def test_beam_cantilever_tip_single_element():
    """One element, node i clamped: tip deflections F L^3/(3 E I) about each axis, axial F L/(E A), twist T L/(G J)."""
    L = 2.0
    ri, rj, rk = np.zeros(3), np.array([L, 0, 0]), np.array([0.0, 0, 1.0])
    K, _ = beam_matrices(ri, rj, rk, **RAIL)
    Kjj = K[6:, 6:]
    F = 1000.0
    u = np.linalg.solve(Kjj, np.array([F, F, F, F, 0, 0]))
    assert np.isclose(u[0], F * L / (RAIL["E"] * RAIL["A"]), rtol=1e-12)
    assert np.isclose(u[1], F * L**3 / (3 * RAIL["E"] * RAIL["I_zz"]), rtol=1e-12)  # lateral bends about z
    assert np.isclose(u[2], F * L**3 / (3 * RAIL["E"] * RAIL["I_yy"]), rtol=1e-12)  # vertical bends about y
    assert np.isclose(u[3], F * L / (RAIL["G"] * RAIL["J"]), rtol=1e-12)
    # rotation sign: a vertical tip load rotates the tip about -y (ry = -dw/dx)
    assert u[4] < 0 and u[5] > 0


def test_beam_vectorized_matches_single():
    rng = np.random.default_rng(1)
    ri = rng.normal(size=(5, 3))
    rj = ri + rng.normal(size=(5, 3))
    rk = ri + rng.normal(size=(5, 3))
    K, M = beam_matrices(ri, rj, rk, **RAIL)
    for e in range(5):
        K1, M1 = beam_matrices(ri[e], rj[e], rk[e], **RAIL)
        assert np.allclose(K[e], K1) and np.allclose(M[e], M1)


def test_beam_frame_rejects_degenerate():
    with pytest.raises(ValueError):
        beam_frame(np.zeros(3), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError):
        beam_frame(np.zeros(3), np.array([1.0, 0, 0]), np.array([2.0, 0, 0]))


def test_spring_damper_relative_motion():
    rng = np.random.default_rng(2)
    A, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    k6 = np.array([1e8, 2e7, 3e6, 4e5, 5e4, 6e3])
    c6 = k6 * 1e-4
    K, C = spring_damper_matrices(A, k6, c6)
    assert np.allclose(K, K.T) and np.allclose(C, C.T)
    # a common translation and a common rotation produce no force
    q = np.tile(rng.normal(size=6), 2)
    assert np.abs(K @ q).max() < 1e-6
    # a relative displacement along the spring's own eta axis gives k_eta along eta, on j and reaction on i
    q = np.zeros(12)
    q[6:9] = A[:, 1] * 1e-3
    f = K @ q
    assert np.allclose(f[6:9], -(-k6[1] * 1e-3 * A[:, 1]) * 1.0)
    assert np.allclose(f[0:3], -f[6:9])
    Kg, Cg = spring_to_ground_matrices(A, k6, c6)
    assert np.allclose(Kg, K[6:, 6:]) and np.allclose(Cg, C[6:, 6:])


def test_rayleigh_ratio_table2_readings():
    f = np.array([1.0, 10.0, 100.0])
    printed = rayleigh_damping_ratio(f, 3.98e-4, 0.94)
    swapped = rayleigh_damping_ratio(f, 0.94, 3.98e-4)
    assert np.all(printed > 1.0)  # printed reading overdamps every mode
    assert np.allclose(swapped, [0.0761, 0.0200, 0.1258], rtol=2e-3)


# ---------------- shape functions (equations 10 and 22) ----------------

xis = st.floats(0.0, 1.0, allow_nan=False)
comp = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(vec3, vec3, vec3, xis, st.lists(comp, min_size=18, max_size=18))
def test_eq22_is_exact_transpose_of_eq10(ri, d, kdir, xi, vals):
    ri, rj, rk = _geom(ri, d, kdir)
    A = beam_frame(ri, rj, rk)
    L = np.linalg.norm(rj - ri)
    v = np.array(vals)
    q, f, n = v[:12], v[12:15] * 1e3, v[15:18] * 1e2
    u, th = section_state(xi, L, A, q[:6], q[6:])
    g = nodal_loads(xi, L, A, f, n)
    assert np.isclose(q @ g, u @ f + th @ n, rtol=1e-10, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(vec3, vec3, vec3, xis, vec3, vec3)
def test_rigid_body_motion_interpolates_exactly(ri, d, kdir, xi, t, w):
    ri, rj, rk = _geom(ri, d, kdir)
    A = beam_frame(ri, rj, rk)
    L = np.linalg.norm(rj - ri)
    w = w * 1e-3

    def disp(r):
        return np.concatenate([t + np.cross(w, r), w])

    u, th = section_state(xi, L, A, disp(ri), disp(rj))
    r = ri + xi * (rj - ri)
    assert np.allclose(u, t + np.cross(w, r), atol=1e-9)
    assert np.allclose(th, w, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(xis, st.floats(0.1, 5.0))
def test_partition_of_unity(xi, L):
    N = shape_matrix_W(xi, L, np.eye(3))[0]
    # a unit translation of both nodes along any axis is reproduced with zero rotation, a unit twist of both
    # nodes is reproduced (bending rotations alone are not rigid motions: they need the translations above)
    for a in range(4):
        q = np.zeros(12)
        q[a] = q[6 + a] = 1.0
        assert np.allclose(N @ q, np.eye(6)[a], atol=1e-12)
    # the resultant of eq 22 loads equals the applied force
    g = nodal_loads(xi, L, np.eye(3), np.array([1.0, 2.0, 3.0]), np.zeros(3))
    assert np.allclose(g[0:3] + g[6:9], [1.0, 2.0, 3.0])


def test_shape_endpoints_and_batch():
    rng = np.random.default_rng(3)
    A, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    A *= np.sign(np.linalg.det(A))
    qi, qj = rng.normal(size=6), rng.normal(size=6)
    u0, t0 = section_state(0.0, 0.6, A, qi, qj)
    u1, t1 = section_state(1.0, 0.6, A, qi, qj)
    assert np.allclose(np.r_[u0, t0], qi) and np.allclose(np.r_[u1, t1], qj)
    xi = np.linspace(0, 1, 7)
    ub, tb = section_state(xi, 0.6, A, qi, qj)
    assert ub.shape == (7, 3)
    for m in range(7):
        um, tm = section_state(xi[m], 0.6, A, qi, qj)
        assert np.allclose(ub[m], um) and np.allclose(tb[m], tm)
    gb = nodal_loads(xi, 0.6, A, np.ones(3), np.zeros(3))
    assert gb.shape == (7, 12)
