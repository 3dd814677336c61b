"""Verification of the track_fe elements and integrator on small models built directly from the elements,
each against an independent closed-form or exact reference with a stated tolerance:

* free 3D beam: six zero eigenvalues (rigid-body modes);
* cantilever: static tip deflection F L^3 / (3 E I) (Hermite elements are exact: 1e-9 relative);
* simply supported beam: first frequency pi/(2 L^2) sqrt(EI/m), convergence rate 4 (consistent mass);
* rail on discrete elastic supports (pad + sleeper + ballast in series, 0.6 m): against the exact
  Euler-Bernoulli span-polynomial solution (1e-8 relative to the peak) and the Winkler beam (2 % of the peak; observed
  0.4-0.7 %);
* rail on rigid supports: pinned-pinned frequency pi/(2 a^2) sqrt(EI/m), vertical with I_yy and lateral with I_zz;
* constant load moving along a beam on a Winkler foundation: the exact (damped, wavenumber-domain) steady state
  within 0.1 % of the peak; that reference itself against Fryba's undamped closed form (1e-6).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from track_fe.dynamics.newmark import Newmark, NewmarkState, static_solve
from track_fe.elements.matrices import beam_frame, beam_matrices, spring_damper_matrices, spring_to_ground_matrices
from track_fe.elements.shape import nodal_loads, section_state
from track_fe.model.modal import lowest_modes

RAIL = dict(E=2.1e11, G=8.08e10, A=7.67e-3, J=2.21e-6, I_yy=3.04e-5, I_zz=5.12e-6, rho=7860.0)
EI_V = RAIL["E"] * RAIL["I_yy"]
EI_L = RAIL["E"] * RAIL["I_zz"]
M_RAIL = RAIL["rho"] * RAIL["A"]
K_PAD, K_BALLAST, SPACING = 2.5e8, 6.19e7, 0.6


def _rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


class LineModel:
    """Tiny test-only assembler: 6 DOF per node, dense element blocks scattered into sparse K, M."""

    def __init__(self, nodes_W):
        self.nodes = np.asarray(nodes_W, float)
        self.n = 6 * len(self.nodes)
        self.rows, self.cols, self.kv, self.mv = [], [], [], []
        self.fixed = np.zeros(self.n, bool)

    def _scatter(self, dofs, K, M=None):
        r = np.repeat(dofs[:, :, None], dofs.shape[1], axis=2)
        self.rows.append(r.ravel())
        self.cols.append(r.transpose(0, 2, 1).ravel())
        self.kv.append(K.ravel())
        self.mv.append((np.zeros_like(K) if M is None else M).ravel())

    def add_beams(self, i, j, orient_W, **prop):
        i, j = np.asarray(i), np.asarray(j)
        K, M = beam_matrices(self.nodes[i], self.nodes[j], orient_W, **prop)
        dofs = np.concatenate([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)], axis=1)
        self._scatter(dofs, K, M)

    def add_springs(self, i, j, A_W, k6):
        i, j = np.asarray(i), np.asarray(j)
        K, _ = spring_damper_matrices(np.broadcast_to(A_W, (len(i), 3, 3)), k6, np.zeros(6))
        dofs = np.concatenate([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)], axis=1)
        self._scatter(dofs, K)

    def add_ground(self, i, A_W, k6):
        i = np.asarray(i)
        K, _ = spring_to_ground_matrices(np.broadcast_to(A_W, (len(i), 3, 3)), k6, np.zeros(6))
        self._scatter(6 * i[:, None] + np.arange(6), K)

    def matrices(self):
        """K, M (csr) over the free DOFs and the free-DOF index array."""
        r, c = np.concatenate(self.rows), np.concatenate(self.cols)
        K = sp.csr_matrix((np.concatenate(self.kv), (r, c)), shape=(self.n, self.n))
        M = sp.csr_matrix((np.concatenate(self.mv), (r, c)), shape=(self.n, self.n))
        free = np.flatnonzero(~self.fixed)
        return K[free][:, free], M[free][:, free], free


_I3, _ZERO3 = np.eye(3), np.zeros(3)


def _straight_rail(length, n_el, R=_I3, origin=_ZERO3):
    x = np.linspace(0.0, length, n_el + 1)
    nodes = origin + (x[:, None] * R[:, 0])
    model = LineModel(nodes)
    e = np.arange(n_el)
    model.add_beams(e, e + 1, nodes[e] + R[:, 2], **RAIL)
    return model, x


# ---------------------------------------------------------------------------------------------------------------


def test_free_beam_has_six_rigid_body_modes():
    R = _rotation(7)
    model, _ = _straight_rail(3.0, 10, R, origin=np.array([5.0, -2.0, 1.0]))
    K, M, _ = model.matrices()
    modes = lowest_modes(M, K, 8)
    w2 = modes.omega2
    assert np.all(np.abs(w2[:6]) < 1e-6 * w2[6]), w2
    assert w2[6] > 1e3
    assert np.allclose(modes.phi.T @ (M @ modes.phi), np.eye(8), atol=1e-8)


@pytest.mark.parametrize("n_el", [1, 3, 8])
def test_cantilever_static_tip_deflection_exact(n_el):
    R = _rotation(11)
    L, F = 2.5, 2.0e4
    model, _ = _straight_rail(L, n_el, R)
    model.fixed[:6] = True
    K, _, free = model.matrices()
    for axis, EI in ((2, EI_V), (1, EI_L)):  # local z bends with I_yy, local y with I_zz
        f = np.zeros(model.n)
        f[6 * n_el : 6 * n_el + 3] = F * R[:, axis]
        u = np.zeros(model.n)
        u[free] = static_solve(K, f[free])
        tip = u[6 * n_el : 6 * n_el + 3]
        assert tip @ R[:, axis] == pytest.approx(F * L**3 / (3 * EI), rel=1e-9)
        assert np.linalg.norm(tip - (tip @ R[:, axis]) * R[:, axis]) < 1e-9 * np.linalg.norm(tip)


def test_simply_supported_frequency_converges_at_rate_four():
    L = 3.0
    f_exact = np.pi / (2 * L**2) * np.sqrt(EI_V / M_RAIL)
    errs = []
    for n_el in (2, 4, 8):
        model, _ = _straight_rail(L, n_el)
        # vertical plane only: keep uz and ry, pin uz at both ends
        keep = np.zeros(model.n, bool)
        keep[2::6] = keep[4::6] = True
        model.fixed = ~keep
        model.fixed[2] = model.fixed[6 * n_el + 2] = True
        K, M, _ = model.matrices()
        f1 = lowest_modes(M, K, 1).f_hz[0]
        errs.append(f1 / f_exact - 1.0)
    errs = np.array(errs)
    assert np.all(errs > 0)  # consistent mass: upper bound
    rates = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(rates - 4.0) < 0.3), (errs, rates)
    assert errs[-1] < 1e-4


# ------------------------------------------- discretely supported rail ------------------------------------------


def _exact_discrete_beam(n_spans, a, ks, EI, x_load, F, x_eval):
    """Exact static deflection of a free-ended Euler-Bernoulli beam on point springs ks at x = 0, a, ..., n a under
    a point load F (positive w direction) at x_load: one cubic per segment, continuity of w, w', w'' and shear jumps
    EI [w'''] = F at the load and -ks w at each spring, w'' = 0 at both ends (independent of the FE matrices)."""
    pts = np.unique(np.r_[np.arange(n_spans + 1) * a, x_load])
    nseg = len(pts) - 1
    h = np.diff(pts)
    A = np.zeros((4 * nseg, 4 * nseg))
    b = np.zeros(4 * nseg)

    def drow(d, xi):  # row of the d-th derivative of c0 + c1 xi + c2 xi^2 + c3 xi^3
        return np.array([[1, xi, xi**2, xi**3], [0, 1, 2 * xi, 3 * xi**2], [0, 0, 2, 6 * xi], [0, 0, 0, 6]])[d]

    def point_terms(p):
        on_spring = np.isclose(p % a, 0.0) or np.isclose(p % a, a)
        return (ks if on_spring else 0.0), (F if np.isclose(p, x_load) else 0.0)

    r = 0
    # left end: w''(0) = 0, EI w'''(0+) = -ks w(0) + F*[load at 0]
    k0, f0 = point_terms(pts[0])
    A[r, 0:4] = drow(2, 0)
    r += 1
    A[r, 0:4] = EI * drow(3, 0) + k0 * drow(0, 0)
    b[r] = f0
    r += 1
    for s in range(nseg - 1):
        kp, fp = point_terms(pts[s + 1])
        L_, R_ = slice(4 * s, 4 * s + 4), slice(4 * s + 4, 4 * s + 8)
        for d in range(3):
            A[r, L_] = drow(d, h[s])
            A[r, R_] = -drow(d, 0)
            r += 1
        # EI (w'''(+) - w'''(-)) = -ks w + F
        A[r, R_] = EI * drow(3, 0)
        A[r, L_] = -EI * drow(3, h[s]) + kp * drow(0, h[s])
        b[r] = fp
        r += 1
    kn, fn = point_terms(pts[-1])
    last = slice(4 * nseg - 4, 4 * nseg)
    A[r, last] = drow(2, h[-1])
    r += 1
    A[r, last] = -EI * drow(3, h[-1]) + kn * drow(0, h[-1])
    b[r] = fn
    c = np.linalg.solve(A, b).reshape(nseg, 4)
    seg = np.clip(np.searchsorted(pts, x_eval, side="right") - 1, 0, nseg - 1)
    xi = x_eval - pts[seg]
    return c[seg, 0] + c[seg, 1] * xi + c[seg, 2] * xi**2 + c[seg, 3] * xi**3


def _discrete_track(n_spans, el_per_span, R):
    """Rail (nodes 0..n_rail-1) on pads to sleeper nodes, sleepers on ballast springs to ground; frame R."""
    n_rail = n_spans * el_per_span + 1
    x = np.linspace(0.0, n_spans * SPACING, n_rail)
    sup = np.arange(0, n_rail, el_per_span)
    rail_nodes = x[:, None] * R[:, 0]
    sleeper_nodes = rail_nodes[sup] - 0.18 * R[:, 2]
    model = LineModel(np.vstack([rail_nodes, sleeper_nodes]))
    e = np.arange(n_rail - 1)
    model.add_beams(e, e + 1, rail_nodes[e] + R[:, 2], **RAIL)
    # pad: (long, lat, vert) translational, torsion about xi, none about eta (pure vertical problem), about zeta
    model.add_springs(sup, n_rail + np.arange(len(sup)), R, [5e7, 5e7, K_PAD, 4.69e5, 0.0, 2.6e5])
    model.add_ground(n_rail + np.arange(len(sup)), R, [5.5e5, 1e7, K_BALLAST, 1e6, 1e6, 1e6])
    return model, x, n_rail


@pytest.mark.parametrize("load_at", ["support", "midspan"])
def test_discretely_supported_rail_static(load_at):
    R = _rotation(3)
    n_spans, eps = 80, 4
    model, x, n_rail = _discrete_track(n_spans, eps, R)
    K, _, free = model.matrices()
    i_load = (n_spans // 2) * eps + (0 if load_at == "support" else eps // 2)
    F = 1.0e5  # N, downwards in the rail's frame
    f = np.zeros(model.n)
    f[6 * i_load : 6 * i_load + 3] = -F * R[:, 2]
    u = np.zeros(model.n)
    u[free] = static_solve(K, f[free])
    w_fe = -(u[: 6 * n_rail].reshape(-1, 6)[:, :3] @ R[:, 2])  # downward deflection of the rail nodes
    ks = 1.0 / (1.0 / K_PAD + 1.0 / K_BALLAST)
    w_ex = _exact_discrete_beam(n_spans, SPACING, ks, EI_V, x[i_load], F, x)
    peak = np.abs(w_ex).max()
    assert np.abs(w_fe - w_ex).max() < 1e-8 * peak
    # Winkler beam with k = ks / a: w = F beta/(2k) e^{-beta r}(cos beta r + sin beta r), within 5 % of the peak
    k = ks / SPACING
    beta = (k / (4 * EI_V)) ** 0.25
    r = np.abs(x - x[i_load])
    w_w = F * beta / (2 * k) * np.exp(-beta * r) * (np.cos(beta * r) + np.sin(beta * r))
    near = r < 4.0 / beta
    assert np.abs(w_fe[near] - w_w[near]).max() < 0.02 * peak
    # the eq 10 interpolation between nodes reproduces the exact cubic (points inside the loaded span)
    A_e = beam_frame(model.nodes[i_load], model.nodes[i_load + 1], model.nodes[i_load] + R[:, 2])
    xi = np.linspace(0, 1, 5)
    us, _ = section_state(xi, SPACING / eps, A_e, u[6 * i_load : 6 * i_load + 6], u[6 * i_load + 6 : 6 * i_load + 12])
    w_mid = -(us @ R[:, 2])
    assert np.allclose(w_mid, _exact_discrete_beam(n_spans, SPACING, ks, EI_V, x[i_load], F,
                                                   x[i_load] + xi * SPACING / eps), rtol=0, atol=1e-8 * peak)


def test_pinned_pinned_frequency_vertical_and_lateral():
    """Rail on rigid point supports every a: the lowest vertical and lateral modes are the pinned-pinned modes."""
    n_spans, eps = 12, 6
    R = np.eye(3)  # axis-aligned so that fixing the world rx DOF pins the twist only
    model, x = _straight_rail(n_spans * SPACING, n_spans * eps, R)
    sup = np.arange(0, n_spans * eps + 1, eps)
    for s in sup:
        model.fixed[6 * s : 6 * s + 4] = True  # translations and twist pinned, bending rotations free
    K, M, free = model.matrices()
    modes = lowest_modes(M, K, 40)
    phi = np.zeros((model.n, 40))
    phi[free] = modes.phi
    tr = phi.reshape(-1, 6, 40)[:, :3, :]  # (nodes, xyz, modes)
    share_z = np.einsum("nim,i->nm", tr, R[:, 2]) ** 2
    share_y = np.einsum("nim,i->nm", tr, R[:, 1]) ** 2
    tot = np.einsum("nim->m", tr**2)
    moving = tot > 1e-6 * tot.max()  # pure twist modes (rx) carry no translation: not classified
    vert = modes.f_hz[moving & (share_z.sum(0) > 0.99 * tot)]
    lat = modes.f_hz[moving & (share_y.sum(0) > 0.99 * tot)]
    f_pp_v = np.pi / (2 * SPACING**2) * np.sqrt(EI_V / M_RAIL)
    f_pp_l = np.pi / (2 * SPACING**2) * np.sqrt(EI_L / M_RAIL)
    assert vert.min() == pytest.approx(f_pp_v, rel=1e-4)  # about 1420 Hz
    assert lat.min() == pytest.approx(f_pp_l, rel=1e-4)  # about 583 Hz


# ---------------------------------------------- moving load (Fryba) ---------------------------------------------


def _fryba_steady_state(r, F, k, EI, m, c):
    """Steady-state deflection (positive along the load) of an undamped Euler-Bernoulli beam on a Winkler
    foundation under a constant load F moving at subcritical speed c, r = x - c t (Fryba 1972, ch. 9):
    w = e^{-a|r|} (C1 cos b r + C2 sin b|r|), a = beta sqrt(1 - alpha^2), b = beta sqrt(1 + alpha^2),
    alpha = c / c_cr, c_cr = (4 k EI / m^2)^(1/4); w'(0) = 0 and the shear jump EI [w'''] = F fix C1, C2."""
    beta = (k / (4 * EI)) ** 0.25
    alpha = c / (4 * k * EI / m**2) ** 0.25
    a, b = beta * np.sqrt(1 - alpha**2), beta * np.sqrt(1 + alpha**2)
    C2_over_C1 = a / b
    z = -a + 1j * b
    w3 = np.real((1 - 1j * C2_over_C1) * z**3)  # third derivative at 0+ per unit C1
    C1 = F / (2 * EI) / w3
    ra = np.abs(r)
    return np.exp(-a * ra) * C1 * (np.cos(b * ra) + C2_over_C1 * np.sin(b * ra))


def _fourier_steady_state(r, F, k, EI, m, c, beta_k, alpha_m, N=2**15, dr=0.004):
    """Steady state of the same beam with Rayleigh damping C = beta_k (EI d^4/dx^4 + k) + alpha_m m, by the exact
    wavenumber-domain solution W(q) = F / (EI q^4 + k - m c^2 q^2 - i c q (beta_k (EI q^4 + k) + alpha_m m))
    (d/dt = -c d/dr in the moving frame), inverted by FFT on a period N dr = 131 m (images negligible)."""
    q = 2 * np.pi * np.fft.fftfreq(N, dr)
    W = F / (EI * q**4 + k - m * c**2 * q**2 - 1j * c * q * (beta_k * (EI * q**4 + k) + alpha_m * m))
    w = np.real(np.fft.ifft(W)) / dr
    rr = np.fft.fftfreq(N, 1.0 / (N * dr))
    order = np.argsort(rr)
    return np.interp(r, rr[order], w[order])


def test_fourier_steady_state_matches_fryba_closed_form():
    k = K_PAD * K_BALLAST / (K_PAD + K_BALLAST) / SPACING
    r = np.arange(-1250, 1251, 10) * 0.004  # on the FFT grid (no interpolation error)
    for c in (0.0, 262.0, 600.0):
        w_f = _fourier_steady_state(r, 1e5, k, EI_V, M_RAIL, c, 0.0, 0.0)
        w_c = _fryba_steady_state(r, 1e5, k, EI_V, M_RAIL, c)
        assert np.abs(w_f - w_c).max() < 1e-6 * w_c.max()


def test_moving_load_on_winkler_beam_matches_steady_state():
    """Load ramped on at x0, then moving at 0.3 c_cr over h = 0.1 m Hermite elements (nodal loads by eq 22);
    after 0.15 s (39 m) the response near the load is the steady state: FE vs the exact damped steady state
    within 0.1 % of the peak (observed 8e-5), sup norm over |r| < 5 m."""
    L, h = 50.0, 0.1
    n_el = int(round(L / h))
    model, x = _straight_rail(L, n_el)
    # Winkler foundation k: consistent matrix k/(rho A) x the beam's vertical consistent-mass block
    k = K_PAD * K_BALLAST / (K_PAD + K_BALLAST) / SPACING
    e = np.arange(n_el)
    _, Me = beam_matrices(model.nodes[e], model.nodes[e + 1], model.nodes[e] + [0, 0, 1.0], **RAIL)
    idx = np.array([2, 4, 8, 10])
    Kf = np.zeros_like(Me)
    Kf[np.ix_(e, idx, idx)] = (k / M_RAIL) * Me[np.ix_(e, idx, idx)]
    dofs = np.concatenate([6 * e[:, None] + np.arange(6), 6 * e[:, None] + 6 + np.arange(6)], axis=1)
    model._scatter(dofs, Kf)
    keep = np.zeros(model.n, bool)
    keep[2::6] = keep[4::6] = True  # vertical plane (uz, ry) of the straight beam decouples exactly
    model.fixed = ~keep
    K, M, free = model.matrices()
    beta_k, alpha_m = 2e-5, 60.0  # zeta ~ 3 % near the 186 Hz cut-off: the start-up transient dies out
    C = beta_k * K + alpha_m * M
    F, c, dt = 1.0e5, 262.0, 5e-5  # c = 0.3 c_cr
    x0, T_ramp, T_end = 4.0, 0.01, 0.15
    integ = Newmark(M, C, K, dt)
    s = NewmarkState.zeros(K.shape[0])
    pos = np.full(model.n, -1)
    pos[free] = np.arange(len(free))
    A_e = np.eye(3)
    for n in range(1, int(round(T_end / dt)) + 1):
        t = n * dt
        xF = x0 + c * t
        el = min(int(xF / h), n_el - 1)
        xi = xF / h - el
        ramp = min(1.0, t / T_ramp)
        g = nodal_loads(xi, h, A_e, np.array([0, 0, -F * ramp]), np.zeros(3))
        f = np.zeros(K.shape[0])
        d = pos[np.r_[6 * el : 6 * el + 6, 6 * el + 6 : 6 * el + 12]]
        f[d[d >= 0]] += g[d >= 0]
        s = integ.step(s, f)
    u = np.zeros(model.n)
    u[free] = s.u
    w_fe = -u[2::6]
    r = x - (x0 + c * T_end)
    near = np.abs(r) < 5.0
    w_ss = _fourier_steady_state(r, F, k, EI_V, M_RAIL, c, beta_k, alpha_m)
    peak = w_ss.max()
    assert np.abs(w_fe[near] - w_ss[near]).max() < 1e-3 * peak
    # the test discriminates: the static solution and the undamped one differ by more than 1 % of the peak
    w_static = _fryba_steady_state(r, F, k, EI_V, M_RAIL, 0.0)
    w_undamped = _fryba_steady_state(r, F, k, EI_V, M_RAIL, c)
    assert np.abs(w_static[near] - w_ss[near]).max() > 0.03 * peak
    assert np.abs(w_undamped[near] - w_ss[near]).max() > 0.005 * peak
