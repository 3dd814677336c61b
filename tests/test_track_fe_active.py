"""Moving active region vs the full-length Newmark solution (the reference), on a window of the case-study line
(constant R = 300 m curve with 100 mm cant, and a straight), for EN 1991-2 moving loads with a dynamic part
(+-20 % at 40 and 70 Hz per wheel, like a recorded wheel-load history).

Norm: e = max over time and over the rail points (both rails, under every wheel and at two observation points)
of |u_active - u_full| (Euclidean, rail centroid translation) divided by the same max of |u_full|; plus the
vertical (z) and horizontal (x, y: lateral + longitudinal) components against their own peaks. Goal: < 1 % and
decreasing as the region grows. Observed with the default 60 m condensed buffers (30 m, then clamped edges in
brackets; 2026-12-17): curve, margins 5/10/20 m: e = 1.4e-4 / 5.3e-5 / 2.6e-5 (2.0e-4 / 1.2e-4 / 6.1e-5; 1.3e-3 /
8.6e-4 / 4.0e-4), vertical 1.5e-4 / 4.4e-7 / 4.1e-9, horizontal 2.5e-4 / 1.5e-4 / 7.3e-5; straight, 10 m: 1.0e-6
(9.3e-7; 2.2e-6); sharp R = 50 m curve, 10 m: 5.0e-4 (1.8e-3; 1.3e-2).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from track_fe.dynamics.active_region import ActiveRegionIntegrator
from track_fe.dynamics.newmark import Newmark, NewmarkState, frequency_error, multirate_report, static_solve
from track_fe.dynamics.region_io import ActiveState, SparseLoad, interpolate_rail, rail_displacement, sparse_rail_loads

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3
N_STEPS = 400
SPEED = 60 / 3.6


def _model(s_start, s_end, scenario="suburban-short.toml"):
    from track_fe.config import load_track_config
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import build_model

    cfg = load_track_config(ROOT / "scenarios" / scenario)
    cfg = dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=s_start, s_end=s_end))
    geometry = cfg.build_geometry()
    return geometry, build_model(build_mesh(cfg.structure, geometry))


class Case:
    def __init__(self, s_start, s_end, car0, scenario="suburban-short.toml"):
        from track_fe.analyses.simplified import SimplifiedConfig, wheel_loads

        self.geometry, self.model = _model(s_start, s_end, scenario)
        sc = SimplifiedConfig(speed=SPEED)
        t = DT * np.arange(N_STEPS + 1)
        W = wheel_loads(self.geometry, sc, car0 + SPEED * t)
        rng = np.random.default_rng(0)
        ph = rng.uniform(0, 2 * np.pi, size=(2, 4, 2))
        mod = 1 + 0.2 * np.sin(2 * np.pi * 40 * t[:, None, None] + ph[0]) + 0.1 * np.sin(
            2 * np.pi * 70 * t[:, None, None] + ph[1])
        self.f_W = W["f_W"] * mod[..., None]
        self.s_rail = W["s_rail"]
        self.sides = np.tile([0, 1], 4)
        obs = np.array([car0 + 8.0, car0 + 14.0])
        self.obs_rail = [np.array([float(self.geometry.s_rail(sd, s)[0]) for s in obs]) for sd in (0, 1)]
        self.u_full = self.run_full()

    def load(self, k) -> SparseLoad:
        return sparse_rail_loads(self.model, self.sides, self.s_rail[k].ravel(), self.f_W[k].reshape(8, 3),
                                 np.zeros((8, 3)))

    def full_load(self, k) -> np.ndarray:
        L = self.load(k)
        f = np.zeros(self.model.n_dofs)
        np.add.at(f, L.dofs, L.values)
        return f

    def points(self, state, k):
        out = []
        for sd in (0, 1):
            s = np.r_[self.s_rail[k, :, sd], self.obs_rail[sd]]
            out.append(rail_displacement(self.model, sd, s, state)[0])
        return np.stack(out)  # (2, 6, 3)

    def run_full(self):
        integ = Newmark(self.model, DT)
        u0 = static_solve(self.model.K, self.full_load(0))
        st = NewmarkState(0.0, u0, np.zeros_like(u0), np.zeros_like(u0))
        rec = []
        for k in range(1, N_STEPS + 1):
            st = integ.step(st, self.full_load(k))
            rec.append(self.points(st, k))
        return np.array(rec)

    def run_active(self, full_vector=False, **kw):
        ar = ActiveRegionIntegrator(self.model, DT, **kw)
        st = ar.initial_state(self.load(0))
        rec = []
        for k in range(1, N_STEPS + 1):
            st = ar.step(st, self.full_load(k) if full_vector else self.load(k))
            rec.append(self.points(st, k))
        return np.array(rec), ar, st

    def errors(self, u):
        d = np.linalg.norm(u - self.u_full, axis=-1).max() / np.linalg.norm(self.u_full, axis=-1).max()
        dv = np.abs(u[..., 2] - self.u_full[..., 2]).max() / np.abs(self.u_full[..., 2]).max()
        lat = np.abs(self.u_full[..., :2]).max()
        dl = np.abs(u[..., :2] - self.u_full[..., :2]).max() / lat
        return d, dv, dl


@pytest.fixture(scope="module")
def curve():
    return Case(905.0, 1120.0, 1000.0)  # R = 300 m left curve, 100 mm cant (900.6-1210.8 m)


@pytest.fixture(scope="module")
def straight():
    return Case(500.0, 700.0, 600.0)


def test_active_matches_full_on_curve_and_converges(curve):
    errs = []
    for margin in (5.0, 10.0, 20.0):
        u, ar, _ = curve.run_active(ahead=margin, behind=margin)
        e, ev, el = curve.errors(u)
        errs.append(e)
        assert ar.info["moves"] >= 2  # the region really moved
        if margin >= 10.0:
            # measured (module docstring) at 10 / 20 m: e 5.3e-5 / 2.6e-5, vertical 4.4e-7 / 4.1e-9, horizontal
            # 1.5e-4 / 7.3e-5; bounds ~3x those at 10 m (the former 1e-2 was 200x): a buffer or edge condition
            # that lost a term of the region's coupling to the rest of the track shows as ~1e-3
            assert e < 2e-4 and ev < 2e-6 and el < 5e-4, (margin, e, ev, el)
    assert errs[0] > errs[1] > errs[2], errs
    # factorizations reused on the constant curve
    assert ar.info["factorizations"] == 1 and ar.info["reused"] >= 1


def test_active_matches_full_on_sharp_curve():
    """Sharp-curves track (Figure 6): R = 50 m, 50 mm cant, centrifugal load 57 % of the vertical at 60 km/h.
    The lateral/axial rail response of a sharp curve reaches far: clamping the region edges costs 1.3 % at 10 m
    margins, the static condensation of the quiescent track brings it to 0.05 %."""
    case = Case(100.0, 250.0, 160.0, "sharp-curves.toml")
    u, ar, _ = case.run_active(ahead=10.0, behind=10.0, condense=0.0)
    e_clamped = case.errors(u)[0]
    errs = []
    for margin in (5.0, 10.0, 20.0):
        u, ar, _ = case.run_active(ahead=margin, behind=margin, condense=60.0)
        errs.append(case.errors(u))
        assert ar.info["moves"] >= 2
    assert errs[0][0] > errs[1][0] > errs[2][0], errs
    assert max(errs[1]) < 1e-3, errs
    assert e_clamped > 10 * errs[1][0]


def test_active_on_straight_with_full_vector_loads(straight):
    u, ar, st = straight.run_active(full_vector=True, ahead=10.0, behind=10.0)
    e, ev, el = straight.errors(u)
    # measured 2026-12-21: e 1.0e-6, vertical 4.4e-7, horizontal 1.4e-5 (of its own small peak on the straight);
    # the former bound 1e-2 on all three was 10^4 times e
    assert e < 5e-6 and ev < 5e-6 and el < 5e-5, (e, ev, el)
    assert ar.info["factorizations"] == 1 and ar.info["reused"] >= 1
    assert ar.info["dropped_max_rel"] <= 1e-3
    # the full-length view of the state agrees with the region arrays
    assert isinstance(st, ActiveState)
    full = st.u
    assert np.array_equal(full[st.lo : st.hi], st.u_r)
    b_lo = min(b.o_lo for b in st.buffers)
    assert not full[:b_lo].any()  # beyond the quasi-static buffers: rest
    d = np.arange(0, st.n, 7)
    assert np.allclose(st.gather(d), full[d], rtol=0, atol=1e-15)


def test_rear_edge_held_when_leaving_state_is_large(straight):
    u, ar, _ = straight.run_active(ahead=10.0, behind=3.0, tol=1e-12)
    assert ar.info["rear_holds"] >= 1
    e, _, _ = straight.errors(u)
    assert e < 0.02


def test_interpolate_rail_matches_trapezoidal_substeps(straight):
    """Inside a track step the trapezoidal displacement is the quadratic with the mean acceleration: two half
    steps of the same rule under a linearly interpolated load differ from it only by O(dt^2) terms."""
    m = straight.model
    integ = Newmark(m, DT)
    u0 = static_solve(m.K, straight.full_load(0))
    s0 = NewmarkState(0.0, u0, np.zeros_like(u0), np.zeros_like(u0))
    s1 = integ.step(s0, straight.full_load(1))
    s_pts = straight.s_rail[1, :, 0]
    uA, thA, vA, omA = interpolate_rail(m, 0, s_pts, s0, s1, DT)
    uB, thB = rail_displacement(m, 0, s_pts, s1)
    assert np.allclose(uA, uB, rtol=0, atol=1e-12) and np.allclose(thA, thB, rtol=0, atol=1e-12)
    uC, _, _, _ = interpolate_rail(m, 0, s_pts, s0, s1, 0.0)
    assert np.allclose(uC, rail_displacement(m, 0, s_pts, s0)[0], atol=1e-15)
    with pytest.raises(ValueError):
        interpolate_rail(m, 0, s_pts, s0, s1, 2 * DT)


def test_multirate_report_values():
    rep = multirate_report(1e-4, 1e-3, f_hz=[100.0])
    assert rep["ratio"] == pytest.approx(10.0)
    w = 2 * np.pi * 100.0
    assert rep["err_track"][0] == pytest.approx(2 / 1e-3 * np.arctan(w * 1e-3 / 2) / w - 1)
    assert rep["err_track"][0] == pytest.approx(float(frequency_error(w, 1e-3)))
    assert abs(rep["err_vehicle"][0]) < abs(rep["err_track"][0]) < 0.035  # omega dt = 0.63: 3.1 %


def test_bad_arguments(straight):
    with pytest.raises(ValueError):
        ActiveRegionIntegrator(straight.model, DT, ahead=-1.0)
    with pytest.raises(ValueError):
        ActiveRegionIntegrator(straight.model, float("nan"))
    ar = ActiveRegionIntegrator(straight.model, DT, ahead=5.0, behind=5.0)
    st = ar.initial_state(straight.load(0))
    far = SparseLoad(np.array([straight.model.n_dofs - 1]), np.array([1.0]))
    # a load far ahead moves the region there (state entering from rest), a load outside after placement fails
    st2 = ar.step(st, far)
    assert st2.hi == straight.model.n_dofs
    with pytest.raises(ValueError, match="outside the active region"):
        ar._region_load(SparseLoad(np.array([0]), np.array([1.0])), st2.lo, st2.hi)


def test_one_option_switches_full_and_active(straight):
    from railcore.strict import ConfigError, from_mapping
    from track_fe.dynamics.integration import IntegrationConfig, make_integrator

    cfg_a = from_mapping(IntegrationConfig, {"dt": DT, "ahead": 10.0, "behind": 10.0}, "track.integration")
    cfg_f = from_mapping(IntegrationConfig, {"dt": DT, "method": "full"}, "track.integration")
    with pytest.raises(ConfigError):
        from_mapping(IntegrationConfig, {"dt": DT, "method": "fastest"}, "track.integration")
    with pytest.raises(ConfigError):
        from_mapping(IntegrationConfig, {"dt": -1.0}, "track.integration")
    with pytest.raises(ConfigError):
        from_mapping(IntegrationConfig, {"ahaed": 3.0}, "track.integration")
    res = []
    for cfg in (cfg_a, cfg_f):
        integ = make_integrator(straight.model, cfg)
        st = integ.initial_state(straight.load(0))
        for k in range(1, 101):
            st = integ.step(st, straight.load(k))
        res.append(straight.points(st, 100))
    assert np.linalg.norm(res[0] - res[1], axis=-1).max() < 1e-3 * np.linalg.norm(res[1], axis=-1).max()
    assert np.allclose(res[1], straight.u_full[99], rtol=0, atol=1e-12)
    rep = make_integrator(straight.model, cfg_a).frequency_report(1e-4)
    assert rep["ratio"] == pytest.approx(10.0)


@pytest.mark.slow
def test_active_matches_full_across_transition_into_curve():
    """Case-study line 150-330 m: straight, clothoid (200-250 m, curvature and cant ramped), R = 300 m curve;
    the car runs 40 m from the straight into the clothoid, so regions change shape (no reuse) on every move."""
    global N_STEPS, DT
    old = (N_STEPS, DT)
    N_STEPS, DT = 1200, 2e-3
    try:
        case = Case(150.0, 330.0, 190.0)
        u, ar, _ = case.run_active(ahead=10.0, behind=10.0)
    finally:
        N_STEPS, DT = old
    e, ev, eh = case.errors(u)
    assert ar.info["moves"] >= 8 and ar.info["factorizations"] >= 5
    assert e < 1e-3 and ev < 1e-3 and eh < 1e-2, (e, ev, eh)


def test_condensation_is_exact_for_statics(straight):
    """With buffers reaching both track ends the condensed region's static solution is the full one (Schur
    complement identity), to round-off; with clamped edges it is not."""
    m = straight.model
    f0 = straight.load(0)
    u_full = static_solve(m.K, straight.full_load(0))
    for condense, tol in ((1000.0, 1e-9), (0.0, None)):
        ar = ActiveRegionIntegrator(m, DT, ahead=5.0, behind=5.0, condense=condense)
        st = ar.initial_state(f0)
        err = np.abs(st.u_r - u_full[st.lo : st.hi]).max() / np.abs(u_full).max()
        if tol is None:
            assert err > 1e-6
        else:
            assert err < tol
            # the state's full view (region + quasi-static buffers) is the full static solution everywhere
            assert np.abs(st.u - u_full).max() < tol * np.abs(u_full).max()
