"""Track damping against closed forms and independent computations (issue 20, "Track damping").

* a clamped rail (one rail of the assembled mesh, everything else fixed): the first vertical bending mode at
  (4.730 / L)^2 sqrt(E I / rho A) (Euler-Bernoulli, clamped-clamped), and its free decay (the project's
  Newmark integrator from the mode shape) at the Rayleigh rate zeta = alpha / (2 omega) + beta omega / 2;
* the rail on its pads (sleepers fixed): the free decay of the rail's vertical mode on the pads against
  (alpha phi^T M_b phi + beta phi^T K_b phi + sum_pads c (Delta u)^2) / (2 omega), the pads' part computed from
  the mode shape and the pads' own k, c (mesh fields), not from the assembled C;
* the receptance at a rail head node of the assembled track (6 m, every component) at 40, 160 and 640 Hz: the
  Newmark steady state under a harmonic load against a direct solve of (K + i w' C_ind - w'^2 M) x = f, with
  C_ind = alpha M_beams + beta K_beams + C_springs built here from the mesh (lumped masses, spring frames,
  spring k and c), w' = (2/h) tan(w h / 2) the trapezoidal rule's frequency (its exact discrete steady state).

Poles of the free decays: matrix pencil on the modal coordinate, mapped back by the inverse of the trapezoidal
rule's bilinear map (s = (2/h)(z - 1)/(z + 1)), so the time step leaves no bias. Measured (2026-12-21):
clamped rail (6 m): omega 202.2394 rad/s against the closed form 202.2389 (2.2e-6, the FE discretization),
zeta 0.0425696 against alpha / (2 omega) + beta omega / 2 to 1e-12; rail on pads (416 Hz): zeta 0.16011, the
first-order modal estimate 0.16160 (pads 0.1550, beta 0.0064, alpha 0.0002; -0.9 %: the pads' damping is not
proportional), the exact complex eigenvalue with the damping built here within 1e-5; receptance (m/N) at the
rail node 8.92e-9 / 1.23e-9 / 1.43e-9 at 40 / 160 / 640 Hz, Newmark on the direct solve's steady state to 8e-14.
Perturbed once in track_fe/model/assembly.py (2026-12-21), each test then failed as marked:
alpha x 1.1 (C_b): clamped-rail zeta +0.55 % (tol 1e-6) FAIL, pads eigenvalue FAIL, receptance drift 8.8e-5 /
8.6e-5 / 3.0e-5 (tol 1e-9) FAIL; beta x 1.1: zeta +9.4 % FAIL, pads FAIL, drift 5.3e-3 / 1.9e-2 / 4.4e-2 FAIL;
every spring's damping x 1.1 (spring_C): clamped rail passes (no springs), pads zeta 0.1757 against 0.1616 (+8.7 %,
tol 1.5 %) FAIL, drift 2.0e-2 / 2.6e-2 / 2.8e-2 FAIL.
"""

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from suspension_oracle import matrix_pencil
from track_fe_testgeom import ArcGeometry

from track_fe.dynamics.newmark import Newmark, NewmarkState
from track_fe.mesh.structure import TrackStructure
from track_fe.mesh.track_mesh import BEAM_PROP_COLUMNS, build_mesh
from track_fe.model.assembly import assemble, build_model, dof_numbering
from track_fe.model.modal import lowest_modes

ORDER = 8
IA, IB = BEAM_PROP_COLUMNS.index("rayleigh_alpha"), BEAM_PROP_COLUMNS.index("rayleigh_beta")


def _submesh(mesh, beams, springs, free_nodes):
    """The mesh restricted to some beams and springs; every node outside ``free_nodes`` fixed, no lumped mass."""
    return dataclasses.replace(
        mesh, beam_nodes=mesh.beam_nodes[beams], beam_orient_W=mesh.beam_orient_W[beams],
        beam_prop=mesh.beam_prop[beams], beam_type=mesh.beam_type[beams], beam_side=mesh.beam_side[beams],
        spring_nodes=mesh.spring_nodes[springs], spring_A_W=mesh.spring_A_W[springs],
        spring_k=mesh.spring_k[springs], spring_c=mesh.spring_c[springs],
        fixed=~np.isin(np.arange(mesh.n_nodes), free_nodes), lumped_mass=np.zeros(mesh.n_nodes))


def _spring_local(mesh, phi_full):
    """Relative displacements (ns, 6) across every spring in its own frame (translations, then rotations)."""
    a, b = mesh.spring_nodes[:, 0], mesh.spring_nodes[:, 1]
    d = phi_full[b] - phi_full[a]
    A = mesh.spring_A_W  # columns: the spring's axes in W
    return np.concatenate([np.einsum("sji,sj->si", A, d[:, :3]), np.einsum("sji,sj->si", A, d[:, 3:])], axis=1)


def _decay_pole(M, C, K, phi, omega, n_periods=6.0, steps_per_period=60, order=2):
    """Continuous pole (1/s) of the free decay from u0 = phi (Newmark), identified on q = phi^T M u: of the
    ``order`` poles of the fit (2: one mode; more where non-proportional damping couples in other modes) the one
    nearest i omega."""
    h = 2 * np.pi / omega / steps_per_period
    nm = Newmark(M, C, K, h)
    st = nm.initial_state(np.zeros(M.shape[0]), u0=phi)
    q = [phi @ (M @ st.u)]
    zero = np.zeros(M.shape[0])
    for _ in range(int(n_periods * steps_per_period)):
        st = nm.step(st, zero)
        q.append(phi @ (M @ st.u))
    s = matrix_pencil(np.array(q)[None], h, order)
    z = np.exp(s * h)  # back to the discrete pole, then through the inverse bilinear map of the trapezoidal rule
    sc = (2.0 / h) * (z - 1.0) / (z + 1.0)
    return sc[np.argmin(np.abs(sc - 1j * omega))]


def _vertical_mode(model, modes):
    """Index of the lowest mode whose motion is mostly vertical translation."""
    for k in range(modes.phi.shape[1]):
        full = model.full_vector(modes.phi[:, k])
        if (full[:, 2] ** 2).sum() > 0.9 * (full[:, :3] ** 2).sum():
            return k
    raise AssertionError("no vertical mode among the computed ones")


@pytest.fixture(scope="module")
def mesh6():
    return build_mesh(TrackStructure(), ArcGeometry(length=6.0))


def test_clamped_rail_bends_at_euler_bernoulli_and_decays_at_rayleigh_rate(mesh6):
    """Catches a wrong Rayleigh alpha or beta of the rail (10 % -> zeta 0.55 % / 9.4 % off, tolerance 1e-6: the
    mode of a uniformly Rayleigh-damped beam is exactly proportionally damped), a wrong rail mass or bending
    stiffness (frequency, 2e-5 against 2.2e-6 measured)."""
    mesh = mesh6
    rb = mesh.rail_elem[0]
    sub = _submesh(mesh, rb, np.zeros(0, int), mesh.rail_nodes(0)[1:-1])
    dm = dof_numbering(sub)
    M, C, K = assemble(sub, dm, parts=("beam",))
    P = sub.beam_props[sub.beam_prop]
    E, I, A, rho = P[0, 0], P[0, BEAM_PROP_COLUMNS.index("I_yy")], P[0, 2], P[0, 6]
    alpha, beta = P[0, IA], P[0, IB]
    L = float(mesh.rail_s_j[0, -1] - mesh.rail_s_i[0, 0])
    md = lowest_modes(M, K, 6)

    class _V:  # full_vector for the sub-model
        @staticmethod
        def full_vector(u):
            out = np.zeros(dm.shape)
            out[dm >= 0] = u[dm[dm >= 0]]
            return out

    k = _vertical_mode(_V, md)
    omega = 2 * np.pi * md.f_hz[k]
    omega_cf = (4.730040745 / L) ** 2 * np.sqrt(E * I / (rho * A))
    assert omega == pytest.approx(omega_cf, rel=2e-5)
    lam = _decay_pole(M, C, K, md.phi[:, k], omega)
    zeta = -lam.real / abs(lam)
    assert abs(lam) == pytest.approx(omega, rel=1e-6)
    assert zeta == pytest.approx(alpha / (2 * omega) + beta * omega / 2, rel=1e-6)


def test_rail_on_pads_decays_at_rayleigh_plus_pad_damping(mesh6):
    """Rail on its pads, sleepers fixed: the mode of the rail bouncing on the pads (416 Hz, zeta 0.16, 96 % of it
    the pads'). Catches the pads' damping 10 % off (zeta -9.6 %, against the modal estimate's 1.5 % and the exact
    eigenvalue's 1e-5) and a Rayleigh coefficient 10 % off (the eigenvalue check)."""
    mesh = mesh6
    rb = mesh.rail_elem[0]
    rail = mesh.rail_nodes(0)
    pads = np.flatnonzero((mesh.spring_type == 2) & np.isin(mesh.spring_nodes, rail).any(axis=1))
    sub = _submesh(mesh, rb, pads, rail)
    dm = dof_numbering(sub)
    M, C, K = assemble(sub, dm, parts=("beam", "spring"))
    md = lowest_modes(M, K, 40)

    def full(u):
        out = np.zeros(dm.shape)
        out[dm >= 0] = u[dm[dm >= 0]]
        return out

    class _V:
        full_vector = staticmethod(full)

    k = _vertical_mode(_V, md)
    phi, w2 = md.phi[:, k], md.omega2[k]
    omega = np.sqrt(w2)
    dl = _spring_local(sub, full(phi))
    k_pads = (sub.spring_k * dl**2).sum()
    c_pads = (sub.spring_c * dl**2).sum()
    alpha, beta = sub.beam_props[sub.beam_prop][0, [IA, IB]]
    # phi mass-normalized: phi^T M_b phi = 1 (no lumped masses), phi^T K_b phi = omega^2 - pads' share
    zeta_modal = (alpha * 1.0 + beta * (w2 - k_pads) + c_pads) / (2 * omega)
    lam = _decay_pole(M, C, K, phi, omega, order=ORDER)
    zeta = -lam.real / abs(lam)
    # measured: 416.4 Hz, pads 0.1550 + beta 0.0064 + alpha 0.0002 = 0.1616, decay 0.1603: the pads' damping is
    # not proportional, the first-order modal estimate is 0.8 % high; the exact complex eigenvalue of the model
    # with the damping built here (C_ind) is the decay's to 1e-6
    assert zeta == pytest.approx(zeta_modal, rel=1.5e-2), (zeta, zeta_modal)
    n = M.shape[0]
    C_ind = _independent_C(sub, dm, M, K).toarray()
    Minv = np.linalg.inv(M.toarray())
    S = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K.toarray(), -Minv @ C_ind]])
    ev = np.linalg.eigvals(S)
    near = ev[np.argmin(np.abs(ev - lam))]
    assert abs(near - lam) < 1e-5 * abs(lam), (near, lam)


def _independent_C(mesh, dm, M, K):
    """alpha M_beams + beta K_beams + C_springs over the free DOFs, with the lumped masses and the springs' K and C
    assembled here from the mesh fields (not by track_fe.model.assembly); one Rayleigh pair for all beams."""
    P = mesh.beam_props[mesh.beam_prop]
    assert np.ptp(P[:, IA]) == 0 and np.ptp(P[:, IB]) == 0
    alpha, beta = P[0, IA], P[0, IB]
    n = M.shape[0]
    nodes = np.flatnonzero((mesh.lumped_mass > 0) & (dm[:, 0] >= 0))
    idx = dm[nodes][:, :3].ravel()
    M_l = sp.coo_matrix((np.repeat(mesh.lumped_mass[nodes], 3), (idx, idx)), shape=(n, n)).tocsr()
    rows, cols, kv, cv = [], [], [], []
    for s in range(len(mesh.spring_k)):
        A = mesh.spring_A_W[s]
        T = np.zeros((6, 12))  # local relative displacement = T [u_a, th_a, u_b, th_b]
        T[:3, 0:3], T[:3, 6:9] = -A.T, A.T
        T[3:, 3:6], T[3:, 9:12] = -A.T, A.T
        d = np.concatenate([dm[mesh.spring_nodes[s, 0]], dm[mesh.spring_nodes[s, 1]]])
        Ks, Cs = T.T @ np.diag(mesh.spring_k[s]) @ T, T.T @ np.diag(mesh.spring_c[s]) @ T
        keep = d >= 0
        ii, jj = np.meshgrid(d[keep], d[keep], indexing="ij")
        rows.append(ii.ravel()), cols.append(jj.ravel())
        kv.append(Ks[np.ix_(keep, keep)].ravel()), cv.append(Cs[np.ix_(keep, keep)].ravel())
    r, c = np.concatenate(rows), np.concatenate(cols)
    K_s = sp.coo_matrix((np.concatenate(kv), (r, c)), shape=(n, n)).tocsr()
    C_s = sp.coo_matrix((np.concatenate(cv), (r, c)), shape=(n, n)).tocsr()
    return alpha * (M - M_l) + beta * (K - K_s) + C_s


@pytest.mark.parametrize("f_hz", [40.0, 160.0, 640.0])
def test_receptance_at_rail_head_against_direct_solve(mesh6, f_hz):
    """Newmark (the project's integrator, the assembled C) started on the steady state of the direct solve and
    driven by F cos(w t) at a rail node stays on it: any difference between the assembled damping and the one
    built here (Rayleigh alpha or beta, a spring's damping, a lumped mass) shows as a drift of order (C error /
    C) x (damping share of the dynamic stiffness) per period."""
    model = build_model(mesh6)
    C_ind = _independent_C(mesh6, model.dof_map, model.M, model.K)
    node = mesh6.rail_nodes(0)[len(mesh6.rail_nodes(0)) // 2]
    j = model.dof_map[node, 2]
    n = model.n_dofs
    F = np.zeros(n)
    F[j] = 1.0e4  # N
    w = 2 * np.pi * f_hz
    h = 1.0 / (40 * f_hz)
    wp = (2.0 / h) * np.tan(w * h / 2.0)
    Z = (model.K + 1j * wp * C_ind - wp**2 * model.M).tocsc()
    X = spla.spsolve(Z, F.astype(complex))
    # the receptance itself (continuous frequency) is within the trapezoidal warp of the discrete one
    Zc = (model.K + 1j * w * C_ind - w**2 * model.M).tocsc()
    Xc = spla.spsolve(Zc, F.astype(complex))
    assert abs(X[j] / Xc[j] - 1) < 0.02
    nm = Newmark(model.M, model.C, model.K, h)
    st = NewmarkState(0.0, X.real.copy(), (1j * wp * X).real.copy(), (-(wp**2) * X).real.copy())
    err = 0.0
    for k in range(1, 81):  # two periods
        st = nm.step(st, F * np.cos(w * k * h))
        ref = (X * np.exp(1j * w * k * h)).real
        err = max(err, np.abs(st.u - ref).max())
    assert err < 1e-9 * np.abs(X).max(), err / np.abs(X).max()  # measured 5e-14 .. 8e-14
