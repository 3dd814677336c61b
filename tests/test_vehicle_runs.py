"""Runner, outputs and derailment detection: the run stops with a clear message and keeps what it computed."""

import csv
import json

import numpy as np
import pytest

from railcore.strict import ConfigError, from_mapping
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import TrackGeometry
from vehicle_mbs.config import load_vehicle_config
from vehicle_mbs.run import run_rigid
from vehicle_mbs.simulation import Derailment, VehicleSimulation
from vehicle_mbs.track import FlexibleTrack, PrescribedRailMotion


@pytest.fixture(scope="module")
def straight():
    return TrackGeometry.from_config(from_mapping(GeometryConfig, {
        "gauge": 1.435, "inclination": "1/40", "centroid_depth": 0.09105,
        "segments": [{"kind": "straight", "start": 0.0, "length": 120.0}]}))


def test_run_rigid_writes_csv_and_stops_on_flange_climb_limit(straight, tmp_path):
    # a Y/Q limit far below the centred wheel's own Y/Q (~0.002) must trip the flange-climb detector
    cfg = load_vehicle_config("manchester_passenger", {
        "run": {"s_start": 30.0}, "solver": {"dt": 1e-3, "settle_time": 0.3, "record_every": 2,
                                             "derailment": {"yq_limit": 1e-4, "yq_time": 0.02}}})
    res = run_rigid(cfg, straight, t_end=0.5, out=tmp_path, progress=False)
    assert res.derailment is not None and "flange climb" in res.derailment and "wheelset" in res.derailment
    assert 0.015 < res.simulated_time < 0.1
    rows = list(csv.DictReader(open(tmp_path / "wheel_loads.csv")))
    assert len(rows) >= 8  # what was computed before the stop is kept (a record every 2 steps)
    assert {"t", "s_car", "speed", "w1l_Q", "w4r_YQ", "w2l_s_rail", "w3r_flange"} <= set(rows[0])
    summary = json.loads((tmp_path / "run_summary.json").read_text())
    assert summary["derailment"] == res.derailment
    assert (tmp_path / "bodies.csv").is_file() and (tmp_path / "results.npz").is_file()


def test_wheel_losing_contact_derails(straight):
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 30.0},
                                                       "solver": {"dt": 1e-3, "settle_time": 0.3,
                                                                                  "record_every": 2}})
    # the left rail drops away by 5 cm from t = 0.1 s on
    drop = PrescribedRailMotion(lambda side, s, t: (np.array([0.0, 0.0, -0.05]), np.zeros(3))
                                if side == 0 and t > 0.1 else None)
    sim = VehicleSimulation(cfg, straight, FlexibleTrack(straight, drop))
    sim.settle()
    with pytest.raises(Derailment, match="no wheel-rail contact") as exc:
        sim.advance(1.0)
    assert 0.14 < exc.value.info["t"] < 0.2 and "left" in exc.value.info["wheel"]
    assert len(sim.results()["t"]) > 50
    with pytest.raises(Derailment):  # a derailed run stays stopped
        sim.advance(1.0)


def test_too_large_step_for_the_speed_is_refused(straight):
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 30.0, "speed": 2.0},
                                                       "solver": {"dt": 1e-3}})
    with pytest.raises(ConfigError, match="solver.dt"):
        VehicleSimulation(cfg, straight)


def test_cli_vehicle_command(tmp_path):
    from scenarios.cli import main

    rc = main(["vehicle", "manchester_passenger_iberian", "--out", str(tmp_path), "--s-start", "40",
               "--t-end", "0.1", "--dt", "1e-3", "--no-progress"])
    assert rc == 0
    data = np.genfromtxt(tmp_path / "wheel_loads.csv", delimiter=",", names=True)
    from vehicle_mbs.config import load_vehicle_config

    every = load_vehicle_config("manchester_passenger_iberian").solver.record_every
    assert len(data) == int(np.ceil(100 / every))  # t_end 0.1 s, dt 1 ms, a record every record_every steps
    Q = np.column_stack([data[f"w{k}{s}_Q"] for k in range(1, 5) for s in "lr"])
    W = (32000 + 2 * 2615 + 4 * 1813) * 9.81
    assert Q.sum(axis=1).mean() == pytest.approx(W, rel=5e-3)
    assert main(["vehicle", "manchester_passenger_iberian", "--out", str(tmp_path), "--speed", "-1"]) == 2
    assert main(["vehicle", "manchester_passenger", "--out", str(tmp_path)]) == 2  # 1435 wheelset on 1668 track
