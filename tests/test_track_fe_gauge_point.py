"""The EN 13848-1 gauge point of the laid UIC60 rail (track_fe.geometry.rail_section.uic60_gauge_point) against an
independent computation on the profile points, and the size of the convention change."""

import math

import numpy as np
import pytest

from contact.profiles import load_rail_profile
from railcore.strict import ConfigError, from_mapping
from track_fe.geometry.rail_section import (
    GAUGE_DEPTH,
    UIC60_CENTROID_DEPTH,
    UIC60_GAUGE_FACE_OFFSET,
    gauge_point_from_points,
    uic60_gauge_point,
)
from track_fe.geometry.segments import GeometryConfig, rail_distance_D


def _independent_gauge_point(inclination):
    """From the contact model's un-inclined UIC60 points (its own reader and crown origin): turn them by the
    inclination, the top from a least-squares parabola through the points within 1.5 mm of the highest one, go 14 mm
    down, and meet the gauge side on the straight line between the two bracketing points. The straight line cuts
    the R 13 mm gauge corner by at most h^2 / (8 R) = 2.1 um at the file's 0.47 mm spacing."""
    r = load_rail_profile("UIC60")
    c, s = math.cos(inclination), math.sin(inclination)
    y, z = c * r.y - s * r.z, s * r.y + c * r.z
    i = int(np.argmax(z))
    m = np.abs(y - y[i]) < 0.0015
    P = np.polyfit(y[m] - y[i], z[m], 2)
    z_top = P[2] - P[1] ** 2 / (4 * P[0])
    level = z_top - GAUGE_DEPTH
    gauge_side = np.flatnonzero((y < y[i]) & (z < level))
    j = gauge_side[np.argmax(y[gauge_side])]        # the first point below the level, walking to the gauge side
    k = j + 1 if y[j + 1] > y[j] else j - 1         # its neighbour above the level
    f = (z[k] - level) / (z[k] - z[j])
    return -(y[k] + f * (y[j] - y[k])), level


@pytest.mark.parametrize("n", [20.0, 40.0])
def test_uic60_gauge_point_against_independent_computation(n):
    a = math.atan(1.0 / n)
    gp = uic60_gauge_point(a)
    off, height = _independent_gauge_point(a)
    assert gp.inclination == a
    assert abs(gp.offset - off) < 3e-6
    assert abs(gp.height - height) < 1e-6
    assert "UIC60" in gp.source and "EN 13848-1" in gp.source


def test_uic60_gauge_point_uninclined_is_the_half_head_width():
    # at zero inclination the EN point is the un-inclined profile's point 14 mm below the crown
    gp = uic60_gauge_point(0.0)
    assert abs(gp.offset - UIC60_GAUGE_FACE_OFFSET) < 3e-6   # the straight-line value cuts the corner by ~2.4 um
    assert abs(gp.height + GAUGE_DEPTH) < 2e-7


@pytest.mark.parametrize("n, widening", [(20.0, 0.43e-3), (40.0, 0.16e-3)])
def test_size_of_the_convention_change(n, widening):
    """The old convention (the un-inclined profile point (-0.035981, -14 mm) carried by the inclination) put the
    centroids D_old = G + 2 (gfo cos a + (c - 14 mm) sin a) apart; with D_old the EN-measured gauge came out
    D_old - D_new wider: 0.43 mm at 1:20, 0.16 mm at 1:40 (issue 14)."""
    a = math.atan(1.0 / n)
    G, c = 1.435, UIC60_CENTROID_DEPTH
    d_old = G + 2 * (UIC60_GAUGE_FACE_OFFSET * math.cos(a) + (c - GAUGE_DEPTH) * math.sin(a))
    d_new = rail_distance_D(G, a, uic60_gauge_point(a).offset, c)
    assert abs((d_old - d_new) - widening) < 0.01e-3


def test_config_default_and_override():
    seg = [{"kind": "straight", "length": 10.0}]
    cfg = from_mapping(GeometryConfig, {"inclination": "1/20", "segments": seg})
    assert cfg.gauge_point == uic60_gauge_point(math.atan(0.05))
    cfg = from_mapping(GeometryConfig, {"inclination": "1/20", "gauge_point_offset": 0.0351, "segments": seg})
    assert cfg.gauge_point.offset == 0.0351 and cfg.gauge_point.height is None
    with pytest.raises(ConfigError, match="gauge_point_offset"):
        from_mapping(GeometryConfig, {"gauge_point_offset": -0.01, "segments": seg})
    with pytest.raises(ConfigError, match="gauge_face_offset"):   # the old key (another quantity) is refused
        from_mapping(GeometryConfig, {"gauge_face_offset": 0.036, "segments": seg})


@pytest.mark.parametrize("a", [0.0, math.atan(1 / 40), math.atan(1 / 20), 0.1])
def test_gauge_point_from_points_on_a_circular_head(a):
    """Closed form: a head that is a circle of radius R through the origin (centre (0, -R)), laid at a about the
    origin: the centre moves to (R sin a, -R cos a), the top is R above it, and the gauge point (14 mm down, gauge
    side) is at y' = R sin a - sqrt(R^2 - (R - 14 mm)^2)."""
    R = 0.04
    th = np.linspace(-0.9 * math.pi, -0.1 * math.pi, 700)     # the upper arc, from the gauge side to the field side
    y, z = R * np.cos(th + math.pi), -R + R * np.sin(-th)
    gp = gauge_point_from_points(y, z, a)
    assert abs(gp.height - (R - R * math.cos(a) - GAUGE_DEPTH)) < 1e-9
    assert abs(gp.offset - (math.sqrt(R * R - (R - GAUGE_DEPTH) ** 2) - R * math.sin(a))) < 1e-9
