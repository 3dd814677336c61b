"""TrackSimulation (the FE track as a steppable object) against independent oracles:

* static start = ``static_solve(K, f)`` of the full model with f from ``LoadAssembler.vector`` (an independent
  path through equations 20 + 22, with an eccentric contact point so that the moment of equation 20 matters);
* constant loads keep the static solution (equilibrium is a fixed point of the trapezoidal rule: no drift);
* checkpoint/restore repeats a stretch of moving-load steps with region moves bit for bit;
* the active region agrees with the full-length solution for a moving bogie on the R = 50 m sharp curves
  (measured 9.4e-4 of the peak rail displacement with 10 m margins, 3 region placements; bound 5e-3);
* rail_state of a rigid translation and a small rigid rotation of the whole track (equation 10 reproduces
  rigid-body motion exactly; the beam shape functions contain it).
"""

import dataclasses

import numpy as np
import pytest

from track_fe.config import track_config_from_mapping
from track_fe.dynamics.integration import IntegrationConfig
from track_fe.dynamics.newmark import NewmarkState, static_solve
from track_fe.loads.rail_loads import RailLoads
from track_fe.loads.simulation import TrackSimulation
from track_fe.loads.transfer import LoadAssembler, RailLoad

DT = 1e-3


@pytest.fixture(scope="module")
def straight():
    cfg = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 90.0, "s_end": 140.0}})
    sim = TrackSimulation(cfg, IntegrationConfig(method="full", dt=DT))
    return cfg, sim



def _of_method(straight, method: str) -> TrackSimulation:
    """The straight track's full-length simulation, or an active-region one sharing its geometry, mesh and model."""
    cfg, full = straight
    if method == "full":
        return full
    return TrackSimulation(cfg, IntegrationConfig(method="active", dt=DT), geometry=full.geometry, mesh=full.mesh,
                           model=full.model)

def _wheel(sim, side, s_c, fz=-5.0e4, fy=8.0e3, offset=(0.0, 0.012, 0.0)):
    """One eccentric contact point: on the rail head 12 mm off the rail axis, vertical + lateral force."""
    pose = sim.geometry.rail(side, np.array([s_c]), irregular=False)
    A = np.asarray(pose.A_rail_W)[0]
    p = np.asarray(pose.r_head_W)[0] + A @ np.asarray(offset)
    return float(np.asarray(pose.s_rail)[0]), p, np.array([0.0, fy, fz])


def test_rail_loads_validation():
    with pytest.raises(ValueError, match="shapes"):
        RailLoads([0, 1], [1.0], np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="side"):
        RailLoads([2], [1.0], np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="NaN"):
        RailLoads([0], [1.0], np.zeros((1, 3)), np.array([[0.0, np.nan, 0.0]]))
    assert RailLoads.from_list([]).n == 0


@pytest.mark.parametrize("method", ["full", "active"])
def test_static_start_equals_static_solve(straight, method):
    sim = _of_method(straight, method)
    pts = [_wheel(sim, 0, 115.0), _wheel(sim, 1, 115.0, fy=-3.0e3, offset=(0.0, -0.02, 0.0))]
    loads = RailLoads([0, 1], [p[0] for p in pts], [p[1] for p in pts], [p[2] for p in pts])
    sim.start(loads)
    f = LoadAssembler(sim.model, sim.geometry).vector([RailLoad(sd, s, p, fw) for sd, (s, p, fw) in
                                                       zip((0, 1), pts)])
    u_ref = static_solve(sim.model.K, f)
    st = sim.state
    scale = np.abs(u_ref).max()
    if method == "full":
        np.testing.assert_allclose(st.u, u_ref, rtol=0, atol=1e-10 * scale)
    else:
        # the region's equilibrium with condensed quiescent buffers: equal to the full one up to the buffer ends
        lo, hi = st.lo, st.hi
        assert np.abs(st.u_r - u_ref[lo:hi]).max() <= 1e-3 * scale
    assert not np.any(st.v) and not np.any(st.a)
    # the rail under the wheel from rail_state agrees with equation 10 on the reference solution
    from track_fe.loads.transfer import rail_section_state

    ref = rail_section_state(sim.model, 0, pts[0][0], u_ref)
    got = sim.rail_state(0, pts[0][0])
    np.testing.assert_allclose(got.u_W, ref.u_W, atol=1e-3 * np.abs(ref.u_W).max())
    assert 1e-4 < -got.u_W[2] < 1e-3  # a ~0.4 mm deflection under 50 kN


@pytest.mark.parametrize("method", ["full", "active"])
def test_constant_loads_stay_static(straight, method):
    sim = _of_method(straight, method)
    s, p, fw = _wheel(sim, 0, 112.0)
    loads = RailLoads([0], [s], [p], [fw])
    sim.start(loads, t0=0.25)
    u0 = sim.state.u.copy()
    n = sim.step_to(0.25 + 40 * DT, lambda t: loads)
    assert n == 40 and sim.t == pytest.approx(0.29, abs=1e-15)
    scale = np.abs(u0).max()
    assert np.abs(sim.state.u - u0).max() <= 1e-9 * scale
    assert np.abs(sim.state.v).max() <= 1e-9 * scale / DT
    with pytest.raises(ValueError, match="t0 \\+ n dt"):
        sim.step_to(sim.t + 0.5 * DT, lambda t: loads)
    with pytest.raises(ValueError, match="t0 \\+ n dt"):
        sim.step_to(sim.t - DT, lambda t: loads)


def _moving_bogie(sim, s0, speed, fz=-5.5e4, spacing=2.56):
    """Four wheels of one bogie moving at ``speed`` (m/s) from front axle at s0; on each rail a contact point
    12 mm inside the rail axis with a vertical and a lateral force (N), modulated at 40 Hz."""
    geo = sim.geometry

    def at(t):
        s_c = s0 + speed * t - np.array([0.0, spacing])
        side = np.array([0, 1, 0, 1])
        s_c = np.repeat(s_c, 2)
        s_rail = np.array([float(geo.s_rail(sd, s)[0]) for sd, s in zip(side, s_c)])
        p = np.zeros((4, 3))
        for i, (sd, s) in enumerate(zip(side, s_c)):
            pose = geo.rail(sd, np.array([s]), irregular=False)
            inward = -0.012 if sd == 0 else 0.012
            p[i] = np.asarray(pose.r_head_W)[0] + np.asarray(pose.A_rail_W)[0] @ np.array([0.0, inward, 0.0])
        mod = 1.0 + 0.2 * np.sin(2 * np.pi * 40.0 * t + np.arange(4))
        f = np.zeros((4, 3))
        f[:, 2] = fz * mod
        f[:, 1] = np.where(side == 0, 6.0e3, 2.0e3) * mod
        return RailLoads(side, s_rail, p, f)

    return at


def test_checkpoint_restore_bit_for_bit():
    cfg = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 100.0, "s_end": 160.0}})
    icfg = IntegrationConfig(method="active", dt=DT, ahead=5.0, behind=6.0, jump=0.6)
    sim = TrackSimulation(cfg, icfg)
    at = _moving_bogie(sim, 112.0, 30.0)
    sim.start(at(0.0))
    sim.step_to(10 * DT, at)
    cp = sim.checkpoint()
    moves0 = sim.info["moves"]
    stations = (np.array([0, 1, 0, 1]), np.array([108.0, 110.0, 113.0, 115.0]))

    def stretch():
        sim.step_to(100 * DT, at)
        st = sim.rail_state(*stations)
        return np.concatenate([st.u_W, st.theta_W, st.v_W, st.omega_W]), sim.state.u_r.copy()

    a1, u1 = stretch()
    moves1 = sim.info["moves"]
    assert moves1 > moves0  # the region moved inside the repeated stretch
    sim.restore(cp)
    assert sim.t == 10 * DT and sim.info["moves"] == moves0
    a2, u2 = stretch()
    assert np.array_equal(a1, a2) and np.array_equal(u1, u2)
    # a different path, then the same checkpoint again
    sim.restore(cp)
    sim.step_to(30 * DT, lambda t: at(2.0 * t))
    sim.restore(cp)
    a3, _ = stretch()
    assert np.array_equal(a1, a3)


def test_active_agrees_with_full_on_sharp_curves():
    cfg = track_config_from_mapping({"geometry": {"include": "sharp_curves", "s_start": 95.0, "s_end": 180.0}})
    full = TrackSimulation(cfg, IntegrationConfig(method="full", dt=2 * DT))
    act = TrackSimulation(cfg, IntegrationConfig(method="active", dt=2 * DT, ahead=10.0, behind=10.0,
                                                          jump=1.0),
                          geometry=full.geometry, mesh=full.mesh, model=full.model)
    speed = 50.0 / 3.6
    at = _moving_bogie(full, 125.0, speed)  # front axle from the clothoid end into the R = 50 m curve
    for sim in (full, act):
        sim.start(at(0.0))
    stations = (np.repeat([0, 1], 5), np.tile(np.linspace(118.0, 132.0, 5), 2))
    err, peak = 0.0, 0.0
    for k in range(1, 151):  # 0.3 s, 4.2 m of travel
        for sim in (full, act):
            sim.step(at(k * 2 * DT))
        uf = full.rail_state(*stations).u_W
        ua = act.rail_state(*stations).u_W
        err = max(err, np.linalg.norm(ua - uf, axis=1).max())
        peak = max(peak, np.linalg.norm(uf, axis=1).max())
    assert act.info["moves"] >= 2
    assert act.state.hi - act.state.lo < 0.6 * full.model.n_dofs  # really a sub-region
    assert 2e-4 < peak < 3e-3
    assert err <= 5e-3 * peak, f"active vs full: {err / peak:.2e} of the peak"


@pytest.mark.parametrize("method", ["full", "active"])
def test_rail_state_of_rigid_motion(straight, method):
    sim = _of_method(straight, method)
    s, p, fw = _wheel(sim, 0, 115.0)
    sim.start(RailLoads([0], [s], [p], [fw]))
    model = sim.model
    c = np.array([1.0e-3, -2.0e-3, 0.5e-3])
    theta = np.array([2.0e-4, -1.0e-4, 3.0e-4])
    w = np.array([0.1, 0.2, -0.3])  # rigid velocity (m/s)
    X = model.mesh.nodes_W
    origin = X.mean(axis=0)
    nodal_u = np.zeros((X.shape[0], 6))
    nodal_u[:, :3] = c + np.cross(theta, X - origin)
    nodal_u[:, 3:] = theta
    mask = model.dof_map >= 0
    u = np.zeros(model.n_dofs)
    u[model.dof_map[mask]] = nodal_u[mask]
    v = np.zeros(model.n_dofs)
    vel = np.zeros_like(nodal_u)
    vel[:, :3] = w
    v[model.dof_map[mask]] = vel[mask]
    if method == "full":
        sim.set_state(NewmarkState(sim.t, u, v, np.zeros_like(u)))
    else:
        st = sim.state
        sim.set_state(dataclasses.replace(st, u_r=u[st.lo:st.hi], v_r=v[st.lo:st.hi]))
    # stations inside the state's support (the whole rail for full, the region for active)
    sides = np.array([0, 1, 1, 0, 1])
    s_rail = np.array([100.13, 104.7, 115.0, 121.91, 126.05])
    if method == "active":
        s_lo = model.mesh.node_s[model.free_dofs[sim.state.lo] // 6]
        s_hi = model.mesh.node_s[model.free_dofs[sim.state.hi - 1] // 6]
        s_rail = np.linspace(s_lo + 1.0, s_hi - 1.0, 5)
    rs = sim.rail_state(sides, s_rail)
    # the undeformed rail centroid on the element chord (where the FE rail lies)
    e_r = np.zeros((5, 3))
    for i, (sd, s) in enumerate(zip(sides, s_rail)):
        e, xi = model.locate(sd, s)
        ij = model.mesh.beam_nodes[model.mesh.rail_elem[sd][e]]
        e_r[i] = X[ij[0]] + xi * (X[ij[1]] - X[ij[0]])
    np.testing.assert_allclose(rs.u_W, c + np.cross(theta, e_r - origin), rtol=0, atol=1e-13)
    np.testing.assert_allclose(rs.theta_W, np.broadcast_to(theta, (5, 3)), rtol=0, atol=1e-13)
    np.testing.assert_allclose(rs.v_W, np.broadcast_to(w, (5, 3)), rtol=0, atol=1e-13)
    np.testing.assert_allclose(rs.omega_W, 0.0, atol=1e-13)
    assert np.array_equal(rs.side, sides)
    # equation 11: the rail head moves with the rigid motion too
    s_c = 115.0
    r, A, pose, _ = sim.rail_position(1, np.array([s_c]), irregular=False)
    head = np.asarray(pose.r_head_W)[0]
    e, xi = model.locate(1, float(np.asarray(pose.s_rail)[0]))
    ij = model.mesh.beam_nodes[model.mesh.rail_elem[1][e]]
    chord = X[ij[0]] + xi * (X[ij[1]] - X[ij[0]])
    expected = head + c + np.cross(theta, chord - origin) + np.cross(theta, head - np.asarray(pose.r_centroid_W)[0])
    np.testing.assert_allclose(r[0], expected, atol=1e-12)
    # off the mesh: zero (rigid track beyond the model)
    off = sim.rail_state(0, 5000.0)
    assert not np.any(off.u_W)
    obs = sim.observe([115.0])
    assert obs["vertical"].shape == (1, 2)
    np.testing.assert_allclose(obs["u_W"][0, 0], sim.rail_state(0, obs["s_rail"][0, 0]).u_W, atol=1e-15)


@pytest.mark.parametrize("irregular", [False, True])
def test_centroid_table_against_geometry(irregular):
    """The cubic table of the equation-20 reference point vs the geometry itself, on the R = 50 m curves
    (design) and with ERRI-low irregularities (1-120 m wavelengths, sampled every 0.25 m)."""
    from track_fe.geometry.centroid_table import CentroidTable
    from track_fe.geometry.irregularities import synthetic_irregularities

    cfg = track_config_from_mapping({"geometry": {"include": "sharp_curves", "s_start": 100.0, "s_end": 200.0}})
    geo = cfg.build_geometry()
    if irregular:
        geo = geo.with_irregularities(synthetic_irregularities("ERRI-low", 0.0, 387.0, seed=3, scale=3.0))
    ranges = [(float(geo.s_rail(sd, 101.0)[0]), float(geo.s_rail(sd, 199.0)[0])) for sd in (0, 1)]
    table = CentroidTable(geo, ranges)
    rng = np.random.default_rng(1)
    for sd in (0, 1):
        s_rail = np.sort(rng.uniform(*ranges[sd], size=400))
        ref = np.asarray(geo.rail(sd, geo.s_from_rail(sd, s_rail), irregular=True).r_centroid_W)
        err = np.linalg.norm(table(sd, s_rail) - ref, axis=1)
        # kinks of the cant ramp at the segment junctions: ~ds x slope jump / 8 (module docstring); else ~1e-12
        assert err.max() < 1e-5 and np.median(err) < 1e-10, (err.max(), np.median(err))
        if irregular:  # the irregularities are really in the table (mm-level offsets from the design rail)
            design = np.asarray(geo.rail(sd, geo.s_from_rail(sd, s_rail), irregular=False).r_centroid_W)
            assert np.linalg.norm(ref - design, axis=1).max() > 1e-3


def test_unloaded_start_and_load_ramp_active_matches_full(straight):
    """Contact points with zero force place the active region (no load to read the extent from); a load ramp
    then gives the full-length result (the region covers the loads with its margins)."""
    cfg, full = straight
    act = TrackSimulation(cfg, IntegrationConfig(method="active", dt=DT, ahead=8.0, behind=8.0),
                          geometry=full.geometry, mesh=full.mesh, model=full.model)
    s, p, fw = _wheel(full, 1, 118.0)

    def at(t):
        return RailLoads([1], [s], [p], [fw * min(1.0, t / (20 * DT))])

    for sim in (full, act):
        sim.start(at(0.0))
        assert not np.any(sim.state.u)
        sim.step_to(30 * DT, at)
    assert act.state.hi - act.state.lo < full.model.n_dofs
    uf, ua = full.rail_state(1, s).u_W, act.rail_state(1, s).u_W
    assert np.abs(uf[2]) > 1e-4
    np.testing.assert_allclose(ua, uf, atol=5e-3 * np.abs(uf).max())
    empty = RailLoads.from_list([])
    with pytest.raises(ValueError, match="no contact point"):
        act.start(empty)
