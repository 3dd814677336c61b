"""The vehicle's records hold the forces exudyn actually applied (issue 14: the curving balance 4-6 % off at 0.5 ms).

Oracle: Newton's second law for the whole car, from the records alone. The suspension, bump stops and spin
dampers are internal, so over a recording interval of length h_r the change of the car's momentum sum m_i v_i
(body states at the interval starts) equals h_r (F_c + M g + F_s) with F_c the recorded contact forces (the
interval means of the patches' f_normal_W + f_tangent_W) and F_s the speed controller's push along the track
tangent, which has no component along the car body's lateral axis nor vertically. A record that is not what was
applied breaks it: the linearization springs' mean force over the steps (the spurious force ramp of
vehicle_mbs.linearization.spring_normals, the h^2 prediction error of the mid-step pose) was about 1 kN lateral
and 3 kN vertical at 0.5 ms in the R = 300 m curve, 6.8 % of the net lateral force and 0.7 % of the weight.
"""

from __future__ import annotations

import numpy as np
import pytest

G = 9.81


@pytest.fixture(scope="module")
def curve_run():
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.simulation import VehicleSimulation

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    # released at speed in the R = 300 m curve: the leading outer wheel flanges within ~0.1 s; 0.5 ms is the step
    # where the mismatch showed (it grew as h^3), whatever the shipped one
    cfg = load_vehicle_config("manchester_passenger_iberian", {
        "run": {"s_start": 320.0}, "solver": {"dt": 5e-4, "record_every": 2, "settle_time": 0.5},
        "contact": {"normal_model": "conformal"}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(1.2)
    return sim, sim.results()


def _residuals(sim, r, t0: float = 0.4):
    """Per interval k (t_k > t0): the momentum change and the recorded impulse (N s) along the car body's lateral
    axis and the vertical, both (n,)."""
    h_r = sim.dt * sim.config.solver.record_every
    m = np.asarray(sim.m.masses, dtype=float)
    v = r["bodies"]["v_W"]                                            # (n, 7, 3)
    P = (m[None, :, None] * v).sum(axis=1)                            # (n, 3)
    pts = r["points"]
    f = np.where(pts["active"][..., None], pts["f_normal_W"] + pts["f_tangent_W"], 0.0).sum(axis=(1, 2))
    J = h_r * (f + np.array([0.0, 0.0, -G]) * m.sum())                # (n, 3) recorded impulse
    dP = P[1:] - P[:-1]
    keep = r["t"][:-1] > t0
    e_y = r["bodies"]["A_W"][:-1, 0, :, 1]                            # car body y axis at the interval start
    lat = (np.einsum("ni,ni->n", dP, e_y)[keep], np.einsum("ni,ni->n", J[:-1], e_y)[keep])
    ver = (dP[keep, 2], J[:-1][keep, 2])
    return lat, ver, h_r * m.sum() * G


def test_records_are_the_applied_forces_laterally(curve_run):
    sim, r = curve_run
    (dP, J), _, _ = _residuals(sim, r)
    # relative to the lateral momentum change (M V^2 / R ~ 40 kN): measured 1.1e-4; 2.1e-2 with the springs stiff
    # along the track, 2.4e-3 with them centred at the constant-rate mid-step pose (no mid_step_rates)
    err = abs((dP - J).sum()) / abs(dP.sum())
    assert err < 1e-3, err


def test_records_are_the_applied_forces_vertically(curve_run):
    sim, r = curve_run
    _, (dP, J), weight_impulse = _residuals(sim, r)
    err = abs((dP - J).sum()) / (weight_impulse * dP.size)
    # relative to the weight: measured 1.2e-5; 3.4e-3 with the springs stiff along the track, 1.4e-4 without
    # mid_step_rates
    assert err < 5e-5, err


# --- the two pieces of the fix, as pure functions / against a recording stand-in for exudyn

def _unit(x):
    x = np.asarray(x, dtype=float)
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def test_spring_normals_drop_only_the_track_tangent_component():
    from contact.slots import NSLOT
    from vehicle_mbs.linearization import spring_normals

    rng = np.random.default_rng(3)
    fn = rng.normal(size=(4, NSLOT, 3)) * 3e4
    xi = _unit(rng.normal(size=(4, 3)))
    out = spring_normals(fn, xi)
    np.testing.assert_allclose(np.einsum("ksi,ki->ks", out, xi), 0.0, atol=1e-9)   # no xi component left
    # what is kept is fn's part perpendicular to xi: fn - out is parallel to xi
    d = fn - out
    np.testing.assert_allclose(np.cross(d, xi[:, None, :]), 0.0, atol=1e-9)
    assert spring_normals(fn, None) is not None and np.array_equal(spring_normals(fn, None), fn)


class _Mbs:
    """Records what is sent to exudyn (the only call apply_springs makes)."""

    def __init__(self):
        self.sent = {}

    def SetObjectParameter(self, obj, name, value):  # noqa: N802 (exudyn's name)
        self.sent[(obj, name)] = np.array(value, dtype=float, copy=True)


def _linearization():
    from types import SimpleNamespace

    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.linearization import ContactLinearization

    built = SimpleNamespace(mbs=_Mbs(), contact_springs=list(range(8)), spin_dampers=list(range(8, 12)),
                            contact_marker_local=np.array([[0.0, 0.8, 0.0], [0.0, -0.8, 0.0]] * 4))
    return ContactLinearization(built, load_vehicle_config("manchester_passenger_iberian"), 5e-4), built.mbs


@pytest.mark.parametrize("fast", [True, False])
def test_springs_sent_have_no_stiffness_along_the_track_as_it_turns(fast):
    """Both the compiled projection (vehicle_mbs._prestep_nb.project_springs) and the numpy loop."""
    lin, mbs = _linearization()
    lin.fast = fast
    rng = np.random.default_rng(5)
    n = _unit(rng.normal(size=(8, 3)))
    K = 1e9 * n[:, :, None] * n[:, None, :]
    upd = np.ones(8, dtype=bool)
    pts = np.zeros((8, 3))
    for k in range(5):   # the track turns by 3e-5 rad per step (R = 300 m, 0.5 ms): K itself is kept (2 % rule)
        a = 3e-5 * k
        xi = np.tile([np.cos(a), np.sin(a), 0.0], (4, 1))
        mbs.sent.clear()
        lin.apply_springs(upd if k == 0 else np.zeros(8, dtype=bool), K, pts, xi)
        assert len([1 for (_, name) in mbs.sent if name == "stiffness"]) == 8   # sent again at every turn
        for wh in range(8):
            Ks = mbs.sent[(wh, "stiffness")][:3, :3]
            assert np.abs(Ks @ xi[wh // 2]).max() < 1e-6 * np.abs(Ks).max()
            np.testing.assert_allclose(Ks, Ks.T, atol=1e-6 * np.abs(Ks).max())
            # across the track the stiffness is the kept one
            P = np.eye(3) - np.outer(xi[wh // 2], xi[wh // 2])
            np.testing.assert_allclose(Ks, P @ K[wh] @ P, rtol=0, atol=1e-6 * np.abs(K[wh]).max())
    mbs.sent.clear()
    lin.apply_springs(np.zeros(8, dtype=bool), K, pts, xi)   # a straight (xi unchanged): nothing to send
    assert not [1 for (_, name) in mbs.sent if name == "stiffness"]
