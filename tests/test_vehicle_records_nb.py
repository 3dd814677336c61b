"""The records' running sums (vehicle_mbs._records_nb, issue 16) against the stacked numpy means they replace.

* :class:`vehicle_mbs.outputs.IntervalAccumulator` = :func:`vehicle_mbs.outputs.interval_means` of the same steps
  (state columns, forces, flags, patch counts bit for bit; Q, Y, Y/Q to round-off) on random batches that reach
  every branch of the weighted-mean rule (never active, one active step, active without force, a wheel without
  any active patch, which takes the geometry's s_rail), for 2 to 7 steps (one step is recorded as it is, not
  averaged), and across a state()/set_state() copy;
* :class:`vehicle_mbs.outputs.LoadSampleAccumulator` = ``cosim.adapters.mean_sample`` of the per-step samples,
  bit for bit;
* the same with RAILCOSIM_NUMBA=0 (the kernels' Python source, interpreted; subprocess);
* a run recorded every 4 steps by the fast path (kernels) and by the numpy path agree to round-off.
(test_records_interval_mean.py checks the numpy rule itself against per-step records.)
"""

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from contact.slots import NSLOT
from vehicle_mbs.outputs import IntervalAccumulator, LoadSampleAccumulator, interval_means

ROOT = Path(__file__).resolve().parents[1]
_STATE = ("s_rail", "p_wheel_W", "p_rail_W", "penetration", "a", "b", "nu_x", "nu_y", "phi", "u_wheel", "u_rail",
          "contact_angle", "rolling_radius")


def random_batch(rng, k):
    """A ContactBatch-like of 4 wheelsets x NSLOT slots (m, N) with the special slots of the module doc."""
    act = rng.random((4, NSLOT)) < 0.6
    act[0, 0] = False                 # never active
    act[0, 1] = k == 0                # active at the first step only
    act[1, :NSLOT // 2] = False       # wheelset 2, left wheel: no active patch at any step
    act[2, 0] = True                  # always active, zero force at every step (plain mean of its positions)
    fn = np.where(act[..., None], rng.normal(0, 5e4, (4, NSLOT, 3)), 0.0)
    ft = np.where(act[..., None], rng.normal(0, 5e3, (4, NSLOT, 3)), 0.0)
    fn[2, 0] = ft[2, 0] = 0.0
    d = {name: np.where(act, rng.normal(size=(4, NSLOT)), 0.0) for name in _STATE if name[:2] != "p_"}
    d["s_rail"] = np.where(act, 100.0 + rng.random((4, NSLOT)), 0.0)
    d["contact_angle"] = np.where(act, rng.uniform(0.0, 1.2, (4, NSLOT)), 0.0)
    d["p_wheel_W"] = rng.normal(size=(4, NSLOT, 3))
    d["p_rail_W"] = np.where(act[..., None], rng.normal(size=(4, NSLOT, 3)), 0.0)
    return SimpleNamespace(active=act, f_normal_W=fn, f_tangent_W=ft, **d)


def _frames(rng):
    Q = np.linalg.qr(rng.normal(size=(4, 3, 3)))[0]
    return np.ascontiguousarray(Q)


def check_interval_accumulator(seed=0):
    rng = np.random.default_rng(seed)
    s_ws = np.array([[10.0, 10.1], [20.0, 20.1], [30.0, 30.1], [40.0, 40.1]])
    acc = IntervalAccumulator()
    for n in (2, 3, 4, 7):
        batches = [random_batch(rng, k) for k in range(n)]
        frames = np.stack([_frames(rng) for _ in range(n)])
        acc.reset()
        for k, (b, f) in enumerate(zip(batches, frames)):
            if k == n // 2:  # a checkpoint copy of the open interval continues the same sums
                st = acc.state()
                acc.reset()
                acc.set_state(st)
            acc.add(b, f)
        got_p, got_w = acc.finish(lambda: s_ws)
        ref_p, ref_w = interval_means(batches, frames, s_ws)
        for name in ref_p.dtype.names:
            np.testing.assert_array_equal(got_p[name], ref_p[name], err_msg=f"points.{name} n={n}")
        for name in ("n_active", "flange", "s_rail"):
            np.testing.assert_array_equal(got_w[name], ref_w[name], err_msg=f"wheels.{name} n={n}")
        scale = np.abs(ref_w["Q"]).max()
        for name in ("Q", "Y", "Y_eta"):
            np.testing.assert_allclose(got_w[name], ref_w[name], rtol=0, atol=1e-13 * scale, err_msg=name)
        np.testing.assert_allclose(got_w["YQ"], ref_w["YQ"], rtol=1e-11, atol=1e-13)
        assert (got_w["n_active"][2] == 0) and got_w["s_rail"][2] == s_ws[1, 0]  # the geometry's s_rail


def check_load_sample_accumulator(seed=1):
    from cosim.adapters import mean_sample

    rng = np.random.default_rng(seed)
    n_sl = 4 * NSLOT
    acc = LoadSampleAccumulator(n_sl)
    for n in (2, 3, 5):
        batches = [random_batch(rng, k) for k in range(n)]
        acc.reset()
        samples = []
        for b in batches:
            acc.add(b)
            act = b.active.reshape(n_sl)
            f = np.where(act[:, None], -(b.f_normal_W + b.f_tangent_W).reshape(n_sl, 3), 0.0)
            samples.append((b.s_rail.reshape(n_sl), b.p_rail_W.reshape(n_sl, 3), f, act))
        for x, y, name in zip(acc.finish(), mean_sample(samples), ("s_rail", "p_rail_W", "f_W", "active")):
            np.testing.assert_array_equal(x, y, err_msg=f"{name} n={n}")


def test_interval_accumulator_equals_interval_means():
    check_interval_accumulator()


def test_load_sample_accumulator_equals_mean_sample():
    check_load_sample_accumulator()


def test_interpreted_kernels_give_the_same_records():
    code = f"""
import sys; sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(Path(__file__).parent)!r})
from vehicle_mbs import _records_nb, outputs
assert not _records_nb.AVAILABLE and not outputs.FAST_RECORDS
import test_vehicle_records_nb as T
T.check_interval_accumulator(5)
T.check_load_sample_accumulator(6)
print("OK")
"""
    env = dict(os.environ, RAILCOSIM_NUMBA="0")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "OK" in r.stdout


@pytest.fixture(scope="module")
def geo():
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml

    return TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))


def test_fast_and_numpy_records_of_a_run_agree(geo):
    """R = 300 m curve (flange contact), records of 4 steps of 0.25 ms: the fast path (compiled forces and
    running sums) and the numpy path (numpy forces, stacked means) give the same records to round-off."""
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.simulation import VehicleSimulation

    res = []
    for fast in (True, False):
        cfg = load_vehicle_config("manchester_passenger_iberian", {
            "run": {"s_start": 310.0}, "solver": {"dt": 2.5e-4, "settle_time": 0.3, "record_every": 4}})
        s = VehicleSimulation(cfg, geo)
        s.fast_forces = fast
        s.settle()
        s.advance(0.05)
        res.append(s.results())
    a, b = res
    assert len(a["t"]) == len(b["t"]) == 50
    Q0 = np.abs(b["wheels"]["Q"]).max()
    for name in ("Q", "Y", "Y_eta"):
        np.testing.assert_allclose(a["wheels"][name], b["wheels"][name], rtol=0, atol=1e-9 * Q0, err_msg=name)
    np.testing.assert_array_equal(a["points"]["active"], b["points"]["active"])
    np.testing.assert_allclose(a["points"]["p_rail_W"], b["points"]["p_rail_W"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a["points"]["f_normal_W"], b["points"]["f_normal_W"], rtol=0, atol=1e-9 * Q0)
    np.testing.assert_allclose(a["bodies"]["p_W"], b["bodies"]["p_W"], rtol=0, atol=1e-12 * 400)
