"""Bad geometry input fails with a ConfigError naming the field; the UIC60 section numbers are reproduced."""

import math
from pathlib import Path

import numpy as np
import pytest

from railcore.strict import ConfigError, from_mapping
from track_fe.geometry.rail_section import UIC60_CENTROID_DEPTH, UIC60_GAUGE_FACE_OFFSET, gauge_face_offset_from_prr
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml

PRR = Path("/work/shared/data/profiles/MBench_UIC60_v3.prr")

STRAIGHT = {"kind": "straight", "length": 10.0}


def build(data):
    return TrackGeometry.from_config(from_mapping(GeometryConfig, data))


@pytest.mark.parametrize("data, needle", [
    ({"segments": [STRAIGHT], "gauge": float("nan")}, "gauge"),
    ({"segments": [{"kind": "straight", "length": -1.0}]}, "segments[0].length"),
    ({"segments": [{"kind": "straight", "length": 0.0}]}, "segments[0].length"),
    ({"segments": [STRAIGHT, {"kind": "curve", "length": 5.0, "radius": -300.0, "direction": "left"}]},
     "segments[1].radius"),
    ({"segments": [STRAIGHT, {"kind": "curve", "length": 5.0, "direction": "left"}]}, "segments[1].radius"),
    ({"segments": [STRAIGHT, {"kind": "curve", "length": 5.0, "radius": 100.0}]}, "segments[1].direction"),
    ({"segments": [{"kind": "curve", "length": 5.0, "radius": 100.0, "direction": "up"}]}, "segments[0].direction"),
    ({"segments": [{"kind": "curve", "length": 5.0, "radius": 100.0, "direction": "left", "cant": 1.6}]},
     "segments[0].cant"),
    ({"segments": [{"kind": "curve", "length": 5.0, "radius": 100.0, "direction": "left", "cant": -0.1}]},
     "segments[0].cant"),
    ({"segments": [{"kind": "straight", "length": 5.0, "radius": 100.0}]}, "segments[0].radius"),
    ({"segments": [STRAIGHT, {"kind": "straight", "length": 5.0, "start": 8.0}]}, "segments[1].start"),
    ({"segments": [STRAIGHT, {"kind": "straight", "length": 5.0, "start": 12.0}]}, "segments[1].start"),
    ({"segments": [STRAIGHT, {"kind": "transition", "length": 5.0}, {"kind": "transition", "length": 5.0}]},
     "segments[2]"),
    ({"segments": [{"kind": "straight", "length": 10.0, "lenght": 3.0}]}, "segments[0].lenght"),
    ({"segments": [STRAIGHT], "gauge_width": 1.4}, "gauge_width"),
    ({"segments": [STRAIGHT], "inclination": "one in twenty"}, "inclination"),
    ({"segments": [STRAIGHT], "s_start": 6.0, "s_end": 4.0}, "s_start"),
    ({"segments": [STRAIGHT], "s_end": 40.0}, "s_end"),
    ({"segments": [{"kind": "straight", "length": 10.0, "grade": 3.5}]}, "segments[0].grade"),
    ({}, "segments"),
    ({"segments": [{"kind": "curve", "length": 1.0, "radius": 1.2, "direction": "left"}]}, "radius"),
])
def test_bad_config_names_the_field(data, needle):
    with pytest.raises(ConfigError) as exc:
        build(data)
    assert needle in str(exc.value)


def write_csv(path, rows, header="s,curvature,cross_level,grade"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize("rows, needle", [
    ([(0, 0, 0, 0), (10, 0, 0, 0), (10, 0.01, 0, 0)], "strictly increasing"),
    ([(0, 0, 0, 0), (10, 0, 0, 0), (5, 0.01, 0, 0)], "strictly increasing"),
    ([(0, 0, 0, 0), (10, float("nan"), 0, 0)], "curvature"),
    ([(0, 0, 0, 0), (10, 0, 2.0, 0)], "cross_level"),
    ([(0, 0, 0, 0)], "at least 2 rows"),
    ([(0, 0, 0, 0), (10, "x", 0, 0)], "not a number"),
])
def test_bad_csv_table(tmp_path, rows, needle):
    p = write_csv(tmp_path / "t.csv", rows)
    with pytest.raises(ConfigError) as exc:
        build({"table": str(p)})
    assert needle in str(exc.value)


def test_csv_wrong_columns_and_missing_file(tmp_path):
    p = write_csv(tmp_path / "t.csv", [(0, 0, 0), (1, 0, 0)], header="s,curvature,cant")
    with pytest.raises(ConfigError, match="columns"):
        build({"table": str(p)})
    with pytest.raises(ConfigError, match="not found"):
        build({"table": str(tmp_path / "nope.csv")})


def test_csv_table_equals_segments(tmp_path):
    """A table with the same piecewise-linear functions reproduces the segment geometry."""
    R, L = 200.0, 30.0
    rows = [(0.0, 0.0, 0.0, 0.0), (20.0, 0.0, 0.0, 0.0), (20.0 + L, -1 / R, 0.08, 0.0), (90.0, -1 / R, 0.08, 0.0)]
    p = write_csv(tmp_path / "t.csv", rows)
    a = build({"table": str(p), "gauge": 1.668, "inclination": "1/20"})
    b = build({"gauge": 1.668, "inclination": "1/20", "segments": [
        {"kind": "straight", "length": 20.0}, {"kind": "transition", "length": L},
        {"kind": "curve", "length": 90.0 - 20.0 - L, "radius": R, "direction": "right", "cant": 0.08}]})
    s = np.linspace(0, 90, 37)
    for side in (0, 1):
        np.testing.assert_allclose(a.rail(side, s).r_head_W, b.rail(side, s).r_head_W, atol=1e-10)
    arr = TrackGeometry.from_table([r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows],
                                   [r[3] for r in rows], gauge=1.668, inclination="1/20")
    np.testing.assert_allclose(arr.rail(1, s).r_centroid_W, b.rail(1, s).r_centroid_W, atol=1e-10)
    with pytest.raises(ConfigError):
        TrackGeometry.from_table([0, 1, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0])


def test_toml_table_relative_to_file(tmp_path):
    write_csv(tmp_path / "line.csv", [(0, 0, 0, 0), (50, 0.001, 0, 0.002)])
    (tmp_path / "g.toml").write_text('gauge = 1.435\ntable = "line.csv"\n')
    g = TrackGeometry.from_config(load_geometry_toml(tmp_path / "g.toml"))
    assert g.length == 50.0
    (tmp_path / "bad.toml").write_text('gauge = 1.435\ntable = "line.csv"\ncolour = "red"\n')
    with pytest.raises(ConfigError, match="colour"):
        load_geometry_toml(tmp_path / "bad.toml")


def test_shipped_geometries_load():
    for name in ("geometry_suburban.toml", "geometry_sharp_curves.toml"):
        g = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / name))
        assert g.length > 300


@pytest.mark.skipif(not PRR.is_file(), reason="shared reference data not present")
def test_uic60_gauge_face_offset_from_profile_file():
    gfo, axis = gauge_face_offset_from_prr(PRR, cant_in_file=math.atan(1 / 40))
    assert gfo == pytest.approx(UIC60_GAUGE_FACE_OFFSET, abs=2e-6)
    # nominal UIC60 head width 72 mm: the gauge points 14 mm down lie just inside the half width
    assert 0.0355 < gfo < 0.036
    assert UIC60_CENTROID_DEPTH == pytest.approx(0.172 - 0.08095, abs=1e-12)
