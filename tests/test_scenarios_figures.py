"""scenarios.figures: PNGs are written, and the Figure objects hold the expected curves, data and rail names."""

from __future__ import annotations

import numpy as np
import pytest
from png_content import assert_png_plot

from scenarios.figures import plot_net_forces, plot_rail_displacements, plot_wheelset_forces, rail_roles, write_figures
from scenarios.records import RailDisplacementHistory, WheelForceHistory, wheel_forces_from_simplified
from track_fe.analyses.simplified import SimplifiedConfig
from track_fe.geometry.track_geometry import TrackGeometry

R = 300.0


@pytest.fixture(scope="module")
def geo():
    """Straight 0-100, clothoid, RIGHT curve 150-250, clothoid, straight 300-400, clothoid, LEFT curve 450-550,
    clothoid to 600 m."""
    s = [0, 100, 150, 250, 300, 400, 450, 550, 600]
    k = [0, 0, -1 / R, -1 / R, 0, 0, 1 / R, 1 / R, 0]
    z = np.zeros(len(s))
    return TrackGeometry.from_table(s, k, z, z, gauge=1.668, inclination="1/20")


@pytest.fixture(scope="module")
def forces(geo):
    cfg = SimplifiedConfig()
    t = np.arange(0.0, 30.0, 0.05)
    simp = wheel_forces_from_simplified(geo, cfg, t, 12.0 + 19.0 * t)
    real = WheelForceHistory(simp.t, simp.s_wheel, 1.1 * simp.f_vertical, 2.0 * simp.f_lateral, "realistic")
    coup = WheelForceHistory(simp.t, simp.s_wheel, 0.9 * simp.f_vertical, 1.5 * simp.f_lateral, "coupled")
    return [simp, real, coup]


def _disp(label: str, scale: float) -> RailDisplacementHistory:
    t = np.linspace(0.0, 10.0, 201)
    s_obs = np.array([350.0, 200.0, 500.0])  # straight, right curve, left curve
    pulse = np.exp(-((t - 5.0) / 0.3) ** 2)
    vert = -1e-3 * scale * pulse[:, None, None] * np.array([[1.0, 1.2]])[None]  # right rail (side 1) more
    lat = 1e-4 * scale * pulse[:, None, None] * np.array([[1.0, -1.0]])[None]
    return RailDisplacementHistory(t, s_obs, np.repeat(vert, 3, axis=1), np.repeat(lat, 3, axis=1), label)


def _lines(ax):
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def _png_ok(path, fig=None):
    """The PNG holds drawn curves (tests/png_content.py), and with ``fig`` every labelled line's colour is in
    the image: a header check alone passes a figure saved blank or with its lines outside the axes."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    colours = [] if fig is None else sorted({ln.get_color() for ax in fig.axes for ln in _lines(ax)})
    assert_png_plot(path, colours=colours)


def test_png_check_rejects_an_empty_or_off_axis_figure(tmp_path):
    """The content check can fail: the axes of a figure saved without data, or with its curve outside the axis
    limits, have a header and ~10 kB like the real figures but no coloured curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for name, data in (("empty", None), ("off", ([0.0, 1.0], [5.0, 6.0]))):
        fig, ax = plt.subplots(figsize=(8, 5))
        if data is not None:
            ax.plot(*data, color="C0")
            ax.set_ylim(0.0, 1.0)
        ax.set_xlabel("s (m)")
        fig.savefig(tmp_path / f"{name}.png", dpi=100)
        plt.close(fig)
        with pytest.raises(AssertionError, match="coloured|colour"):
            assert_png_plot(tmp_path / f"{name}.png", colours=["C0"])


def test_net_forces_figure(tmp_path, forces, geo):
    fig = plot_net_forces(forces, geo, tmp_path / "net.png")
    _png_ok(tmp_path / "net.png", fig)
    ax_v, ax_l = fig.axes
    for ax in (ax_v, ax_l):
        assert [ln.get_label() for ln in _lines(ax)] == ["simplified", "realistic", "coupled"]
    # the plotted net vertical force of the simplified loading is -M g (eq 13), in kN
    cfg = SimplifiedConfig()
    np.testing.assert_allclose(_lines(ax_v)[0].get_ydata(), -1e-3 * cfg.vehicle_mass * cfg.g)
    np.testing.assert_allclose(_lines(ax_l)[1].get_ydata(), 2e-3 * forces[0].net_lateral)
    # shading: 4 transitions and 2 curves of the geometry -> 6 spans per panel
    assert len(ax_v.patches) == 6


def test_wheelset_forces_figure(tmp_path, forces, geo):
    for ws in (0, 1):
        fig = plot_wheelset_forces(forces, ws, geo, tmp_path / f"ws{ws}.png")
        _png_ok(tmp_path / f"ws{ws}.png", fig)
        assert len(fig.axes) == 4
        for ax in fig.axes:
            assert len(_lines(ax)) == 3
        # top-right panel: vertical force of the right wheel of that wheelset against its own arc length
        ln = _lines(fig.axes[1])[0]
        np.testing.assert_allclose(ln.get_xdata(), forces[0].s_wheel[:, 2 * ws + 1])
        np.testing.assert_allclose(ln.get_ydata(), 1e-3 * forces[0].f_vertical[:, 2 * ws + 1])


def test_rail_roles_right_left_straight(geo):
    assert rail_roles(geo, 200.0) == {0: "outer", 1: "inner"}   # right curve: outer = left rail
    assert rail_roles(geo, 500.0) == {1: "outer", 0: "inner"}   # left curve: outer = right rail
    assert rail_roles(geo, 350.0) == {0: "left", 1: "right"}
    assert rail_roles(geo, 125.0) == {0: "outer", 1: "inner"}   # clothoid into the right curve
    assert rail_roles(None, 200.0) == {0: "left", 1: "right"}


def test_rail_displacement_figure(tmp_path, geo):
    disps = [_disp("simplified", 1.0), _disp("realistic", 1.5), _disp("coupled", 1.2)]
    fig = plot_rail_displacements(disps, geo, tmp_path / "disp.png")
    _png_ok(tmp_path / "disp.png", fig)
    assert len(fig.axes) == 6  # 3 points x (vertical, lateral)
    for ax in fig.axes:
        assert len(_lines(ax)) == 6  # 3 analyses x 2 rails
    labels = {i: [ln.get_label() for ln in _lines(fig.axes[2 * i])] for i in range(3)}
    assert labels[0][:2] == ["simplified, left rail", "simplified, right rail"]
    assert labels[1][:2] == ["simplified, outer rail", "simplified, inner rail"]
    assert labels[2][:2] == ["simplified, outer rail", "simplified, inner rail"]
    # right curve (row 1): the outer rail is the left one (side 0, 1.0 mm peak); left curve: side 1 (1.2 mm)
    assert np.min(_lines(fig.axes[2])[0].get_ydata()) == pytest.approx(-1.0, rel=1e-3)
    assert np.min(_lines(fig.axes[4])[0].get_ydata()) == pytest.approx(-1.2, rel=1e-3)
    # zoomed on the passage: the pulse at 5 s is inside, the 0-10 s record ends are outside
    lo, hi = fig.axes[0].get_xlim()
    assert 0.0 < lo < 5.0 < hi < 10.0


def test_write_figures_all_and_partial(tmp_path, forces, geo):
    paths = write_figures(forces, [_disp("simplified", 1.0)], geo, tmp_path)
    assert sorted(paths) == ["net_forces_png", "rail_displacements_png", "wheelset0_forces_png",
                             "wheelset1_forces_png"]
    for p in paths.values():
        _png_ok(p)
    assert sorted(write_figures([], [_disp("coupled", 1.0)], None, tmp_path / "d")) == ["rail_displacements_png"]


def test_from_a_real_simplified_run(tmp_path):
    """A 60 m window (straight 180-200 m, then the clothoid into the right curve) run by track_fe.analyses.simplified,
    read back from its CSV: weights balance, lateral net force = sum (M/8) v^2 (s_w - 200)/(50 R) (eq 12),
    displacements of the order of a tenth of a millimetre, figures and tables written."""
    import dataclasses

    from scenarios.records import simplified_records
    from scenarios.summary import write_summary
    from track_fe.analyses.simplified import load_simplified_config, run_simplified
    from track_fe.config import load_track_config

    text = open("scenarios/suburban-short.toml").read()
    lines = []
    for ln in text.splitlines():
        key = ln.split("=")[0].strip()
        repl = {"s_start": "s_start = 180.0", "s_end": "s_end = 240.0", "dt": "dt = 2.0e-3",
                "observation_points": "observation_points = [205.0, 215.0]"}
        lines.append(repl.get(key, ln))
    scn = tmp_path / "window.toml"
    scn.write_text("\n".join(lines) + "\n")
    track_cfg = load_track_config(scn)
    cfg = dataclasses.replace(load_simplified_config(scn), vtk=False)
    run_simplified(track_cfg, cfg, tmp_path / "simplified", progress=False)
    geo = track_cfg.build_geometry()
    forces, disps = simplified_records(tmp_path / "simplified", geo, cfg)

    M, g, v = cfg.vehicle_mass, cfg.g, cfg.speed
    np.testing.assert_allclose(forces.net_vertical, -M * g, rtol=1e-12)
    kappa = np.where(forces.s_wheel < 200.0, 0.0, -(forces.s_wheel - 200.0) / (50.0 * R))
    np.testing.assert_allclose(forces.net_lateral, (M / 8) * v**2 * (-kappa).sum(axis=1), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(disps.s_obs, [205.0, 215.0])
    peak = np.abs(disps.vertical).max()
    assert 5e-5 < peak < 2e-3  # about 0.3 mm under a 54.5 kN wheel
    assert np.abs(disps.lateral).max() < peak

    paths = write_figures([forces], [disps], geo, tmp_path / "fig")
    for p in paths.values():
        _png_ok(p)
    fig = plot_rail_displacements([disps], geo)
    assert [ln.get_label() for ln in _lines(fig.axes[0])] == ["simplified, outer rail", "simplified, inner rail"]
    summ = write_summary([forces], geo, tmp_path / "fig")
    md = summ["markdown"].read_text()
    assert "straight 180.0-200.0 m" in md and "transition right 200.0-240.0 m" in md


def test_displacements_aligned_on_the_passage(geo):
    """Two analyses whose clocks start at different car positions: with the passage times from their force
    records the pulses (at the passage by construction) line up at 0."""
    from scenarios.figures import passage_times

    s_obs = np.array([200.0])
    recs_f, recs_d = [], []
    for label, s0 in (("simplified", 20.0), ("realistic", 110.0)):
        t = np.arange(0.0, 20.0, 0.01)
        s_car = s0 + 15.0 * t
        s_w = np.repeat(s_car[:, None], 8, axis=1)
        recs_f.append(WheelForceHistory(t, s_w, np.zeros_like(s_w), np.zeros_like(s_w), label))
        t_pass = (200.0 - s0) / 15.0
        pulse = -1e-3 * np.exp(-((t - t_pass) / 0.2) ** 2)
        d = np.repeat(pulse[:, None, None], 2, axis=2)
        recs_d.append(RailDisplacementHistory(t, s_obs, d, 0.1 * d, label))
    tp = passage_times(recs_f, s_obs)
    assert tp["simplified"][0] == pytest.approx(12.0) and tp["realistic"][0] == pytest.approx(6.0)
    fig = plot_rail_displacements(recs_d, geo, passage=tp)
    for ln in _lines(fig.axes[0]):
        x, y = ln.get_xdata(), ln.get_ydata()
        assert abs(x[np.argmin(y)]) < 0.011
    assert fig.axes[0].get_xlabel().startswith("t - t(car centre")
    # without passage times: absolute time, the pulses 6 s apart
    fig = plot_rail_displacements(recs_d, geo)
    mins = [ln.get_xdata()[np.argmin(ln.get_ydata())] for ln in _lines(fig.axes[0])]
    assert mins[0] == pytest.approx(12.0, abs=0.011) and mins[2] == pytest.approx(6.0, abs=0.011)


def test_spikes_left_off_the_axis_and_counted(forces, geo):
    simp = forces[0]
    fv = simp.f_vertical.copy()
    fv[100, 0] = -3e7  # one contact-impact spike of 30 MN on the leading left wheel
    spiky = WheelForceHistory(simp.t, simp.s_wheel, fv, simp.f_lateral, "realistic")
    fig = plot_wheelset_forces([simp, spiky], 0, geo)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    assert lo > -100.0 and "1 samples off the axis" in ax.get_title()  # axis in kN around -54.5
    assert np.min(_lines(ax)[1].get_ydata()) == pytest.approx(-3e4)  # the data keep the spike
    assert "off the axis" not in fig.axes[1].get_title()
    fig = plot_net_forces([simp, spiky], geo)
    assert "1 samples off the axis" in fig.axes[0].get_ylabel()
