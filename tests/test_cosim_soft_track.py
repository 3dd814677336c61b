"""The car coupled to a soft track (issue 20, "Soft coupled track"): pads 10 x softer than the case study's.

With the case-study pads (2.5e8 N/m) the rail deflects ~0.45 mm under a wheel (tests/test_cosim_coupled_start.py);
with 2.5e7 N/m, 0.86 mm (the ballast carries the rest of the compliance), and both directions of the coupling
must be right:

* the rail deflection under each wheel (the logged rail state at the stations, interpolated at the wheel's contact
  point) equals the static solve of the track under the coupled wheel loads logged at the same time (the car
  runs at 16.7 m/s, far below the track's critical speed: quasi-static);
* the car body, the bogies and the wheelsets stand lower than on rigid rails by the mean rail deflection under
  their wheels (the same wheel loads, so the same suspension and Hertz deflections).

The oracle is independent of the coupled path: track_fe's own full-length static solve (``TrackSimulation``
with ``method = "full"``, i.e. ``K u = f`` over the whole mesh, built from the ``[track]`` table, the logged loads
turned into ``RailLoads`` here) read by track_fe's numpy equation 10 (``region_io.rail_displacement``), never
through cosim's ``TrackAdapter`` / ``FieldProvider`` nor the compiled reader of the run. Perturbed once each
(2026-12-21, monkeypatched from a sitecustomize, nothing of it committed):

* the rail displacement scaled by 0.9 on the track side (``cosim.adapters.TrackAdapter.rail_state``: what the
  car is sent and what is logged) fails both tests: the rail under the wheels -0.773 mm against the static
  solve's -0.863 mm (all 8 wheels, 10.5 % off against rtol 1.5 %), the car body's drop 0.790 mm against the
  static deflection's 0.857 mm (67 um against 30 um);
* scaled by 0.9 on the vehicle side (``cosim.adapters.FieldProvider.rail_state/rail_states``: what the car
  reads) fails the car's drop the same way (0.790 against 0.857 mm), while the rail deflection under the wheels
  stays right (the loads are the car's weight either way), as it should.

The run: scenarios/suburban-short.toml with every axle on the straight (car centre at 165 m), 20 ms coupled at the
explicit 0.1 ms macro step (pinned: the scenario now ships 0.5 ms with the interface
Jacobians), in-process transport.
"""

from pathlib import Path

import numpy as np
import pytest

from cosim.adapters import RealCase, build_vehicle_simulation
from cosim.config import cosim_section_from_mapping
from cosim.logread import loads_history, rail_history, read_log
from cosim.modes import run_coupled
from railcore.strict import load_toml

PAD_K_VERT = 2.5e7  # N/m per rail seat: the case study's 2.5e8 / 10


def _rail_z_at(rs, side, s):
    """Vertical rail displacement (m) of rail ``side`` at arc lengths s (k,), interpolated between stations."""
    m = np.asarray(rs.side) == side
    ss = np.asarray(rs.s_rail)[m]
    uz = np.asarray(rs.u_W).reshape(-1, 3)[m, 2]
    o = np.argsort(ss)
    return np.interp(s, ss[o], uz[o])


def _wheel_deflections(rs, L, k):
    """Per wheel (8,) the mean vertical rail displacement (m) at its active contact points of load sample k."""
    out = np.zeros(8)
    for w in range(8):
        j = np.flatnonzero((np.asarray(L.wheel) == w) & L.active[k])
        out[w] = np.mean([_rail_z_at(rs, int(L.side[i]), L.s_rail[k, i]) for i in j])
    return out


def _static_deflections(case, L, k, rs):
    """The oracle: per wheel (8,) the mean vertical rail displacement (m) at its active contact points of track_fe's
    full-length static equilibrium under the logged loads of sample ``k``, read at the logged stations ``rs`` by
    track_fe's numpy equation 10 and interpolated between them like the logged state (:func:`_wheel_deflections`).
    Nothing of cosim's adapters or the run's compiled reader is used."""
    import dataclasses
    from types import SimpleNamespace

    from track_fe.config import track_config_from_mapping
    from track_fe.dynamics.region_io import rail_displacement
    from track_fe.loads.rail_loads import RailLoads
    from track_fe.loads.simulation import TrackSimulation

    cfg = track_config_from_mapping(case.doc["track"], "track", base_dir=Path("scenarios"))
    sim = TrackSimulation(cfg, dataclasses.replace(cfg.integration, method="full"))
    sim.start(RailLoads(np.asarray(L.side), L.s_rail[k], L.p_contact_W[k], L.f_W[k], L.active[k]))
    side, s_st = np.asarray(rs.side), np.asarray(rs.s_rail)
    u = np.zeros((s_st.size, 3))
    for sd in (0, 1):
        m = side == sd
        u[m] = rail_displacement(sim.model, sd, s_st[m], sim.state)[0]
    return _wheel_deflections(SimpleNamespace(side=side, s_rail=s_st, u_W=u), L, k)


@pytest.fixture(scope="module")
def soft_run(tmp_path_factory):
    doc = load_toml("scenarios/suburban-short.toml")
    doc["track"]["pad"]["k_vert"] = PAD_K_VERT
    doc["vehicle"].setdefault("solver", {})["dt"] = 1e-4
    doc["cosim"]["observation_points"] = []
    doc["cosim"]["log_every"] = 20  # rail states every 2 ms (the test's instants), whatever the demo logs
    # the soft track's static start takes longer than the stiff one's; on a busy machine more than the default 60 s
    doc["cosim"]["coupling"].update({"timeout": 900.0, "connect_timeout": 900.0})
    # the explicit exchange at 0.1 ms this test was written for (the scenario's own is Gauss-Seidel at 0.5 ms with
    # the interface Jacobians): vehicle, track and macro step 0.1 ms
    doc["cosim"]["track_dt"] = 1e-4
    doc["cosim"]["coupling"].update({"macro_step": 1e-4, "interface_jacobians": False, "extrapolation": "linear"})
    case = RealCase(doc, "scenarios", cosim_section_from_mapping(doc["cosim"]))
    out = tmp_path_factory.mktemp("soft")
    res = run_coupled(case, out, transport="inprocess", duration=0.02, progress=False, log_process=False)
    return case, read_log(res.files["cosim_mcap"])


def test_rail_deflection_under_the_wheels_is_the_static_solve_of_the_coupled_loads(soft_run):
    case, log = soft_run
    L = loads_history(log)
    rails = rail_history(log)
    rs = rails[-2]  # t = 18 ms (the last rail state, 20 ms, is after the last load sample)
    k = int(np.argmin(np.abs(L.t - float(rs.t))))
    assert abs(L.t[k] - float(rs.t)) < 1e-9 and L.t[k] > 0.015
    dyn = _wheel_deflections(rs, L, k)
    # oracle: track_fe's full-length static equilibrium under the loads of that instant (independent of the run)
    static = _static_deflections(case, L, k, rs)
    assert np.all(static < -0.7e-3)  # 0.86 mm measured: 10 x softer pads than the case study's (~0.45 mm)
    # measured (2026-12-21): within 0.51 % (-0.51 / +0.40 / -0.28 / +0.21 % per wheelset: the sleeper-passing
    # dynamics at 28 Hz); a 10 % error in the loads applied to the track or in the rail state the track reports
    # fails it
    np.testing.assert_allclose(dyn, static, rtol=0.015)


def test_car_stands_lower_by_the_rail_deflection(soft_run):
    case, log = soft_run
    L = loads_history(log)
    rails = rail_history(log)
    rs0 = rails[0]
    k0 = int(np.argmin(np.abs(L.t - float(rs0.t))))
    # (8,) m: the static deflection under the first loads (the car settled on it), by the independent oracle
    d_w = _static_deflections(case, L, k0, rs0)
    v0 = log.topic("/vehicle/state")[0]
    z_coupled = np.asarray(v0["p_W"], dtype=float).reshape(7, 3)[:, 2]
    rigid = build_vehicle_simulation(case)  # the same car on rigid rails, settled at the same place
    rigid.settle(max_time=4.0, tol=1e-6, start_running=False)
    z_rigid = rigid.read_states()[0][:, 2]
    drop = z_coupled - z_rigid
    ws = d_w.reshape(4, 2).mean(axis=1)
    want = np.concatenate([[d_w.mean()], [ws[:2].mean(), ws[2:].mean()], ws])
    # measured (2026-12-21): car body 0.8779 mm against 0.8573 mm (the coupled settling stops at body speeds
    # < 1e-4 m/s, which leaves up to ~20 um of its 1.1 Hz bounce), bogies within 7.1 um, wheelsets within 5.1 um
    # (the contact point's share of the rail's roll); the drop is 0.86 mm, so 10 % (86 um) fails all of them
    assert abs(drop[0] - want[0]) < 3e-5, (drop[0], want[0])
    np.testing.assert_allclose(drop[1:], want[1:], rtol=0, atol=1e-5)

