"""scenarios.records.records_from_mcap: figures and tables regenerated from an MCAP log alone.

A log is written with cosim's own writer (cosim.log) from loads and observations known by construction; the records
read back must equal them, and the figures/tables made from the log alone must be those of the original records.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.log import CosimRecorder, LogWriter
from cosim.signals import ContactLoads
from scenarios.figures import write_figures
from scenarios.records import records_from_mcap, wheel_forces_from_contact_loads
from scenarios.summary import write_summary
from track_fe.geometry.track_geometry import TrackGeometry

R = 300.0


@pytest.fixture(scope="module")
def geo():
    s = [0, 100, 150, 250, 300]
    k = [0, 0, -1 / R, -1 / R, 0]
    z = np.zeros(len(s))
    return TrackGeometry.from_table(s, k, z, z, gauge=1.668, inclination="1/20")


def _loads(geo, t):
    """8 wheels x (tread, flange) points; treads carry -50 kN vertical and a lateral force growing with t."""
    offsets = np.repeat([10.78, 8.22, -8.22, -10.78], 2)
    side = np.repeat(np.tile([0, 1], 4), 2)
    wheel = np.repeat(np.arange(8), 2)
    m, n = t.size, 16
    s_c = 60.0 + 16.0 * t[:, None] + np.repeat(offsets, 2)[None, :]
    s_rail = np.zeros((m, n))
    for sd in (0, 1):
        cols = side == sd
        s_rail[:, cols] = geo.s_rail(sd, s_c[:, cols].ravel()).reshape(m, -1)
    active = np.zeros((m, n), bool)
    active[:, ::2] = True
    f = np.zeros((m, n, 3))
    f[:, ::2, 2] = -50e3
    f[:, ::2, 1] = 1e3 * t[:, None] * np.arange(1, 9)[None, :]  # along world y: the track runs along +x here
    return ContactLoads(t, side, wheel, s_rail, np.zeros((m, n, 3)), f, active)


def test_records_from_mcap_round_trip(tmp_path, geo):
    t = np.linspace(0.01, 2.0, 200)
    loads = _loads(geo, t)
    path = tmp_path / "coupled.mcap"
    obs_s = np.array([90.0, 200.0])
    with LogWriter(path, {"name": "test"}) as w:
        rec = CosimRecorder(w)
        for i in range(t.size):
            rec.record_loads(loads.sample(i), step=i + 1)
            vert = -1e-4 * np.sin(t[i]) * np.array([[1.0, 1.1], [1.2, 1.3]])
            rec.record_obs("/track/observation", float(t[i]), {"t": np.array(t[i]), "s": obs_s,
                                                                "vertical": vert, "lateral": 0.1 * vert}, i + 1)
    forces, disps = records_from_mcap(path, geo)
    direct = wheel_forces_from_contact_loads(loads, geo)
    for name in ("t", "s_wheel", "f_vertical", "f_lateral"):
        np.testing.assert_array_equal(getattr(forces, name), getattr(direct, name))
    np.testing.assert_allclose(forces.f_vertical, -50e3)
    # the straight part runs along +x: lateral (z x xi) = +y there
    straight = forces.s_wheel[:, 0] < 100.0
    np.testing.assert_allclose(forces.f_lateral[straight, 0], 1e3 * t[straight], rtol=1e-12)
    np.testing.assert_allclose(forces.s_wheel[:, 0], 60.0 + 16.0 * t + 10.78, atol=1e-8)
    assert forces.label == disps.label == "coupled"
    np.testing.assert_array_equal(disps.t, t)
    np.testing.assert_array_equal(disps.s_obs, obs_s)
    # observations are a record, logged in float32 (cosim.log): the values are exactly their float32 roundings
    vert = (-1.2e-4 * np.sin(t)).astype(np.float32).astype(float)
    np.testing.assert_array_equal(disps.vertical[:, 1, 0], vert)
    np.testing.assert_allclose(disps.lateral, 0.1 * disps.vertical, rtol=1.2e-7)

    # figures and tables from the log alone
    figs = write_figures([forces], [disps], geo, tmp_path / "out")
    assert len(figs) == 4 and all(p.stat().st_size > 10_000 for p in figs.values())
    summ = write_summary([forces], geo, tmp_path / "out")
    assert "coupled" in summ["forces_csv"].read_text()


def test_records_from_mcap_without_topics(tmp_path, geo):
    path = tmp_path / "empty.mcap"
    with LogWriter(path, {}) as w:
        w.write("/cosim/coupling", 0.1, {"t": 0.1, "step": 1, "iterations": 1, "residuals": [0.0]})
    assert records_from_mcap(path, geo) == (None, None)


def test_observations_in_world_displacements(geo):
    """cosim.adapters.TrackAdapter layout: u_W per rail, projected on z and z x xi_r (xi_r = +x on the straight
    at 50 m, so lateral = u_y there; at 200 m in the curve only vertical displacements are given)."""
    from scenarios.records import rail_displacements_from_observations

    s_obs = np.array([50.0, 200.0])
    msgs = []
    for i, t in enumerate([0.0, 0.1, 0.1, 0.2]):  # 0.1 logged twice: the first one is kept
        u_l = np.array([[0.0, 1e-4, -2e-4], [0.0, 0.0, -3e-4]]) * (1 + i)
        u_r = np.array([[5e-5, -1e-4, -2e-4], [0.0, 0.0, -4e-4]]) * (1 + i)
        msgs.append({"t": t, "step": i, "s_obs": s_obs.tolist(), "u_W_left": u_l.tolist(), "u_W_right": u_r.tolist()})
    rec = rail_displacements_from_observations(msgs, geo)
    np.testing.assert_array_equal(rec.t, [0.0, 0.1, 0.2])
    np.testing.assert_allclose(rec.vertical[:, 0, 0], -2e-4 * np.array([1, 2, 4]))
    np.testing.assert_allclose(rec.vertical[:, 1, 1], -4e-4 * np.array([1, 2, 4]))
    np.testing.assert_allclose(rec.lateral[:, 0, 0], 1e-4 * np.array([1, 2, 4]), atol=1e-15)
    np.testing.assert_allclose(rec.lateral[:, 0, 1], -1e-4 * np.array([1, 2, 4]), atol=1e-15)
    np.testing.assert_allclose(rec.lateral[:, 1], 0.0, atol=1e-15)
    with pytest.raises(ValueError, match="geometry"):
        rail_displacements_from_observations(msgs, None)


def test_report_from_run_folder(tmp_path, geo):
    """A run folder with a simplified CSV and a coupled MCAP log: both analyses found, figures and tables
    written, the ratio table compares coupled with simplified."""
    from scenarios.records import wheel_forces_from_simplified
    from scenarios.report import collect_records, write_report
    from track_fe.analyses.simplified import SimplifiedConfig

    cfg = SimplifiedConfig()
    t = np.arange(0.0, 8.0, 0.01)
    s_car = 60.0 + 20.0 * t
    d = tmp_path / "run" / "simplified"
    d.mkdir(parents=True)
    cols = ["t", "s_car", "left_vertical_200", "left_lateral_200", "right_vertical_200", "right_lateral_200"]
    pulse = -1e-4 * np.exp(-((s_car - 200.0) / 5.0) ** 2)
    np.savetxt(d / "displacements.csv", np.column_stack([t, s_car, pulse, 0.1 * pulse, pulse, -0.1 * pulse]),
               delimiter=",", header=",".join(cols), comments="")
    simp = wheel_forces_from_simplified(geo, cfg, t, s_car)
    # the coupled log: the simplified loads with the outer (left, right curve) leading wheel x1.25
    side = np.tile([0, 1], 4)
    s_rail = np.stack([geo.s_rail(sd, simp.s_wheel[:, w]) for w, sd in enumerate(side)], axis=1)
    _, A_T = geo.centreline(simp.s_wheel.ravel())
    eta = A_T[:, :, 1].reshape(t.size, 8, 3)
    eta_h = eta * np.array([1.0, 1.0, 0.0])
    eta_h /= np.linalg.norm(eta_h, axis=2, keepdims=True)  # horizontal left direction = z x xi for level rails
    lat = simp.f_lateral.copy()
    lat[:, 0] *= 1.25
    f_W = eta_h * lat[..., None] + np.array([0.0, 0.0, 1.0]) * simp.f_vertical[..., None]
    loads = ContactLoads(t + 1e-3, side, np.arange(8), s_rail, np.zeros((t.size, 8, 3)), f_W,
                         np.ones((t.size, 8), bool))
    with LogWriter(tmp_path / "run" / "coupled" / "coupled.mcap", {}) as w:
        CosimRecorder(w).record_loads(loads)
    forces, disps = collect_records(tmp_path / "run", geo, cfg)
    assert [f.label for f in forces] == ["simplified", "coupled"] and [r.label for r in disps] == ["simplified"]
    paths = write_report(tmp_path / "run", geo, cfg)
    assert {"net_forces_png", "wheelset0_forces_png", "rail_displacements_png", "summary_ratios_csv"} <= set(paths)
    import csv

    with paths["summary_ratios_csv"].open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["analysis"] for r in rows] == ["coupled"] and rows[0]["outer_side"] == "left"
    assert float(rows[0]["ratio_mean"]) == pytest.approx(1.25, rel=1e-6)


def test_report_for_scenario_on_a_simplified_csv(tmp_path):
    """report_for_scenario reads the scenario's geometry and [simplified] table: the table rows of the straight
    150-200 m carry the eq-13 wheel load M g / 8."""
    from scenarios.report import report_for_scenario
    from track_fe.analyses.simplified import load_simplified_config

    cfg = load_simplified_config("scenarios/suburban-short.toml")
    d = tmp_path / "run" / "simplified"
    d.mkdir(parents=True)
    t = np.arange(0.0, 3.0, 0.01)
    s_car = 162.0 + cfg.speed * t
    z = np.zeros_like(t)
    np.savetxt(d / "displacements.csv", np.column_stack([t, s_car, z, z, z, z]), delimiter=",", comments="",
               header="t,s_car,left_vertical_180,left_lateral_180,right_vertical_180,right_lateral_180")
    paths = report_for_scenario("scenarios/suburban-short.toml", tmp_path / "run", tmp_path / "rep")
    import csv

    with paths["summary_forces_csv"].open() as fh:
        rows = [r for r in csv.DictReader(fh) if r["kind"] == "straight"]
    assert rows and all(float(r["vertical_mean_N"]) == pytest.approx(-cfg.vehicle_mass * cfg.g / 8) for r in rows)
