"""Records do not alias what they sample (issue 14): a record of N steps is the mean over its steps.

Oracles: the same run recorded at every step (the every-step records are the per-step values) against the run
recorded every 10th step; the recorded mean must equal the mean of the every-step records of its interval
(forces, Q, Y: plain means; positions: force-weighted means computed here from the every-step records), body
states must be the every-step sample at the interval start, and the whole-run mean of a force must not depend on
the recording interval. The extraction's decimation (cosim.adapters.VehicleAdapter.sample_every) is checked the
same way on a stand-in vehicle that produces random loads every step.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from contact.slots import FLANGE_ANGLE, NSLOT
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
from vehicle_mbs.config import load_vehicle_config
from vehicle_mbs.outputs import weighted_mean
from vehicle_mbs.simulation import VehicleSimulation

N_REC = 10


def _config(record_every):
    # s = 330 m: in the suburban line's first curve (R = 300 m), the car starting from rest
    return load_vehicle_config("manchester_passenger_iberian",
                               {"run": {"s_start": 330.0},
                                "solver": {"dt": 1e-4, "settle_time": 0.3, "record_every": record_every}})


@pytest.fixture(scope="module")
def runs():
    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    out = {}
    for n in (1, N_REC):
        sim = VehicleSimulation(_config(n), geo)
        sim.settle()
        sim.advance(0.03)
        out[n] = sim.results()
    return out


def _intervals(x, n=N_REC):
    """Every-step records (m, ...) -> (m // n, n, ...) grouped by recording interval."""
    m = x.shape[0] // n
    return x[: m * n].reshape((m, n) + x.shape[1:])


def test_interval_records_are_the_means_of_their_steps(runs):
    every, dec = runs[1], runs[N_REC]
    m = len(dec["t"])
    assert m == len(every["t"]) // N_REC and m >= 25
    # labels and body states: the sample at the interval's first step
    np.testing.assert_array_equal(dec["t"], every["t"][::N_REC][:m])
    for f in ("p_W", "v_W", "omega_W", "s"):
        np.testing.assert_array_equal(dec["bodies"][f], every["bodies"][f][::N_REC][:m])
    P, Pd = every["points"], dec["points"]
    for f in ("f_normal_W", "f_tangent_W"):
        ref = np.where(P["active"][..., None], P[f], 0.0)
        np.testing.assert_allclose(Pd[f], _intervals(ref).mean(axis=1), rtol=1e-12, atol=1e-9)
    W, Wd = every["wheels"], dec["wheels"]
    for f in ("Q", "Y", "Y_eta"):
        np.testing.assert_allclose(Wd[f], _intervals(W[f]).mean(axis=1), rtol=1e-12, atol=1e-7)
    np.testing.assert_array_equal(Pd["active"], _intervals(P["active"]).any(axis=1))
    # a moving point load's position: the force-weighted mean over its active steps, computed from scratch
    act = _intervals(P["active"])
    fmag = _intervals(np.linalg.norm(P["f_normal_W"] + P["f_tangent_W"], axis=-1))
    s = _intervals(P["s_rail"])
    w = np.where(act, fmag, 0.0)
    ref = (w * s).sum(axis=1) / np.where(w.sum(axis=1) > 0, w.sum(axis=1), 1.0)
    on = act.any(axis=1)
    np.testing.assert_allclose(Pd["s_rail"][on], ref[on], rtol=0, atol=1e-9)
    pr = _intervals(P["p_rail_W"])
    ref = (w[..., None] * pr).sum(axis=1) / np.where(w.sum(axis=1) > 0, w.sum(axis=1), 1.0)[..., None]
    np.testing.assert_allclose(Pd["p_rail_W"][on], ref[on], rtol=0, atol=1e-9)
    assert np.all(Pd["s_rail"][~on] == 0.0)


def test_whole_run_mean_does_not_depend_on_the_recording_interval(runs):
    every, dec = runs[1], runs[N_REC]
    m = len(dec["t"]) * N_REC
    for f in ("Q", "Y"):
        a = every["wheels"][f][:m].mean(axis=0)
        b = dec["wheels"][f].mean(axis=0)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-7)
    # the sample of one step in ten (the old rule) is not that mean where the contact switches: the test sees it
    samp = every["wheels"]["Y"][:m:N_REC].mean(axis=0)
    assert np.abs(samp - every["wheels"]["Y"][:m].mean(axis=0)).max() > 1e-3


def test_flange_flag_and_patch_layout_of_the_records(runs):
    P, W = runs[1]["points"], runs[1]["wheels"]
    assert P.shape[1:] == (4, NSLOT)
    np.testing.assert_array_equal(P["patch"][0, 0], [0, 1, 2, 0, 1, 2])
    np.testing.assert_array_equal(P["side"][0, 0], [0, 0, 0, 1, 1, 1])
    assert not P["active"][..., 2].any() and not P["active"][..., 5].any()   # Hertz: patch 2 is always empty
    # a patch is a flange contact when active with a contact angle above FLANGE_ANGLE; a wheel's flag is "any of
    # its patches"
    np.testing.assert_array_equal(P["flange"], P["active"] & (P["contact_angle"] > FLANGE_ANGLE))
    fl = P["flange"].reshape(-1, 4, 2, 3).any(axis=-1).reshape(-1, 8)
    np.testing.assert_array_equal(W["flange"], fl)


# ------------------------------------------------------------------ the extraction's decimation
class _StandInSim:
    """What VehicleAdapter.advance uses of a VehicleSimulation: t, dt, settled, advance(t_end, on_step),
    last_batch; random contact loads (4 wheelsets x NSLOT) every step, some slots switching on and off."""

    def __init__(self, seed=0, dt=1e-4):
        self.rng = np.random.default_rng(seed)
        self.dt, self.t, self.settled, self.last_batch = dt, 0.0, True, None
        self.n = 0

    def advance(self, t_end, on_step=None):
        while self.t < t_end - 0.5 * self.dt:
            r = self.rng
            act = r.random((4, NSLOT)) < 0.6
            z = np.zeros((4, NSLOT))
            self.last_batch = SimpleNamespace(
                active=act, s_rail=np.where(act, 100.0 + 0.01 * self.n + r.random((4, NSLOT)) * 1e-3, 0.0),
                p_wheel_W=r.normal(size=(4, NSLOT, 3)),
                p_rail_W=np.where(act[..., None], r.normal(size=(4, NSLOT, 3)), 0),
                f_normal_W=np.where(act[..., None], r.normal(0, 5e4, (4, NSLOT, 3)), 0.0),
                f_tangent_W=np.where(act[..., None], r.normal(0, 5e3, (4, NSLOT, 3)), 0.0),
                penetration=z, a=z, b=z, nu_x=z, nu_y=z, phi=z, u_wheel=z, u_rail=z, contact_angle=z,
                rolling_radius=z)
            if on_step is not None:
                on_step(self)
            self.n += 1
            self.t = self.n * self.dt


def test_extracted_samples_are_interval_means_across_macro_steps():
    from cosim.adapters import FieldProvider, VehicleAdapter

    every = VehicleAdapter(_StandInSim(), FieldProvider())
    dec = VehicleAdapter(_StandInSim(), FieldProvider())
    dec.sample_every = N_REC
    # macro steps of 25 steps: intervals of 10 steps straddle them
    a = [every.advance(k * 25e-4, None) for k in range(1, 5)]
    b = [dec.advance(k * 25e-4, None) for k in range(1, 5)]
    from cosim.signals import ContactLoads

    A, B = ContactLoads.concat(a), ContactLoads.concat(b)
    assert B.m == 10 and A.m == 100
    np.testing.assert_allclose(B.t, A.t[::N_REC], rtol=0, atol=1e-15)
    np.testing.assert_allclose(B.f_W, _intervals(A.f_W).mean(axis=1), rtol=1e-13, atol=1e-9)
    np.testing.assert_array_equal(B.active, _intervals(A.active).any(axis=1))
    act = _intervals(A.active)
    w = np.where(act, np.linalg.norm(_intervals(A.f_W), axis=-1), 0.0)
    ref = (w * _intervals(A.s_rail)).sum(axis=1) / np.where(w.sum(axis=1) > 0, w.sum(axis=1), 1.0)
    np.testing.assert_allclose(B.s_rail[B.active], ref[B.active], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(B.patch, np.tile([0, 1, 2], 8))


def test_weighted_mean_rule():
    rng = np.random.default_rng(3)
    x = 1000.0 + rng.random((7, 5, 3))
    w = rng.random((7, 5))
    act = rng.random((7, 5)) < 0.5
    act[:, 0] = False           # never active: zero
    act[:, 1] = [True] + [False] * 6  # one active step: that value exactly
    w[:, 2] = 0.0               # active without weight: the plain mean of the active steps
    act[:3, 2] = True
    got = weighted_mean(x, w, act)
    assert np.all(got[0] == 0.0)
    np.testing.assert_array_equal(got[1], x[0, 1])
    np.testing.assert_allclose(got[2], x[act[:, 2], 2].mean(axis=0), rtol=1e-15)
    for j in (3, 4):
        if act[:, j].any():
            ref = (w[act[:, j], j, None] * x[act[:, j], j]).sum(axis=0) / w[act[:, j], j].sum()
            np.testing.assert_allclose(got[j], ref, rtol=1e-14)
