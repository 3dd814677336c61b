"""The pre-step's state kernel (vehicle_mbs._prestep_nb.step_state, issue 16) against the calls it replaces.

Body states from exudyn's coordinate vectors and rotation matrices, the centreline update and the mid-step poses
in one compiled call = :meth:`VehicleSimulation.read_states`, :meth:`~VehicleSimulation._update_s` and
:func:`vehicle_mbs.step_forces.advance_pose` (its kernel; its numpy composition to round-off), bit for bit, in a
running car (R = 300 m curve) at the start of a step and for the mid-step sampling; and the same with the
kernel's Python source (RAILCOSIM_NUMBA=0, subprocess). read_states itself equals exudyn's per-node outputs
(test_vehicle_fastpath.py).
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vehicle_mbs.step_forces import advance_pose

ROOT = Path(__file__).resolve().parents[1]


def make_sim():
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.simulation import VehicleSimulation

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    cfg = load_vehicle_config("manchester_passenger_iberian",
                              {"run": {"s_start": 310.0}, "solver": {"dt": 2.5e-4, "settle_time": 0.3}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    sim.advance(0.01)
    return sim


def check_step_state(sim):
    s0 = sim.s.copy()
    for tau in (0.0, 0.5 * sim.dt):
        sim.s = s0.copy()
        got = sim._step_state(tau)
        s_got = sim.s.copy()
        sim.s = s0.copy()
        p, A, v, w = sim.read_states()
        _, A_T = sim._update_s(p)
        # the poses: bitwise those of advance_pose's kernel, and the numpy composition's to round-off
        pc, Ac, sc = advance_pose(p, A, v, w, A_T, sim.s, tau, fast=True) if tau > 0 else (p, A, sim.s)
        for x, y, name in zip(got, (p, A, v, w, A_T, pc, Ac, sc), ("p", "A", "v", "w", "A_T", "p_c", "A_c", "s_c")):
            np.testing.assert_array_equal(x, y, err_msg=f"{name} tau={tau}")
        for x, y in zip(got[5:], advance_pose(p, A, v, w, A_T, sim.s, tau)):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-15 * max(1.0, np.abs(y).max()))
        np.testing.assert_array_equal(s_got, sim.s)
        assert np.abs(w[3:]).max() > 10.0  # the wheelsets spin: the angular velocities are exercised
    sim.s = s0


@pytest.fixture(scope="module")
def sim():
    return make_sim()


def test_step_state_equals_the_numpy_calls(sim):
    check_step_state(sim)


def test_step_state_interpreted_equals_the_numpy_calls():
    code = f"""
import sys; sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(Path(__file__).parent)!r})
from vehicle_mbs import _prestep_nb
assert not _prestep_nb.AVAILABLE
import test_vehicle_step_state as T
sim = T.make_sim()
assert sim.fast_forces is False
T.check_step_state(sim)
print("OK")
"""
    env = dict(os.environ, RAILCOSIM_NUMBA="0")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "OK" in r.stdout
