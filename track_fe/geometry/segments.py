"""Design geometry input (paper section 2.1, Figure 1): segment lists, CSV tables, and their piecewise-linear form.

TOML (loaded with :func:`railcore.strict.from_mapping` into :class:`GeometryConfig`)::

    gauge = 1.668                 # m, EN 13848-1: 14 mm below the top of the laid rails, in the track plane
    inclination = "1/20"          # rail inclination 1:n ("1/20", "1:20" or the number 0.05)
    # gauge_point_offset = 0.0350215  (m; default: computed from the UIC60 profile at the inclination)
    # centroid_depth = 0.09105        (UIC60 default, m)
    # s_start = 150.0  s_end = 600.0    optional window, keeps the line's global arc length
    [[segments]]
    kind = "straight"             # "straight" | "transition" | "curve"
    length = 200.0                # m, > 0
    [[segments]]
    kind = "transition"           # clothoid: curvature and cross-level linear between the neighbours
    length = 50.0
    [[segments]]
    kind = "curve"
    length = 200.0
    radius = 300.0                # m, > 0
    direction = "right"           # "left" | "right"
    cant = 0.100                  # m, magnitude, outer rail raised
    grade = 0.0                   # optional dz/ds (-); on a transition, default = linear between neighbours

Optional ``start`` (m) on a segment is checked against the accumulated length (catches overlaps and gaps).
A grade change between two segments is a kink; a ``transition`` between them ramps the grade linearly, i.e. a
parabolic vertical curve (a transition between two straights is a pure vertical curve).
Instead of ``segments`` give ``table = "file.csv"`` with the columns ``s, curvature, cross_level, grade``
(signed, conventions of docs/interfaces.md; linear between rows, s strictly increasing).

Everything reduces to :class:`Pieces`: on piece p, s in [s0_p, s1_p], curvature kappa, cross-level h and grade g
are linear in s. Jumps (a curve without transition) are allowed between pieces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from railcore.strict import ConfigError, from_mapping, load_toml, param, read_numeric_csv
from track_fe.geometry.rail_section import GAUGE_DEPTH, UIC60_CENTROID_DEPTH, GaugePoint, uic60_gauge_point

__all__ = ["SegmentConfig", "GeometryConfig", "load_geometry_toml", "Pieces", "pieces_from_segments",
           "read_geometry_csv", "pieces_from_table", "parse_inclination", "rail_distance_D"]

#: largest |grade| accepted (-); railways stay far below, this catches per-mille/percent mix-ups
MAX_GRADE = 0.2


@dataclass(frozen=True)
class SegmentConfig:
    """One element of the design alignment (checked by :class:`GeometryConfig`, which knows the index)."""

    kind: Literal["straight", "transition", "curve"] = param(doc="segment type")
    length: float = param(unit="m", doc="arc length of the segment along the centreline", gt=0.0)
    radius: float | None = param(None, "m", "curve radius (curves only)", gt=0.0)
    direction: Literal["left", "right"] | None = param(None, "-", "curve direction (curves only)")
    cant: float | None = param(None, "m", "cant magnitude, outer rail raised (curves only, default 0)", ge=0.0)
    grade: float | None = param(None, "-", "dz/ds; default 0, or linear between neighbours on a transition")
    start: float | None = param(None, "m", "optional start arc length, checked against the previous segments",
                                ge=0.0)


def parse_inclination(value: float | str, where: str = "inclination") -> float:
    """Rail inclination 1:n as tan(angle) (-): accepts "1/20", "1:20", "20" (as n) or a number like 0.05."""
    if isinstance(value, str):
        txt = value.replace(" ", "")
        try:
            if "/" in txt or ":" in txt:
                num, den = txt.replace(":", "/").split("/")
                ratio = float(num) / float(den)
            else:
                ratio = 1.0 / float(txt)
        except (ValueError, ZeroDivisionError):
            raise ConfigError(f"{where} = {value!r}: write it as \"1/20\", \"1:40\" or a number like 0.05.") from None
    else:
        ratio = float(value)
    if not math.isfinite(ratio) or not 0.0 <= ratio <= 0.2:
        raise ConfigError(f"{where} = {value!r}: the inclination must be between 0 and 1/5 (e.g. \"1/20\").")
    return ratio


def rail_distance_D(gauge: float, inclination_angle: float, gauge_point_offset: float, centroid_depth: float):
    """Distance D (m) between the rail centroid axes (paper Figure 3) for the gauge G (m) of EN 13848-1.

    The left rail section is the track frame rolled by +alpha (rad, top turned to the centre); its crown (profile
    origin) sits ``centroid_depth`` (m) above the centroid along zeta_r, i.e. centroid_depth sin(alpha) nearer the
    track centre than the centroid. The gauge point of the laid rail
    (:class:`track_fe.geometry.rail_section.GaugePoint`, 14 mm below the top of the inclined rail, in the track plane)
    lies ``gauge_point_offset`` (m) further towards the centre, so G/2 = D/2 - centroid_depth sin(alpha) -
    gauge_point_offset and D = G + 2 (gauge_point_offset + centroid_depth sin(alpha)).
    """
    return gauge + 2.0 * (gauge_point_offset + centroid_depth * math.sin(inclination_angle))


@dataclass(frozen=True)
class GeometryConfig:
    """Track design geometry: the segments (or a CSV table), the gauge, the inclination and the rail section."""

    gauge: float = param(1.435, "m", "track gauge (EN 13848-1): between the gauge faces 14 mm below the top of the "
                         "laid (inclined) rails, in the track plane", gt=0.3, lt=3.0)
    inclination: float | str = param("1/40", "-", "rail inclination 1:n, e.g. \"1/20\", \"1/40\" or 0.05")
    gauge_point_offset: float | None = param(
        None, "m", "lateral distance in the track plane from the rail's crown (profile origin) to its gauge point "
        "14 mm below the top of the laid rail, towards the track centre, at the configured inclination; default: "
        "computed from the UIC60 profile file (UIC60: 0.0350215 at 1/20, 0.0355409 at 1/40)", gt=0.0, lt=0.2)
    centroid_depth: float = param(UIC60_CENTROID_DEPTH, "m", "crown to section centroid (UIC60: 0.09105)",
                                  gt=GAUGE_DEPTH, lt=0.5)
    segments: tuple[SegmentConfig, ...] = param((), "-", "design segments in running order")
    table: Path | None = param(None, "-", "CSV with columns s, curvature, cross_level, grade (instead of segments)")
    s_start: float | None = param(None, "m", "window start (global arc length)", ge=0.0)
    s_end: float | None = param(None, "m", "window end (global arc length)", gt=0.0)
    origin: tuple[float, float, float] = param((0.0, 0.0, 0.0), "m", "world position of the centreline at s = 0")
    heading: float = param(0.0, "rad", "heading angle of the centreline at s = 0 (from the world x axis)",
                           ge=-2 * math.pi, le=2 * math.pi)
    table_ds: float = param(1.0, "m", "internal tabulation step (error < 1e-9 m at 2 m even for R = 50 m)",
                            gt=0.0, le=2.0)

    def __post_init__(self) -> None:
        parse_inclination(self.inclination)
        if bool(self.segments) == (self.table is not None):
            raise ConfigError("give either 'segments' (a non-empty [[segments]] list) or 'table' (a CSV path), "
                              "not both and not neither.")
        acc = 0.0
        for i, seg in enumerate(self.segments):
            w = f"segments[{i}]"
            if seg.start is not None and abs(seg.start - acc) > 1e-6:
                what = "overlaps the previous segment" if seg.start < acc else "leaves a gap after the previous one"
                raise ConfigError(f"{w}.start = {seg.start:g} m {what}, which ends at {acc:g} m. "
                                  f"Fix the start or the lengths.")
            acc += seg.length
            if seg.grade is not None and not abs(seg.grade) <= MAX_GRADE:
                raise ConfigError(f"{w}.grade = {seg.grade!r} must satisfy |grade| <= {MAX_GRADE} (dz/ds, not %).")
            if seg.kind == "curve":
                if seg.radius is None:
                    raise ConfigError(f"{w}.radius is missing: a curve needs radius (m, > 0).")
                if seg.direction is None:
                    raise ConfigError(f"{w}.direction is missing: a curve needs direction = \"left\" or \"right\".")
                if seg.cant is not None and not seg.cant < self.gauge:
                    raise ConfigError(f"{w}.cant = {seg.cant:g} m is not smaller than the gauge {self.gauge:g} m. "
                                      f"Cant is in metres (e.g. 0.100 for 100 mm).")
            else:
                for name in ("radius", "direction", "cant"):
                    if getattr(seg, name) is not None:
                        raise ConfigError(f"{w}.{name} is not allowed on a {seg.kind} (only on curves); remove it.")
            if seg.kind == "transition" and i > 0 and self.segments[i - 1].kind == "transition":
                raise ConfigError(f"{w}: two transitions in a row; merge them into one (the ends come from the "
                                  f"neighbouring straight/curve).")
        total = acc if self.segments else None
        if self.s_start is not None and self.s_end is not None and not self.s_start < self.s_end:
            raise ConfigError(f"s_start = {self.s_start:g} m must be smaller than s_end = {self.s_end:g} m.")
        if total is not None and self.s_end is not None and self.s_end > total + 1e-9:
            raise ConfigError(f"s_end = {self.s_end:g} m is beyond the end of the segments ({total:g} m).")
        if total is not None and self.s_start is not None and self.s_start >= total:
            raise ConfigError(f"s_start = {self.s_start:g} m is not before the end of the segments ({total:g} m).")

    @property
    def inclination_ratio(self) -> float:
        """tan of the rail inclination angle (-), e.g. 0.05 for 1:20."""
        return parse_inclination(self.inclination)

    @property
    def gauge_point(self) -> GaugePoint:
        """The EN 13848-1 gauge point of the laid rails: ``gauge_point_offset`` as given, or the UIC60's computed
        from its profile file at this inclination (:func:`track_fe.geometry.rail_section.uic60_gauge_point`)."""
        alpha = math.atan(self.inclination_ratio)
        if self.gauge_point_offset is None:
            return uic60_gauge_point(alpha)
        return GaugePoint(alpha, float(self.gauge_point_offset), None, GAUGE_DEPTH,
                          "geometry.gauge_point_offset (configured)")


@dataclass(frozen=True)
class Pieces:
    """Piecewise-linear design functions. Arrays of shape (m,): on piece p, for t = s - s0[p] in [0, s1-s0],
    kappa = k0 + k1 t (1/m), h = h0 + h1 t (m), g = g0 + g1 t (-)."""

    s0: np.ndarray
    s1: np.ndarray
    k0: np.ndarray
    k1: np.ndarray
    h0: np.ndarray
    h1: np.ndarray
    g0: np.ndarray
    g1: np.ndarray


def _pieces(s0, s1, ka, kb, ha, hb, ga, gb) -> Pieces:
    s0, s1 = np.asarray(s0, float), np.asarray(s1, float)
    L = s1 - s0
    arr = [np.asarray(x, float) for x in (ka, kb, ha, hb, ga, gb)]
    return Pieces(s0, s1, arr[0], (arr[1] - arr[0]) / L, arr[2], (arr[3] - arr[2]) / L, arr[4],
                  (arr[5] - arr[4]) / L)


def pieces_from_segments(segments: tuple[SegmentConfig, ...]) -> Pieces:
    """Segments -> pieces. Transitions take curvature, cross-level (and grade unless given) from their neighbours;
    a missing neighbour (transition at an end of the list) counts as a level straight."""
    n = len(segments)
    kap = np.zeros(n)
    h = np.zeros(n)
    g = np.zeros(n)
    for i, seg in enumerate(segments):
        if seg.kind == "curve":
            sign = 1.0 if seg.direction == "left" else -1.0
            kap[i] = sign / seg.radius
            # outer rail raised: left curve -> right rail up -> h < 0 (h = left over right)
            h[i] = -sign * (seg.cant or 0.0)
        if seg.grade is not None:
            g[i] = seg.grade
    s = np.concatenate([[0.0], np.cumsum([seg.length for seg in segments])])
    ka, kb, ha, hb, ga, gb = (np.zeros(n) for _ in range(6))
    for i, seg in enumerate(segments):
        if seg.kind == "transition":
            prv = i - 1 if i > 0 else None
            nxt = i + 1 if i + 1 < n else None
            ka[i], kb[i] = (kap[prv] if prv is not None else 0.0), (kap[nxt] if nxt is not None else 0.0)
            ha[i], hb[i] = (h[prv] if prv is not None else 0.0), (h[nxt] if nxt is not None else 0.0)
            if seg.grade is not None:
                ga[i] = gb[i] = seg.grade
            else:
                ga[i], gb[i] = (g[prv] if prv is not None else 0.0), (g[nxt] if nxt is not None else 0.0)
        else:
            ka[i] = kb[i] = kap[i]
            ha[i] = hb[i] = h[i]
            ga[i] = gb[i] = g[i]
    return _pieces(s[:-1], s[1:], ka, kb, ha, hb, ga, gb)


def read_geometry_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a design table CSV with exactly the columns s, curvature, cross_level, grade (header row, SI units)."""
    path = Path(path)
    header, cols = read_numeric_csv(path, f"table = {str(path)!r}: file not found.",
                                    "empty table; it needs the header s, curvature, cross_level, grade.")
    want = ["s", "curvature", "cross_level", "grade"]
    if sorted(header) != sorted(want):
        raise ConfigError(f"{path}: columns {header} must be exactly {want} (any order).")
    out = {c: np.asarray(cols[c]) for c in want}
    validate_table(out, str(path))
    return out


def validate_table(t: dict[str, np.ndarray], where: str, gauge: float | None = None) -> None:
    """Checks of a design table: finite, >= 2 rows, s strictly increasing, |grade| <= 0.2, |h| < gauge."""
    for c in ("s", "curvature", "cross_level", "grade"):
        a = np.asarray(t[c], float)
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ConfigError(f"{where}: column {c!r} row {bad[0] + 1} is {a[bad[0]]!r}; values must be finite.")
    s = np.asarray(t["s"], float)
    if s.size < 2:
        raise ConfigError(f"{where}: the table needs at least 2 rows.")
    ds = np.diff(s)
    if (ds <= 0).any():
        i = int(np.flatnonzero(ds <= 0)[0])
        raise ConfigError(f"{where}: column 's' must be strictly increasing; row {i + 2} (s = {s[i + 1]:g} m) "
                          f"does not exceed row {i + 1} (s = {s[i]:g} m). Overlapping or unsorted rows?")
    if (np.abs(t["grade"]) > MAX_GRADE).any():
        raise ConfigError(f"{where}: column 'grade' must satisfy |grade| <= {MAX_GRADE} (dz/ds, not percent).")
    if gauge is not None and (np.abs(t["cross_level"]) >= gauge).any():
        i = int(np.flatnonzero(np.abs(t["cross_level"]) >= gauge)[0])
        raise ConfigError(f"{where}: column 'cross_level' row {i + 1} = {t['cross_level'][i]:g} m is not smaller "
                          f"than the gauge {gauge:g} m (cross-level is in metres).")


def pieces_from_table(t: dict[str, np.ndarray]) -> Pieces:
    """Table rows -> pieces between consecutive rows (linear interpolation of all three functions)."""
    s, k, h, g = (np.asarray(t[c], float) for c in ("s", "curvature", "cross_level", "grade"))
    return _pieces(s[:-1], s[1:], k[:-1], k[1:], h[:-1], h[1:], g[:-1], g[1:])


def load_geometry_toml(path: str | Path, table_key: str | None = None) -> GeometryConfig:
    """Load a :class:`GeometryConfig` from a TOML file (or its sub-table ``table_key``).

    A relative ``table`` CSV path is resolved against the TOML file's folder.
    """
    path = Path(path)
    data = load_toml(path)
    where = ""
    if table_key:
        if table_key not in data:
            raise ConfigError(f"{path}: no [{table_key}] table.")
        data, where = data[table_key], table_key
    if isinstance(data, dict) and isinstance(data.get("table"), str) and not Path(data["table"]).is_absolute():
        data = dict(data, table=str(path.parent / data["table"]))
    try:
        return from_mapping(GeometryConfig, data, where)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
