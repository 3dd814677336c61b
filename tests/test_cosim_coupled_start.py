"""The coupled run starts from the static equilibrium of the COUPLED system: the car settles on the FE track's
static deflection (fixed-point rounds of vehicle settling and track_fe static solve, ``make_vehicle(coupled=True)``),
so at t = 0+ the wheels neither drop onto the rails nor lift off (before: the car settled on rigid rails, the FE
track started ~0.45 mm lower, the wheels lost contact for 2 ms and the loads swung between 0 and 100 kN)."""

import numpy as np

from cosim.adapters import RealCase
from cosim.config import cosim_section_from_mapping
from cosim.logread import loads_history, read_log
from cosim.modes import run_coupled
from railcore.strict import load_toml

MASS = 44482.0  # kg, the Manchester car (32000 + 2 x 2615 + 4 x 1813), scenarios/suburban-short.toml [simplified]


def test_coupled_run_starts_in_static_equilibrium(tmp_path):
    doc = load_toml("scenarios/suburban-short.toml")  # car centre at s = 165 m: every axle on the straight
    doc["vehicle"].setdefault("solver", {})["dt"] = 1e-4  # 0.1 ms vehicle steps: 200 load samples in 20 ms
    doc["cosim"]["observation_points"] = []
    case = RealCase(doc, "scenarios", cosim_section_from_mapping(doc["cosim"]))  # the scenario's exchange
    res = run_coupled(case, tmp_path, transport="inprocess", duration=0.02, progress=False, log_process=False)
    L = loads_history(read_log(res.files["cosim_mcap"]))
    assert L.m >= 190 and L.t[-1] > 0.019
    fz = -np.where(L.active[..., None], L.f_W, 0.0)[..., 2]  # downward force on the rail, N
    Q = np.zeros((L.m, 8))
    for j in range(L.n):
        Q[:, L.wheel[j]] += fz[:, j]
    # oracle: on a straight level track the symmetric car puts 1/8 of its weight on every wheel
    Q_static = MASS * 9.81 / 8
    dev = np.abs(Q / Q_static - 1.0)
    assert dev[0].max() < 0.005  # the first step sees the state the car settled on
    # the remaining wobble is the car starting to run over discrete sleepers (0.6 m, 28 Hz at 60 km/h)
    assert dev.max() < 0.05, f"max |Q/Q_static - 1| = {dev.max():.3f} in the first 20 ms"
    assert np.abs(Q.mean(axis=0) / Q_static - 1.0).max() < 0.02


def test_coupled_creep_forces_are_smooth_with_the_contact_dampers(tmp_path):
    """In the R = 300 m curve at 0.1 ms steps the creep forces evaluated by the vehicle and applied to the light
    rail as zero-order-hold loads drove a 3.3 kHz limit cycle (step-to-step change of the tread lateral forces
    15-27 kN, std 10-16 kN, on rigid rails 0.3 kN); with the contact dampers (the default) the track integrates
    their rail-velocity part implicitly and the tread forces change smoothly from step to step."""
    doc = load_toml("scenarios/suburban-short.toml")
    doc["vehicle"]["run"] = {"s_start": 330.0, "s_end": 585.0}  # every axle in the curve
    doc["vehicle"].setdefault("solver", {})["dt"] = 1e-4
    doc["cosim"]["observation_points"] = []
    # the explicit exchange at 0.1 ms steps this test is about (the scenario's own runs Gauss-Seidel at 0.5 ms with
    # the interface Jacobians), with its rate of the dampers' records (every 5 ms)
    doc["cosim"].update({"track_dt": 1e-4, "log_every": 50})
    doc["cosim"]["coupling"].update({"macro_step": 1e-4, "interface_jacobians": False, "extrapolation": "linear"})
    case = RealCase(doc, "scenarios", cosim_section_from_mapping(doc["cosim"]))
    res = run_coupled(case, tmp_path, transport="inprocess", duration=0.03, progress=False, log_process=False)
    log = read_log(res.files["cosim_mcap"])
    L = loads_history(log)
    # the dampers went over the wire and into the log (their own topic, every log_every macro steps)
    damp = log.topic("/cosim/dampers")
    assert len(damp) == len(L.t) // case.cosim.log_every and np.abs(np.array(damp[-1]["c_W"])).max() > 1e3
    tread = np.flatnonzero(L.patch == 0)  # patch 0 of every wheel: the Hertz model's tread-set points
    fy = np.where(L.active[..., None], L.f_W, 0.0)[:, tread, 1]
    on = L.active[:, tread].all(axis=0)
    dfy = np.abs(np.diff(fy[50:, on], axis=0))
    assert on.sum() >= 6
    assert np.percentile(dfy, 99) < 2e3, \
        f"99th percentile of the step-to-step tread lateral force change {np.percentile(dfy, 99):.0f} N"
