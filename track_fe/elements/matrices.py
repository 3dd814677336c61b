"""Finite elements of the track model (paper section 2.2): 3D Euler-Bernoulli beam and 6-DOF spring-damper.

Pure functions on numpy arrays, vectorized over elements: every function accepts either one element
(vectors of shape (3,), matrices (3, 3), scalars) or a batch of ``n`` elements (shapes (n, 3), (n, 3, 3),
(n,) or scalars broadcast to all) and returns (12, 12) or (n, 12, 12) accordingly.

Degrees of freedom, 6 per node, all in the world frame W: ``ux, uy, uz`` (m) then small rotations
``rx, ry, rz`` (rad) about the W axes; element vectors are ordered ``[node i (6), node j (6)]``.

Beam local frame (paper Figure 5a, nodes i, j and orientation node k), see :func:`beam_frame`:
local x along i -> j (the section's xi axis), local z in the plane (i, j, k) pointing towards k (the
section's zeta axis: equations 2 and 4 place k at ``+ b * zeta``), local y = z x x (the section's eta axis).
The paper's Table 2 names map to the arguments as

* ``J`` = J_xixi, torsional constant (m^4), twisting about local x;
* ``I_yy`` = I_etaeta, "second moment of area in the xi-zeta plane" (m^4): bending in the local x-z plane,
  i.e. about local y (for the rail: vertical bending, UIC60 3.04e-5 m^4);
* ``I_zz`` = I_zetazeta, "second moment of area in the xi-eta plane" (m^4): bending in the local x-y plane,
  i.e. about local z (for the rail: lateral bending, UIC60 5.12e-6 m^4).

Rayleigh damping and the Table 2 alpha/beta question
-----------------------------------------------------
``C = alpha M + beta K`` (per beam material, :func:`rayleigh_damping`), modal damping ratio
``zeta(omega) = alpha / (2 omega) + beta omega / 2`` (:func:`rayleigh_damping_ratio`). Both readings of Table 2:

=========  ======================================  =========================================
f (Hz)     printed: alpha=3.98e-4 1/s, beta=0.94 s  swapped: alpha=0.94 1/s, beta=3.98e-4 s
=========  ======================================  =========================================
1          2.95                                    0.0761
2          5.91                                    0.0399
5          14.8                                    0.0212
10         29.5                                    0.0200
20         59.1                                    0.0288
50         148                                     0.0640
100        295                                     0.126
200        591                                     0.250
500        1477                                    0.625
1000       2953                                    1.25
2000       5906                                    2.50
=========  ======================================  =========================================

The printed reading overdamps every mode above 0.34 Hz (zeta > 1), i.e. the rails would
behave like a viscous fluid; the swapped reading has its minimum zeta = sqrt(alpha beta) = 1.93 % at
sqrt(alpha/beta) / (2 pi) = 7.7 Hz, 2-13 % over 1-100 Hz (plausible for track structures) and becomes
overdamped only above ~800 Hz. The swapped reading is the physically plausible one; both are configurable
(they are plain arguments here; the scenario file documents the choice).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "beam_frame",
    "beam_local_matrices",
    "beam_matrices",
    "beam_transformation",
    "spring_damper_matrices",
    "spring_to_ground_matrices",
    "rayleigh_damping",
    "rayleigh_damping_ratio",
]


def _as_batch(x: np.ndarray, inner_ndim: int) -> tuple[np.ndarray, bool]:
    x = np.asarray(x, dtype=float)
    if x.ndim == inner_ndim:
        return x[None], True
    return x, False


def beam_frame(r_i_W: np.ndarray, r_j_W: np.ndarray, r_k_W: np.ndarray) -> np.ndarray:
    """Element frame -> world rotation ``A_e_W`` (columns: local x, y, z in W) from nodes i, j, k.

    x = (r_j - r_i) / |r_j - r_i|; z = the component of (r_k - r_i) orthogonal to x, normalized (so z lies in the
    plane of i, j, k and points towards the orientation node k, the section's zeta axis for rails and sleepers,
    equations 2 and 4); y = z x x (right-handed, the section's eta axis).

    Args: positions (3,) or (n, 3), m. Returns (3, 3) or (n, 3, 3), orthonormal, det = +1.
    Raises ValueError for zero-length elements or an orientation node on the element axis.
    """
    ri, single = _as_batch(r_i_W, 1)
    rj, _ = _as_batch(r_j_W, 1)
    rk, _ = _as_batch(r_k_W, 1)
    ri, rj, rk = np.broadcast_arrays(ri, rj, rk)
    d = rj - ri
    L = np.linalg.norm(d, axis=-1)
    if np.any(~(L > 0.0)):
        raise ValueError("beam_frame: zero-length element (r_i_W == r_j_W)")
    x = d / L[:, None]
    z0 = rk - ri
    z = z0 - np.sum(z0 * x, axis=-1)[:, None] * x
    nz = np.linalg.norm(z, axis=-1)
    if np.any(~(nz > 1e-12 * np.maximum(L, np.linalg.norm(z0, axis=-1)))):
        raise ValueError("beam_frame: orientation node k lies on the element axis i-j")
    z = z / nz[:, None]
    y = np.cross(z, x)
    A = np.stack([x, y, z], axis=-1)
    return A[0] if single else A


def beam_transformation(A_e_W: np.ndarray) -> np.ndarray:
    """12x12 block-diagonal ``T = diag(A, A, A, A)`` so that ``q_W = T q_local``. (3,3)/(n,3,3) -> (12,12)/(n,12,12)."""
    A, single = _as_batch(A_e_W, 2)
    T = np.zeros((A.shape[0], 12, 12))
    for b in range(4):
        T[:, 3 * b : 3 * b + 3, 3 * b : 3 * b + 3] = A
    return T[0] if single else T


def _bending_blocks(L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit Hermite bending stiffness (times L^3/EI) and mass (times 420/(rho A L)) for DOFs (v_i, rz_i, v_j, rz_j)."""
    n = L.shape[0]
    o = np.ones(n)
    k = np.array(
        [
            [12 * o, 6 * L, -12 * o, 6 * L],
            [6 * L, 4 * L**2, -6 * L, 2 * L**2],
            [-12 * o, -6 * L, 12 * o, -6 * L],
            [6 * L, 2 * L**2, -6 * L, 4 * L**2],
        ]
    ).transpose(2, 0, 1)
    m = np.array(
        [
            [156 * o, 22 * L, 54 * o, -13 * L],
            [22 * L, 4 * L**2, 13 * L, -3 * L**2],
            [54 * o, 13 * L, 156 * o, -22 * L],
            [-13 * L, -3 * L**2, -22 * L, 4 * L**2],
        ]
    ).transpose(2, 0, 1)
    return k, m


def beam_local_matrices(L, E, G, A, J, I_yy, I_zz, rho, I_polar=None) -> tuple[np.ndarray, np.ndarray]:
    """Local stiffness and consistent mass of the 3D Euler-Bernoulli beam (12 DOF), shapes (n, 12, 12).

    Local DOFs per node: u (axial, x), v (y), w (z), rx (twist), ry, rz.
    * axial: EA/L [[1,-1],[-1,1]], mass rho A L/6 [[2,1],[1,2]] (linear shape functions);
    * torsion: G J/L [[1,-1],[-1,1]], mass rho I_polar L/6 [[2,1],[1,2]] with the rotary inertia of the
      section about x taken as ``rho * I_polar``, default ``I_polar = I_yy + I_zz`` (polar second moment: the
      mass moment of inertia per length; the St-Venant constant J is a stiffness quantity and would
      under-estimate the rail's twisting inertia 16-fold);
    * bending about local z (v, rz) with I_zz, about local y (w, ry) with I_yy: cubic Hermite stiffness
      E I/L^3 [...] and consistent mass rho A L/420 [...] (rotary inertia of bending neglected, Euler-Bernoulli);
      for the x-z plane ry = -dw/dx, hence the sign-flipped coupling terms.

    Args: L (m), E, G (Pa), A (m^2), J, I_yy, I_zz, I_polar (m^4), rho (kg/m^3); scalars or (n,).
    """
    L = np.atleast_1d(np.asarray(L, dtype=float))
    n = L.shape[0]
    E, G, A, J, I_yy, I_zz, rho = (np.broadcast_to(np.asarray(v, dtype=float), (n,))
                                   for v in (E, G, A, J, I_yy, I_zz, rho))
    Ip = I_yy + I_zz if I_polar is None else np.broadcast_to(np.asarray(I_polar, dtype=float), (n,))
    K = np.zeros((n, 12, 12))
    M = np.zeros((n, 12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    cons = np.array([[2.0, 1.0], [1.0, 2.0]])
    ax = np.ix_(range(n), [0, 6], [0, 6])
    K[ax] = (E * A / L)[:, None, None] * bar
    M[ax] = (rho * A * L / 6.0)[:, None, None] * cons
    tw = np.ix_(range(n), [3, 9], [3, 9])
    K[tw] = (G * J / L)[:, None, None] * bar
    M[tw] = (rho * Ip * L / 6.0)[:, None, None] * cons
    kb, mb = _bending_blocks(L)
    m0 = (rho * A * L / 420.0)[:, None, None]
    # x-y plane: (v_i, rz_i, v_j, rz_j), rz = +dv/dx
    xy = np.ix_(range(n), [1, 5, 7, 11], [1, 5, 7, 11])
    K[xy] = (E * I_zz / L**3)[:, None, None] * kb
    M[xy] = m0 * mb
    # x-z plane: (w_i, ry_i, w_j, ry_j), ry = -dw/dx  ->  S k S with S = diag(1, -1, 1, -1)
    S = np.array([1.0, -1.0, 1.0, -1.0])
    sS = S[:, None] * S[None, :]
    xz = np.ix_(range(n), [2, 4, 8, 10], [2, 4, 8, 10])
    K[xz] = (E * I_yy / L**3)[:, None, None] * kb * sS
    M[xz] = m0 * mb * sS
    return K, M


def beam_matrices(r_i_W, r_j_W, r_k_W, E, G, A, J, I_yy, I_zz, rho, I_polar=None) -> tuple[np.ndarray, np.ndarray]:
    """World-frame stiffness ``K_W`` and consistent mass ``M_W`` of 3D Euler-Bernoulli beams, (12,12) or (n,12,12).

    ``K_W = T K_loc T^T``, ``M_W = T M_loc T^T`` with ``T = diag(A_e_W x 4)`` from :func:`beam_frame` (the
    orientation-node transformation of Figure 5a) and the local matrices of :func:`beam_local_matrices`
    (``I_yy`` = Table 2 I_etaeta bends about local y, ``I_zz`` = I_zetazeta about local z, ``J`` = J_xixi).

    Args: node positions (3,) or (n,3) in m; E, G (Pa); A (m^2); J, I_yy, I_zz, I_polar (m^4); rho (kg/m^3).
    """
    single = np.asarray(r_i_W).ndim == 1
    A_e = beam_frame(r_i_W, r_j_W, r_k_W)
    A_e = A_e[None] if single else A_e
    L = np.linalg.norm(np.atleast_2d(np.asarray(r_j_W, float) - np.asarray(r_i_W, float)), axis=-1)
    L = np.broadcast_to(L, (A_e.shape[0],))
    K_l, M_l = beam_local_matrices(L, E, G, A, J, I_yy, I_zz, rho, I_polar)
    T = beam_transformation(A_e)
    Tt = T.transpose(0, 2, 1)
    K_W = T @ K_l @ Tt
    M_W = T @ M_l @ Tt
    # exact symmetry (round-off of the triple product) keeps the global matrices symmetric for Cholesky
    K_W = 0.5 * (K_W + K_W.transpose(0, 2, 1))
    M_W = 0.5 * (M_W + M_W.transpose(0, 2, 1))
    return (K_W[0], M_W[0]) if single else (K_W, M_W)


def _node_block(A: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(n,6,6) = diag(A diag(d[:3]) A^T, A diag(d[3:]) A^T)."""
    out = np.zeros((A.shape[0], 6, 6))
    out[:, :3, :3] = np.einsum("nij,nj,nkj->nik", A, d[:, :3], A)
    out[:, 3:, 3:] = np.einsum("nij,nj,nkj->nik", A, d[:, 3:], A)
    return out


def spring_to_ground_matrices(A_s_W, k6, c6) -> tuple[np.ndarray, np.ndarray]:
    """6-DOF spring-damper between one node and the fixed ground: ``K_W, C_W`` (6,6) or (n,6,6).

    Force on the node ``f = -A diag(k_t) A^T u`` and moment ``n = -A diag(k_r) A^T theta`` (plus the same with
    c and the velocities), so K = diag(A diag(k_t) A^T, A diag(k_r) A^T).

    Args: A_s_W (3,3)/(n,3,3) element frame -> world (columns: the spring's xi, eta, zeta axes in W);
    k6, c6 (6,)/(n,6): translational stiffnesses (N/m) / dampings (N s/m) along xi, eta, zeta, then torsional
    ones (N m/rad, N m s/rad) about xi, eta, zeta.
    """
    A, single = _as_batch(A_s_W, 2)
    k = np.broadcast_to(np.asarray(k6, dtype=float), (A.shape[0], 6))
    c = np.broadcast_to(np.asarray(c6, dtype=float), (A.shape[0], 6))
    K, C = _node_block(A, k), _node_block(A, c)
    return (K[0], C[0]) if single else (K, C)


def spring_damper_matrices(A_s_W, k6, c6) -> tuple[np.ndarray, np.ndarray]:
    """6-DOF spring-damper between nodes i and j (paper: "six spring-dampers overlapped"): (12,12)/(n,12,12).

    Acts on the relative displacement ``u_j - u_i`` and relative rotation ``theta_j - theta_i`` resolved in the
    spring frame, K = [[K6, -K6], [-K6, K6]] with K6 from :func:`spring_to_ground_matrices`; same for C.
    The element is a zero-length bushing: the offset between the two nodes creates no moment arm (as in the
    paper's pads and ballast elements). Arguments and units as :func:`spring_to_ground_matrices`.
    """
    K6, C6 = spring_to_ground_matrices(A_s_W, k6, c6)
    single = K6.ndim == 2
    K6, C6 = (K6[None], C6[None]) if single else (K6, C6)

    def expand(B: np.ndarray) -> np.ndarray:
        out = np.empty((B.shape[0], 12, 12))
        out[:, :6, :6] = B
        out[:, 6:, 6:] = B
        out[:, :6, 6:] = -B
        out[:, 6:, :6] = -B
        return out

    K, C = expand(K6), expand(C6)
    return (K[0], C[0]) if single else (K, C)


def rayleigh_damping(M, K, alpha: float, beta: float):
    """Rayleigh damping ``C = alpha M + beta K`` (alpha in 1/s, beta in s); dense arrays or scipy.sparse matrices."""
    return alpha * M + beta * K


def rayleigh_damping_ratio(f_hz, alpha: float, beta: float) -> np.ndarray:
    """Modal damping ratio ``zeta = alpha / (2 omega) + beta omega / 2`` (-) at frequencies f (Hz), omega = 2 pi f."""
    w = 2.0 * np.pi * np.asarray(f_hz, dtype=float)
    return alpha / (2.0 * w) + beta * w / 2.0
