"""The vehicle's per-step force kernel, one compiled call (numba) for what the pre-step computes in Python.

:func:`prestep_forces` evaluates, from the body states at the step start and the contact batch, exactly what the
numpy composition in :mod:`vehicle_mbs.linearization` (:func:`~vehicle_mbs.linearization.spring_terms`,
:func:`~vehicle_mbs.linearization.spin_terms`) and :meth:`vehicle_mbs.step_forces.StepForces.numpy`
(wheelset resultants, bump stops, settling dashpots) evaluate: the frozen loads F, T (7, 3) (N, N m, world
frame, at the CGs), the linearization springs' new stiffnesses and offsets, and the spin dampers' damping and
velocity offsets. The same operations in the same order, but scalar loops instead of ~150 small numpy calls
(``benchmarks/bench_vehicle.py`` prints the per-step split); what can differ from the numpy path is only the
summation order inside a few 3x3 matrix-vector products (numpy may hand them to BLAS) and libm's log against numpy's,
i.e. round-off
(tests/test_vehicle_fastpath.py compares both to 1e-12).

:func:`step_state` is the state part of the pre-step in one call (body states from exudyn's coordinate vectors,
:func:`centreline_update`, :func:`advance_pose`), bit for bit what the simulation computes without it.

``RAILCOSIM_NUMBA=0`` (read at import, as in :mod:`contact._kernels`) or a missing numba: ``AVAILABLE`` is
False and the simulation uses the numpy composition; the function below then still runs (interpreted, slow),
which is what the tests use to check the kernel's arithmetic without the compiler.
"""

from __future__ import annotations

import math

import numpy as np

from contact.slots import NPATCH, NSLOT
from railcore.numba_opt import AVAILABLE as AVAILABLE  # re-exported: callers read _prestep_nb.AVAILABLE
from railcore.numba_opt import njit as _njit

# layout of the float parameter vector ``prm``
P_H, P_KCAP, P_DCAP, P_G, P_VMIN, P_R0, P_SETTLE, P_BSK, P_BSC, P_RAILV, P_XI = range(11)
NPRM = 11


@_njit
def prestep_forces(p, A, v, w, act, pen, n_exp, fn, pw, vrail, a, b, rr, force_W, moment_W, ml2, lg, tab, bc, bb,
                   c_lin, c_rot, prm, K_set, upd, pts, d, om_rel, F, T, xi):
    """One step's frozen loads and linearization parameters (module doc); all arguments float64 unless stated.

    In: body states p, v, w (7,3) (m, m/s, rad/s, W), A (7,3,3); contact batch in the patch slots of
    :mod:`contact.slots` (slot c of wheelset k: side c // NPATCH, patch c % NPATCH) act (4,NSLOT) bool, pen, a, b,
    rr (4,NSLOT) m, n_exp (4,NSLOT) the patches' load exponents (the springs' stiffness uses the penetration
    1.5 pen / n_exp where n_exp > 0 and != 1.5: vehicle_mbs.linearization.stiffness_penetration), fn, pw
    (4,NSLOT,3) N, m; vrail (4,NSLOT,3) m/s rail velocity at the points (used if
    prm[P_RAILV] > 0);
    force_W, moment_W (4,3) N, N m; ml2 (2,3) m axle points of the springs; lg, tab the Kalker C11 table over
    log(a/b); bc, bb (2,3) m bump-stop points in the car body and bogie frames; c_lin (7,) N s/m, c_rot (7,3)
    N m s settling dashpots; prm (NPRM,) see P_*. In/out: K_set (8,3,3) N/m the springs' stiffnesses (rows with
    upd set are replaced). Out: upd (8,) bool, pts (8,3) m spring offsets, d (4,) N m s and om_rel (4,) rad/s
    spin dampers, F, T (7,3) loads. xi (4,3): the track tangents at the wheelsets; with prm[P_XI] > 0 (and not
    settling) the springs use the normal forces without their components along them,
    fn - (fn . xi) xi (vehicle_mbs.linearization.spring_normals, the same operations), the resultants fn itself."""
    h = prm[P_H]
    k_cap = prm[P_KCAP]
    settling = prm[P_SETTLE] > 0.0
    F[:, :] = 0.0
    T[:, :] = 0.0
    kn = np.empty((4, NSLOT, 3))
    nv = np.empty((4, NSLOT, 3))
    scale = np.empty(8)
    Kw = np.empty((3, 3))
    arm = np.empty((4, 2, 3))
    fs = fn
    if prm[P_XI] > 0.0 and not settling:  # linearization.spring_normals
        fs = np.empty((4, NSLOT, 3))
        for k in range(4):
            for c in range(NSLOT):
                dot = fn[k, c, 0] * xi[k, 0] + fn[k, c, 1] * xi[k, 1] + fn[k, c, 2] * xi[k, 2]
                for i in range(3):
                    fs[k, c, i] = fn[k, c, i] - dot * xi[k, i]
    # --- contact normal stiffness per wheel (linearization.spring_terms)
    for k in range(4):
        for s in range(2):
            wh = 2 * k + s
            for j in range(NPATCH):
                c = NPATCH * s + j
                f0, f1, f2 = fs[k, c, 0], fs[k, c, 1], fs[k, c, 2]
                N = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
                kk = 0.0
                pe = pen[k, c]
                ne = n_exp[k, c]
                if not (ne == 1.5 or not ne > 0.0):  # stiffness_penetration: the same operations
                    pe = pe * 1.5 / ne
                if act[k, c] and pe > 1e-9 and N > 0.0:
                    kk = 1.5 * N / pe
                den = N if N > 0 else 1.0
                for i in range(3):
                    nv[k, c, i] = fs[k, c, i] / den
                    kn[k, c, i] = kk * nv[k, c, i]
            # the wheel's stiffness: the sum over its patches, in patch order (the numpy path's order)
            c0 = NPATCH * s
            for i in range(3):
                for jj in range(3):
                    acc = kn[k, c0, i] * nv[k, c0, jj] + kn[k, c0 + 1, i] * nv[k, c0 + 1, jj]
                    for j in range(2, NPATCH):
                        acc = acc + kn[k, c0 + j, i] * nv[k, c0 + j, jj]
                    Kw[i, jj] = acc
            tr = Kw[0, 0] + Kw[1, 1] + Kw[2, 2]
            sc = min(1.0, k_cap / max(tr, 1e-30))
            scale[wh] = sc
            dK = 0.0
            ks = 0.0
            anyf = False
            for i in range(3):
                for jj in range(3):
                    Kw[i, jj] *= sc
                    dK = max(dK, abs(Kw[i, jj] - K_set[wh, i, jj]))
                    ks = max(ks, abs(K_set[wh, i, jj]))
                    if Kw[i, jj] != 0.0:
                        anyf = True
            u = (dK > 0.02 * max(ks, 1e-30)) or (dK > 0 and not anyf)
            upd[wh] = u
            if u:
                for i in range(3):
                    for jj in range(3):
                        K_set[wh, i, jj] = Kw[i, jj]
            for i in range(3):
                arm[k, s, i] = A[3 + k, i, 0] * ml2[s, 0] + A[3 + k, i, 1] * ml2[s, 1] + A[3 + k, i, 2] * ml2[s, 2]
                pts[wh, i] = p[3 + k, i] + arm[k, s, i]
    # --- frozen bias correction of the springs
    use_rail = prm[P_RAILV] > 0.0
    Fw = np.empty(3)
    va = np.empty(3)
    vr = np.empty(3)
    for k in range(4):
        wx, wy, wz = w[3 + k, 0], w[3 + k, 1], w[3 + k, 2]
        for s in range(2):
            wh = 2 * k + s
            ax, ay, az = arm[k, s, 0], arm[k, s, 1], arm[k, s, 2]
            va[0] = v[3 + k, 0] + (wy * az - wz * ay)
            va[1] = v[3 + k, 1] + (wz * ax - wx * az)
            va[2] = v[3 + k, 2] + (wx * ay - wy * ax)
            for i in range(3):
                Fw[i] = K_set[wh, i, 0] * va[0] + K_set[wh, i, 1] * va[1] + K_set[wh, i, 2] * va[2]
            for j in range(NPATCH):
                c = NPATCH * s + j
                rx = pw[k, c, 0] - p[3 + k, 0]
                ry = pw[k, c, 1] - p[3 + k, 1]
                rz = pw[k, c, 2] - p[3 + k, 2]
                vr[0] = -(v[3 + k, 0] + (wy * rz - wz * ry))
                vr[1] = -(v[3 + k, 1] + (wz * rx - wx * rz))
                vr[2] = -(v[3 + k, 2] + (wx * ry - wy * rx))
                if use_rail:
                    for i in range(3):
                        vr[i] += vrail[k, c, i]
                dd = nv[k, c, 0] * vr[0] + nv[k, c, 1] * vr[1] + nv[k, c, 2] * vr[2]
                ds = dd * scale[wh]
                for i in range(3):
                    Fw[i] = Fw[i] + kn[k, c, i] * ds
            for i in range(3):
                Fw[i] = 0.5 * h * Fw[i]
            # F[3+k] = F_contact + (Fw_side0 + Fw_side1), the order of the numpy path; the resultant comes below
            if s == 0:
                F0x, F0y, F0z = Fw[0], Fw[1], Fw[2]
                T0x = ay * Fw[2] - az * Fw[1]
                T0y = az * Fw[0] - ax * Fw[2]
                T0z = ax * Fw[1] - ay * Fw[0]
            else:
                cx = F0x + Fw[0]
                cy = F0y + Fw[1]
                cz = F0z + Fw[2]
                tx = T0x + (ay * Fw[2] - az * Fw[1])
                ty = T0y + (az * Fw[0] - ax * Fw[2])
                tz = T0z + (ax * Fw[1] - ay * Fw[0])
        # --- wheelset resultants (vehicle_mbs.wheelrail.wheelset_resultants), then the spring correction
        if settling:
            sx = 0.0
            sy = 0.0
            sz = 0.0
            mx = 0.0
            my = 0.0
            mz = 0.0
            for c in range(NSLOT):
                if act[k, c]:
                    gx, gy, gz = fn[k, c, 0], fn[k, c, 1], fn[k, c, 2]
                else:
                    gx, gy, gz = 0.0, 0.0, 0.0
                rx = pw[k, c, 0] - p[3 + k, 0]
                ry = pw[k, c, 1] - p[3 + k, 1]
                rz = pw[k, c, 2] - p[3 + k, 2]
                if c == 0:
                    sx, sy, sz = gx, gy, gz
                    mx, my, mz = ry * gz - rz * gy, rz * gx - rx * gz, rx * gy - ry * gx
                else:
                    sx += gx
                    sy += gy
                    sz += gz
                    mx += ry * gz - rz * gy
                    my += rz * gx - rx * gz
                    mz += rx * gy - ry * gx
        else:
            sx, sy, sz = force_W[k, 0], force_W[k, 1], force_W[k, 2]
            mx, my, mz = moment_W[k, 0], moment_W[k, 1], moment_W[k, 2]
        F[3 + k, 0] = sx + cx
        F[3 + k, 1] = sy + cy
        F[3 + k, 2] = sz + cz
        T[3 + k, 0] = mx + tx
        T[3 + k, 1] = my + ty
        T[3 + k, 2] = mz + tz
    # --- spin creep dampers (linearization.spin_terms)
    G = prm[P_G]
    for k in range(4):
        ib = 1 + k // 2
        om_rel[k] = ((w[3 + k, 0] - w[ib, 0]) * A[ib, 0, 1] + (w[3 + k, 1] - w[ib, 1]) * A[ib, 1, 1]
                     + (w[3 + k, 2] - w[ib, 2]) * A[ib, 2, 1])
        if settling:
            d[k] = 0.0
            continue
        tot = 0.0
        for c in range(NSLOT):
            r = rr[k, c] if act[k, c] else 0.0
            if not r > 0:
                r = prm[P_R0]
            f11 = 0.0
            if act[k, c] and a[k, c] > 0 and b[k, c] > 0:
                f11 = G * a[k, c] * b[k, c] * np.interp(math.log(a[k, c] / b[k, c]), lg, tab)
            if c == 0:
                tot = f11 * (r * r)
            else:
                tot += f11 * (r * r)
        V = max(abs(v[3 + k, 0] * A[ib, 0, 0] + v[3 + k, 1] * A[ib, 1, 0] + v[3 + k, 2] * A[ib, 2, 0]), prm[P_VMIN])
        d[k] = min(tot / V, prm[P_DCAP])
    # --- lateral bump stops car body <-> bogie (vehicle_mbs.step_forces.StepForces.bump_stops)
    if prm[P_BSK] > 0:
        for jb in range(2):
            ib = 1 + jb
            Pc = np.empty(3)
            Pb = np.empty(3)
            for i in range(3):
                Pc[i] = p[0, i] + (A[0, i, 0] * bc[jb, 0] + A[0, i, 1] * bc[jb, 1] + A[0, i, 2] * bc[jb, 2])
                Pb[i] = p[ib, i] + (A[ib, i, 0] * bb[jb, 0] + A[ib, i, 1] * bb[jb, 1] + A[ib, i, 2] * bb[jb, 2])
            dist = (A[0, 0, 1] * (Pb[0] - Pc[0]) + A[0, 1, 1] * (Pb[1] - Pc[1])) + A[0, 2, 1] * (Pb[2] - Pc[2])
            if abs(dist) > prm[P_BSC]:
                mag = -prm[P_BSK] * (abs(dist) - prm[P_BSC]) * math.copysign(1.0, dist)
                f = np.empty(3)
                for i in range(3):
                    f[i] = mag * A[0, i, 1]
                rb = np.empty(3)
                rc = np.empty(3)
                for i in range(3):
                    rb[i] = Pb[i] - p[ib, i]
                    rc[i] = Pc[i] - p[0, i]
                for i in range(3):
                    F[ib, i] += f[i]
                T[ib, 0] += rb[1] * f[2] - rb[2] * f[1]
                T[ib, 1] += rb[2] * f[0] - rb[0] * f[2]
                T[ib, 2] += rb[0] * f[1] - rb[1] * f[0]
                for i in range(3):
                    F[0, i] -= f[i]
                T[0, 0] -= rc[1] * f[2] - rc[2] * f[1]
                T[0, 1] -= rc[2] * f[0] - rc[0] * f[2]
                T[0, 2] -= rc[0] * f[1] - rc[1] * f[0]
    # --- settling: world-fixed dashpots on every body
    if settling:
        wl = np.empty(3)
        for ib in range(7):
            for i in range(3):
                F[ib, i] -= c_lin[ib] * v[ib, i]
            for i in range(3):
                wl[i] = c_rot[ib, i] * (A[ib, 0, i] * w[ib, 0] + A[ib, 1, i] * w[ib, 1] + A[ib, 2, i] * w[ib, 2])
            for i in range(3):
                T[ib, i] -= A[ib, i, 0] * wl[0] + A[ib, i, 1] * wl[1] + A[ib, i, 2] * wl[2]


@_njit
def centreline_update(s, p, lo, inv_ds, n_max, tr, tA, tdr, tdA, r_out, A_out, s_out):
    """:class:`vehicle_mbs.linearization.Centreline` at the arc lengths s (n,) m and one Newton step of the
    projection of the points p (n,3) m on the centreline: r_out (n,3) m, A_out (n,3,3) the table's position and
    frame at s, s_out (n,) m = s + xi . (p - r). Table: tr (m,3), tA (m,3,3) and their differences tdr, tdA at
    the nodes lo + i / inv_ds."""
    for k in range(s.shape[0]):
        u = (s[k] - lo) * inv_ds
        i = int(u)  # truncation, as numpy's astype(intp)
        if i < 0:
            i = 0
        elif i > n_max:
            i = n_max
        f = u - i
        for a in range(3):
            r_out[k, a] = tr[i, a] + f * tdr[i, a]
            for b in range(3):
                A_out[k, a, b] = tA[i, a, b] + f * tdA[i, a, b]
        s_out[k] = s[k] + ((A_out[k, 0, 0] * (p[k, 0] - r_out[k, 0]) + A_out[k, 1, 0] * (p[k, 1] - r_out[k, 1]))
                           + A_out[k, 2, 0] * (p[k, 2] - r_out[k, 2]))


@_njit
def advance_pose(p, A, v, w, A_T, s, tau, p_out, A_out, s_out):
    """:func:`vehicle_mbs.step_forces.advance_pose` in one call: p_out (n,3) m = p + tau v, A_out (n,3,3) =
    exp(tau [w]x) A (Rodrigues), s_out (n,) m = s + tau xi_T . v, for p, v (n,3) m, m/s, w (n,3) rad/s (W), A,
    A_T (n,3,3), s (n,) m and tau (s)."""
    R = np.empty((3, 3))
    for k in range(p.shape[0]):
        t0, t1, t2 = w[k, 0] * tau, w[k, 1] * tau, w[k, 2] * tau
        ang = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        den = ang if ang > 0 else 1.0
        k0, k1, k2 = t0 / den, t1 / den, t2 / den
        sn, c1 = math.sin(ang), 1.0 - math.cos(ang)
        # R = I + sin K + (1 - cos) K K, K = [k]x
        R[0, 0] = 1.0 - c1 * (k1 * k1 + k2 * k2)
        R[1, 1] = 1.0 - c1 * (k0 * k0 + k2 * k2)
        R[2, 2] = 1.0 - c1 * (k0 * k0 + k1 * k1)
        R[0, 1] = -sn * k2 + c1 * k0 * k1
        R[1, 0] = sn * k2 + c1 * k0 * k1
        R[0, 2] = sn * k1 + c1 * k0 * k2
        R[2, 0] = -sn * k1 + c1 * k0 * k2
        R[1, 2] = -sn * k0 + c1 * k1 * k2
        R[2, 1] = sn * k0 + c1 * k1 * k2
        for a in range(3):
            p_out[k, a] = p[k, a] + tau * v[k, a]
            for b in range(3):
                A_out[k, a, b] = R[a, 0] * A[k, 0, b] + R[a, 1] * A[k, 1, b] + R[a, 2] * A[k, 2, b]
        s_out[k] = s[k] + tau * (A_T[k, 0, 0] * v[k, 0] + A_T[k, 1, 0] * v[k, 1] + A_T[k, 2, 0] * v[k, 2])



@_njit
def step_state(q, qt, A_flat, ref_pos, i_pos, i_rot, s, lo, inv_ds, n_max, tr, tA, tdr, tdA, tau, p, A, v, w, r_T,
               A_T, s_new, p_c, A_c, s_c, vp, wp, rates):
    """The state part of the pre-step in one call: the body states from exudyn's coordinate vectors (what
    :meth:`vehicle_mbs.simulation.VehicleSimulation.read_states` computes: p = reference + q, v = q_t,
    omega_W = A omega_local summed in the same order), the centreline update (:func:`centreline_update`) and, for
    tau > 0, the mid-step poses (:func:`advance_pose`). In: q, qt (nq,) ODE2 coordinates and velocities, A_flat
    (7*9,) the nodes' rotation matrices (row-major, exudyn's RotationMatrix outputs), ref_pos (7,3) m node
    reference positions, i_pos, i_rot (7,3) int64 coordinate indices, s (7,) m, the centreline table (as
    centreline_update), tau (s). Out: p, v, w (7,3), A (7,3,3), r_T (7,3), A_T (7,3,3), s_new (7,), p_c (7,3),
    A_c (7,3,3), s_c (7,) (copies of p, A, s_new when tau = 0). With rates > 0 the poses are predicted with the
    rates of :func:`vehicle_mbs.step_forces.mid_step_rates` from the previous step's start velocities vp, wp (7,3)
    (v + (v - vp) / 3, w + (w - wp) / 4, the same operations), else with v, w."""
    for k in range(7):
        for a in range(3):
            for b in range(3):
                A[k, a, b] = A_flat[9 * k + 3 * a + b]
    for k in range(7):
        wl0, wl1, wl2 = qt[i_rot[k, 0]], qt[i_rot[k, 1]], qt[i_rot[k, 2]]
        for a in range(3):
            p[k, a] = ref_pos[k, a] + q[i_pos[k, a]]
            v[k, a] = qt[i_pos[k, a]]
            w[k, a] = A[k, a, 0] * wl0 + A[k, a, 1] * wl1 + A[k, a, 2] * wl2
    centreline_update(s, p, lo, inv_ds, n_max, tr, tA, tdr, tdA, r_T, A_T, s_new)
    if tau > 0.0 and rates > 0.0:
        ve = np.empty((7, 3))
        we = np.empty((7, 3))
        for k in range(7):
            for a in range(3):
                ve[k, a] = v[k, a] + (1.0 / 3.0) * (v[k, a] - vp[k, a])
                we[k, a] = w[k, a] + 0.25 * (w[k, a] - wp[k, a])
        advance_pose(p, A, ve, we, A_T, s_new, tau, p_c, A_c, s_c)
    elif tau > 0.0:
        advance_pose(p, A, v, w, A_T, s_new, tau, p_c, A_c, s_c)
    else:
        p_c[:, :] = p
        A_c[:, :, :] = A
        s_c[:] = s_new


@_njit
def project_springs(K_set, K_sent, xi, upd, send):
    """The stiffnesses to send to exudyn when the track turns (:meth:`vehicle_mbs.linearization.
    ContactLinearization.apply_springs` with track tangents): for each wheel's spring wh (8) whose stiffness was
    just replaced (upd) or whose stiffness in exudyn K_sent (8,3,3) N/m has a column along its wheelset's track
    tangent xi[wh // 2] (4,3) (unit, W) above 1e-7 of its largest entry, K_sent[wh] = P K_set[wh] P with
    P = I - xi xi^T, written as K - (K x) x^T - x (x^T K) + (x^T K x) x x^T (K symmetric); send (8,) bool marks
    them (the same operations as the numpy loop it replaces)."""
    for wh in range(8):
        k = wh // 2
        x0, x1, x2 = xi[k, 0], xi[k, 1], xi[k, 2]
        col = 0.0
        big = 0.0
        for i in range(3):
            col = max(col, abs(K_sent[wh, i, 0] * x0 + K_sent[wh, i, 1] * x1 + K_sent[wh, i, 2] * x2))
            for j in range(3):
                big = max(big, abs(K_sent[wh, i, j]))
        go = upd[wh] or col > 1e-7 * big
        send[wh] = go
        if not go:
            continue
        Kx = np.empty(3)
        for i in range(3):
            Kx[i] = K_set[wh, i, 0] * x0 + K_set[wh, i, 1] * x1 + K_set[wh, i, 2] * x2
        xKx = x0 * Kx[0] + x1 * Kx[1] + x2 * Kx[2]
        x = (x0, x1, x2)
        for i in range(3):
            for j in range(3):
                K_sent[wh, i, j] = K_set[wh, i, j] - Kx[i] * x[j] - x[i] * Kx[j] + xKx * (x[i] * x[j])
