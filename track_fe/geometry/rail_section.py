"""Rail cross-section geometry needed to place the rails of the track (paper Figure 3b).

Two numbers of the rail section are used by the track geometry (:mod:`track_fe.geometry.track_geometry`):

* the **gauge point** (:class:`GaugePoint`, EN 13848-1): the gauge-side point of the rail head 14 mm below the top
  of the *laid* (inclined) rail, found horizontally, i.e. in the track plane. Its ``offset`` (m) is the lateral
  distance in the track plane from the rail's profile origin (the crown on the head's symmetry axis) to that point,
  towards the track centre. It depends on the inclination: the highest point of an inclined UIC60 head moves
  11.7 mm (1:20) / 7.3 mm (1:40) to the field side, so the 14 mm level and the point on the gauge face move too;
* ``centroid_depth`` (m): distance from the crown down to the section centroid along zeta_r.

The rails are placed so that the gauge G runs between the two gauge points
(:func:`track_fe.geometry.segments.rail_distance_D`).

UIC60 (60E1) values and their provenance:

* the gauge point of the inclined UIC60 is computed at load time by :func:`uic60_gauge_point` (any inclination)
  from ``contact/data/MBench_UIC60_v3.prr`` (Manchester contact benchmark profile, as distributed with CONTACT,
  Apache-2.0; the same file as ``/work/shared/data/profiles/MBench_UIC60_v3.prr``): the file is canted 1:40, so it
  is rotated back by +atan(1/40) (y' = c y - s z, z' = s y + c z with the file's z pointing down), the origin is put
  on the crown of the head's symmetry axis (y = -7.4917 mm in the un-canted file coordinates: mid-points of the head
  at depths 3-25 mm agree within 1e-6 mm), the profile is turned by the inclination, and
  :func:`gauge_point_from_points` finds the top, goes 14 mm down and meets the gauge side. Results:
  offset 35.0215 mm at 1:20, 35.5409 mm at 1:40, 35.9838 mm un-inclined, height -13.650 / -13.906 / -14.000 mm
  (``tests/test_track_fe_gauge_point.py`` checks them against an independent computation on the contact model's
  profile points, and the gauge of the placed rails in the world);
* ``UIC60_GAUGE_FACE_OFFSET = 0.035981 m`` (kept for reference): half the head width 14 mm below the crown of the
  *un-inclined* profile (:func:`gauge_face_offset_from_prr`, straight lines between the points, which cut the
  gauge corner: the spline of :func:`gauge_point_from_points` gives 35.9838 mm), the offset at zero inclination;
* ``UIC60_CENTROID_DEPTH = 0.09105 m``: EN 13674-1 60E1 height 172 mm, centroid 80.95 mm above the foot,
  172 - 80.95 = 91.05 mm below the crown.

Convention history: until this version the gauge point was the profile point (y_p, z_p) = (-+0.035981, -14 mm) of
the *un-inclined* profile frame, carried along by the inclination. That point lies 0.22 mm (1:20) / 0.08 mm (1:40)
further from the rail axis than the EN point, so the tracks came out 0.44 mm (1:20) / 0.16 mm (1:40) too wide.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from railcore.strict import ConfigError

__all__ = [
    "UIC60_GAUGE_FACE_OFFSET",
    "UIC60_CENTROID_DEPTH",
    "GAUGE_DEPTH",
    "UIC60_PROFILE_FILE",
    "GaugePoint",
    "read_prr_points",
    "gauge_face_offset_from_prr",
    "uncant_prr_points",
    "gauge_point_from_points",
    "uic60_gauge_point",
]

#: depth below the crown at which the gauge is measured (m), EN 13848-1
GAUGE_DEPTH = 0.014
#: UIC60 gauge-face offset (m), see the module docstring for the derivation
UIC60_GAUGE_FACE_OFFSET = 0.035981
#: UIC60 crown-to-centroid distance (m), 172 mm - 80.95 mm
UIC60_CENTROID_DEPTH = 0.09105
#: the UIC60 (60E1) point file the gauge point is computed from (shipped with the contact package, canted 1:40)
UIC60_PROFILE_FILE = Path(__file__).resolve().parents[2] / "contact" / "data" / "MBench_UIC60_v3.prr"
#: the cant contained in UIC60_PROFILE_FILE (rad)
UIC60_FILE_CANT = math.atan(1.0 / 40.0)


@dataclass(frozen=True)
class GaugePoint:
    """EN 13848-1 gauge point of one rail laid at ``inclination`` (rad), in track-aligned axes (lateral in the track
    plane, height along the track-plane normal) with the origin on the rail's profile origin (crown).

    offset (m): lateral distance from the profile origin to the gauge point, positive towards the gauge side (the
    track centre); height (m): height of the gauge point above the profile origin (about -14 mm: ``depth`` below the
    top of the laid rail, which is slightly above the crown origin), None when only the offset was configured;
    depth (m): the measuring depth below the top of the laid rail; source: where the numbers come from.
    """

    inclination: float
    offset: float
    height: float | None
    depth: float = GAUGE_DEPTH
    source: str = ""


def read_prr_points(path: str | Path) -> np.ndarray:
    """Profile points of a SIMPACK ``.prr``/``.prw`` file, (n, 2) [y, z] in mm as written (z down)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: profile file not found.")
    text = path.read_text(errors="replace")
    if "point.begin" not in text or "point.end" not in text:
        raise ConfigError(f"{path}: no 'point.begin ... point.end' block; not a SIMPACK profile file.")
    block = text.split("point.begin", 1)[1].split("point.end", 1)[0]
    pts = []
    for line in block.splitlines():
        line = line.split("!", 1)[0].strip()
        if line:
            pts.append([float(v) for v in line.split()[:2]])
    arr = np.asarray(pts, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 10 or not np.isfinite(arr).all():
        raise ConfigError(f"{path}: the point block must hold at least 10 finite (y, z) pairs.")
    return arr


def _crossings(y: np.ndarray, z: np.ndarray, level: float) -> np.ndarray:
    d = z - level
    idx = np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))
    t = d[idx] / (d[idx] - d[idx + 1])
    return y[idx] + t * (y[idx + 1] - y[idx])


def gauge_face_offset_from_prr(path: str | Path, cant_in_file: float = math.atan(1 / 40), depth: float = 0.014):
    """Un-cant a rail profile and measure it.

    Returns ``(gauge_face_offset_m, axis_y_mm)``: half the head width ``depth`` (m) below the crown (m), and the
    position of the head's symmetry axis in the un-canted file coordinates (mm).
    """
    p = read_prr_points(path)
    c, s = math.cos(cant_in_file), math.sin(cant_in_file)
    y = c * p[:, 0] - s * p[:, 1]
    z = s * p[:, 0] + c * p[:, 1]  # z down
    ztop = z.min()
    mids = []
    for d in (3.0, 6.0, 10.0, 14.0, 20.0, 25.0):
        ys = _crossings(y, z, ztop + d)
        mids.append(0.5 * (ys.min() + ys.max()))
    axis = float(np.mean(mids))
    head = z < ztop + 5.0
    order = np.argsort(y[head])
    z_crown = float(np.interp(axis, y[head][order], z[head][order]))
    ys = _crossings(y, z, z_crown + depth * 1e3)
    return 0.5 * float(ys.max() - ys.min()) * 1e-3, axis


def uncant_prr_points(path: str | Path, cant_in_file: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (y, z) (m) of a SIMPACK rail file with its cant (rad) removed, field side positive, z up, origin on
    the crown of the head's symmetry axis (the axis and crown of :func:`gauge_face_offset_from_prr`)."""
    p = read_prr_points(path)
    c, s = math.cos(cant_in_file), math.sin(cant_in_file)
    y = c * p[:, 0] - s * p[:, 1]
    z = s * p[:, 0] + c * p[:, 1]  # z down
    _, axis = gauge_face_offset_from_prr(path, cant_in_file)
    head = z < z.min() + 5.0
    order = np.argsort(y[head])
    z_crown = float(np.interp(axis, y[head][order], z[head][order]))
    y, z = (y - axis) * 1e-3, -(z - z_crown) * 1e-3
    if y[0] > y[-1]:
        y, z = y[::-1], z[::-1]
    return y, z


def gauge_point_from_points(y: np.ndarray, z: np.ndarray, inclination: float, depth: float = GAUGE_DEPTH,
                            source: str = "") -> GaugePoint:
    """EN 13848-1 gauge point of a rail profile laid at ``inclination`` (rad, top turned towards the gauge side).

    ``y, z`` (n,) m: the *un-inclined* profile, field side positive (gauge side negative), z up, origin on the
    crown, ordered along the contour. The profile is turned by the inclination about its origin
    (y' = c y - s z, z' = s y + c z) and interpolated by cubic splines in the chord length t (scipy
    ``CubicSpline``; straight lines between the points would cut the R 13 mm gauge corner by ~2 um at the file's
    0.47 mm spacing). The top of the laid rail is the highest point (max z'(t)); the gauge point is the first
    crossing of z'(t) = z_top - ``depth`` (m) walking from the top towards the gauge side (decreasing y')."""
    y, z = np.asarray(y, float), np.asarray(z, float)
    c, s = math.cos(inclination), math.sin(inclination)
    yi, zi = c * y - s * z, s * y + c * z
    keep = np.concatenate([[True], np.hypot(np.diff(yi), np.diff(zi)) > 1e-12])   # repeated points
    yi, zi = yi[keep], zi[keep]
    t = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(yi), np.diff(zi)))])
    Y, Z = CubicSpline(t, yi), CubicSpline(t, zi)
    i = int(np.argmax(zi))
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)]
    cand = [lo, hi, t[i]] + [r for r in Z.derivative().roots(extrapolate=False) if lo <= r <= hi]
    t_top = max(cand, key=lambda r: float(Z(r)))
    z_top = float(Z(t_top))
    level = z_top - depth
    towards_gauge = -1.0 if float(Y(t_top, 1)) > 0 else 1.0   # direction of t in which y' decreases
    roots = np.asarray(Z.solve(level, extrapolate=False), float)
    ahead = roots[(roots - t_top) * towards_gauge > 0]
    if ahead.size == 0:
        raise ConfigError(f"{source or 'rail profile'}: the head does not reach {depth * 1e3:g} mm below its top on "
                          "the gauge side; the gauge point cannot be located (check the profile file).")
    t_g = float(ahead[np.argmin(np.abs(ahead - t_top))])
    return GaugePoint(float(inclination), -float(Y(t_g)), level, depth, source)


@lru_cache(maxsize=32)
def uic60_gauge_point(inclination: float, depth: float = GAUGE_DEPTH) -> GaugePoint:
    """The EN 13848-1 gauge point (:class:`GaugePoint`) of the UIC60 (60E1) rail laid at ``inclination`` (rad),
    computed from :data:`UIC60_PROFILE_FILE` (see the module docstring for the provenance)."""
    if not UIC60_PROFILE_FILE.is_file():
        raise ConfigError(f"{UIC60_PROFILE_FILE}: the UIC60 profile file (shipped with the contact package) is "
                          "missing; reinstall railcosim or give geometry.gauge_point_offset (m) explicitly.")
    y, z = uncant_prr_points(UIC60_PROFILE_FILE, UIC60_FILE_CANT)
    src = (f"UIC60 (60E1) {UIC60_PROFILE_FILE.name} (Manchester benchmark, canted 1:40 in the file), laid at "
           f"{inclination:.6g} rad, {depth * 1e3:g} mm below its top (EN 13848-1)")
    return gauge_point_from_points(y, z, float(inclination), depth, src)
