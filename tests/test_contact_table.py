"""contact-table: EN 15302 linearized equivalent conicity against closed forms, the Manchester benchmark setup's
trends, antisymmetry of Delta r, and the CLI's files and bad input."""

import numpy as np
import pytest

from contact.geometry_table import contact_table, equivalent_conicity, straight_track
from contact.wheelset import ContactConfig, WheelsetContactModel
from railcore.strict import ConfigError
from scenarios.cli import main


@pytest.mark.parametrize("gamma, c", [(0.05, 0.0), (0.2, 0.0), (0.1, 3000.0), (0.15, -500.0)])
def test_conicity_of_closed_form_delta_r(gamma, c):
    # Delta r / 2 = gamma y + c/2 y^3 -> first harmonic slope gamma + (3/8) c A^2
    y = np.linspace(-0.012, 0.012, 4801)
    dr = 2 * gamma * y + c * y**3
    A = np.array([0.001, 0.003, 0.006])
    assert np.allclose(equivalent_conicity(y, dr, A), gamma + 3 / 8 * c * A**2, rtol=1e-5, atol=1e-7)


def test_conicity_rejects_amplitude_outside_table():
    with pytest.raises(ConfigError):
        equivalent_conicity(np.linspace(-0.002, 0.002, 11), np.zeros(11), [0.003])


@pytest.fixture(scope="module")
def bench():
    model = WheelsetContactModel.from_config(ContactConfig())
    return model, straight_track(model, 1.435, "1/40")


def test_manchester_setup_trends(bench):
    model, geo = bench
    ys = np.linspace(-0.006, 0.006, 49)
    rows = contact_table(model, geo, ys)
    dr = np.array([r.delta_r for r in rows])
    assert np.max(np.abs(dr + dr[::-1])) < 1e-8            # antisymmetric
    assert np.all(np.diff(dr) >= -1e-7)                      # non-decreasing
    g3 = equivalent_conicity(ys, dr, [0.003])[0]
    assert 0.10 < g3 < 0.30                                  # literature: ~0.15-0.25 for new S1002/UIC60 1:40
    # the left wheel runs on the larger radius when y > 0, so the left side rises: roll phi >= 0
    assert all(r.phi >= -1e-9 for r in rows if r.y > 0)


def test_cli_writes_csv_and_png(tmp_path, capsys):
    rc = main(["contact-table", "--y-max", "0.002", "--dy", "0.001", "--amplitudes", "0.001,0.002",
               "--out", str(tmp_path)])
    assert rc == 0
    data = np.genfromtxt(tmp_path / "contact_table.csv", delimiter=",", names=True)
    assert len(data) == 3 and np.allclose(data["y_m"], [0, 0.001, 0.002])
    assert abs(data["radius_left_m"][0] - 0.46) < 1e-3
    # the angles name their frame; the elastic patches at the default 10 kN wheel load
    assert abs(data["angle_axle_left_rad"][0] - data["angle_axle_right_rad"][0]) < 1e-9   # centred: mirror image
    assert abs(data["angle_axle_left_rad"][0] - data["angle_track_left_rad"][0]) < 1e-4   # no roll when centred
    assert np.allclose(data["Q_left_N"], 1e4, rtol=2e-4) and np.allclose(data["Q_right_N"], 1e4, rtol=2e-4)
    assert np.all(data["patches_left"] >= 1)
    assert np.allclose(data["patch0_Q_left_N"] + np.nan_to_num(data["patch1_Q_left_N"]), data["Q_left_N"], rtol=1e-9)
    assert (tmp_path / "contact_table.png").stat().st_size > 1000
    assert "equivalent conicity" in capsys.readouterr().out


@pytest.mark.parametrize("args, msg", [
    (["--gauge", "nan"], "gauge"), (["--wheel", "/no/such/file.prw"], "not found"),
    (["--r0", "-1"], "r0"), (["--inclination", "1/x"], "inclination"),
    (["--gauge", "1.60"], "never meets"), (["--wheel-load", "-1"], "wheel-load"),
])
def test_cli_bad_input(tmp_path, capsys, args, msg):
    rc = main(["contact-table", "--y-max", "0.001", "--dy", "0.001", "--amplitudes", "0.001",
               "--out", str(tmp_path / "o"), *args])
    assert rc == 2
    assert msg in capsys.readouterr().err
    assert not (tmp_path / "o" / "contact_table.csv").exists()


def test_yawed_table_reaches_flange_contact(bench):
    model, geo = bench
    rows = contact_table(model, geo, [0.0, 0.009], psi=0.005)
    assert not rows[0].flange[0] and rows[1].flange[0] and rows[1].angle[0] > 0.8
    assert abs(rows[0].delta_r) < 1e-4   # centred: yaw alone barely changes the radii


@pytest.fixture(scope="module")
def bench_old_gauge(bench):
    """The benchmark setup with the rails placed by the gauge convention before issue 14 (gauge point 14 mm below
    the crown of the un-inclined profile, carried by the 1:40 inclination): where the three crashes were found."""
    import math

    from contact.geometry_table import gauge_point_offset
    from track_fe.geometry.track_geometry import TrackGeometry

    model, _ = bench
    a = math.atan(1 / 40)
    g_old = gauge_point_offset(model.rails[0], 0.0) * math.cos(a) - 0.014 * math.sin(a)
    z = np.zeros(2)
    return model, TrackGeometry.from_table(np.array([0.0, 20.0]), z, z, z, gauge=1.435, inclination="1/40",
                                           gauge_point_offset=g_old)


def _dense_min_gap(model, geo, row, side):
    """Check of a solved pose: the wheel's gap walked downhill on a 150 um strip grid (the finest that covers the
    whole S1002 profile within the kernel's MAX_STRIPS; the table's grid is 250 um, then refined), minimum over the
    grid: the true minimum lies within curvature * h^2 / 8 (< 3e-7 m here) below it."""
    from contact import _kernels as K
    from contact.conformal import ConformalParams, wheel_strips
    from contact.geometry_table import _candidate_rows

    cf, _ = _candidate_rows(model, geo, 10.0, row.y, row.psi, row.z + 0.5 * sum(
        geo.rail(k, np.array([10.0])).r_head_W[0, 2] for k in (0, 1)), row.phi)
    S = wheel_strips(cf[2 * side], model.pack, side, ConformalParams(strip_spacing=1.5e-4, window_gap=2e-3))
    g = S[S[:, K.S_OK] > 0.5]
    k = int(np.argmin(g[:, K.S_G]))
    return float(g[k, K.S_G]), float(g[k, K.S_YW])


@pytest.mark.parametrize("psi, y", [(0.0, 0.00634), (0.018, 0.007), (0.024, 0.0065)])
def test_table_at_the_flange_jump_does_not_fail(bench, bench_old_gauge, psi, y):
    """The three poses of issue 14 ('a wheel loses its contact point under a 1 um perturbation') and their
    neighbours, on the old-convention track where they failed and on the EN-gauge track: every row is solved, both
    wheels just touch (a finer gap scan: min gap in [-5e-9, 3e-7] m) and the left wheel is in flange
    contact (root or flank: the contact angle relative to the axle above 0.4 rad); the elastic contact there carries
    the 10 kN wheel load on both wheels (at yaw 0.024 rad the conformal model's default coarse window missed the
    yawed flange contact: no patch at all)."""
    from contact.elastic_table import elastic_patches

    for model, geo in (bench_old_gauge, bench):
        rows = contact_table(model, geo, [y - 2e-5, y, y + 2e-5], psi=psi)
        for e in elastic_patches(model, geo, rows):
            assert np.allclose(e.Q, 1e4, rtol=1e-4) and all(len(p) >= 1 for p in e.patches)
        for r in rows:
            assert np.isfinite([r.z, r.phi, *r.u_wheel, *r.angle, *r.angle_track, *r.radius]).all()
            for side in (0, 1):
                g, _ = _dense_min_gap(model, geo, r, side)
                # -5e-9: the strip gap itself depends on its warm-start normal at the nm level (two passes of
                # contact._kernels._strip), the dense scan warm-starts from its neighbour
                assert -5e-9 <= g < 3e-7, (side, g)
            assert r.flange[0] and r.angle[0] > 0.4


def test_elastic_patches_carry_the_wheel_load(bench):
    """Centred: both wheels carry 10 kN through mirror-image patches near the rigid point; off-centre on the tread
    (y = 3 mm, right wheel: a nearly circular Hertz contact) the conformal patch's normal load equals the Hertz
    model's at the same loaded pose (the conformal model reduces to Hertz on elliptic gaps) within 3 %."""
    from contact import _kernels as K
    from contact.elastic_table import elastic_patches
    from contact.geometry_table import wheelset_rotation
    from contact.wheelset import evaluate_arrays

    model, geo = bench
    rows = contact_table(model, geo, [0.0, 0.003])
    el = elastic_patches(model, geo, rows, wheel_load=1e4)
    e0 = el[0]
    assert np.allclose(e0.Q, 1e4, rtol=1e-4)
    for k in (0, 1):
        assert 1 <= len(e0.patches[k]) <= K.NPATCH
        assert abs(sum(p.Q for p in e0.patches[k]) - e0.Q[k]) < 1e-6 * e0.Q[k]
        # the patch centre lies inside the patch around the rigid point (semi-axis b laterally)
        assert abs(e0.patches[k][0].u_wheel - rows[0].u_wheel[k]) < e0.patches[k][0].b
    pl, pr = e0.patches
    assert abs(pl[0].u_wheel - pr[0].u_wheel) < 1e-7 and abs(pl[0].N - pr[0].N) < 1e-3 * pl[0].N
    assert abs(e0.phi) < 1e-9   # Gauss-Seidel solves one wheel first: symmetric to the root-find tolerance
    # the Hertz model at the loaded pose of y = 3 mm
    e3 = el[1]
    zc = 0.5 * sum(geo.rail(k, np.array([10.0])).r_head_W[0, 2] for k in (0, 1))
    p = np.array([[10.0, 0.003, e3.z + zc]])
    zero = np.zeros((1, 3))
    hb, _ = evaluate_arrays(model, geo, p, wheelset_rotation(0.0, e3.phi)[None], zero, zero, np.array([10.0]))
    n_hertz = float(np.sum(hb.N[0, 2:4][hb.active[0, 2:4]]))       # right wheel: slots 2, 3 (tread, flange)
    assert len(e3.patches[1]) == 1
    assert abs(e3.patches[1][0].N - n_hertz) < 0.03 * n_hertz


def test_elastic_flange_patch_angle_frames(bench):
    """In flange contact (y = 9 mm, left wheel) the patch carries the wheel load at a steep angle; its vertical load
    is N cos(angle relative to the track) (the normal lies in the cross-section at zero yaw), and the angle to
    the axle differs from the one to the track by the wheelset roll."""
    from contact.elastic_table import elastic_patches

    model, geo = bench
    rows = contact_table(model, geo, [0.009])
    e = elastic_patches(model, geo, rows)[0]
    fl = [p for p in e.patches[0] if p.angle > 0.8]
    assert fl and abs(e.Q[0] - 1e4) < 1.0
    for p in e.patches[0]:
        assert abs(p.Q - p.N * np.cos(p.angle_track)) < 1e-6 * p.N
        assert abs((p.angle_track - p.angle) - e.phi) < 1e-6       # left wheel: the roll turns the axle by phi
