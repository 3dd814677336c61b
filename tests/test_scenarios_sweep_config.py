"""Sweep files (scenarios.sweep_config): strict validation with clear errors (CLI exit 2, nothing written), the
points (grid x Latin hypercube x seeds), their hashes, and the shipped sweeps."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from railcore.strict import ConfigError
from scenarios.cli import main
from scenarios.sweep_config import load_sweep
from scenarios.sweep_points import point_toml

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "scenarios" / "suburban-short.toml"


def _write(tmp_path: Path, body: str, base: Path = BASE, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(f'base = "{base}"\n' + body)
    return p


SPEED = '''
analyses = ["vehicle"]
[[parameter]]
key = "vehicle.run.speed"
values = [10.0, 12.0]
'''


@pytest.mark.parametrize("body, match", [
    ("colour = 1\n" + SPEED, "unknown top-level key.*colour"),
    (SPEED.replace("values =", "valus = [1.0]\nvalues ="), r"unknown key.*parameter\[0\]\.valus"),
    (SPEED.replace("vehicle.run.speed", "vehicle.run.sped"), "sped"),
    (SPEED.replace("vehicle.run.speed", "track.mesh.sleeper_spacing.x"), "bad dotted path.*is a value, not a table"),
    (SPEED.replace("vehicle.run.speed", "speed"), "dotted scenario key"),
    (SPEED.replace("12.0", "nan"), r"values\[1\] = nan is not a finite number"),
    (SPEED.replace("12.0", "-5.0"), r"speed.*-5"),
    (SPEED.replace("vehicle.run.speed", "vehicle.friction").replace("[10.0, 12.0]", "[0.3, 1.5]"),
     r"vehicle\.friction = 1\.5: the wheel-rail friction coefficient must be a number in \(0, 1\]"),
    (SPEED.replace("vehicle.run.speed", "vehicle.friction").replace("[10.0, 12.0]", "[0.0]"),
     r"vehicle\.friction = 0\.0"),
    (SPEED.replace("vehicle.run.speed", "vehicle.frictoin"), r"unknown key\(s\) vehicle\.frictoin"),
    (SPEED.replace('["vehicle"]', '["vehicle", "flying"]'), "unknown flying"),
    ('quantities = ["YQ_max", "wear"]\n' + SPEED, "unknown quantity wear"),
    (SPEED + "[assessment]\nquantile = 1.5\n", r"assessment\.quantile"),
    (SPEED + "[assessment]\nwindow = nan\n", r"assessment\.window"),
    (SPEED.replace("values = [10.0, 12.0]", "low = 10.0\nhigh = 12.0"), r"add \[sample\]"),
    (SPEED.replace("values = [10.0, 12.0]", "start = 10.0\nstop = 12.0"), "missing num"),
    (SPEED + "[irregularities]\nseeds = [1, 2]\n", r"need a \[track.irregularities\] table"),
    ('analyses = ["vehicle"]\n', "nothing is swept"),
])
def test_bad_sweep_files_are_clear_errors(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match):
        load_sweep(_write(tmp_path, body))


def test_cli_exits_2_and_writes_nothing(tmp_path, capsys):
    p = _write(tmp_path, SPEED.replace("vehicle.run.speed", "vehicle.run.sped"))
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "railcosim sweep: error:" in err and "sped" in err
    assert not out.exists()
    assert main(["sweep", str(_write(tmp_path, SPEED, name="ok.toml")), "--out", str(out), "--workers", "2",
                 "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert not (out / "points").exists()


def test_points_are_the_product_and_hashes_are_stable(tmp_path):
    body = '''
analyses = ["vehicle"]
[set]
"vehicle.run.s_start" = 200.0
[[parameter]]
key = "vehicle.run.speed"
start = 10.0
stop = 14.0
num = 3
[[parameter]]
key = "track.pad.k_vert"
values = [2.5e8, 1.0e8]
'''
    s1 = load_sweep(_write(tmp_path, body))
    assert [p.params for p in s1.points] == [{"vehicle.run.speed": v, "track.pad.k_vert": k}
                                              for v in (10.0, 12.0, 14.0) for k in (2.5e8, 1.0e8)]
    p = s1.points[3]
    assert p.doc["vehicle"]["run"] == {"s_start": 200.0, "s_end": 585.0, "speed": 12.0}
    assert p.doc["track"]["pad"]["k_vert"] == 1.0e8 and p.doc["track"]["pad"]["k_lat"] == 5.0e7
    s2 = load_sweep(_write(tmp_path, body, name="again.toml"), validate=False)
    assert [q.hash for q in s2.points] == [q.hash for q in s1.points]
    s3 = load_sweep(_write(tmp_path, body.replace("num = 3", "num = 2"), name="other.toml"), validate=False)
    # speeds 10, 14 m/s: the same points as in s1 (whatever else the sweep has), so they would be skipped
    assert [q.hash for q in s3.points] == [s1.points[i].hash for i in (0, 1, 4, 5)]
    s4 = load_sweep(_write(tmp_path, body.replace("stop = 14.0", "stop = 15.0"), name="o4.toml"), validate=False)
    assert s4.points[2].hash not in {q.hash for q in s1.points}  # 12.5 m/s: a new point
    assert len({q.id for q in s1.points}) == 6


def test_friction_is_sweepable_and_reaches_the_contact_law_and_nadals_limit(tmp_path):
    """``vehicle.friction`` of the scenario replaces the vehicle file's friction coefficient: each point's case has
    it as Polach's mu0 and in its Nadal limit (the assessment's Y/Q limit), the other points keep theirs."""
    import math

    from scenarios.sweep import _vehicle_constants
    from vehicle_mbs.contact_setup import contact_config
    from vehicle_mbs.run import load_case

    body = SPEED.replace("vehicle.run.speed", "vehicle.friction").replace("[10.0, 12.0]", "[0.2, 0.36]")
    sw = load_sweep(_write(tmp_path, body))
    assert [p.params for p in sw.points] == [{"vehicle.friction": 0.2}, {"vehicle.friction": 0.36}]
    assert len({p.hash for p in sw.points}) == 2
    for p, mu in zip(sw.points, (0.2, 0.36)):
        path = tmp_path / f"point_{p.id}.toml"
        path.write_text(point_toml(p.doc))
        cfg, _ = load_case(path)
        assert cfg.vehicle.friction == mu
        assert contact_config(cfg.vehicle, cfg.contact).polach.mu0 == mu
        gamma = cfg.vehicle.flange_angle
        assert math.isclose(cfg.vehicle.nadal_limit, (math.tan(gamma) - mu) / (1 + mu * math.tan(gamma)))
        assert _vehicle_constants(path)[1] == mu


def test_latin_hypercube_is_stratified_and_reproducible(tmp_path):
    body = '''
analyses = ["vehicle"]
[[parameter]]
key = "vehicle.run.speed"
low = 10.0
high = 20.0
[[parameter]]
key = "track.pad.k_vert"
low = 0.2e8
high = 0.4e8
[sample]
n = 5
seed = 3
'''
    s = load_sweep(_write(tmp_path, body), validate=False)
    v = np.array([[p.params["vehicle.run.speed"], 1e-8 * p.params["track.pad.k_vert"]] for p in s.points])
    # one sample in each fifth of each range
    assert sorted(np.floor((v[:, 0] - 10.0) / 2.0).astype(int)) == [0, 1, 2, 3, 4]
    assert sorted(np.floor((v[:, 1] - 0.2) / 0.04).astype(int)) == [0, 1, 2, 3, 4]
    again = load_sweep(_write(tmp_path, body, name="b.toml"), validate=False)
    assert [p.params for p in again.points] == [p.params for p in s.points]
    other = load_sweep(_write(tmp_path, body.replace("seed = 3", "seed = 4"), name="c.toml"), validate=False)
    assert [p.params for p in other.points] != [p.params for p in s.points]


def test_relative_files_of_the_base_become_absolute(tmp_path):
    from track_fe.geometry.track_geometry import DATA_DIR

    (tmp_path / "base").mkdir()
    shutil.copy(DATA_DIR / "geometry_suburban.toml", tmp_path / "base" / "line.toml")
    text = BASE.read_text().replace('include = "suburban"', 'include = "line.toml"')
    (tmp_path / "base" / "scn.toml").write_text(text)
    s = load_sweep(_write(tmp_path, SPEED, base=tmp_path / "base" / "scn.toml"))
    inc = s.points[0].doc["track"]["geometry"]["include"]
    assert inc == str((tmp_path / "base" / "line.toml").resolve())
    # the named file is part of the point's identity
    h = s.points[0].hash
    (tmp_path / "base" / "line.toml").write_text((tmp_path / "base" / "line.toml").read_text() + "\n# edited\n")
    assert load_sweep(_write(tmp_path, SPEED, base=tmp_path / "base" / "scn.toml"), validate=False).points[0].hash != h


def test_coupled_points_get_their_own_zenoh_key_prefix(tmp_path):
    s = load_sweep(_write(tmp_path, SPEED.replace('["vehicle"]', '["coupled"]')), validate=False)
    prefixes = [p.doc["cosim"]["zenoh"]["key_prefix"] for p in s.points]
    assert len(set(prefixes)) == 2 and all(pr.startswith("railcosim-sweep-") for pr in prefixes)
    assert all(p.doc["run"]["modes"] == ["coupled"] for p in s.points)
    assert "port" not in s.points[0].doc["cosim"]["zenoh"]  # a free port, picked by each coupled run


@pytest.mark.parametrize("name, n", [("sweep-speed-curve.toml", 7), ("sweep-irregularity-seeds.toml", 5)])
def test_shipped_sweeps_load(name, n):
    s = load_sweep(ROOT / "scenarios" / name)
    assert len(s.points) == n and s.analyses == ("realistic",)
    if "speed" in name:
        kmh = [round(p.params["vehicle.run.speed"] * 3.6, 9) for p in s.points]
        assert kmh == [40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
    else:
        assert [p.doc["track"]["irregularities"]["seed"] for p in s.points] == [7, 11, 23, 42, 101]


def test_table_and_plots_of_a_two_parameter_sweep(tmp_path):
    """write_table / plot_results on synthetic rows: the Parquet and CSV tables hold the rows, every quantity gets
    a plot per swept key, and a full two-parameter grid a heat map."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    from scenarios.sweep import _columns, plot_results, write_table

    body = '''
analyses = ["vehicle"]
quantities = ["YQ_max", "sumY_max"]
[[parameter]]
key = "vehicle.run.speed"
values = [10.0, 12.0, 14.0]
[[parameter]]
key = "track.pad.k_vert"
values = [1.0e8, 2.5e8]
'''
    s = load_sweep(_write(tmp_path, body), validate=False)
    rows = []
    for p in s.points:
        v, k = p.params["vehicle.run.speed"], p.params["track.pad.k_vert"]
        row = {"point": p.id, "index": p.index, "analysis": "vehicle", **p.params, "status": "ok", "error": None}
        row.update(dict.fromkeys(_columns(s.quantities), 0.0))
        row.update(YQ_max=0.01 * v + 1e-10 * k, YQ_limit=1.2, sumY_max=1e3 * v, sumY_limit=46e3)
        rows.append(row)
    files = write_table(rows, tmp_path)
    assert pq.read_table(files["parquet"]).to_pylist() == rows
    assert pacsv.read_csv(files["csv"]).column("YQ_max").to_pylist() == [r["YQ_max"] for r in rows]
    plots = plot_results(s, rows, tmp_path / "plots")
    assert {"YQ_max_vs_vehicle_run_speed", "YQ_max_vs_track_pad_k_vert", "sumY_max_vs_vehicle_run_speed",
            "YQ_max_heatmap_vehicle", "sumY_max_heatmap_vehicle"} <= set(plots)
    assert all(f.stat().st_size > 1000 for f in plots.values())
