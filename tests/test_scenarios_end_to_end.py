"""The quick-start job end to end: ``railcosim run scenarios/suburban-short.toml`` (issue 7, Verification).

One run of the real short scenario (simplified, realistic and coupled analyses) is shared by the tests below. The
oracles are physical, independent of the code under test: the rails carry the car's weight M g (Newton), the
simplified lateral load in the curve is M v^2 / R (eq 12 with c1 = 1), wheel loads stay in the range a 44.5 t car
on 8 wheels can produce, rail displacements are of the order of a millimetre; and the report rebuilt from the MCAP
logs alone (every CSV/NPZ deleted) is identical to the one of the run.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from scenarios.config import load_scenario
from scenarios.report import collect_records, report_for_scenario
from scenarios.runner import run_scenario

# the whole quick-start job (about 8 minutes on 2 cores): run by .ci/run after the default suite (make test-e2e)
pytestmark = [pytest.mark.slow, pytest.mark.timeout(3000)]

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "suburban-short.toml"
G = 9.81


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("suburban-short")
    summary = run_scenario(SCENARIO, out_dir=out, progress=False)
    scn = load_scenario(SCENARIO)
    return out, summary, scn


def test_every_output_is_present(run):
    out, summary, _ = run
    for mode in ("simplified", "realistic", "coupled"):
        assert summary["modes"][mode]["status"] == "ok", summary["modes"][mode].get("error")
    expected = [
        "simplified/simplified.mcap", "simplified/rail_displacement.pvd", "simplified/displacements.csv.gz",
        "simplified/displacements.png", "realistic/realistic.mcap", "realistic/extract/loads.mcap",
        "realistic/rail_displacement.pvd", "realistic/displacements.png", "coupled/cosim.mcap",
        "report/net_forces.png", "report/wheelset0_forces.png", "report/wheelset1_forces.png",
        "report/rail_displacements.png", "report/summary_forces.csv", "report/summary_ratios.csv",
        "report/summary.md", "run_summary.json",
    ]
    missing = [p for p in expected if not (out / p).is_file() or (out / p).stat().st_size == 0]
    assert not missing, f"missing or empty outputs: {missing}"
    assert list((out / "realistic" / "vtk").glob("*.vtu")), "no VTK frames of the realistic run"


def test_the_coupled_run_covers_the_whole_window_and_reports_its_cost(run):
    out, summary, scn = run
    c = summary["modes"]["coupled"]
    run_cfg = scn.section("vehicle").run
    # the whole vehicle run of the realistic loading (165-585 m at 60 km/h), not a piece of it
    assert c["s_start"] == run_cfg.s_start and c["s_end"] == pytest.approx(run_cfg.s_end)
    assert c["simulated_time"] == pytest.approx((run_cfg.s_end - run_cfg.s_start) / run_cfg.speed)
    H = scn.section("cosim").coupling.macro_step
    assert c["macro_steps"] == round(c["simulated_time"] / H)
    split = c["macro_step_cost_ms"]
    assert set(split) == {"vehicle", "contact", "track", "exchange", "logging", "other"}
    assert all(v >= 0.0 for v in split.values())
    assert sum(split.values()) * 1e-3 * c["macro_steps"] == pytest.approx(c["loop_wall_s"], rel=1e-9)
    assert c["real_time_factor"] == pytest.approx(c["loop_wall_s"] / c["simulated_time"])
    assert c["wall_per_simulated"] == pytest.approx(c["wall_time_s"] / c["simulated_time"])
    forces, disps, _ = _records(run)
    f = forces["coupled"]
    # every wheel's loads from the start of the window to its end, and both observation points passed
    assert f.s_wheel.min() < run_cfg.s_start - 9.0 and f.s_wheel.max() > run_cfg.s_end + 9.0
    d = disps["coupled"]
    assert np.all(np.abs(d.vertical).max(axis=0) > 0.1e-3), "a car passing loads every observed rail"


def _records(run):
    out, _, scn = run
    geometry = scn.section("track").build_geometry()
    forces, disps = collect_records(out, geometry, scn.sections["simplified"])
    return {f.label: f for f in forces}, {d.label: d for d in disps}, scn


def test_weights_balance(run):
    forces, _, scn = _records(run)
    mass = scn.sections["simplified"].vehicle_mass
    for label in ("simplified", "realistic", "coupled"):
        f = forces[label]
        net = f.f_vertical.sum(axis=1)  # on the rails, downwards negative
        # the mean over the run: dynamic oscillations average out, the weight does not
        assert np.mean(net) == pytest.approx(-mass * G, rel=0.03), label


def test_simplified_lateral_load_in_the_curve_is_the_centrifugal_force(run):
    forces, _, scn = _records(run)
    f = forces["simplified"]
    cfg = scn.sections["simplified"]
    in_curve = np.all((f.s_wheel > 260.0) & (f.s_wheel < 440.0), axis=1)  # all 8 wheels in the R = 300 m curve
    assert in_curve.sum() > 10
    net_lat = np.abs(f.f_lateral[in_curve].sum(axis=1))
    expected = cfg.vehicle_mass * cfg.speed ** 2 / 300.0
    # the lateral direction is horizontal, the load acts in the canted plane: cos(phi) ~ 0.998
    np.testing.assert_allclose(net_lat, expected, rtol=0.01)


def test_forces_in_the_expected_range(run):
    forces, _, scn = _records(run)
    static = scn.sections["simplified"].vehicle_mass * G / 8
    for label in ("realistic", "coupled"):
        f = forces[label]
        q = -f.f_vertical
        # wheel loads: positive on average on every wheel; 99.5 % of the samples within [0.2, 2] x static (load
        # transfer to the outer rail and flange contact in the R = 300 m curve, sleeper passing; measured
        # 0.37-1.47 x static for the realistic run)
        assert np.all(np.mean(q, axis=0) > 0.5 * static), label
        lo, hi = np.percentile(q, [0.25, 99.75])
        assert 0.2 * static < lo and hi < 2.0 * static, (label, lo / static, hi / static)
        # lateral forces below Nadal's flange-climb limit (70 deg flange, mu = 0.36: Y/Q < 1.2) at the peaks
        assert np.percentile(np.abs(f.f_lateral), 99.75) < 1.2 * hi, label


def test_rail_displacements_of_the_order_of_a_millimetre(run):
    _, disps, _ = _records(run)
    for label in ("simplified", "realistic"):
        d = disps[label]
        peak = np.abs(d.vertical).max()
        assert 0.1e-3 < peak < 3e-3, (label, peak)
        # laterally the outer rail moves under the flange forces in the curve (soft pads, 50 MN/m): at most a few mm
        assert 0.01e-3 < np.abs(d.lateral).max() < 3e-3, label


def test_report_is_regenerated_from_the_mcap_logs_alone(run, tmp_path):
    out, _, _ = run
    logs_only = tmp_path / "logs"
    for mcap in out.rglob("*.mcap"):
        dst = logs_only / mcap.relative_to(out)
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(mcap, dst)
    assert not list(logs_only.rglob("*.csv")) and not list(logs_only.rglob("*.npz"))
    paths = report_for_scenario(SCENARIO, logs_only, logs_only / "report")
    assert (logs_only / "report" / "summary_forces.csv").read_text() == \
        (out / "report" / "summary_forces.csv").read_text()
    assert set(paths) >= {"net_forces_png", "rail_displacements_png", "summary_markdown"}
