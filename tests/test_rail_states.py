"""region_io.rail_states (equation 10 at many points of both rails, u and v in one pass; compiled kernel of
track_fe.dynamics._shape_nb or its numpy path) against the per-side, per-vector region_io.rail_displacement it replaces:
active-region states with random values (points inside the region, in the condensed buffers beyond it, off the
meshed rail), full-length states, and TrackSimulation.rail_state / observe. Run in both numba modes
(RAILCOSIM_NUMBA=0 skips the compiled cases)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from track_fe.dynamics import _shape_nb
from track_fe.dynamics.active_region import ActiveRegionIntegrator
from track_fe.dynamics.newmark import NewmarkState
from track_fe.dynamics.region_io import ActiveState, rail_displacement, rail_states, sparse_rail_loads

ROOT = Path(__file__).resolve().parents[1]
MODES = [False] + ([True] if _shape_nb.AVAILABLE else [])


@pytest.fixture(scope="module")
def model():
    from track_fe.config import load_track_config
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import build_model

    cfg = load_track_config(ROOT / "scenarios" / "suburban-short.toml")
    cfg = dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=300.0, s_end=380.0))
    return build_model(build_mesh(cfg.structure, cfg.build_geometry()))


@pytest.fixture(scope="module")
def region_state(model):
    rng = np.random.default_rng(11)
    ar = ActiveRegionIntegrator(model, 1e-4, ahead=8.0, behind=8.0, condense=20.0)
    sides, s = np.array([0, 1]), np.array([335.0, 335.3])
    load = sparse_rail_loads(model, sides, s, np.array([[0, 1e3, -5e4]] * 2), np.zeros((2, 3)))
    st = ar.initial_state(load, static=False)
    m = st.hi - st.lo
    st = ActiveState(0.0, st.lo, st.hi, st.n, rng.normal(size=m) * 1e-6, rng.normal(size=m) * 1e-3,
                     rng.normal(size=m), st.f_r, load, st.buffers)
    assert st.buffers, "the test wants condensed buffers next to the region"
    return st


def _reference(model, side, s, state, which):
    """The replaced path: rail_displacement per side and vector on the on-rail points, zero elsewhere."""
    out = np.zeros((len(which), s.size, 6))
    for k in (0, 1):
        sel = np.flatnonzero((side == k) & model.on_rail(k, s))
        for i, w in enumerate(which):
            if sel.size:
                u, th = rail_displacement(model, k, s[sel], state, w)
                out[i, sel, :3], out[i, sel, 3:] = u, th
    return out


def _close(a, b, rtol=1e-12):
    scale = max(np.max(np.abs(b)), 1e-300)
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=0, atol=rtol * scale)


def _points(rng, model, lo, hi, m):
    s = rng.uniform(lo, hi, m)
    return rng.integers(0, 2, m), s


@pytest.mark.parametrize("fast", MODES)
@pytest.mark.parametrize("which", [("u",), ("u", "v"), ("v", "a")])
def test_inside_region_equals_per_side_path(model, region_state, fast, which):
    rng = np.random.default_rng(1)
    side, s = _points(rng, model, 331.0, 339.0, 88)  # the wheels' and stations' case: all inside the region
    ref = _reference(model, side, s, region_state, which)
    got = rail_states(model, side, s, region_state, which, fast=fast)
    assert np.max(np.abs(ref)) > 0
    _close(got, ref)
    if not fast:  # the numpy path is the replaced arithmetic on one batch: equal bit for bit
        np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("fast", MODES)
def test_buffers_and_off_rail(model, region_state, fast):
    rng = np.random.default_rng(2)
    side, s = _points(rng, model, 290.0, 390.0, 60)  # beyond the region (buffers, rest) and beyond the mesh
    s[:3] = [250.0, 420.0, 335.0]
    ref = _reference(model, side, s, region_state, ("u", "v"))
    got = rail_states(model, side, s, region_state, ("u", "v"), fast=fast)
    assert np.any(ref[:, 2:] != 0) and not np.any(got[:, :2])
    _close(got, ref)


@pytest.mark.parametrize("fast", MODES)
def test_full_state(model, fast):
    rng = np.random.default_rng(3)
    n = model.K.shape[0]
    st = NewmarkState(0.0, rng.normal(size=n) * 1e-6, rng.normal(size=n) * 1e-3, np.zeros(n))
    side, s = _points(rng, model, 299.0, 381.0, 40)
    ref = _reference(model, side, s, st, ("u", "v"))
    _close(rail_states(model, side, s, st, ("u", "v"), fast=fast), ref)


@pytest.mark.skipif(not _shape_nb.AVAILABLE, reason="numba not available")
def test_batch_independent_compiled(model, region_state):
    """A point's compiled result does not depend on the other points of the call (bit for bit)."""
    rng = np.random.default_rng(4)
    side, s = _points(rng, model, 331.0, 339.0, 30)
    all_ = rail_states(model, side, s, region_state, ("u", "v"), fast=True)
    for i in (0, 7, 29):
        one = rail_states(model, side[i:i + 1], s[i:i + 1], region_state, ("u", "v"), fast=True)
        np.testing.assert_array_equal(one[:, 0], all_[:, i])


def test_compiled_requested_without_numba(model, region_state):
    if _shape_nb.AVAILABLE:
        pytest.skip("numba available")
    with pytest.raises(RuntimeError):
        rail_states(model, np.array([0]), np.array([335.0]), region_state, fast=True)


def test_simulation_readers(region_state):
    """TrackSimulation.rail_state / rail_displacement / observe on the one-pass path equal the per-side path."""
    from track_fe.config import load_track_config
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.simulation import TrackSimulation, vertical_lateral

    cfg = load_track_config(ROOT / "scenarios" / "suburban-short.toml")
    cfg = dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=300.0, s_end=380.0))
    obs = [333.0, 336.5]
    sim = TrackSimulation(cfg, IntegrationConfig(method="active", dt=1e-4, ahead=8.0, behind=8.0, condense=20.0),
                          observation_points=obs)
    rng = np.random.default_rng(5)
    n = sim.model.K.shape[0]
    st = NewmarkState(0.0, rng.normal(size=n) * 1e-6, rng.normal(size=n) * 1e-3, np.zeros(n))
    sim.set_state(st)
    side, s = _points(rng, sim.model, 301.0, 379.0, 20)
    r = sim.rail_state(side, s)
    ref = _reference(sim.model, side, s, st, ("u", "v"))
    got = np.stack([np.concatenate([r.u_W, r.theta_W], 1), np.concatenate([r.v_W, r.omega_W], 1)])
    _close(got, ref)
    r1 = sim.rail_state(1, float(s[0]))
    _close(np.concatenate([r1.u_W, r1.theta_W]), _reference(sim.model, np.array([1]), s[:1], st, ("u",))[0, 0])
    u, th = sim.rail_displacement(side, s)
    _close(np.concatenate([u, th], 1), ref[0])
    ob = sim.observe()
    s_rail, xi = sim._observation_setup(np.array(obs))
    uo = np.stack([_reference(sim.model, np.full(2, k), s_rail[k], st, ("u",))[0, :, :3] for k in (0, 1)])
    _close(ob["u_W"], uo.transpose(1, 0, 2))
    vert, lat = vertical_lateral(ob["u_W"].transpose(1, 0, 2), xi)
    np.testing.assert_array_equal(ob["vertical"], vert.T)
    np.testing.assert_array_equal(ob["lateral"], lat.T)
    with pytest.raises(ValueError):
        sim.rail_state(2, 335.0)


@pytest.mark.skipif(not _shape_nb.AVAILABLE, reason="numba not available")
def test_point_dampers_compiled_equals_numpy(model):
    """point_dampers: the compiled equation-22 kernel for W (both rails in one pass) equals the world shape-matrix
    path to round-off; keys, DOFs and C identical."""
    from track_fe.dynamics.contact_damping import point_dampers

    rng = np.random.default_rng(6)
    c = 9
    side, s = rng.integers(0, 2, c), rng.uniform(301.0, 379.0, c)
    s[0] = 335.0  # a point on a node (xi = 0 or 1 of the neighbours)
    arm = rng.normal(size=(c, 3)) * 0.05
    C = rng.normal(size=(c, 3, 3)) * 1e5
    ref = point_dampers(model, side, s, arm, C, fast=False)
    got = point_dampers(model, side, s, arm, C, fast=True)
    np.testing.assert_array_equal(got.key, ref.key)
    np.testing.assert_array_equal(got.dofs, ref.dofs)
    np.testing.assert_array_equal(got.C, ref.C)
    assert got.key.dtype == ref.key.dtype and got.dofs.dtype == ref.dofs.dtype
    _close(got.W, ref.W)
    one = point_dampers(model, side[3:4], s[3:4], arm[3:4], C[3:4], fast=True)
    np.testing.assert_array_equal(one.W[0], got.W[3])  # batch-independent


def test_point_dampers_compiled_requested_without_numba(model):
    from track_fe.dynamics.contact_damping import point_dampers

    if _shape_nb.AVAILABLE:
        pytest.skip("numba available")
    with pytest.raises(RuntimeError):
        point_dampers(model, np.array([0]), np.array([335.0]), np.zeros((1, 3)), np.eye(3)[None], fast=True)
