"""scenarios.summary / scenarios.records: sections, per-section statistics and ratios against values known by
construction; the simplified loading's net force against equations 12-13 on the real case-study geometry."""

from __future__ import annotations

import csv
from types import SimpleNamespace

import numpy as np
import pytest

from scenarios.records import (
    N_WHEELS,
    RailDisplacementHistory,
    WheelForceHistory,
    rail_displacements_from_csv,
    vertical_lateral,
    wheel_forces_from_contact_loads,
    wheel_forces_from_simplified,
    wheel_forces_from_vehicle,
    wheel_forces_from_vehicle_npz,
)
from scenarios.summary import (
    curve_ratio_rows,
    outer_side,
    section_force_rows,
    section_of,
    track_sections,
    write_summary,
)
from track_fe.analyses.simplified import SimplifiedConfig
from track_fe.geometry.track_geometry import TrackGeometry

R = 300.0


@pytest.fixture(scope="module")
def two_curves():
    """Straight 0-100, clothoid 100-150, RIGHT curve 150-250, clothoid 250-300, straight 300-400, clothoid
    400-450, LEFT curve 450-550, clothoid 550-600 (m), no cant."""
    s = [0, 100, 150, 250, 300, 400, 450, 550, 600]
    k = [0, 0, -1 / R, -1 / R, 0, 0, 1 / R, 1 / R, 0]
    z = np.zeros(len(s))
    return TrackGeometry.from_table(s, k, z, z, gauge=1.668, inclination="1/20")


@pytest.fixture(scope="module")
def short_geometry():
    from track_fe.config import load_track_config

    return load_track_config("scenarios/suburban-short.toml").build_geometry()


def test_sections_of_synthetic_table(two_curves):
    secs = track_sections(two_curves)
    got = [(x.kind, x.s_from, x.s_to, x.direction) for x in secs]
    assert got == [("straight", 0, 100, None), ("transition", 100, 150, "right"), ("curve", 150, 250, "right"),
                   ("transition", 250, 300, "right"), ("straight", 300, 400, None),
                   ("transition", 400, 450, "left"), ("curve", 450, 550, "left"), ("transition", 550, 600, "left")]
    assert secs[2].kappa_max == pytest.approx(-1 / R) and secs[6].kappa_max == pytest.approx(1 / R)


def test_sections_of_case_study_window(short_geometry):
    # suburban.toml segments: straight to 200, clothoid 200-250, right R300 250-450, clothoid 450-500, straight;
    # the window 150-600 m keeps only what lies inside it
    got = [(x.kind, x.s_from, x.s_to) for x in track_sections(short_geometry)]
    assert got == [("straight", 150, 200), ("transition", 200, 250), ("curve", 250, 450),
                   ("transition", 450, 500), ("straight", 500, 600)]


def test_outer_side_convention():
    # kappa > 0 turns left: the outer rail is the right one (side 1); a right curve's outer rail is the left one
    assert outer_side(1 / R) == 1 and outer_side(-1 / R) == 0 and outer_side(0.0) is None


def test_section_of_half_open(two_curves):
    secs = track_sections(two_curves)
    idx = section_of(secs, np.array([0.0, 99.999, 100.0, 150.0, 600.0, 600.1, -1.0]))
    assert idx.tolist() == [0, 0, 1, 2, 7, -1, -1]


def _moving(h: float = 2.0**-6, v: float = 10.0):
    """Wheels moving over 0..600 m: wheel w at s = s0 + v t + offset, sampled so that every wheel visits the
    same grid s = k h (h and the offsets are binary fractions: the grid is exact in floating point)."""
    offsets = np.array([12.0, 12.0, 10.0, 10.0, -10.0, -10.0, -12.0, -12.0])
    s_car = 12.0 + h * np.arange(int(576.0 / h) + 1)
    t = (s_car - s_car[0]) / v
    s_wheel = s_car[:, None] + offsets[None, :]
    return t, s_wheel


def test_constant_ramp_and_sine_statistics(two_curves):
    """Constant vertical force, lateral ramp and sine: means and peaks known in closed form."""
    h = 2.0**-6
    t, s_w = _moving(h)
    w_const = -1000.0 * (1 + np.arange(N_WHEELS))
    fv = np.broadcast_to(w_const, s_w.shape).copy()
    lam, amp, alpha = 25.0, 3000.0, 2.0
    fl = alpha * s_w
    fl[:, 1] = amp * np.sin(2 * np.pi * s_w[:, 1] / lam)
    rec = WheelForceHistory(t=t, s_wheel=s_w, f_vertical=fv, f_lateral=fl, label="synthetic")
    secs = track_sections(two_curves)
    rows = {(r["section"], r["wheel"]): r for r in section_force_rows([rec], secs)}
    n_sine = 0
    for i, sec in enumerate(secs):
        # every wheel visits all grid points of [s_from, s_to) inside its travel range (the last one closed)
        a, b = sec.s_from, sec.s_to
        r0 = rows[(sec.name, "ws0-left")]
        s_in = s_w[(s_w[:, 0] >= a) & ((s_w[:, 0] < b) | ((i == len(secs) - 1) & (s_w[:, 0] == b))), 0]
        lo, hi = s_in.min(), s_in.max()
        assert r0["vertical_mean_N"] == pytest.approx(-1000.0) and r0["vertical_peak_N"] == pytest.approx(-1000.0)
        assert rows[(sec.name, "ws3-right")]["vertical_mean_N"] == pytest.approx(-8000.0)
        # ramp alpha s over the uniform grid [lo, hi]: mean alpha (lo + hi) / 2, peak alpha hi
        assert r0["lateral_mean_N"] == pytest.approx(alpha * (lo + hi) / 2, rel=1e-9)
        assert r0["lateral_peak_N"] == pytest.approx(alpha * hi, rel=1e-9)
        if (b - a) % lam == 0 and lo == a:  # whole periods: mean 0, peak +-amp
            r1 = rows[(sec.name, "ws0-right")]
            assert abs(r1["lateral_mean_N"]) < 1e-6 * amp
            assert abs(r1["lateral_peak_N"]) == pytest.approx(amp, rel=1e-9)
            n_sine += 1
    assert n_sine == 7  # all sections but the first (which the leading wheel enters at 24 m)


def test_outer_rail_ratios_right_and_left_curve(two_curves):
    """Realistic = simplified with the leading wheelset's left wheel x1.5 and right wheel x0.5: the ratio is
    1.5 in the right curve (outer = left) and 0.5 in the left curve (outer = right)."""
    cfg = SimplifiedConfig()
    t = np.arange(0.0, 50.0, 0.01)
    simp = wheel_forces_from_simplified(two_curves, cfg, t, 12.0 + cfg.speed * t * 0.6)
    fl = simp.f_lateral.copy()
    fl[:, 0] *= 1.5
    fl[:, 1] *= 0.5
    fl[:, 2:] *= 7.0  # other wheels must not matter
    real = WheelForceHistory(simp.t, simp.s_wheel, simp.f_vertical, fl, "realistic")
    rows = curve_ratio_rows([simp, real], track_sections(two_curves))
    assert [(r["section"].split()[1], r["outer_side"], r["wheel"]) for r in rows] == [
        ("right", "left", "ws0-left"), ("left", "right", "ws0-right")]
    assert rows[0]["ratio_mean"] == pytest.approx(1.5) and rows[0]["ratio_peak"] == pytest.approx(1.5)
    assert rows[1]["ratio_mean"] == pytest.approx(0.5) and rows[1]["ratio_peak"] == pytest.approx(0.5)
    # outer-rail force ON THE RAIL points outwards: + (left) in the right curve, - in the left curve (eq 12)
    m_w = cfg.vehicle_mass / 8
    assert rows[0]["simplified_lateral_mean_N"] == pytest.approx(m_w * cfg.speed**2 / R, rel=1e-9)
    assert rows[1]["simplified_lateral_mean_N"] == pytest.approx(-m_w * cfg.speed**2 / R, rel=1e-9)


def test_simplified_net_force_equations_12_13(short_geometry):
    """Net force of the simplified loading on the case-study window: -M g vertically at every instant (eq 13),
    and laterally sum_w (M/8) v^2 (-kappa(s_w)) with the clothoid kappa = -(s - 200)/(50 R) (eq 12, c1 = 1)."""
    cfg = SimplifiedConfig(speed=60 / 3.6, vehicle_mass=44482.0)
    s_car = np.linspace(165.0, 585.0, 841)
    rec = wheel_forces_from_simplified(short_geometry, cfg, s_car / cfg.speed, s_car)
    M, g, v = 44482.0, 9.81, 60 / 3.6
    np.testing.assert_allclose(rec.net_vertical, -M * g, rtol=1e-12)

    def kappa(s):  # Figure 9 design, written independently of the geometry code
        return np.select([s < 200, s < 250, s < 450, s < 500], [0.0, -(s - 200) / 50 / R, -1 / R, -(500 - s) / 50 / R],
                         0.0)

    expected = (M / 8) * v**2 * (-kappa(rec.s_wheel)).sum(axis=1)
    np.testing.assert_allclose(rec.net_lateral, expected, rtol=1e-9, atol=1e-6)
    mid = (rec.s_car > 270) & (rec.s_car < 430)  # whole car inside the curve
    np.testing.assert_allclose(rec.net_lateral[mid], M * v**2 / R, rtol=1e-12)
    np.testing.assert_allclose(rec.s_car, s_car, atol=1e-12)


def test_vertical_lateral_directions():
    # rail running along +x: lateral = +y (left); along +y: lateral = -x
    f = np.array([[1.0, 2.0, -3.0], [1.0, 2.0, -3.0]])
    xi = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    v, lat = vertical_lateral(f, xi)
    np.testing.assert_allclose(v, [-3.0, -3.0])
    np.testing.assert_allclose(lat, [2.0, -1.0])


def test_vehicle_and_contact_loads_converters(two_curves, tmp_path):
    """Known forces ON THE WHEEL on the straight along +x -> forces on the rail by Newton III."""
    from contact.slots import NSLOT, slot_index
    from vehicle_mbs.outputs import POINT_DTYPE, WHEEL_DTYPE

    n = 3
    pts = np.zeros((n, 4, NSLOT), dtype=POINT_DTYPE)
    wheels = np.zeros((n, 8), dtype=WHEEL_DTYPE)
    for ws in range(4):
        for side in (0, 1):
            w = 2 * ws + side
            # patch 0 carries the vertical load, patch 2 the lateral one: the wheel's force is their sum
            pts["active"][:, ws, slot_index(side, 0)] = True
            pts["f_normal_W"][:, ws, slot_index(side, 0)] = [0.0, 0.0, 50e3 + w]
            pts["active"][:, ws, slot_index(side, 2)] = True
            pts["f_tangent_W"][:, ws, slot_index(side, 2)] = [0.0, 1e3 * (w + 1), 0.0]
            # inactive patch with a stale force: must be ignored
            pts["f_normal_W"][:, ws, slot_index(side, 1)] = [9e9, 9e9, 9e9]
            wheels["s_rail"][:, w] = two_curves.s_rail(side, np.array([50.0 - 2 * ws]))[0]
    rec = wheel_forces_from_vehicle({"t": np.arange(n) * 1e-3, "points": pts, "wheels": wheels}, two_curves)
    w = np.arange(8)
    np.testing.assert_allclose(rec.f_vertical, np.broadcast_to(-(50e3 + w), (n, 8)))
    np.testing.assert_allclose(rec.f_lateral, np.broadcast_to(-1e3 * (w + 1), (n, 8)), atol=1e-6)
    np.testing.assert_allclose(rec.s_wheel, np.broadcast_to(50.0 - 2 * (w // 2), (n, 8)), atol=1e-6)
    # the same through the results.npz that vehicle_mbs.run.run_rigid writes
    np.savez_compressed(tmp_path / "results.npz", t=np.arange(n) * 1e-3, points=pts, wheels=wheels,
                        speed=np.zeros(n))
    rec_npz = wheel_forces_from_vehicle_npz(tmp_path / "results.npz", two_curves)
    np.testing.assert_array_equal(rec_npz.f_lateral, rec.f_lateral)

    # the same as a ContactLoads-like history: 2 points per wheel, second inactive
    side = np.repeat(np.tile([0, 1], 4), 2)
    wheel = np.repeat(np.arange(8), 2)
    f_W = np.zeros((n, 16, 3))
    f_W[:, ::2] = np.stack([np.zeros(8), -1e3 * (w + 1), -(50e3 + w)], axis=1)
    active = np.zeros((n, 16), bool)
    active[:, ::2] = True
    s_rail = np.repeat(wheels["s_rail"][0], 2)[None, :].repeat(n, 0)
    loads = SimpleNamespace(t=np.arange(n) * 1e-3, side=side, wheel=wheel, s_rail=s_rail, f_W=f_W + ~active[..., None],
                            active=active)
    rec2 = wheel_forces_from_contact_loads(loads, two_curves)
    np.testing.assert_allclose(rec2.f_vertical, rec.f_vertical)
    np.testing.assert_allclose(rec2.f_lateral, rec.f_lateral, atol=1e-6)
    np.testing.assert_allclose(rec2.s_wheel, rec.s_wheel, atol=1e-9)
    # track_fe.analyses.recorded.LoadHistory layout: side (m, k)
    loads3 = SimpleNamespace(**{**vars(loads), "side": np.broadcast_to(side, (n, 16))})
    np.testing.assert_array_equal(wheel_forces_from_contact_loads(loads3, two_curves).f_lateral, rec2.f_lateral)


def test_displacement_csv_roundtrip(tmp_path):
    t = np.array([0.0, 0.1, 0.2])
    cols = ["t", "s_car"]
    data = [t, 100 + t]
    for s in (180.0, 350.5):
        for side in ("left", "right"):
            cols += [f"{side}_vertical_{s:g}", f"{side}_lateral_{s:g}"]
            data += [-(s + (side == "right")) * 1e-6 * (1 + t), s * 1e-7 * (1 + t) * (1 if side == "left" else -1)]
    p = tmp_path / "displacements.csv"
    np.savetxt(p, np.column_stack(data), delimiter=",", header=",".join(cols), comments="")
    rec = rail_displacements_from_csv(p)
    assert isinstance(rec, RailDisplacementHistory)
    np.testing.assert_allclose(rec.s_obs, [180.0, 350.5])
    np.testing.assert_allclose(rec.vertical[:, 1, 1], -351.5e-6 * (1 + t))
    np.testing.assert_allclose(rec.lateral[:, 0, 1], -180e-7 * (1 + t))
    stacked = np.stack([rec.vertical, rec.lateral], axis=-1)
    again = RailDisplacementHistory.from_components(rec.t, rec.s_obs, stacked, "x")
    np.testing.assert_array_equal(again.lateral, rec.lateral)
    np.testing.assert_array_equal(again.vertical, rec.vertical)


def test_write_summary_files(tmp_path, two_curves):
    cfg = SimplifiedConfig()
    t = np.arange(0.0, 30.0, 0.02)
    simp = wheel_forces_from_simplified(two_curves, cfg, t, 12.0 + 19.0 * t)
    real = WheelForceHistory(simp.t, simp.s_wheel, 1.1 * simp.f_vertical, 2.0 * simp.f_lateral, "realistic")
    paths = write_summary([simp, real], two_curves, tmp_path)
    with paths["ratios_csv"].open() as fh:
        ratios = list(csv.DictReader(fh))
    assert len(ratios) == 2 and all(float(r["ratio_mean"]) == pytest.approx(2.0) for r in ratios)
    with paths["forces_csv"].open() as fh:
        forces = list(csv.DictReader(fh))
    assert len(forces) == 2 * 8 * 8  # 2 analyses x 8 sections x 8 wheels
    md = paths["markdown"].read_text()
    assert "| realistic | curve right 150.0-250.0 m |" in md and md.count("\n|") > 2 * 64


def test_record_shape_checks():
    with pytest.raises(ValueError, match="f_vertical"):
        WheelForceHistory(np.zeros(3), np.zeros((3, 8)), np.zeros((3, 7)), np.zeros((3, 8)), "x")
    with pytest.raises(ValueError, match="lateral"):
        RailDisplacementHistory(np.zeros(3), np.zeros(2), np.zeros((3, 2, 2)), np.zeros((3, 2, 1)), "x")
