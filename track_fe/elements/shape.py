"""Beam shape functions: cross-section state from nodal DOFs (paper equation 10) and its transpose (equation 22).

Natural coordinate ``xi = (s_r - s_i) / (s_j - s_i)`` in [0, 1] (extrapolation outside is allowed but not exact).
In the element's local frame (x along i -> j, see :func:`track_fe.elements.matrices.beam_frame`) the section state
``[u, v, w, rx, ry, rz]_local`` is ``N(xi, L) q_local`` with

* axial u and twist rx: linear, ``(1 - xi), xi``;
* v (bending in x-y) with cubic Hermite functions ``H1 = 1 - 3xi^2 + 2xi^3, H2 = L (xi - 2xi^2 + xi^3),
  H3 = 3xi^2 - 2xi^3, H4 = L (xi^3 - xi^2)`` on ``(v_i, rz_i, v_j, rz_j)``, and ``rz = dv/dx``;
* w (bending in x-z) with ``(H1, -H2, H3, -H4)`` on ``(w_i, ry_i, w_j, ry_j)``, and ``ry = -dw/dx``.

These are the N^dd, N^dtheta, N^thetad, N^thetatheta blocks of equation 10; in W (equation 10)
``[delta; theta]_W = diag(A_e, A_e) N diag(A_e, A_e, A_e, A_e)^T q_W`` and the virtual-work-consistent nodal
loads of a point force f and moment n at xi (equation 22) are the exact transpose
``[f_i; n_i; f_j; n_j]_W = diag(A_e x 4) N^T diag(A_e, A_e)^T [f; n]_W``.

All functions accept one point (xi scalar, A_e_W (3,3), q (6,)) or m points (xi (m,), L (m,) or scalar,
A_e_W (m,3,3), q (m,6)); the outputs have a leading m axis in the batched case.

Fast paths for a few points per track step (:func:`point_state`, :func:`point_loads`): the same equations without
the world-frame (6,12) matrix. :func:`point_state` builds N from the 10 shape-function values with two small
constant matrices (cubic coefficients, signed scatter) and rotates the nodal values into the element frame
(``A_e^T``) and back, ~10 numpy calls. :func:`point_loads` forms ``N^T g`` element-wise and rotates with per-point
(3,3) products only (no matrix product across points), so a point's loads do not depend on the other points:
run_recorded forms the loads of many steps in one call and gets the bits TrackSimulation.nodal_load forms step by
step. Both equal the shape-matrix forms to round-off (tests) and are several times faster than
:func:`nodal_loads` + :func:`section_state` for a few points. They stay numpy: a numba loop of the same is faster
per call, but its first call per process (even from numba's disk cache, plus importing numba) costs more than it
saves in a short track-only run (figures: benchmarks/README.md). The coupled track participant, which loads numba for
the contact dampers anyway and reads ~90 stations per macro step, uses the compiled kernels of
:mod:`track_fe.dynamics._shape_nb` through :func:`track_fe.dynamics.region_io.rail_states` and
:func:`track_fe.dynamics.contact_damping.point_dampers` (numpy fallbacks: :func:`point_state` and the shape matrices).
"""

from __future__ import annotations

import numpy as np

__all__ = ["shape_matrix_local", "shape_matrix_W", "section_state", "nodal_loads", "point_state", "point_loads"]


def shape_matrix_local(xi, L) -> np.ndarray:
    """Local shape matrix N (m, 6, 12) mapping local nodal DOFs to the section's [u, v, w, rx, ry, rz].

    Args: xi (-) scalar or (m,); L (m) element length, scalar or (m,).
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    L = np.broadcast_to(np.asarray(L, dtype=float), xi.shape)
    x2, x3 = xi * xi, xi * xi * xi
    H1, H2, H3, H4 = 1 - 3 * x2 + 2 * x3, L * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, L * (x3 - x2)
    dH1, dH2, dH3, dH4 = (-6 * xi + 6 * x2) / L, 1 - 4 * xi + 3 * x2, (6 * xi - 6 * x2) / L, 3 * x2 - 2 * xi
    N = np.zeros((xi.shape[0], 6, 12))
    N[:, 0, 0], N[:, 0, 6] = 1 - xi, xi
    N[:, 1, 1], N[:, 1, 5], N[:, 1, 7], N[:, 1, 11] = H1, H2, H3, H4
    N[:, 2, 2], N[:, 2, 4], N[:, 2, 8], N[:, 2, 10] = H1, -H2, H3, -H4
    N[:, 3, 3], N[:, 3, 9] = 1 - xi, xi
    N[:, 4, 2], N[:, 4, 4], N[:, 4, 8], N[:, 4, 10] = -dH1, dH2, -dH3, dH4
    N[:, 5, 1], N[:, 5, 5], N[:, 5, 7], N[:, 5, 11] = dH1, dH2, dH3, dH4
    return N


def shape_matrix_W(xi, L, A_e_W) -> np.ndarray:
    """World-frame shape matrix (m, 6, 12): ``diag(A, A) N diag(A, A, A, A)^T`` (equation 10)."""
    N = shape_matrix_local(xi, L)
    m = N.shape[0]
    A = np.asarray(A_e_W, dtype=float)
    A = np.broadcast_to(A if A.ndim == 3 else A[None], (m, 3, 3))
    # the 2 x 4 blocks of 3x3, each rotated A B A^T, in two batched products
    B = N.reshape(m, 2, 3, 4, 3).transpose(0, 1, 3, 2, 4)
    B = A[:, None, None] @ B @ A.transpose(0, 2, 1)[:, None, None]
    return B.transpose(0, 1, 3, 2, 4).reshape(m, 6, 12)


def section_state(xi, L, A_e_W, q_i, q_j) -> tuple[np.ndarray, np.ndarray]:
    """Equation 10: displacement ``u_W`` (m) and small rotation ``theta_W`` (rad) of the section at xi.

    Args: xi (-) scalar or (m,); L (m); A_e_W (3,3) or (m,3,3) element -> world; q_i, q_j (6,) or (m,6):
    nodal [ux, uy, uz, rx, ry, rz] in W (m, rad). Also valid for velocities/accelerations (linear map).
    Returns (3,), (3,) or (m,3), (m,3).
    """
    single = np.ndim(xi) == 0
    Nw = shape_matrix_W(xi, L, A_e_W)
    q = np.concatenate([np.atleast_2d(q_i), np.atleast_2d(q_j)], axis=-1)
    q = np.broadcast_to(q, (Nw.shape[0], 12))
    s = np.einsum("mij,mj->mi", Nw, q)
    return (s[0, :3], s[0, 3:]) if single else (s[:, :3], s[:, 3:])


def nodal_loads(xi, L, A_e_W, f_W, n_W) -> np.ndarray:
    """Equation 22: nodal ``[f_i, n_i, f_j, n_j]`` in W (N, N m), shape (12,) or (m,12), of a point force f_W (N)
    and moment n_W (N m) acting on the section at xi; the exact transpose of :func:`section_state`, so that
    ``q . nodal_loads = u . f + theta . n`` for every q (virtual work)."""
    single = np.ndim(xi) == 0
    Nw = shape_matrix_W(xi, L, A_e_W)
    g = np.concatenate([np.atleast_2d(f_W), np.atleast_2d(n_W)], axis=-1)
    g = np.broadcast_to(g, (Nw.shape[0], 6))
    out = np.einsum("mij,mi->mj", Nw, g)
    return out[0] if single else out


def _shape_tables():
    """Constant tables of :func:`point_state`: ``C (4,10)`` the cubic coefficients in ``[1, xi, xi^2, xi^3]`` of
    the 10 shape-function values (1 - xi, xi, H1..H4, dH1..dH4: module docstring), ``E (10,)`` their power of
    L (m), and ``S (10,72)`` the signed scatter of those values into the flattened local shape matrix N (6,12) of
    :func:`shape_matrix_local`."""
    C = np.array([[1, 0, 1, 0, 0, 0, 0, 1, 0, 0],
                  [-1, 1, 0, 1, 0, 0, -6, -4, 6, -2],
                  [0, 0, -3, -2, 3, -1, 6, 3, -6, 3],
                  [0, 0, 2, 1, -2, 1, 0, 0, 0, 0]], float)
    E = np.array([0, 0, 0, 1, 0, 1, -1, 0, -1, 0], float)
    # (row, column, value index, sign) of the nonzeros of N, as in shape_matrix_local
    l0, l1, H1, H2, H3, H4, d1, d2, d3, d4 = range(10)
    nz = [(0, 0, l0, 1), (0, 6, l1, 1), (1, 1, H1, 1), (1, 5, H2, 1), (1, 7, H3, 1), (1, 11, H4, 1),
          (2, 2, H1, 1), (2, 4, H2, -1), (2, 8, H3, 1), (2, 10, H4, -1), (3, 3, l0, 1), (3, 9, l1, 1),
          (4, 2, d1, -1), (4, 4, d2, 1), (4, 8, d3, -1), (4, 10, d4, 1),
          (5, 1, d1, 1), (5, 5, d2, 1), (5, 7, d3, 1), (5, 11, d4, 1)]
    S = np.zeros((10, 72))
    for r, c, k, sg in nz:
        S[k, 12 * r + c] = sg
    return C, E, S


_C, _E, _S = _shape_tables()


_P4 = np.arange(4.0)


def _local_N(xi, L):
    # few numpy calls for a few points (the cost is per call, not per point): N = ((X C) * L^E) S; einsum, not
    # matmul: for many points (run_recorded's batches) the 2-D BLAS products wake OpenBLAS's threads, which spin
    # for ~0.1 s afterwards and slowed the following track steps by 25 % on the shared 2-core machine
    X = xi[:, None] ** _P4
    return np.einsum("mk,kj->mj", np.einsum("mk,kj->mj", X, _C) * L[:, None] ** _E, _S).reshape(-1, 6, 12)


def _point_state_np(xi, L, A, q):
    m = xi.shape[0]
    ql = (q.reshape(m, 4, 3) @ A).reshape(m, 12, 1)  # nodal blocks in the element frame: A^T q_b
    loc = (_local_N(xi, L) @ ql).reshape(m, 2, 3)
    return (loc @ A.transpose(0, 2, 1)).reshape(m, 6)  # A [u; theta]_local


def _load_tables():
    """Constant tables of :func:`point_loads`: the 10 shape-function values ``V = (K0 + K1 xi + K2 xi^2 + K3 xi^3)
    L^E`` in the order (1 - xi, xi, H1, H3, H2, H4, dH1, dH3, dH2, dH4) (node i, node j pairs), and the signed
    gathers IA, IB (into ``[V, -V, 0]``) and GA, GB (into ``g = [A^T f, A^T n]``) with which the local nodal loads
    ``N^T g`` of node b are ``V[IA] g[GA] + V[IB] g[GB]``: force block [P f0, Ha f1 + da n2, Ha f2 - da n1], moment
    block [P n0, db n1 - Hb f2, Hb f1 + db n2] (P linear, Ha = H1|H3, Hb = H2|H4, da = dH1|dH3, db = dH2|dH4)."""
    #        l0   l1  H1  H3  H2  H4  d1  d3  d2  d4
    K0 = np.array([1, 0, 1, 0, 0, 0, 0, 0, 1, 0], float)
    K1 = np.array([-1, 1, 0, 0, 1, 0, -6, 6, -4, -2], float)
    K2 = np.array([0, 0, -3, 3, -2, -1, 6, -6, 3, 3], float)
    K3 = np.array([0, 0, 2, -2, 1, 1, 0, 0, 0, 0], float)
    E = np.array([0, 0, 0, 0, 1, 1, -1, -1, 0, 0], float)
    P, Ha, Hb, da, db = (0, 1), (2, 3), (4, 5), (6, 7), (8, 9)
    neg, zero = 10, 20  # offsets into [V, -V, 0]
    IA, IB = [], []
    for b in (0, 1):
        IA += [P[b], Ha[b], Ha[b], P[b], db[b], Hb[b]]
        IB += [zero, da[b], neg + da[b], zero, neg + Hb[b], db[b]]
    GA = [0, 1, 2, 3, 4, 1] * 2
    GB = [0, 5, 4, 0, 2, 5] * 2
    return K0, K1, K2, K3, E, np.array(IA), np.array(IB), np.array(GA), np.array(GB)


_K0, _K1, _K2, _K3, _EL, _IA, _IB, _GA, _GB = _load_tables()


def _point_loads_np(xi, L, A, f, n):
    # batch-independent: element-wise arithmetic for N^T g and per-point (2,3)(3,3) / (4,3)(3,3) products for the
    # rotations (each point's product is its own call of the same kernel), no matrix product across points, so a
    # point's loads do not depend on the batch: run_recorded's loads of many steps at once equal the per-step
    # TrackSimulation.nodal_load bit for bit (tested)
    m = xi.shape[0]
    X = xi[:, None]
    x2 = X * X
    V = (((_K0 + _K1 * X) + _K2 * x2) + _K3 * (x2 * X)) * L[:, None] ** _EL  # (m,10)
    VV = np.concatenate([V, -V, np.zeros((m, 1))], axis=1)
    g = (np.concatenate([f, n], axis=1).reshape(m, 2, 3) @ A).reshape(m, 6)  # A^T f, A^T n
    loc = VV[:, _IA] * g[:, _GA] + VV[:, _IB] * g[:, _GB]  # (m,12): N^T g, node i then j, [force, moment]
    return (loc.reshape(m, 4, 3) @ A.transpose(0, 2, 1)).reshape(m, 12)  # A times each 3-block


def _as_points(xi, L, A_e_W):
    if (isinstance(xi, np.ndarray) and isinstance(L, np.ndarray) and isinstance(A_e_W, np.ndarray)
            and xi.ndim == 1 and L.shape == xi.shape and A_e_W.shape == xi.shape + (3, 3)
            and xi.dtype == L.dtype == A_e_W.dtype == np.float64):
        return xi, L, A_e_W  # the per-step case: gathered table rows (the matmuls take any strides)
    xi = np.ascontiguousarray(np.atleast_1d(xi), dtype=np.float64)
    L = np.asarray(L, dtype=np.float64)
    if L.shape != xi.shape:  # (broadcasting only when needed: it costs more than the kernel for a few points)
        L = np.broadcast_to(L, xi.shape)
    A = np.asarray(A_e_W, dtype=np.float64)
    if A.shape != xi.shape + (3, 3):
        A = np.broadcast_to(A, xi.shape + (3, 3))
    return xi, np.ascontiguousarray(L), np.ascontiguousarray(A)


def point_state(xi, L, A_e_W, q) -> np.ndarray:
    """Equation 10 for m points without the shape matrix: ``[u_W, theta_W] (m,6)`` (m, rad; or their rates) from
    the element nodal values ``q (m,12)`` = ``[u_i, theta_i, u_j, theta_j]`` in W (m, rad). ``xi (m,)`` (-),
    ``L`` (m) scalar or (m,), ``A_e_W (m,3,3)`` element -> world. Equals :func:`section_state` to round-off."""
    xi, L, A = _as_points(xi, L, A_e_W)
    q = np.asarray(q, dtype=np.float64).reshape(xi.shape[0], 12)
    if xi.shape[0] == 0:
        return np.zeros((0, 6))
    return _point_state_np(xi, L, A, q)


def point_loads(xi, L, A_e_W, f_W, n_W) -> np.ndarray:
    """Equation 22 for m points without the shape matrix: nodal ``[f_i, n_i, f_j, n_j]`` in W (m,12) (N, N m) of
    point forces ``f_W (m,3)`` N and moments ``n_W (m,3)`` N m at xi (arguments as :func:`point_state`); the
    transpose of :func:`point_state` (virtual work). Each row is independent of the batch, bit for bit.
    Equals :func:`nodal_loads` to round-off."""
    xi, L, A = _as_points(xi, L, A_e_W)
    f = np.asarray(f_W, dtype=np.float64).reshape(xi.shape[0], 3)
    n = np.asarray(n_W, dtype=np.float64).reshape(xi.shape[0], 3)
    if xi.shape[0] == 0:
        return np.zeros((0, 12))
    return _point_loads_np(xi, L, A, f, n)
