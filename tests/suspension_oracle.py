"""Independent suspension oracles for the vehicle tests (numpy/scipy only, no exudyn, no vehicle_mbs.model).

Built from the vehicle parameter file (``vehicle_mbs.config.VehicleParams``) and the suspension layout that
vehicle_mbs.model documents: per axlebox a primary spring (kx, ky, kz, cx, cy, cz) between bogie and wheelset at
axle height, acting in the bogie frame; per side of each bogie a secondary spring (kx, ky, kz, cx, lateral
damper, cz) between car body and bogie at the secondary height, acting in the mid frame of the two bodies
(intrinsic formulation); per bogie an anti-roll bar (roll stiffness car body - bogie); vertical preloads that put
the nominal layout in equilibrium under gravity.

* :func:`spring_deflections` - the springs' deflections (joint frame) from recorded body poses;
* :func:`suspension_forces` - the nonlinear spring-damper forces of that layout on the car body and bogies
  (wheelsets fixed to the ground: rigid rails, wheelsets held laterally), for the linear model;
* :func:`linear_model` - M, C, K (18 x 18: car body, front bogie, rear bogie; x y z and small rotations about
  the body axes) of small motions about the nominal layout, K and C by central differences of
  :func:`suspension_forces` (so gravity and the turned preloads, the geometric stiffness, are in K);
* :func:`modes` - eigenvalues of that model: frequency (Hz) and damping ratio per mode.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial.transform import Rotation

G = 9.81


def _layout(v):
    a, b = v.layout.bogie_semi_spacing, v.layout.semi_wheelbase
    x = np.array([0.0, a, -a, a + b, a - b, -a + b, -a - b])
    r0 = v.wheelset.wheel_radius
    h = np.array([v.car_body.cg_height, v.bogie.cg_height, v.bogie.cg_height, r0, r0, r0, r0])
    return x, h


def mid_frame(A0: np.ndarray, A1: np.ndarray) -> np.ndarray:
    """The rotation half-way from A0 to A1: A0 exp(log(A0^T A1) / 2) (3,3)."""
    rv = Rotation.from_matrix(A0.T @ A1).as_rotvec()
    return A0 @ Rotation.from_rotvec(0.5 * rv).as_matrix()


def secondary_points(v):
    """Per secondary spring k = 2 (bogie - 1) + (0 left, 1 right): (bogie index, marker on the car body (3,) m,
    marker on the bogie (3,) m), body-frame coordinates."""
    x, h = _layout(v)
    ys, hs = v.layout.secondary_lateral_semi_spacing, v.layout.secondary_height
    return [(ib, np.array([x[ib], y, hs - h[0]]), np.array([0.0, y, hs - h[ib]])) for ib in (1, 2) for y in (ys, -ys)]


def primary_points(v):
    """Per primary spring: (bogie index, wheelset index, marker on the bogie (3,) m, marker on the wheelset (3,) m)."""
    x, h = _layout(v)
    yp = v.layout.primary_lateral_semi_spacing
    out = []
    for w in range(4):
        iw, ib = 3 + w, 1 + w // 2
        for y in (yp, -yp):
            out.append((ib, iw, np.array([x[iw] - x[ib], y, h[iw] - h[ib]]), np.array([0.0, y, 0.0])))
    return out


def spring_deflections(v, p: np.ndarray, A: np.ndarray):
    """Deflections from body poses p (..., 7, 3) m, A (..., 7, 3, 3): secondary (..., 4, 3) m in the mid frame of
    car body and bogie (bogie marker relative to the car-body marker), primary (..., 8, 3) m in the bogie frame
    (wheelset marker relative to the bogie marker), and the mid frames of the secondaries (..., 4, 3, 3)."""
    p, A = np.asarray(p, float), np.asarray(A, float)
    lead = p.shape[:-2]
    pf, Af = p.reshape(-1, 7, 3), A.reshape(-1, 7, 3, 3)
    n = pf.shape[0]
    sec, mids, prim = np.zeros((n, 4, 3)), np.zeros((n, 4, 3, 3)), np.zeros((n, 8, 3))
    for t in range(n):
        for k, (ib, m0, m1) in enumerate(secondary_points(v)):
            Am = mid_frame(Af[t, 0], Af[t, ib])
            d = (pf[t, ib] + Af[t, ib] @ m1) - (pf[t, 0] + Af[t, 0] @ m0)
            sec[t, k], mids[t, k] = Am.T @ d, Am
        for k, (ib, iw, m0, m1) in enumerate(primary_points(v)):
            d = (pf[t, iw] + Af[t, iw] @ m1) - (pf[t, ib] + Af[t, ib] @ m0)
            prim[t, k] = Af[t, ib].T @ d
    return sec.reshape(lead + (4, 3)), prim.reshape(lead + (8, 3)), mids.reshape(lead + (4, 3, 3))


def suspension_forces(v, q: np.ndarray, qd: np.ndarray, *, anti_roll: float | None = None) -> np.ndarray:
    """Generalized forces (18,) on car body, front bogie, rear bogie (force N in W, moment N m in the body frame)
    at coordinates q (18,) (per body: x y z m, rotation vector rad, body frame, about the nominal layout on
    level straight track) and their rates qd (18,); wheelsets at rest in the nominal layout; gravity included.

    ``anti_roll`` overrides the parameter file's anti-roll stiffness (N m/rad per bogie)."""
    x, h = _layout(v)
    k_ar = v.secondary.anti_roll if anti_roll is None else anti_roll
    P0 = np.column_stack([x, np.zeros(7), h])
    p = P0.copy()
    A = np.tile(np.eye(3), (7, 1, 1))
    vel = np.zeros((7, 3))
    om = np.zeros((7, 3))  # body frame
    for i in range(3):
        p[i] = P0[i] + q[6 * i:6 * i + 3]
        A[i] = Rotation.from_rotvec(q[6 * i + 3:6 * i + 6]).as_matrix()
        vel[i] = qd[6 * i:6 * i + 3]
        om[i] = qd[6 * i + 3:6 * i + 6]  # small motions: rotation-vector rate = body angular velocity
    F = np.zeros((7, 3))
    M = np.zeros((7, 3))  # W

    def point_vel(i, r_loc):  # velocity (W) of a body point
        return vel[i] + A[i] @ np.cross(om[i], r_loc)

    def apply(i, r_loc, f_W):
        F[i] += f_W
        M[i] += np.cross(A[i] @ r_loc, f_W)

    se, pr = v.secondary, v.primary
    Ks, Ds = np.array([se.kx, se.ky, se.kz]), np.array([se.cx, se.lateral_damper, se.cz])
    off_s = np.array([0.0, 0.0, -v.car_body.mass * G / 4.0 / se.kz])
    for ib, m0, m1 in secondary_points(v):
        Am = mid_frame(A[0], A[ib])
        d = Am.T @ ((p[ib] + A[ib] @ m1) - (p[0] + A[0] @ m0))
        dd = Am.T @ (point_vel(ib, m1) - point_vel(0, m0))
        f_on_1 = -(Ks * (d - off_s) + Ds * dd)  # force on marker 1 (bogie), joint frame
        # intrinsic formulation (Masarati & Morandini, exudyn's useIntrinsicFormulation): the loads work-
        # conjugate to the mid-frame strain act at the mid-point of the two markers, on both bodies. Applied at the
        # markers instead, the preloads' moment arms change and the car-body roll / sway histories differ by ~10 %
        x_m = 0.5 * ((p[ib] + A[ib] @ m1) + (p[0] + A[0] @ m0))
        f_W = Am @ f_on_1
        F[ib] += f_W
        M[ib] += np.cross(x_m - p[ib], f_W)
        F[0] -= f_W
        M[0] -= np.cross(x_m - p[0], f_W)
    Kp, Dp = np.array([pr.kx, pr.ky, pr.kz]), np.array([pr.cx, pr.cy, pr.cz])
    off_p = np.array([0.0, 0.0, -(v.car_body.mass + 2 * v.bogie.mass) * G / 8.0 / pr.kz])
    for ib, iw, m0, m1 in primary_points(v):
        d = A[ib].T @ ((p[iw] + A[iw] @ m1) - (p[ib] + A[ib] @ m0))
        dd = A[ib].T @ (0.0 - point_vel(ib, m0))
        f_on_1 = -(Kp * (d - off_p) + Dp * dd)  # on the wheelset, bogie frame
        apply(ib, m0, -(A[ib] @ f_on_1))  # bogie frame (marker 0), at the bogie's marker
    for ib in (1, 2):  # anti-roll bar: torque -k_ar * (relative roll about the mid frame's x) on the bogie
        Am = mid_frame(A[0], A[ib])
        roll = Rotation.from_matrix(A[0].T @ A[ib]).as_rotvec()[0]
        tq = -k_ar * roll * Am[:, 0]
        M[ib] += tq
        M[0] -= tq
    masses = np.array([v.car_body.mass, v.bogie.mass, v.bogie.mass])
    out = np.zeros(18)
    for i in range(3):
        out[6 * i:6 * i + 3] = F[i] + masses[i] * np.array([0.0, 0.0, -G])
        out[6 * i + 3:6 * i + 6] = A[i].T @ M[i]
    return out


@functools.lru_cache(maxsize=16)
def linear_model(v, *, anti_roll: float | None = None, eps: float = 1e-6):
    """M, C, K (18, 18) of small motions about the nominal layout (:func:`suspension_forces`), by central
    differences (step eps m or rad, m/s or rad/s). Also returns the force residual at the layout (18,) (N, N m;
    ~0: the preloads balance gravity). Cached (VehicleParams is frozen); do not modify the returned arrays."""
    z = np.zeros(18)
    f0 = suspension_forces(v, z, z, anti_roll=anti_roll)
    K, C = np.zeros((18, 18)), np.zeros((18, 18))
    for j in range(18):
        e = np.zeros(18)
        e[j] = eps
        K[:, j] = -(suspension_forces(v, e, z, anti_roll=anti_roll)
                    - suspension_forces(v, -e, z, anti_roll=anti_roll)) / (2 * eps)
        C[:, j] = -(suspension_forces(v, z, e, anti_roll=anti_roll)
                    - suspension_forces(v, z, -e, anti_roll=anti_roll)) / (2 * eps)
    m = np.zeros(18)
    for i, par in enumerate((v.car_body, v.bogie, v.bogie)):
        m[6 * i:6 * i + 6] = [par.mass] * 3 + [par.Ixx, par.Iyy, par.Izz]
    return np.diag(m), C, K, f0


def modes(M, C, K):
    """Eigenvalues of M q'' + C q' + K q = 0: lam (2n,) complex, shapes (n, 2n), frequency f = |lam| / 2 pi (Hz)
    and damping ratio zeta = -Re lam / |lam|, sorted by f."""
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    Asys = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    lam, vec = np.linalg.eig(Asys)
    f = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.abs(lam)
    o = np.argsort(f)
    return lam[o], vec[:n, o], f[o], zeta[o]


def matrix_pencil(Y: np.ndarray, dt: float, order: int, L: int | None = None) -> np.ndarray:
    """Continuous-time poles (order,) (1/s) of the sampled free response Y (n_channels, N) at step dt (s), by the
    matrix pencil method (Hua & Sarkar 1990; multichannel: the channels' Hankel matrices stacked): the
    response is taken as sum_k c_k exp(lam_k t); the model order is the number of poles (2 per mode)."""
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    N = Y.shape[1]
    L = N // 3 if L is None else L
    H = np.vstack([np.lib.stride_tricks.sliding_window_view(y, L + 1) for y in Y])  # (n_ch (N - L), L + 1)
    _, _, Vt = np.linalg.svd(H, full_matrices=False)
    V = Vt[:order].T  # (L + 1, order)
    V1, V2 = V[:-1], V[1:]
    z = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    return np.log(z.astype(complex)) / dt


def pose_from_q(v, q: np.ndarray):
    """Body poses (7,3) m and rotations (7,3,3) of the nominal layout on level straight track displaced by the
    linear model's coordinates q (18,) (wheelsets in the nominal layout)."""
    x, h = _layout(v)
    p = np.column_stack([x, np.zeros(7), h])
    A = np.tile(np.eye(3), (7, 1, 1))
    for i in range(3):
        p[i] = p[i] + q[6 * i:6 * i + 3]
        A[i] = Rotation.from_rotvec(q[6 * i + 3:6 * i + 6]).as_matrix()
    return p, A


def steady_curve_deflections(v, a_lat: float, a_vert: float = 0.0, *, anti_roll: float | None = None):
    """Quasi-static secondary (4,3) and primary (8,3) deflections (m, joint frames as in
    :func:`spring_deflections`) under a uniform acceleration field: each body's inertial + gravity load in the
    track plane is m a_lat laterally (+y, e.g. V^2/R cos(phi) - g sin(phi) towards the curve's outside taken
    negative) and m a_vert vertically in addition to gravity, wheelsets fixed. Solved with the linear model."""
    _, _, K, _ = linear_model(v, anti_roll=anti_roll)
    f = np.zeros(18)
    for i, m in enumerate((v.car_body.mass, v.bogie.mass, v.bogie.mass)):
        f[6 * i + 1] = m * a_lat
        f[6 * i + 2] = m * a_vert
    q = np.linalg.solve(K, f)
    p, A = pose_from_q(v, q)
    sec, prim, _ = spring_deflections(v, p, A)
    p0, A0 = pose_from_q(v, np.zeros(18))
    sec0, prim0, _ = spring_deflections(v, p0, A0)
    return sec - sec0, prim - prim0, q
