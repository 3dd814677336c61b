"""The coupled analysis of a scenario (issue 17): its stretch (by default the vehicle run's whole range), the
cost figures of run_summary.json, the progress bar.

Oracles: the stretch is the closed form (s_end - s_start) / speed from the scenario's own numbers; the cost split
adds up to the loop's wall time by construction of the inputs; the progress bar's shown time is the sum of the
updates."""

from __future__ import annotations

import io
from pathlib import Path
from types import SimpleNamespace

import pytest

from railcore.strict import ConfigError
from scenarios.config import load_scenario
from scenarios.runner import coupled_case, coupled_cost, coupled_range, run_scenario

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "scenarios" / "suburban-short.toml"
FULL = ROOT / "scenarios" / "suburban.toml"
V = 16.666666666666668  # m/s, [vehicle.run] speed of both scenarios (the vehicle file's 60 km/h)


def _scenario(tmp_path: Path, replace: dict[str, str], src: Path = SHORT) -> Path:
    text = src.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / src.name
    p.write_text(text)
    return p


def test_the_coupled_run_covers_the_whole_vehicle_run_by_default():
    s0, T = coupled_range(load_scenario(SHORT))
    assert s0 == 165.0 and T == pytest.approx((585.0 - 165.0) / V, rel=1e-12)
    scn = load_scenario(FULL)
    s0, T = coupled_range(scn)
    # the whole line: [vehicle.run] s_start = 15 m to the default end (front axle 5 m before the end of the line)
    from vehicle_mbs.config import track_end_for_car

    s_end = track_end_for_car(scn.section("vehicle"), scn.section("track").build_geometry())
    assert s0 == 15.0 and T == pytest.approx((s_end - 15.0) / V, rel=1e-12)
    assert 1440.0 < s_end < 1460.8 and 85.0 < T < 87.0
    # the same range as the realistic loading's vehicle run
    from scenarios.runner import _vehicle_run_time

    assert T == pytest.approx(_vehicle_run_time(scn), rel=1e-12)
    case, s0, _ = coupled_case(scn)
    assert case.doc["vehicle"]["solver"]["dt"] == scn.run.coupled_vehicle_dt
    assert case.doc["vehicle"].get("run", {}).get("s_start", 15.0) == 15.0 and s0 == 15.0


def test_a_chosen_start_runs_to_the_end_or_for_the_given_duration(tmp_path):
    p = _scenario(tmp_path, {"coupled_vehicle_dt = 5.0e-4": "coupled_vehicle_dt = 5.0e-4\ncoupled_s_start = 330.0"})
    s0, T = coupled_range(load_scenario(p))
    assert s0 == 330.0 and T == pytest.approx((585.0 - 330.0) / V, rel=1e-12)
    case, s0, _ = coupled_case(load_scenario(p))
    assert case.doc["vehicle"]["run"]["s_start"] == 330.0 and "s_end" not in case.doc["vehicle"]["run"]
    p = _scenario(tmp_path, {"coupled_vehicle_dt = 5.0e-4": "coupled_vehicle_dt = 5.0e-4\ncoupled_s_start = 330.0",
                             "log_every = 10 ": "duration = 2.5\nlog_every = 10 "})
    assert coupled_range(load_scenario(p)) == (330.0, 2.5)


def test_a_coupled_stretch_off_the_track_is_an_error_before_anything_is_written(tmp_path):
    p = _scenario(tmp_path, {"log_every = 10 ": "duration = 30.0\nlog_every = 10 "})
    with pytest.raises(ConfigError, match="beyond the last car position on the track"):
        coupled_range(load_scenario(p))
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match="cosim.duration"):
        run_scenario(p, out, only=["coupled"], progress=False)
    assert not out.exists()
    p = _scenario(tmp_path, {"coupled_vehicle_dt = 5.0e-4": "coupled_vehicle_dt = 5.0e-4\ncoupled_s_start = 590.0"})
    with pytest.raises(ConfigError, match="has no length"):
        coupled_range(load_scenario(p))


def test_the_cost_split_adds_up_to_the_loop():
    wall = {"vehicle": 30.0, "contact": 10.0, "track": 25.0, "exchange": 8.0, "logging": 1.0, "total": 70.0,
            "startup": 3.0, "setup": 20.0}
    res = SimpleNamespace(wall=wall, info={"result": SimpleNamespace(steps=1000)})
    c = coupled_cost(res, 0.5)
    split = c["macro_step_cost_ms"]
    assert split["vehicle"] == pytest.approx(20.0) and split["contact"] == pytest.approx(10.0)
    assert split["other"] == pytest.approx(67.0 - 64.0)  # the loop (total - startup) less the parts
    assert sum(split.values()) == pytest.approx(1e3 * 67.0 / 1000)
    assert c["real_time_factor"] == pytest.approx(67.0 / 0.5) and c["macro_step_s"] == pytest.approx(5e-4)
    assert c["setup_s"] == pytest.approx(23.0) and c["macro_steps"] == 1000


def test_the_progress_bar_shows_simulated_time_position_and_speed():
    from cosim.progress import SimProgress

    buf = io.StringIO()
    pos = iter(range(10 ** 6))
    bar = SimProgress(0.01, "cosim", position=lambda: 100.0 + next(pos), mininterval=0.0, file=buf)
    for _ in range(20):
        bar.update(5e-4)
    bar.close()
    assert bar.bar.n == pytest.approx(0.01)
    text = buf.getvalue()
    assert "0.01/0.01 s sim" in text and "s = 1" in text and "s wall/s sim" in text

    def broken() -> float:
        raise RuntimeError("no position")

    bar = SimProgress(1.0, "cosim", position=broken, mininterval=0.0, file=io.StringIO())
    bar.update(0.5)  # a failing position never ends the run
    bar.close()
