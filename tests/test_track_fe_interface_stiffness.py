"""Interface stiffness Jacobians on the rail (track_fe.dynamics.contact_damping PointDampers.K): the Woodbury step with
``c1 D_c + K_c`` against a direct sparse solve of the augmented trapezoidal system (full length and active region),
and the static limit: a rail point held by the stiffness to a fixed reference settles where the static solve of
``(K + K_c) u = f + K_c u_ref`` puts it."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from damper_oracle import dense_low_rank, short_model

from track_fe.dynamics.active_region import ActiveRegionIntegrator
from track_fe.dynamics.contact_damping import point_dampers
from track_fe.dynamics.newmark import Newmark, NewmarkState
from track_fe.dynamics.region_io import ActiveState, sparse_rail_loads

DT = 1e-4


@pytest.fixture(scope="module")
def model():
    return short_model()


def _points(model, rng, s=(330.17, 331.02, 340.5)):
    side = np.array([0, 1, 0])[: len(s)]
    arm = rng.normal(0, 0.03, (len(s), 3)) + [0, 0, 0.08]
    C, K = [], []
    for _ in s:
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        B = rng.normal(size=(3, 3))
        C.append(5e5 * (B @ B.T / 3 + 0.1 * np.eye(3)))
        K.append(1.5e9 * np.outer(n, n) + 1e7 * np.eye(3))  # a Hertz-sized normal stiffness plus a small rest
    return point_dampers(model, side, np.array(s), arm, np.array(C), K_W=np.array(K))


def test_full_length_step_with_stiffness_equals_direct_solve(model):
    rng = np.random.default_rng(12)
    d = _points(model, rng)
    nm = Newmark(model, DT)
    n = nm.n
    st = NewmarkState(0.0, rng.normal(size=n) * 1e-5, rng.normal(size=n) * 1e-3, rng.normal(size=n))
    f = rng.normal(size=n) * 1e3
    out = nm.step(st, f, damper=d)
    Dc, Kc = dense_low_rank(model, d, d.C), dense_low_rank(model, d, d.K)
    b = nm.rhs(st, f) + Dc @ (nm.c1 * st.u + st.v)
    u_ref = spla.spsolve((nm.K_eff + nm.c1 * Dc + Kc).tocsc(), b)
    assert np.max(np.abs(out.u - u_ref)) <= 1e-9 * np.max(np.abs(u_ref))
    # equation of motion at t + dt under the applied load f - D_c v_{n+1} - K_c u_{n+1}
    res = nm.M @ out.a + nm.C @ out.v + nm.K @ out.u - (f - Dc @ out.v - Kc @ out.u)
    assert np.max(np.abs(res)) <= 1e-7 * np.max(np.abs(f))


def test_active_region_step_with_stiffness_equals_direct_solve(model):
    rng = np.random.default_rng(13)
    ar = ActiveRegionIntegrator(model, DT, ahead=10.0, behind=10.0)
    sides, s = np.array([0, 1]), np.array([335.0, 335.3])
    load = sparse_rail_loads(model, sides, s, np.array([[0, 1e4, -6e4], [0, -1e4, -6e4]]), np.zeros((2, 3)))
    st = ar.initial_state(load, static=False)
    r = ar.region
    m = r.hi - r.lo
    st = ActiveState(0.0, r.lo, r.hi, st.n, rng.normal(size=m) * 1e-6, rng.normal(size=m) * 1e-3, np.zeros(m),
                     st.f_r, load, st.buffers)
    K = np.array([1.5e9 * np.diag([0.01, 0.05, 1.0])] * 2)
    C = np.array([np.diag([4e5, 5e5, 1.5e5])] * 2)
    d = point_dampers(model, sides, s, np.tile([0.01, 0, 0.08], (2, 1)), C, K_W=K)
    out = ar.step(st, load, damper=d)
    Dc = dense_low_rank(model, d, d.C)[r.lo:r.hi, r.lo:r.hi]
    Kc = dense_low_rank(model, d, d.K)[r.lo:r.hi, r.lo:r.hi]
    Keff = (r.K + ar.c1 * r.C + ar.c0 * r.M).tocsc()
    f = np.zeros(m)
    np.add.at(f, load.dofs - r.lo, load.values)
    b = f + st.f_r + ar.c2 * (r.M @ st.v_r) - 2.0 * (r.K @ st.u_r) + Dc @ st.v_r - Kc @ st.u_r
    du = spla.spsolve((Keff + ar.c1 * Dc + Kc).tocsc(), b)
    assert np.max(np.abs(out.u_r - st.u_r - du)) <= 1e-9 * np.max(np.abs(du))
    assert np.allclose(out.f_r, f - Dc @ out.v_r - Kc @ out.u_r, rtol=0, atol=1e-9 * np.abs(f).max())


def test_track_simulation_with_stiffness_settles_on_the_static_solve():
    """A wheel-sized load whose stiffness ties the rail point to a fixed reference (u_ref = 0, f_W = F):
    stepped from the plain static deflection, the track settles on the static solution of the augmented system
    ``(K + K_c) u = f`` (scipy, assembled independently), well below the plain deflection for this stiffness;
    the Rayleigh and pad damping settle it within 0.2 s."""
    from track_fe.config import track_config_from_mapping
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.rail_loads import RailLoads
    from track_fe.loads.simulation import TrackSimulation

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 300.0, "s_end": 340.0}})
    sim = TrackSimulation(track, IntegrationConfig(method="full", dt=5e-4))
    side, s = np.array([0, 1]), np.array([320.0, 320.0])
    p = sim.centroid(side, s) + [0.0, 0.0, 0.08]
    f = np.array([[0.0, 0.0, -6e4], [0.0, 0.0, -6e4]])
    K = np.array([np.diag([0.0, 0.0, 1.0e9])] * 2)
    plain = RailLoads(side, s, p, f)
    stiff = RailLoads(side, s, p, f, k_W=K, u_ref_W=np.zeros((2, 3)))
    sim.start(plain)
    u0 = sim.rail_state(side, s).u_W[:, 2].copy()
    sim.step_to(0.2, lambda t: stiff)
    u = sim.rail_state(side, s).u_W[:, 2]
    # the independent static solve of the augmented system
    _, d = sim._dampers(stiff)
    A = (sim.model.K + dense_low_rank(sim.model, d, d.K)).tocsc()
    x = spla.spsolve(A, _full(sim.nodal_load(plain), sim.model.K.shape[0]))
    from track_fe.dynamics.region_io import rail_displacement

    xs = NewmarkState(0.0, x, np.zeros_like(x), np.zeros_like(x))
    u_static = np.array([rail_displacement(sim.model, sd, np.array([s[sd]]), xs)[0][0, 2] for sd in (0, 1)])
    assert np.all(np.abs(u_static) < 0.5 * np.abs(u0))  # held back by the stiffness
    np.testing.assert_allclose(u, u_static, rtol=2e-3)


def _full(load, n):
    out = np.zeros(n)
    np.add.at(out, load.dofs, load.values)
    return out
