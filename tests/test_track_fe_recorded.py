"""Realistic-loading track run (run_recorded) against independent checks:

* the EN 1991-2 moving loads expressed as a LoadHistory reproduce run_simplified's rail displacements to
  round-off (two independent load paths: wheel_loads + sparse_rail_loads in run_simplified, contact points +
  equation 20 + interpolation in run_recorded), for both integration methods;
* the same history gives bit-for-bit the same result;
* linear interpolation between samples: a load moving at constant speed with constant force sampled at 2 dt gives
  the result of the same load sampled at dt (the interpolation is exact for it), and LoadHistory.at against the
  closed-form linear values, with slots switching on/off;
* bad input fails before anything is written.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from railcore.strict import ConfigError
from track_fe.analyses.recorded import history_from_simplified, run_recorded
from track_fe.analyses.simplified import SimplifiedConfig, run_simplified
from track_fe.config import track_config_from_mapping
from track_fe.dynamics.integration import IntegrationConfig
from track_fe.loads.load_history import LoadHistory
from track_fe.loads.simulation import TrackSimulation

DT = 4e-3


@pytest.fixture(scope="module")
def window():
    return track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 100.0, "s_end": 130.0}})


@pytest.mark.parametrize("method", ["full", "active"])
def test_recorded_reproduces_simplified(window, tmp_path, method):
    track = dataclasses.replace(window, integration=IntegrationConfig(method=method, dt=DT))
    scfg = SimplifiedConfig(dt=DT, observation_points=(105.0, 124.0), vtk=False)
    paths = run_simplified(track, scfg, tmp_path / "simplified", progress=False)
    hist = history_from_simplified(track, scfg)
    res = run_recorded(track, hist, tmp_path / "recorded", observation_points=scfg.observation_points,
                       progress=False, vtk_interval=0.1, vtk_window=1.0)
    ref = np.genfromtxt(paths["displacements_csv"], delimiter=",", names=True)
    got = np.genfromtxt(res.paths["displacements_csv"], delimiter=",", names=True)
    assert got.size == ref.size and got.size > 50
    np.testing.assert_array_equal(got["t"], ref["t"])
    names = [n for n in ref.dtype.names if n not in ("t", "s_car")]
    assert set(names) == set(got.dtype.names) - {"t"}
    peak = max(np.abs(ref[n]).max() for n in names)
    assert 2e-4 < peak < 2e-3
    for n in names:
        np.testing.assert_allclose(got[n], ref[n], rtol=0, atol=1e-9 * peak)
    # in memory as well (the CSV keeps 9 digits)
    i = list(res.observation_points).index(124.0)
    np.testing.assert_allclose(res.obs_vertical[:, i, 0], ref["left_vertical_124"], rtol=0, atol=1e-8 * peak)
    # the net vertical force is the car's weight
    f = np.genfromtxt(res.paths["forces_csv"], delimiter=",", names=True)
    np.testing.assert_allclose(f["net_vertical"], -8 * scfg.wheel_load, rtol=1e-12)
    # under the wheels: a wheel deflection of the order of 0.5 mm, wheels tracked along the rails
    assert res.wheel.size == 8
    assert np.all((res.wheel_vertical < -2e-4) & (res.wheel_vertical > -1.5e-3))
    np.testing.assert_allclose(np.diff(res.wheel_s_rail[:, 0]), scfg.speed * DT, rtol=1e-6)
    # every 0.1 s = 25 steps
    assert len(list((tmp_path / "recorded" / "vtk").glob("*.vtu"))) == (res.t.size - 1) // 25 + 1
    # vtk_window = 1 m: each frame holds the rail nodes from 1 m behind the rearmost to 1 m ahead of the foremost
    # loaded point (the nodes inside that window: the outermost within one node spacing of its ends; the mesh
    # ends clip it)
    import re

    import meshio

    mesh = TrackSimulation(track).mesh
    node_s = mesh.node_s[mesh.rail_nodes(0)]
    pvd = res.paths["pvd"].read_text()
    for t_f, name in re.findall(r'timestep="([^"]+)".*?file="([^"]+)"', pvd):
        pts = meshio.read(res.paths["pvd"].parent / name).points
        left = pts[: pts.shape[0] // 2].astype(float)
        idx = [int(np.argmin(np.linalg.norm(mesh.nodes_W[mesh.rail_nodes(0)] - p, axis=1))) for p in left]
        ld = hist.at(float(t_f))
        s_on = ld.s_rail[ld.active]
        lo, hi = max(node_s[0], s_on.min() - 1.0), min(node_s[-1], s_on.max() + 1.0)
        assert lo - 1e-9 <= node_s[idx[0]] < lo + 0.31 and hi - 0.31 < node_s[idx[-1]] <= hi + 1e-9, t_f
        assert len(idx) < node_s.size
    for key in ("wheel_displacements_csv", "displacements_png", "forces_png", "summary_json", "pvd"):
        assert res.paths[key].stat().st_size > 0


def test_recorded_is_deterministic(window, tmp_path):
    track = dataclasses.replace(window, integration=IntegrationConfig(method="active", dt=DT))
    hist = history_from_simplified(track, SimplifiedConfig(dt=DT))
    # a dynamic part, like a recorded history (+-20 % at 40 Hz)
    mod = 1 + 0.2 * np.sin(2 * np.pi * 40.0 * hist.t[:, None, None] + np.arange(8)[None, :, None])
    hist = dataclasses.replace(hist, f_W=hist.f_W * mod)
    a = run_recorded(track, hist, None, observation_points=(115.0,), progress=False)
    sim = TrackSimulation(track)
    run_recorded(track, dataclasses.replace(hist, f_W=0.5 * hist.f_W), None, progress=False, sim=sim)
    b = run_recorded(track, hist, None, observation_points=(115.0,), progress=False, sim=sim)  # a restarted sim
    for name in ("t", "obs_vertical", "obs_lateral", "wheel_s_rail", "wheel_vertical", "wheel_lateral"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert not a.paths


def test_interpolation_between_samples_is_exact_for_uniform_motion(window):
    sim = TrackSimulation(window, IntegrationConfig(method="full", dt=2e-3))
    geo = sim.geometry
    speed = 20.0

    def history(dt_s, n):
        t = dt_s * np.arange(n + 1)
        s_rail = np.stack([106.0 + speed * t, 106.0 + speed * t], axis=1)  # rail arc lengths, both rails
        p = np.zeros((t.size, 2, 3))
        for sd in (0, 1):
            p[:, sd] = sim.centroid(sd, s_rail[:, sd])
        f = np.broadcast_to(np.array([0.0, 3.0e3, -6.0e4]), (t.size, 2, 3))
        return LoadHistory(t, np.array([0, 1]), s_rail, p, f, np.ones((t.size, 2), bool))

    fine = run_recorded(window, history(2e-3, 100), None, observation_points=(108.0,), progress=False, sim=sim)
    coarse = run_recorded(window, history(4e-3, 50), None, observation_points=(108.0,), progress=False, sim=sim)
    assert fine.t.size == coarse.t.size == 101
    peak = np.abs(fine.obs_vertical).max()
    assert peak > 1e-4
    # the interpolated contact point lies on the chord between samples (8 cm apart, R = 300 m straight here):
    # the lever arm changes by < 1e-9 m, far below the displacement scale
    np.testing.assert_allclose(coarse.obs_vertical, fine.obs_vertical, rtol=0, atol=1e-9 * peak)
    np.testing.assert_allclose(coarse.obs_lateral, fine.obs_lateral, rtol=0, atol=1e-9 * peak)
    assert geo is sim.geometry


def test_load_history_at_linear_and_switching():
    t = np.array([0.0, 0.01, 0.02])
    s = np.array([[10.0, 20.0], [10.5, 20.5], [11.0, 21.0]])
    p = np.arange(18, dtype=float).reshape(3, 2, 3)
    f = np.arange(18, dtype=float).reshape(3, 2, 3) * 100.0
    active = np.array([[True, True], [True, False], [True, True]])
    h = LoadHistory(t, np.array([0, 1]), s, p, f, active)
    mid = h.at(0.0025)
    w = 0.25
    np.testing.assert_allclose(mid.s_rail[0], (1 - w) * s[0, 0] + w * s[1, 0])
    np.testing.assert_allclose(mid.p_contact_W[0], (1 - w) * p[0, 0] + w * p[1, 0])
    np.testing.assert_allclose(mid.f_W[0], (1 - w) * f[0, 0] + w * f[1, 0])
    # slot 1 switches off: it keeps the active sample's position, its force ramps to zero
    np.testing.assert_allclose(mid.s_rail[1], s[0, 1])
    np.testing.assert_allclose(mid.f_W[1], (1 - w) * f[0, 1])
    assert mid.active.all()
    exact = h.at(0.01)
    assert np.array_equal(exact.f_W, f[1]) and np.array_equal(exact.active, active[1])
    late = h.at(0.0175)
    np.testing.assert_allclose(late.f_W[1], 0.75 * f[2, 1])
    with pytest.raises(ValueError, match="outside"):
        h.at(0.03)
    # zero-order hold: the sample at the start of the interval, the last one at the end
    assert np.array_equal(h.at(0.0175, "hold").f_W, f[1]) and np.array_equal(h.at(0.02, "hold").f_W, f[2])
    assert np.array_equal(h.at(0.0, "hold").s_rail, s[0])
    with pytest.raises(ValueError, match="interpolation"):
        h.at(0.01, "cubic")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(1e-4, 1.0), min_size=2, max_size=6), st.floats(0.0, 1.0), st.integers(0, 2**31 - 1))
def test_load_history_at_is_linear_between_samples(steps, frac, seed):
    """For slots active at both ends, every field is the linear blend of the two samples; at sample times the
    sample itself, bit for bit."""
    t = np.concatenate([[0.0], np.cumsum(steps)])
    rng = np.random.default_rng(seed)
    m, k = t.size, 3
    h = LoadHistory(t, rng.integers(0, 2, k), rng.normal(size=(m, k)) * 100, rng.normal(size=(m, k, 3)),
                    rng.normal(size=(m, k, 3)) * 1e4, np.ones((m, k), bool))
    j = int(rng.integers(0, m - 1))
    tq = t[j] + frac * (t[j + 1] - t[j])
    got = h.at(tq)
    w = (tq - t[j]) / (t[j + 1] - t[j])
    for name in ("s_rail", "p_contact_W", "f_W"):
        a, b = getattr(h, name)[j], getattr(h, name)[j + 1]
        np.testing.assert_allclose(getattr(got, name), (1 - w) * a + w * b, rtol=1e-12, atol=1e-9)
    for i in range(m):
        assert np.array_equal(h.at(t[i]).f_W, h.f_W[i]) and np.array_equal(h.at(t[i]).s_rail, h.s_rail[i])


def test_load_history_validation_and_roundtrip(tmp_path):
    t = np.array([0.0, 0.01])
    ok = dict(t=t, side=np.array([0]), s_rail=np.zeros((2, 1)), p_contact_W=np.zeros((2, 1, 3)),
              f_W=np.zeros((2, 1, 3)), active=np.ones((2, 1), bool))
    h = LoadHistory(**ok)
    assert h.side.shape == (2, 1)
    with pytest.raises(ConfigError, match="f_W has shape"):
        LoadHistory(**{**ok, "f_W": np.zeros((2, 2, 3))})
    with pytest.raises(ConfigError, match="strictly increasing"):
        LoadHistory(**{**ok, "t": np.array([0.0, 0.0])})
    with pytest.raises(ConfigError, match="NaN"):
        LoadHistory(**{**ok, "s_rail": np.array([[0.0], [np.nan]])})
    with pytest.raises(ConfigError, match="side"):
        LoadHistory(**{**ok, "side": np.array([3])})
    assert np.array_equal(h.between(0.005, 1.0).t, [0.01])
    with pytest.raises(ConfigError, match="no sample"):
        h.between(0.2, 0.3)
    back = LoadHistory.load(h.save(tmp_path / "h.npz"))
    for name in ("t", "side", "s_rail", "p_contact_W", "f_W", "active", "wheel"):
        assert np.array_equal(getattr(back, name), getattr(h, name))
    with pytest.raises(ConfigError, match="does not exist"):
        LoadHistory.load(tmp_path / "missing.npz")


def test_bad_input_fails_before_writing(window, tmp_path):
    track = dataclasses.replace(window, integration=IntegrationConfig(method="full", dt=DT))
    hist = history_from_simplified(track, SimplifiedConfig(dt=DT))
    sim = TrackSimulation(track)
    off = dataclasses.replace(hist, s_rail=hist.s_rail + 50.0)
    with pytest.raises(ConfigError, match="off the meshed"):
        run_recorded(track, off, tmp_path / "a", progress=False, sim=sim)
    with pytest.raises(ConfigError, match="observation_points"):
        run_recorded(track, hist, tmp_path / "b", observation_points=(500.0,), progress=False, sim=sim)
    both = dataclasses.replace(hist, wheel=np.zeros(8, np.int64))
    with pytest.raises(ConfigError, match="both rails"):
        run_recorded(track, both, tmp_path / "c", progress=False, sim=sim)
    with pytest.raises(ConfigError, match="less than one track step"):
        run_recorded(track, dataclasses.replace(hist, t=hist.t * 1e-3), tmp_path / "d", progress=False, sim=sim)
    assert not any((tmp_path / x).exists() for x in "abcd")


def test_macro_steps_with_restore_replay_the_offline_run_bitwise():
    """What the co-simulation does with the track: macro steps of several track steps through ``step_to``,
    each tried first with other loads (an implicit iteration), restored, and repeated with the history; the end
    state equals run_recorded's bit for bit (the contract of issue 5: replayed loads reproduce the offline run)."""
    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 100.0, "s_end": 150.0},
                                       "integration": {"method": "active", "dt": 4e-3, "ahead": 5.0,
                                                       "behind": 5.0, "jump": 0.6}})
    hist = history_from_simplified(track, SimplifiedConfig(dt=8e-3))  # samples every 8 ms: interpolated at 4 ms
    offline = TrackSimulation(track)
    run_recorded(track, hist, None, observation_points=(125.0,), progress=False, sim=offline)
    sim = TrackSimulation(track)
    sim.start(hist.sample(0), t0=float(hist.t[0]))
    n_total = offline.n_steps
    t_end = hist.t[0]
    for k in range(5, n_total + 5, 5):
        k = min(k, n_total)
        t_end = hist.t[0] + k * sim.dt
        cp = sim.checkpoint()
        sim.step_to(t_end, lambda t: hist.at(max(hist.t[0], t - 5e-3)))  # a wrong guess of the loads
        sim.restore(cp)
        sim.step_to(t_end, hist.at)
        if k == n_total:
            break
    assert sim.n_steps == offline.n_steps and sim.info["moves"] == offline.info["moves"] > 1
    assert np.array_equal(sim.state.u_r, offline.state.u_r) and np.array_equal(sim.state.v_r, offline.state.v_r)
    assert np.array_equal(sim.observe([125.0])["u_W"], offline.observe([125.0])["u_W"])


@pytest.mark.slow
def test_recorded_reproduces_simplified_on_suburban_short(tmp_path):
    """The cross-check on the whole suburban-short scenario (450 m, active region, [simplified] dt)."""
    from pathlib import Path

    from track_fe.analyses.simplified import load_simplified_config
    from track_fe.config import load_track_config

    path = Path(__file__).resolve().parents[1] / "scenarios" / "suburban-short.toml"
    track = load_track_config(path)
    scfg = dataclasses.replace(load_simplified_config(path), vtk=False)
    track = dataclasses.replace(track, integration=dataclasses.replace(track.integration, dt=scfg.dt,
                                                                       solver=scfg.solver))
    paths = run_simplified(track, scfg, tmp_path / "simplified", progress=False)
    res = run_recorded(track, history_from_simplified(track, scfg), tmp_path / "recorded",
                       observation_points=scfg.observation_points, progress=False)
    ref = np.genfromtxt(paths["displacements_csv"], delimiter=",", names=True)
    got = np.genfromtxt(res.paths["displacements_csv"], delimiter=",", names=True)
    names = [n for n in ref.dtype.names if n not in ("t", "s_car")]
    peak = max(np.abs(ref[n]).max() for n in names)
    assert peak > 1e-4
    for n in names:
        np.testing.assert_allclose(got[n], ref[n], rtol=0, atol=1e-9 * peak)
