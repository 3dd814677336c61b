"""Implicit contact dampers on the rail (track_fe.dynamics.contact_damping): the Woodbury step against a direct
solve of the augmented system, the full-length and active-region steps against each other, the point-velocity map
against equation 10, and the stability the implicit treatment buys over the same damper applied as an explicit force."""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from damper_oracle import dense_low_rank, short_model

from track_fe.dynamics.active_region import ActiveRegionIntegrator
from track_fe.dynamics.contact_damping import InfluenceCache, damper_matvec, point_dampers, woodbury_solve
from track_fe.dynamics.newmark import Newmark, NewmarkState
from track_fe.dynamics.region_io import rail_displacement

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-4


@pytest.fixture(scope="module")
def model():
    return short_model()


def _dampers(model, rng, s=(330.17, 331.02, 340.5), c=5e5):
    side = np.array([0, 1, 0])[: len(s)]
    arm = rng.normal(0, 0.03, (len(s), 3)) + [0, 0, 0.08]
    C = []
    for _ in s:
        B = rng.normal(size=(3, 3))
        C.append(c * (B @ B.T / 3 + 0.1 * np.eye(3)))
    return point_dampers(model, side, np.array(s), arm, np.array(C))


def test_point_velocity_is_equation_10_at_the_point(model):
    """W^T q_dot = v_c + omega x a with (v_c, omega) from equation 10 (section_state) at the point."""
    rng = np.random.default_rng(1)
    s = np.array([330.17, 331.02, 340.5])
    side = np.array([0, 1, 0])
    arm = rng.normal(0, 0.03, (3, 3)) + [0, 0, 0.08]
    d = point_dampers(model, side, s, arm, np.zeros((3, 3, 3)))
    q = rng.normal(size=model.K.shape[0])
    st = NewmarkState(0.0, q, q, q)
    vp = d.point_velocity(lambda dofs: np.where(dofs >= 0, q[np.maximum(dofs, 0)], 0.0))
    for i in range(3):
        v, om = rail_displacement(model, int(side[i]), [s[i]], st, "v")
        assert np.allclose(vp[i], v[0] + np.cross(om[0], arm[i]), rtol=1e-12, atol=1e-12 * np.abs(vp).max())


def test_woodbury_step_equals_direct_solve_of_the_augmented_system(model):
    rng = np.random.default_rng(2)
    d = _dampers(model, rng)
    nm = Newmark(model, DT)
    n = nm.n
    st = NewmarkState(0.0, rng.normal(size=n) * 1e-5, rng.normal(size=n) * 1e-3, rng.normal(size=n))
    f = rng.normal(size=n) * 1e3
    out = nm.step(st, f, damper=d)
    Dc = dense_low_rank(model, d, d.C)
    b = nm.rhs(st, f) + Dc @ (nm.c1 * st.u + st.v)
    u_ref = spla.spsolve((nm.K_eff + nm.c1 * Dc).tocsc(), b)
    assert np.max(np.abs(out.u - u_ref)) <= 1e-9 * np.max(np.abs(u_ref))
    # the equation of motion holds at t + dt with the applied load f - D_c v_{n+1}
    res = nm.M @ out.a + nm.C @ out.v + nm.K @ out.u - (f - Dc @ out.v)
    assert np.max(np.abs(res)) <= 1e-7 * np.max(np.abs(f))
    # the cache serves the next step without new solves
    solves = nm._influence.solves
    nm.step(out, f, damper=d)
    assert nm._influence.solves == solves


def test_woodbury_solve_with_no_points_is_the_plain_solve(model):
    nm = Newmark(model, DT)
    d = point_dampers(model, np.zeros(0, int), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, 3)))
    b = np.random.default_rng(3).normal(size=nm.n)
    cache = InfluenceCache(nm.factor, nm.n)
    assert np.array_equal(woodbury_solve(b, d, cache, nm.c1), nm.factor(b))
    assert np.array_equal(damper_matvec(d, cache, b), np.zeros_like(b))


def test_active_region_with_dampers_matches_full_length(model):
    """Same loads and dampers, 200 steps: the active region agrees with the full-length solution (to the
    region's truncation error: 5e-3 of the peak without dampers, 1.9e-3 with them, for this impulsive start)."""
    nm = Newmark(model, DT)
    ar = ActiveRegionIntegrator(model, DT, ahead=10.0, behind=10.0)
    s_pts = np.array([335.0, 335.0])
    sides = np.array([0, 1])
    from track_fe.dynamics.region_io import sparse_rail_loads

    n = nm.n

    def loads(k):
        t = k * DT
        s = s_pts + 16.7 * t
        f_W = np.array([[0, 2e4 * np.sin(2 * np.pi * 300 * t), -6e4], [0, -1e4, -6e4]])
        load = sparse_rail_loads(model, sides, s, f_W, np.zeros((2, 3)))
        full = np.zeros(n)
        np.add.at(full, load.dofs, load.values)
        d = point_dampers(model, sides, s, np.tile([0, 0, 0.08], (2, 1)), np.array([np.diag([4e5, 5e5, 1.5e5])] * 2))
        return load, full, d

    load, full, _ = loads(0)
    # both from rest under the load at t = 0 (the active region's velocity form keeps f_n = that load)
    u_f = nm.initial_state(full)
    st_a = ar.initial_state(load, static=False)
    errs, peak = 0.0, 0.0
    for k in range(1, 201):
        load, full, d = loads(k)
        u_f = nm.step(u_f, full, damper=d)
        st_a = ar.step(st_a, load, damper=d)
        peak = max(peak, np.abs(u_f.u).max())
        errs = max(errs, np.abs(st_a.u - u_f.u).max())
    # the region's own truncation (5e-3 without dampers for this impulsively started load) dominates
    assert errs <= 1e-2 * peak


def test_implicit_damper_is_stable_where_the_explicit_force_is_not(model):
    """A creep-sized damper (5e5 N s/m lateral) at the rail head, driven by a wheel moving laterally at constant
    speed: applied as a zero-order-hold force from the previous step's rail velocity it grows a sawtooth (c h / m
    far above 2); integrated implicitly the rail velocity under the wheel settles smoothly."""
    nm = Newmark(model, DT)
    n = nm.n
    s = np.array([335.1])
    side = np.array([0])
    C = np.array([np.diag([0.0, 5e5, 0.0])])
    arm = np.array([[0.0, 0.0, 0.08]])
    d = point_dampers(model, side, s, arm, C)
    v_w = np.array([0.0, 0.01, 0.0])  # wheel material point velocity (m/s)
    nodal = lambda f: _nodal(model, d, f, n)  # noqa: E731
    # implicit: the force on the rail C (v_w - v_p), all of it in the damper (v_ref = v_w, f_W = 0)
    st = nm.initial_state(np.zeros(n))
    vp_imp = []
    for _ in range(300):
        st = nm.step(st, nodal(C[0] @ v_w), damper=d)
        vp_imp.append(d.point_velocity(lambda dd, st=st: np.where(dd >= 0, st.v[np.maximum(dd, 0)], 0.0))[0, 1])
    # explicit: the same force law evaluated with the rail velocity of the step start
    st = nm.initial_state(np.zeros(n))
    vp_exp = []
    for _ in range(60):
        vp = d.point_velocity(lambda dd, st=st: np.where(dd >= 0, st.v[np.maximum(dd, 0)], 0.0))[0]
        st = nm.step(st, nodal(C[0] @ (v_w - vp)))
        vp_exp.append(d.point_velocity(lambda dd, st=st: np.where(dd >= 0, st.v[np.maximum(dd, 0)], 0.0))[0, 1])
    vp_imp, vp_exp = np.array(vp_imp), np.array(vp_exp)
    assert np.all(np.isfinite(vp_imp)) and np.abs(vp_imp).max() < 2 * v_w[1]
    # smooth: no step-to-step sign alternation after the first steps
    dv = np.diff(vp_imp[20:])
    assert np.sum(dv[1:] * dv[:-1] < 0) <= 5
    assert np.abs(vp_exp[-10:]).max() > 100 * v_w[1]  # the explicit one has blown up


def _nodal(model, d, f_point, n):
    dofs, vals = d.nodal(np.atleast_2d(f_point))
    out = np.zeros(n)
    np.add.at(out, dofs, vals)
    return out


def test_active_region_step_with_dampers_equals_direct_solve(model):
    """One region step from a random state: (K_eff_r + c1 D_c) du = b + D_c v_n solved directly."""
    from track_fe.dynamics.region_io import ActiveState

    rng = np.random.default_rng(5)
    ar = ActiveRegionIntegrator(model, DT, ahead=10.0, behind=10.0)
    sides, s = np.array([0, 1]), np.array([335.0, 335.3])
    load = sparse_rail_loads_(model, sides, s)
    st = ar.initial_state(load, static=False)
    r = ar.region
    m = r.hi - r.lo
    st = ActiveState(0.0, r.lo, r.hi, st.n, rng.normal(size=m) * 1e-6, rng.normal(size=m) * 1e-3, np.zeros(m),
                     st.f_r, load, st.buffers)
    d = point_dampers(model, sides, s, np.tile([0.01, 0, 0.08], (2, 1)), np.array([np.diag([4e5, 5e5, 1.5e5])] * 2))
    out = ar.step(st, load, damper=d)
    Dc = dense_low_rank(model, d, d.C)[r.lo:r.hi, r.lo:r.hi]
    Keff = (r.K + ar.c1 * r.C + ar.c0 * r.M).tocsc()
    f = np.zeros(m)
    np.add.at(f, load.dofs - r.lo, load.values)
    b = f + st.f_r + ar.c2 * (r.M @ st.v_r) - 2.0 * (r.K @ st.u_r) + Dc @ st.v_r
    du = spla.spsolve((Keff + ar.c1 * Dc).tocsc(), b)
    assert np.max(np.abs(out.u_r - st.u_r - du)) <= 1e-9 * np.max(np.abs(du))
    # the stored load at t + dt is the applied one, f - D_c v_{n+1}
    assert np.allclose(out.f_r, f - Dc @ out.v_r, rtol=0, atol=1e-9 * np.abs(f).max())


def sparse_rail_loads_(model, sides, s):
    from track_fe.dynamics.region_io import sparse_rail_loads

    return sparse_rail_loads(model, sides, s, np.array([[0, 1e4, -6e4], [0, -1e4, -6e4]]), np.zeros((2, 3)))


def test_track_simulation_applies_the_dampers_of_the_loads():
    """RailLoads with zero dampers step bit for bit like plain loads; with dampers the rail point velocity under
    a creep-sized lateral damper follows v_ref instead of the free response; malformed dampers are refused."""
    from track_fe.config import track_config_from_mapping
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.rail_loads import RailLoads
    from track_fe.loads.simulation import TrackSimulation

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 300.0, "s_end": 360.0}})
    sim = TrackSimulation(track, IntegrationConfig(method="active", dt=DT, ahead=5.0, behind=5.0))
    side, s = np.array([0, 1]), np.array([330.0, 330.0])
    p = sim.centroid(side, s) + [0.0, 0.0, 0.08]
    f = np.array([[0.0, 1e4, -6e4], [0.0, -1e4, -6e4]])
    plain = RailLoads(side, s, p, f)
    zero = RailLoads(side, s, p, f, c_W=np.zeros((2, 3, 3)), v_ref_W=np.zeros((2, 3)))
    runs = []
    for ld in (plain, zero):
        sim.start(plain)
        for _ in range(5):
            sim.step(ld)
        runs.append(sim.state.u_r.copy())
    assert np.array_equal(runs[0], runs[1])
    C = np.array([np.diag([0.0, 5e5, 0.0])] * 2)
    v_ref = np.array([[0.0, 1e-3, 0.0], [0.0, -1e-3, 0.0]])
    damped = RailLoads(side, s, p, np.zeros((2, 3)), c_W=C, v_ref_W=v_ref)
    sim.start(RailLoads(side, s, p, np.zeros((2, 3))))
    for _ in range(200):
        sim.step(damped)
    st = sim.rail_state(side, s)
    arm = p - sim.centroid(side, s)
    v_p = st.v_W + np.cross(st.omega_W, arm)
    # a stiff damper drags the rail point towards v_ref (the pads resist, so it does not quite reach it)
    assert np.all(v_p[:, 1] * v_ref[:, 1] > 0) and np.all(np.abs(v_p[:, 1]) <= np.abs(v_ref[:, 1]) * 1.001)
    with pytest.raises(ValueError, match="both c_W and v_ref_W"):
        RailLoads(side, s, p, f, c_W=C)
    with pytest.raises(ValueError, match="NaN"):
        RailLoads(side, s, p, f, c_W=C * np.nan, v_ref_W=v_ref)
    with pytest.raises(ValueError, match="expected"):
        RailLoads(side, s, p, f, c_W=np.zeros((3, 3, 3)), v_ref_W=v_ref)


@pytest.mark.skipif(not __import__("track_fe.dynamics._damping_nb", fromlist=["AVAILABLE"]).AVAILABLE,
                    reason="numba not installed")
def test_compiled_woodbury_equals_the_numpy_path(model):
    """The fused kernel and the numpy path solve the same system (round-off apart), and a pool too small for one
    step's nodes grows instead of evicting a node in use."""
    rng = np.random.default_rng(6)
    nm = Newmark(model, DT)
    s = np.array([330.17, 330.2, 331.02, 340.5, 341.1, 345.0])
    d = point_dampers(model, np.array([0, 0, 1, 0, 1, 1]), s, rng.normal(0, 0.02, (6, 3)),
                      np.array([np.diag([4e5, 5e5, 1e5])] * 6))
    b = rng.normal(size=nm.n)
    small = InfluenceCache(nm.factor, nm.n, size=3)
    x_np = woodbury_solve(b, d, small, nm.c1, fused=False)
    assert small.size >= 10  # six points on up to 12 distinct nodes
    x_nb = woodbury_solve(b, d, small, nm.c1, fused=True)
    assert np.max(np.abs(x_nb - x_np)) <= 1e-12 * np.max(np.abs(x_np))
    Dc = dense_low_rank(model, d, d.C)
    x_ref = spla.spsolve((nm.K_eff + nm.c1 * Dc).tocsc(), b)
    assert np.max(np.abs(x_nb - x_ref)) <= 1e-9 * np.max(np.abs(x_ref))


def test_numpy_fallback_of_the_dampers_in_a_fresh_interpreter():
    """RAILCOSIM_NUMBA=0: the module falls back to the numpy path and a damped step still equals the direct solve."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, RAILCOSIM_NUMBA="0")
    script = (
        "import numpy as np, dataclasses\n"
        "from track_fe.dynamics import _damping_nb; assert not _damping_nb.AVAILABLE\n"
        "from track_fe.model.assembly import build_model\nfrom track_fe.config import load_track_config\n"
        "from track_fe.mesh.track_mesh import build_mesh\nfrom track_fe.dynamics.newmark import Newmark, NewmarkState\n"
        "from track_fe.dynamics.contact_damping import point_dampers\n"
        "import scipy.sparse as sp, scipy.sparse.linalg as spla\n"
        "cfg = load_track_config('scenarios/suburban-short.toml')\n"
        "cfg = dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=300.0, s_end=340.0))\n"
        "model = build_model(build_mesh(cfg.structure, cfg.build_geometry()))\n"
        "nm = Newmark(model, 1e-4); rng = np.random.default_rng(0); n = nm.n\n"
        "d = point_dampers(model, np.array([0, 1]), np.array([320.1, 320.4]), np.tile([0, 0, 0.08], (2, 1)),"
        " np.array([np.diag([4e5, 5e5, 1e5])] * 2))\n"
        "st = NewmarkState(0.0, rng.normal(size=n) * 1e-6, rng.normal(size=n) * 1e-3, np.zeros(n))\n"
        "f = rng.normal(size=n); out = nm.step(st, f, damper=d)\n"
        "rows, cols, vals = [], [], []\n"
        "for i in range(d.c):\n"
        "    G = d.W[i] @ d.C[i] @ d.W[i].T; ok = d.dofs[i] >= 0; dd = d.dofs[i][ok]\n"
        "    r, c = np.meshgrid(dd, dd, indexing='ij'); rows.append(r.ravel()); cols.append(c.ravel())\n"
        "    vals.append(G[np.ix_(ok, ok)].ravel())\n"
        "Dc = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))\n"
        "u = spla.spsolve((nm.K_eff + nm.c1 * Dc).tocsc(), nm.rhs(st, f) + Dc @ (nm.c1 * st.u + st.v))\n"
        "assert np.max(np.abs(out.u - u)) <= 1e-9 * np.max(np.abs(u)), np.max(np.abs(out.u - u))\n"
        "print('ok')\n"
    )
    r = subprocess.run([sys.executable, "-c", script], env=env, cwd=str(ROOT), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-2000:]
