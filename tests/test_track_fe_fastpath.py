"""The per-step fast paths of the track (issue 6 performance) against the straightforward evaluations they replace:

* equation 10 / 22 without the shape matrix (track_fe.elements.shape.point_state / point_loads) = section_state /
  nodal_loads (the (6,12) world-frame shape matrix) to round-off, and exact transposes (virtual work);
* locate_points (both rails in one pass) = TrackModel.locate + on_rail, exactly;
* sparse_rail_loads = the per-side assembly with nodal_loads; the active region's bincount load = np.add.at, bits;
* run_recorded's rail reader (fixed observation rows + moving wheels, one gather) = TrackSimulation.rail_displacement
  + vertical_lateral, for a full state and for an active state with observers in the condensed buffers and beyond;
* LoadHistory.at's all-active branch = the general rule x0 + w (x1 - x0), bit for bit.
"""

import dataclasses

import numpy as np
import pytest

from track_fe.analyses.recorded import _RailReader
from track_fe.config import track_config_from_mapping
from track_fe.dynamics.integration import IntegrationConfig
from track_fe.dynamics.region_io import SparseLoad, locate_points, sparse_rail_loads
from track_fe.elements.shape import nodal_loads, point_loads, point_state, section_state
from track_fe.loads.load_history import LoadHistory
from track_fe.loads.rail_loads import RailLoads
from track_fe.loads.simulation import TrackSimulation, vertical_lateral


def _rotations(m, rng):
    q, _ = np.linalg.qr(rng.normal(size=(m, 3, 3)))
    return q * np.sign(np.linalg.det(q))[:, None, None]


@pytest.mark.parametrize("m", [1, 3, 8])
def test_point_state_and_loads_equal_the_shape_matrix_form(m):
    rng = np.random.default_rng(m)
    xi, L, A = rng.uniform(-0.1, 1.1, m), rng.uniform(0.2, 0.4, m), _rotations(m, rng)
    q = rng.normal(size=(m, 12)) * np.tile([1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4], 2)
    f, n = rng.normal(size=(m, 3)) * 1e5, rng.normal(size=(m, 3)) * 1e3
    ref = np.concatenate(section_state(xi, L, A, q[:, :6], q[:, 6:]), axis=1)
    got = point_state(xi, L, A, q)
    assert np.abs(got - ref).max() <= 1e-14 * np.abs(ref).max()
    ref_l = nodal_loads(xi, L, A, f, n)
    got_l = point_loads(xi, L, A, f, n)
    assert np.abs(got_l - ref_l).max() <= 1e-14 * np.abs(ref_l).max()
    # exact transposes: q . loads = u . f + theta . n (virtual work)
    np.testing.assert_allclose(np.sum(q * got_l, axis=1), np.sum(got[:, :3] * f + got[:, 3:] * n, axis=1),
                               rtol=1e-12)
    # a scalar length broadcasts
    np.testing.assert_allclose(point_state(xi, 0.3, A, q), np.concatenate(section_state(xi, 0.3, A, q[:, :6],
                                                                                        q[:, 6:]), axis=1),
                               rtol=0, atol=1e-14 * np.abs(ref).max())
    assert point_state(np.zeros(0), 0.3, np.zeros((0, 3, 3)), np.zeros((0, 12))).shape == (0, 6)


@pytest.fixture(scope="module")
def curve():
    """A window of the case-study R = 300 m curve (100 mm cant): rotated element frames."""
    cfg = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 950.0, "s_end": 1000.0}})
    icfg = IntegrationConfig(method="active", dt=1e-3, ahead=4.0, behind=4.0, condense=8.0, jump=0.6)
    return TrackSimulation(cfg, icfg)


def test_locate_points_equals_locate_and_on_rail(curve):
    model = curve.model
    rng = np.random.default_rng(3)
    s = np.r_[rng.uniform(945.0, 1005.0, 40), model.mesh.rail_s_i[0, :5], model.mesh.rail_s_j[1, -3:]]
    side = rng.integers(0, 2, s.size)
    e, xi, on = locate_points(model, side, s)
    for sd in (0, 1):
        m = side == sd
        e_ref, xi_ref = model.locate(sd, s[m])
        assert np.array_equal(e[m], e_ref) and np.array_equal(xi[m], xi_ref)
        assert np.array_equal(on[m], model.on_rail(sd, s[m]))
    assert (~on).any() and on.any()


def test_sparse_rail_loads_equals_the_per_side_assembly(curve):
    model = curve.model
    rng = np.random.default_rng(4)
    m = 9
    side = np.tile([0, 1], 5)[:m]
    s = rng.uniform(960.0, 990.0, m)
    s[3] = 2000.0  # off the rail: ignored
    f, n = rng.normal(size=(m, 3)) * 1e5, rng.normal(size=(m, 3)) * 1e3
    got = np.zeros(model.n_dofs)
    L = sparse_rail_loads(model, side, s, f, n)
    np.add.at(got, L.dofs, L.values)
    ref = np.zeros(model.n_dofs)
    for sd in (0, 1):
        sel = np.flatnonzero((side == sd) & model.on_rail(sd, s))
        e, xi = model.locate(sd, s[sel])
        q = nodal_loads(xi, model.mesh.rail_L[sd, e], model.mesh.rail_A_e_W[sd, e], f[sel], n[sel])
        d = model.rail_dofs[sd, e]
        np.add.at(ref, d[d >= 0], q[d >= 0])
    assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()


def test_region_load_bincount_equals_add_at_bitwise(curve):
    impl = curve.integrator.impl
    rng = np.random.default_rng(5)
    d = rng.integers(100, 400, 96)  # repeated DOFs add up
    v = rng.normal(size=96) * 1e5
    ref = np.zeros(500 - 50)
    np.add.at(ref, d - 50, v)
    assert impl._region_load(SparseLoad(d, v), 50, 500).tobytes() == ref.tobytes()
    with pytest.raises(ValueError, match="outside"):
        impl._region_load(SparseLoad(d, v), 150, 500)


def _loads(sim, s_car, f_scale=1.0):
    """Two axles (1.3 m either side of s_car, m), contact points 20 mm above the centroid (a moment arm)."""
    side, s = np.tile([0, 1], 2), np.repeat(s_car + np.array([1.3, -1.3]), 2)
    p = sim.centroid(side, s) + np.array([0.0, 0.0, 0.02])
    return RailLoads(side, s, p, np.tile([0.0, 2e4, -8e4], (4, 1)) * f_scale)


def test_rail_reader_equals_rail_displacement_and_vertical_lateral(curve):
    sim = curve
    obs = np.array([975.0, 985.0, 998.0])  # in the region, in the condensed buffer ahead, beyond it
    s_rail, xi = sim._observation_setup(obs)
    reader = _RailReader(sim.model, np.repeat([0, 1], obs.size), s_rail.ravel(), xi.reshape(-1, 3))
    sim.start(_loads(sim, 975.0))
    for k in range(1, 6):
        sim.step(_loads(sim, 975.0 + 0.05 * k, 1.0 + 0.1 * k))
    st = sim.state
    d_obs = sim.model.rail_dofs[0, sim.model.locate(0, s_rail[0])[0], 0]
    in_buf = [any(b.o_lo <= d < b.o_hi for b in st.buffers) for d in d_obs]
    assert st.lo <= d_obs[0] < st.hi and in_buf == [False, True, False] and d_obs[2] >= st.hi
    side = np.array([0, 1, 1])
    s_w = np.array([975.3, 976.1, 2000.0])  # the last one off the rail: reads zero
    (v_o, l_o), (v_w, l_w) = reader(st, side, s_w)
    u = sim.rail_displacement(np.repeat([0, 1], obs.size), s_rail.ravel())[0]
    v_ref, l_ref = vertical_lateral(u, xi.reshape(-1, 3))
    peak = np.abs(u).max()
    assert 1e-5 < peak < 1e-2 and np.abs(v_ref[1]) > 1e-7 * peak and v_ref[2] == 0.0  # buffer: condensed field
    np.testing.assert_allclose(v_o, v_ref, rtol=0, atol=1e-13 * peak)
    np.testing.assert_allclose(l_o, l_ref, rtol=0, atol=1e-13 * peak)
    u_w = sim.rail_displacement(side, s_w)[0]
    e = np.array([sim.model.locate(sd, s)[0] for sd, s in zip(side, s_w)])
    vw_ref, lw_ref = vertical_lateral(u_w, sim.mesh.rail_A_e_W[side, e][:, :, 0])
    np.testing.assert_allclose(v_w, vw_ref, rtol=0, atol=1e-13 * peak)
    np.testing.assert_allclose(l_w, lw_ref, rtol=0, atol=1e-13 * peak)
    assert v_w[2] == 0.0 and l_w[2] == 0.0
    # a full-length state through the same reader
    from track_fe.dynamics.newmark import NewmarkState

    full = NewmarkState(st.t, st.u, st.v, st.a)
    (v_f, l_f), (vw_f, lw_f) = reader(full, side, s_w)
    np.testing.assert_allclose(v_f, v_o, rtol=0, atol=1e-15 * peak)
    np.testing.assert_allclose(lw_f, l_w, rtol=0, atol=1e-15 * peak)


def test_load_history_all_active_branch_is_the_general_rule_bitwise():
    rng = np.random.default_rng(6)
    m, k = 5, 4
    t = np.cumsum(rng.uniform(1e-3, 2e-3, m))
    h = LoadHistory(t, np.tile([0, 1], 2), rng.normal(size=(m, k)) * 100, rng.normal(size=(m, k, 3)),
                    rng.normal(size=(m, k, 3)) * 1e4, np.ones((m, k), bool))
    # the same history with one slot inactive at the last sample only: intervals 0-2 still all active
    act = np.ones((m, k), bool)
    act[-1, 2] = False
    g = dataclasses.replace(h, active=act)
    for j in range(m - 2):
        tq = t[j] + 0.37 * (t[j + 1] - t[j])
        a, b = h.at(tq), g.at(tq)
        w = (tq - t[j]) / (t[j + 1] - t[j])
        for name in ("s_rail", "p_contact_W", "f_W"):
            x0, x1 = getattr(h, name)[j], getattr(h, name)[j + 1]
            assert getattr(a, name).tobytes() == (x0 + w * (x1 - x0)).tobytes(), name
            assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
        assert np.array_equal(a.side, b.side) and a.active.all()
    # the mixed interval takes the general rule: slot 2 keeps its last active position, its force ramps down
    tq = t[-2] + 0.5 * (t[-1] - t[-2])
    b = g.at(tq)
    assert b.s_rail[2] == h.s_rail[-2, 2] and np.allclose(b.f_W[2], 0.5 * h.f_W[-2, 2])


def test_region_condensation_equals_condense_side(curve):
    """The active region's condensation (sparse Schur product) = track_fe.dynamics.condensation.condense_side."""
    from track_fe.dynamics.condensation import condense_side, condense_sparse

    K = curve.model.K
    n = K.shape[0]
    lo, hi = n // 3, n // 2
    for o_lo, o_hi in ((lo - 600, lo), (hi, hi + 600), (lo, lo)):
        a, b = condense_sparse(K, o_lo, o_hi, lo, hi, "auto"), condense_side(K, o_lo, o_hi, lo, hi, "auto")
        assert np.array_equal(a.cols, b.cols) and a.S.shape == b.S.shape and a.X.shape == b.X.shape
        if b.S.size:
            assert np.abs(a.S - b.S).max() <= 1e-12 * np.abs(b.S).max()
            assert np.array_equal(a.X, b.X)


@pytest.mark.parametrize("chunk", [50, 2048])
def test_lazy_centroid_table_equals_the_whole_table_bitwise(chunk):
    """CentroidTable fills its grid chunk by chunk where it is read; the values (and so the interpolation) are
    those of the whole grid evaluated at once, bit for bit, also for stencils across chunk boundaries."""
    from track_fe.geometry.centroid_table import CentroidTable

    class Small(CentroidTable):
        CHUNK = chunk

    cfg = track_config_from_mapping({"geometry": {"include": "sharp_curves", "s_start": 100.0, "s_end": 130.0}})
    geo = cfg.build_geometry()
    ranges = [(float(geo.s_rail(sd, 101.0)[0]), float(geo.s_rail(sd, 129.0)[0])) for sd in (0, 1)]
    table = Small(geo, ranges)
    rng = np.random.default_rng(7)
    s = np.r_[rng.uniform(ranges[0][0], ranges[0][1], 30), ranges[0][0] + chunk * table.ds * np.arange(1, 4)]
    side = np.zeros(s.size, np.int64)
    got = table(side, s)
    assert 0 < table._built.sum() < table._built.size or chunk == 2048
    # the whole grid at once (the eager construction)
    whole = []
    for sd in (0, 1):
        n = table._sizes[sd]
        grid = np.minimum(table.s0[sd] + table.ds * np.arange(n), table._hi_g[sd])
        whole.append(np.asarray(geo.rail(sd, geo.s_from_rail(sd, grid), irregular=True).r_centroid_W))
    table._build_chunks(np.arange(table._built.size))
    assert table._r.tobytes() == np.concatenate(whole).tobytes()
    assert table(side, s).tobytes() == got.tobytes()
    side1 = np.ones(5, np.int64)
    s1 = np.linspace(ranges[1][0], ranges[1][1], 5)
    fresh = Small(geo, ranges)
    assert fresh(side1, s1).tobytes() == table(side1, s1).tobytes()


@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_load_history_at_many_equals_at_bitwise(interpolation):
    """The vectorized interpolation run_recorded uses equals LoadHistory.at row by row, bit for bit: slots
    switching on and off, times at and between samples, the ends."""
    rng = np.random.default_rng(8)
    m, k = 7, 5
    t = np.cumsum(rng.uniform(1e-3, 2e-3, m))
    act = rng.uniform(size=(m, k)) > 0.3
    act[2] = True
    h = LoadHistory(t, rng.integers(0, 2, (m, k)), rng.normal(size=(m, k)) * 100, rng.normal(size=(m, k, 3)),
                    rng.normal(size=(m, k, 3)) * 1e4, act)
    times = np.sort(np.r_[t, rng.uniform(t[0], t[-1], 40), t[0] + 0.5e-9])
    got = h.at_many(times, interpolation)
    for i, tq in enumerate(times):
        ref = h.at(float(tq), interpolation)
        for arr, name in zip(got, ("side", "s_rail", "p_contact_W", "f_W", "active")):
            assert arr[i].tobytes() == np.asarray(getattr(ref, name), dtype=arr.dtype).tobytes(), (i, name)
    with pytest.raises(ValueError, match="outside"):
        h.at_many([t[-1] + 1.0])


def test_run_recorded_records_equation_10_of_its_states():
    """run_recorded's batched recording (fixed observation rows, wheel rows of many steps at once) against the
    straightforward reading of the final state: TrackSimulation.rail_displacement + vertical_lateral at the
    observation points and at the force-weighted wheel positions."""
    from track_fe.analyses.recorded import history_from_simplified, run_recorded
    from track_fe.analyses.simplified import SimplifiedConfig

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 100.0, "s_end": 160.0}})
    icfg = IntegrationConfig(method="active", dt=2e-3, ahead=5.0, behind=5.0, jump=0.6)
    sim = TrackSimulation(track, icfg)
    hist = history_from_simplified(track, SimplifiedConfig(dt=2e-3, s_vehicle_start=128.0, s_vehicle_end=129.0),
                                   geometry=sim.geometry, mesh=sim.mesh)
    act = hist.active.copy()
    act[-1, 0] = False  # one point unloaded at the end: its wheel carries no load, records NaN
    hist = dataclasses.replace(hist, active=act)
    obs = (119.0, 137.0)  # under the bogies (axles at 117.2, 119.8, 136.2, 138.8 m)
    res = run_recorded(track, hist, None, observation_points=obs, progress=False, sim=sim)
    s_rail, xi = sim._observation_setup(np.array(obs))
    u = sim.rail_displacement(np.repeat([0, 1], 2), s_rail.ravel())[0]
    v, lat = vertical_lateral(u, xi.reshape(-1, 3))
    peak = np.abs(res.obs_vertical).max()
    assert peak > 1e-5
    np.testing.assert_allclose(res.obs_vertical[-1], v.reshape(2, 2).T, rtol=0, atol=1e-12 * peak)
    np.testing.assert_allclose(res.obs_lateral[-1], lat.reshape(2, 2).T, rtol=0, atol=1e-12 * peak)
    ld = sim.loads
    assert np.isnan(res.wheel_vertical[-1, 0]) and np.isnan(res.wheel_s_rail[-1, 0])
    np.testing.assert_array_equal(res.wheel_s_rail[-1, 1:], ld.s_rail[1:])
    side = ld.side[1:]
    u_w = sim.rail_displacement(side, ld.s_rail[1:])[0]
    e = np.array([sim.model.locate(sd, s)[0] for sd, s in zip(side, ld.s_rail[1:])])
    vw, lw = vertical_lateral(u_w, sim.mesh.rail_A_e_W[side, e][:, :, 0])
    np.testing.assert_allclose(res.wheel_vertical[-1, 1:], vw, rtol=0, atol=1e-12 * peak)
    np.testing.assert_allclose(res.wheel_lateral[-1, 1:], lw, rtol=0, atol=1e-12 * peak)


def test_point_loads_do_not_depend_on_the_batch():
    """Each point's equation-22 loads are the same bits alone, in a step's batch and in many steps' batch (what
    lets run_recorded form many steps at once and still equal TrackSimulation.nodal_load bit for bit)."""
    rng = np.random.default_rng(9)
    M = 1000
    xi, L, A = rng.uniform(0, 1, M), rng.uniform(0.2, 0.4, M), _rotations(M, rng)
    f, n = rng.normal(size=(M, 3)) * 1e5, rng.normal(size=(M, 3)) * 1e3
    big = point_loads(xi, L, A, f, n)
    for i in range(0, M - 8, 111):
        sl = slice(i, i + 8)
        assert point_loads(xi[sl], L[sl], A[sl], f[sl], n[sl]).tobytes() == big[sl].tobytes()
    assert point_loads(xi[3:4], L[3:4], A[3:4], f[3:4], n[3:4]).tobytes() == big[3:4].tobytes()


def test_region_matrices_multiply_like_scipy_bitwise(curve):
    """The region's M and K (the direct CSR kernel for vectors) give scipy's csr_matrix products bit for bit."""
    import scipy.sparse as sp

    r = curve.integrator.impl._build(5, 20)
    x = np.random.default_rng(10).normal(size=r.hi - r.lo)
    for A in (r.M, r.K):
        ref = sp.csr_matrix(A)
        assert (A @ x).tobytes() == (ref @ x).tobytes()
        X = np.stack([x, 2 * x], axis=1)
        assert np.array_equal(A @ X, ref @ X)  # other operands: the csr_matrix path


def test_condensation_reused_for_shifted_buffers_equals_a_fresh_one(curve):
    """On the constant R = 300 m curve (rotated frames) a region shifted by whole sleepers reuses the cached
    condensations (rotated into its frame); they equal track_fe.dynamics.condensation.condense_side of its own buffers
    to round-off. A buffer of another length is not taken from the cache."""
    from track_fe.dynamics.condensation import condense_side

    impl = curve.integrator.impl
    impl.condensations.clear()
    impl.info.pop("condensations_reused", None)
    K = curve.model.K
    impl._build(20, 12)
    r = impl._build(23, 12)
    assert impl.info.get("condensations_reused", 0) == 2
    for c, (o_lo, o_hi) in ((r.left, (r.left.o_lo, r.lo)), (r.right, (r.hi, r.right.o_hi))):
        ref = condense_side(K, o_lo, o_hi, r.lo, r.hi)
        assert np.array_equal(c.cols, ref.cols)
        assert np.abs(c.X - ref.X).max() <= 1e-9 * np.abs(ref.X).max()
        assert np.abs(c.S - ref.S).max() <= 1e-9 * np.abs(ref.S).max()
    impl._build(23, 14)  # another region size: new condensations
    assert impl.info["condensations_reused"] == 2
