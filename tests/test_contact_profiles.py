"""Profiles: SIMPACK/CSV reading, S1002 point file vs the analytic Netter definition, UIC60 un-canting, gauge
placement on track_fe's TrackGeometry, and bad input."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contact.profile_io import read_csv, read_simpack
from contact.profiles import (
    load_rail_profile,
    load_wheel_profile,
    rail_top_and_gauge_point,
    rotate_profile,
    s1002_analytic,
    s1002_height,
)
from contact.spline import ProfileSpline
from railcore.strict import ConfigError


def test_s1002_point_file_matches_netter_definition():
    w = load_wheel_profile("S1002")
    # the file, oriented field side positive (S = y), agrees with Netter's F(S) to 1e-5 m (actually ~1e-9 m)
    assert np.max(np.abs(s1002_height(w.y * 1e3) * 1e-3 - w.z)) < 1e-5
    # and so does the spline between the points, over the whole profile
    sp = ProfileSpline.from_points(w.y, w.z)
    S = np.linspace(-69.5, 59.5, 3001)
    u = sp.u_at_y(S * 1e-3)
    assert np.max(np.abs(sp.y(u) - S * 1e-3)) < 1e-9
    assert np.max(np.abs(sp.z(u) - s1002_height(S) * 1e-3)) < 1e-5
    # the flange (largest radius, ~28 mm above the tape circle) is on the negative side
    assert w.y[np.argmax(w.z)] < -0.04 and 0.026 < w.z.max() < 0.030
    a = s1002_analytic()
    assert a.back_offset == 0.070 and abs(a.y[0] + 0.070) < 1e-12


def test_uic60_uncanted_is_symmetric_with_r300_crown():
    r = load_rail_profile("UIC60")
    assert abs(r.z.max()) < 1e-6  # origin on the crown
    sp = ProfileSpline.from_points(r.y, r.z)
    t = np.linspace(0.0, 0.035, 200)
    zl = sp.z(sp.u_at_y(-t))
    zr = sp.z(sp.u_at_y(t))
    assert np.max(np.abs(zl - zr)) < 1e-5
    # README arc fit of the point file: R300 centred on the axis for |y| <= ~9.75 mm
    m = np.abs(r.y) < 0.0095
    assert np.max(np.abs(r.z[m] + 0.3 - np.sqrt(0.09 - r.y[m] ** 2))) < 1e-5
    # re-canting by the file's cant restores the file's own shape (rigid rotation, crown shift)
    yc, zc = rotate_profile(r.y, r.z, math.atan(1 / 40))
    raw = read_simpack("contact/data/MBench_UIC60_v3.prr")
    i = np.argmax(zc)
    j = np.argmin(raw.z)  # z down in the file
    assert abs((yc[i] - yc[0]) - (raw.y[j] - raw.y[0])) < 5e-4


def _placed(pose, sig, sp, uu):
    """World point of the profile parameter uu placed as the contact model places it (y_p = sig y)."""
    return pose.r_head_W[0] + sig * sp.y(uu) * pose.A_rail_W[0][:, 1] + sp.z(uu) * pose.A_rail_W[0][:, 2]


def _up(pose, sig, sp, uu, zeta):
    return float(_placed(pose, sig, sp, uu) @ zeta)


def test_gauge_between_gauge_points_equals_configured_gauge():
    """The rails placed by track_fe have the configured gauge between the EN 13848-1 gauge points of the contact
    model's own profile: 14 mm below the top of the laid (inclined) rail, horizontally in the track plane.
    (Before the convention change the gauge point was the un-inclined profile's point 14 mm below the crown,
    carried by the inclination; that made the track 0.43 mm (1:20) / 0.16 mm (1:40) wider than EN.)"""
    from track_fe.geometry.track_geometry import TrackGeometry

    r = load_rail_profile("UIC60")
    sp = ProfileSpline.from_points(r.y, r.z)
    u = np.linspace(sp.u0, sp.u1, 4001)
    for gauge, inc in ((1.435, "1/40"), (1.668, "1/20")):
        a = math.atan(1 / float(inc[2:]))
        z = np.zeros(2)
        geo = TrackGeometry.from_table(np.array([0.0, 50.0]), z, z, z, gauge=gauge, inclination=inc)
        _, A_T = geo.centreline(np.array([10.0]))
        eta, zeta = A_T[0, :, 1], A_T[0, :, 2]
        y_g = []
        for side, sig in ((0, 1.0), (1, -1.0)):
            pose = geo.rail(side, np.array([10.0]))
            # the profile placed as the contact model places it: left rail y_p = +y, right rail y_p = -y
            pts = (pose.r_head_W[0] + np.outer(sig * sp.y(u), pose.A_rail_W[0][:, 1])
                   + np.outer(sp.z(u), pose.A_rail_W[0][:, 2]))
            lat, up = pts @ eta, pts @ zeta
            # top of the laid rail, then bisection for the gauge-side point 14 mm lower
            i = int(np.argmax(up))
            level = up[i] - 0.014
            step = -1 if (lat[i - 1] - lat[i]) * -sig > 0 else 1   # along u towards the gauge side (centre)
            j = i
            while up[j] > level:
                j += step
            lo, hi = (u[j], u[i]) if j < i else (u[i], u[j])
            for _ in range(60):
                m = 0.5 * (lo + hi)
                above = _up(pose, sig, sp, m, zeta) > level
                lo, hi = (m, hi) if above == (_up(pose, sig, sp, lo, zeta) > level) else (lo, m)
            y_g.append(float(_placed(pose, sig, sp, lo) @ eta))
        assert abs((y_g[0] - y_g[1]) - gauge) < 2e-6, (inc, y_g[0] - y_g[1] - gauge)
        # the same point as rail_top_and_gauge_point's on the inclined profile
        assert abs(geo.gauge_point.offset + rail_top_and_gauge_point(r, a)[2]) < 2e-6


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.2, 0.2))
def test_rotation_round_trip(a):
    r = load_rail_profile("UIC60")
    y, z = rotate_profile(*rotate_profile(r.y, r.z, a), -a)
    assert np.allclose(y, r.y, atol=1e-14) and np.allclose(z, r.z, atol=1e-14)


PRW = """  header.begin
    type          =  1
  header.end
  spline.begin
    shift.y        = {sy}
    shift.z        = 0.0
    mirror.y       = {my}
    inversion      = {inv}
    units.len.f    = {uf}
    point.begin
{pts}
    point.end
  spline.end
"""


def _write(tmp_path, name, pts, sy=0.0, my=0, inv=0, uf=1000.0):
    p = tmp_path / name
    p.write_text(PRW.format(sy=sy, my=my, inv=inv, uf=uf, pts="\n".join(f"{a:.9e} {b:.9e}" for a, b in pts)))
    return p


def test_simpack_processing_keys(tmp_path):
    y = np.linspace(-30, 30, 21)
    z = 0.01 * y**2
    p = _write(tmp_path, "w.prw", zip(y, z), sy=2.0, my=1, inv=1)
    raw = read_simpack(p)
    # shift, then mirror, then inversion, then mm -> m
    assert np.allclose(raw.y, (-(y + 2.0))[::-1] * 1e-3) and np.allclose(raw.z, z[::-1] * 1e-3)
    assert raw.kind == "wheel"
    c = tmp_path / "w.csv"
    c.write_text("y,z\n" + "".join(f"{a},{b}\n" for a, b in zip(y, z)))
    assert np.allclose(read_csv(c).y, y * 1e-3)


@pytest.mark.parametrize("case, msg", [
    ("missing", "not found"), ("nan", "NaN"), ("few", "at least"), ("dup", "duplicated"),
    ("order", "not monotonic"), ("metres", "metres"),
])
def test_bad_profiles(tmp_path, case, msg):
    y = list(np.linspace(-30, 30, 21))
    z = [0.01 * v**2 for v in y]
    uf = 1000.0
    if case == "nan":
        z[5] = float("nan")
    elif case == "few":
        y, z = y[:4], z[:4]
    elif case == "dup":
        y[6], z[6] = y[5], z[5]
    elif case == "order":
        y[6], y[7] = y[7], y[6]
    elif case == "metres":
        y = [v * 1e-3 for v in y]
        z = [v * 1e-3 for v in z]
    path = tmp_path / "missing.prr" if case == "missing" else _write(tmp_path, f"{case}.prr", zip(y, z), uf=uf)
    with pytest.raises(ConfigError, match=msg) as exc:
        read_simpack(path)
    assert str(path) in str(exc.value)


def test_wrong_kind_rejected():
    with pytest.raises(ConfigError, match="rail profile"):
        load_wheel_profile("contact/data/MBench_UIC60_v3.prr")
    with pytest.raises(ConfigError, match="wheel profile"):
        load_rail_profile("contact/data/MBench_S1002_v3.prw")


def test_side_frames_are_mirror_images_and_flanges_face_the_track_centre():
    from contact.profiles import rail_frame_points, wheelset_frame_points

    r = load_rail_profile("UIC60")
    w = load_wheel_profile("S1002")
    (yl, zl), (yr, zr) = rail_frame_points(r, 0), rail_frame_points(r, 1)
    assert np.allclose(yl, -yr) and np.allclose(zl, zr)
    L, r0 = 0.75, 0.46
    (wyl, wzl), (wyr, wzr) = wheelset_frame_points(w, 0, L, r0), wheelset_frame_points(w, 1, L, r0)
    assert np.allclose(wyl, -wyr) and np.allclose(wzl, wzr)
    # the flange tip (lowest point of the wheel) lies inside the tape circles, towards the track centre
    assert 0 < wyl[np.argmin(wzl)] < L and -L < wyr[np.argmin(wzr)] < 0
    # the flange back sits at half the flange-back spacing when L = 1.36/2 + back_offset
    assert abs(wheelset_frame_points(w, 0, 0.68 + w.back_offset, r0)[0].min() - (0.68 + 0.00039)) < 1e-5


def test_csv_wheel_profile_is_oriented_like_the_builtin(tmp_path):
    """A two-column CSV of S1002 written flange-side positive (the raw Manchester orientation) loads to the same
    field-side-positive profile as the built-in .prw."""
    S = np.linspace(-69.5, 59.5, 500)
    p = tmp_path / "s1002_raw.csv"
    p.write_text("# y_mm, z_mm\n" + "".join(f"{-a:.9f},{b:.9f}\n" for a, b in zip(S, s1002_height(S))))
    w = load_wheel_profile(p, back_offset=0.070)
    ref = load_wheel_profile("S1002")
    assert np.all(np.diff(w.y) > 0) and w.y[np.argmax(w.z)] < 0
    sp = ProfileSpline.from_points(ref.y, ref.z)
    assert np.max(np.abs(sp.z(sp.u_at_y(w.y)) - w.z)) < 1e-6
