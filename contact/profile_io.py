"""Reading wheel and rail profile files (SIMPACK ``.prw``/``.prr``, two-column CSV), in mm, converted to m here.

SIMPACK's ``spline.begin`` block lists processing keys numbered in the order SIMPACK applies them; we apply them in
that order to the raw point list: 2 ``shift.y/z`` (added), 3 ``rotate`` (rotation about the profile x axis, angle in
the file's angle unit, positive turning +y towards +z), 4 ``bound.y/z.min/max`` (only when ``min < max``; SIMPACK
writes ``min > max`` for "no bound"), 5 ``mirror.y/z`` (sign flip), 6 ``inversion`` (reverse point order), 7
``units.len.f`` (file length unit per metre, 1000 for mm) and ``units.ang.f``. ``point.dist.min`` (1) drops points
closer than that to their predecessor. Lines starting with ``!`` are comments (a commented-out point is not a point).

The result is a :class:`RawProfile`: the processed file coordinates ``(y, z)`` in metres, z as in the file
(SIMPACK profiles have z pointing *down*, i.e. larger z = lower rail surface / larger wheel radius).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.strict import ConfigError

__all__ = ["RawProfile", "read_simpack", "read_csv", "read_profile_file", "validate_points"]

#: a profile's lateral extent must lie in this band once in metres; a file in m read as mm is ~1000x too small
_MIN_EXTENT_M = 0.01
_MAX_EXTENT_M = 0.5
_MIN_POINTS = 8


@dataclass(frozen=True)
class RawProfile:
    """Processed profile points of one file.

    y (n,) m, z (n,) m: file coordinates after the file's own processing keys (z down for SIMPACK files);
    kind: 'wheel', 'rail' or '' (unknown, CSV); source: file name; comment: the file's comment text.
    """

    y: np.ndarray
    z: np.ndarray
    kind: str
    source: str
    comment: str = ""


_KEY_RE = re.compile(r"^\s*([A-Za-z][\w.]*)\s*=\s*(.*?)\s*(?:!.*)?$")


def _parse_value(text: str) -> float | str:
    text = text.strip()
    if text.startswith("'"):
        return text.strip("'")
    try:
        return float(text)
    except ValueError:
        return text


def read_simpack(path: str | Path) -> RawProfile:
    """Read a SIMPACK ``.prw`` (wheel) or ``.prr`` (rail) profile; apply its processing keys; return metres."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: profile file not found. Check the path of the wheel/rail profile.")
    data = path.read_bytes()
    if b"\0" in data:
        raise ConfigError(f"{path}: not a text file (it contains NUL bytes): not a SIMPACK profile.")
    try:
        text = data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        text = data.decode("latin-1").splitlines()  # comments in a legacy encoding; numbers are ASCII anyway
    keys: dict[str, float | str] = {}
    pts: list[tuple[float, float]] = []
    pt_lines: list[int] = []
    in_points = False
    block = ""
    seen: dict[str, int] = {}  # block markers -> line
    for lineno, line in enumerate(text, 1):
        s = line.strip()
        if not s or s.startswith("!"):
            continue
        if s in ("header.begin", "spline.begin", "header.end", "spline.end"):
            seen[s] = lineno
            block = s.split(".")[0] if s.endswith(".begin") else ""
            continue
        if s == "point.begin":
            seen[s] = lineno
            in_points = True
            continue
        if s == "point.end":
            seen[s] = lineno
            in_points = False
            continue
        if in_points:
            fields = s.split("!")[0].split()
            try:
                vals = [float(v) for v in fields]
            except ValueError:
                raise ConfigError(f"{path}:{lineno}: point line {s!r} is not numeric (field 'point').") from None
            if len(vals) != 2:
                raise ConfigError(f"{path}:{lineno}: a point line holds y and z, got {s!r} (field 'point'); is the "
                                  "file cut or damaged?")
            pts.append((vals[0], vals[1]))
            pt_lines.append(lineno)
            continue
        m = _KEY_RE.match(s)
        if m:
            keys[f"{block}.{m.group(1)}" if block else m.group(1)] = _parse_value(m.group(2))
        elif block == "spline" or block == "header":
            raise ConfigError(f"{path}:{lineno}: line {s[:60]!r} is neither a key = value line nor a comment "
                              "(is the file cut or damaged?)")
    if not pts:
        raise ConfigError(f"{path}: no point.begin/point.end block with points (field 'point').")
    for begin, end in (("point.begin", "point.end"), ("spline.begin", "spline.end")):
        if begin in seen and end not in seen:
            raise ConfigError(f"{path}:{len(text)}: the file ends without '{end}' (opened at line {seen[begin]}): it "
                              f"is truncated ({len(pts)} points read). Use the complete profile file.")
    kind_flag = keys.get("header.type")
    kind = {0.0: "rail", 1.0: "wheel"}.get(kind_flag, "") if isinstance(kind_flag, float) else ""

    def num(name: str, default: float) -> float:
        v = keys.get("spline." + name, default)
        if not isinstance(v, float) or not math.isfinite(v):
            raise ConfigError(f"{path}: key spline.{name} = {v!r} must be a finite number.")
        return v

    yz = np.array(pts, dtype=float)
    lines = np.array(pt_lines)
    if not np.all(np.isfinite(yz)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(yz), axis=1))[0])
        raise ConfigError(f"{path}:{lines[bad]}: point {bad} is {tuple(yz[bad])}: NaN or infinity (field 'point').")
    f_len = num("units.len.f", 1000.0)
    f_ang = num("units.ang.f", 1.0)
    if f_len <= 0 or f_ang <= 0:
        raise ConfigError(f"{path}: spline.units.len.f and spline.units.ang.f must be > 0.")
    # 1: minimum point distance (file length unit)
    dmin = num("point.dist.min", 0.0)
    if dmin > 0:
        keep = [0]
        for i in range(1, len(yz)):
            if np.hypot(*(yz[i] - yz[keep[-1]])) >= dmin:
                keep.append(i)
        yz, lines = yz[keep], lines[keep]
    # 2: shift, 3: rotation about x
    yz = yz + np.array([num("shift.y", 0.0), num("shift.z", 0.0)])
    ang = num("rotate", 0.0) / f_ang
    if ang != 0.0:
        c, s_ = math.cos(ang), math.sin(ang)
        yz = np.c_[c * yz[:, 0] - s_ * yz[:, 1], s_ * yz[:, 0] + c * yz[:, 1]]
    # 4: bounds (active only when min < max)
    for j, ax in enumerate("yz"):
        lo, hi = num(f"bound.{ax}.min", 1.0), num(f"bound.{ax}.max", 0.0)
        if lo < hi:
            inside = (yz[:, j] >= lo) & (yz[:, j] <= hi)
            yz, lines = yz[inside], lines[inside]
    # 5: mirror, 6: inversion
    if num("mirror.y", 0.0) == 1.0:
        yz[:, 0] = -yz[:, 0]
    if num("mirror.z", 0.0) == 1.0:
        yz[:, 1] = -yz[:, 1]
    if num("inversion", 0.0) == 1.0:
        yz, lines = yz[::-1], lines[::-1]
    # 7: units -> metres
    yz = yz / f_len
    comment = keys.get("spline.comment", "")
    raw = RawProfile(np.ascontiguousarray(yz[:, 0]), np.ascontiguousarray(yz[:, 1]), kind, str(path), str(comment))
    validate_points(raw.y, raw.z, str(path), lines)
    return raw


def read_csv(path: str | Path, *, unit: float = 1e-3, kind: str = "") -> RawProfile:
    """Read a two-column (y, z) CSV/whitespace profile; ``unit`` = metres per file unit (1e-3 for mm).

    Lines starting with ``#`` or ``!`` and a non-numeric first line (a header) are skipped. z as in the file.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: profile file not found. Check the path of the wheel/rail profile.")
    pts, pt_lines = [], []
    data = path.read_bytes()
    if b"\0" in data:
        raise ConfigError(f"{path}: not a text file (it contains NUL bytes): not a profile table.")
    for lineno, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
        s = line.strip()
        if not s or s[0] in "#!":
            continue
        fields = [f for f in re.split(r"[,;\s]+", s) if f]
        try:
            vals = [float(f) for f in fields[:2]]
        except ValueError:
            if not pts:
                continue  # a header line
            raise ConfigError(f"{path}:{lineno}: row {s!r} is not numeric (fields 'y', 'z').") from None
        if len(vals) < 2:
            raise ConfigError(f"{path}:{lineno}: row {s!r} needs two columns y, z.")
        pts.append(vals)
        pt_lines.append(lineno)
    if not pts:
        raise ConfigError(f"{path}: no numeric rows (fields 'y', 'z').")
    yz = np.array(pts, dtype=float)
    if not np.all(np.isfinite(yz)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(yz), axis=1))[0])
        raise ConfigError(f"{path}:{pt_lines[bad]}: row {bad} is {tuple(yz[bad])}: NaN or infinity (fields 'y', "
                          "'z').")
    raw = RawProfile(yz[:, 0] * unit, yz[:, 1] * unit, kind, str(path))
    validate_points(raw.y, raw.z, str(path), np.array(pt_lines))
    return raw


def read_profile_file(path: str | Path, *, unit: float = 1e-3) -> RawProfile:
    """Dispatch on the suffix: ``.prw``/``.prr`` SIMPACK, anything else two-column text (``unit`` m per unit)."""
    path = Path(path)
    if path.suffix.lower() in (".prw", ".prr"):
        return read_simpack(path)
    return read_csv(path, unit=unit)


def validate_points(y: np.ndarray, z: np.ndarray, where: str, lines: np.ndarray | None = None) -> None:
    """Reject profiles that cannot be splined: too few points, NaN, duplicates, reversals, self-intersections,
    wrong units.

    Points must advance along the curve (no duplicated point, no step back along the overall direction of
    travel of the lateral coordinate ``y`` except on near-vertical parts, no two segments crossing) and the
    lateral extent must be between 10 mm and 500 mm once in metres (a file already in m but read as mm is 1000x
    too small). ``lines`` (n,): the file line of each point, named in the messages.
    """
    y = np.asarray(y, float)
    z = np.asarray(z, float)

    def at(i: int) -> str:  # "file:line" of point i when the lines are known
        return f"{where}:{int(lines[i])}" if lines is not None and 0 <= i < len(lines) else where

    if y.shape != z.shape or y.ndim != 1:
        raise ConfigError(f"{where}: y and z must be 1-D arrays of equal length (fields 'y', 'z').")
    if len(y) < _MIN_POINTS:
        raise ConfigError(f"{where}: only {len(y)} profile points; at least {_MIN_POINTS} are needed (field 'point').")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
        bad = int(np.flatnonzero(~(np.isfinite(y) & np.isfinite(z)))[0])
        raise ConfigError(f"{where}: point {bad} = ({y[bad]!r}, {z[bad]!r}) is NaN or infinite (field 'point').")
    extent = max(np.ptp(y), np.ptp(z))
    if extent < _MIN_EXTENT_M:
        raise ConfigError(
            f"{where}: profile extent is only {extent * 1e3:.4g} mm; a wheel/rail profile spans tens of mm. The file "
            f"is probably in metres but was read as mm: set its unit factor (units.len.f = 1, or unit=1 for CSV)."
        )
    if extent > _MAX_EXTENT_M:
        raise ConfigError(
            f"{where}: profile extent is {extent:.4g} m; a wheel/rail profile spans < 0.5 m. Check the unit factor "
            f"(the file is probably in a smaller unit than declared)."
        )
    seg = np.hypot(np.diff(y), np.diff(z))
    tol = 1e-9 * extent
    if np.any(seg <= tol):
        i = int(np.flatnonzero(seg <= tol)[0])
        raise ConfigError(
            f"{at(i + 1)}: points {i} and {i + 1} are duplicated ({y[i]!r}, {z[i]!r}) (field 'point'). "
            "Remove one of them."
        )
    dy = np.diff(y)
    direction = np.sign(y[-1] - y[0])
    # a step back in y is allowed only on (near-)vertical parts of the profile, where |dy| << |dz|
    back = (dy * direction < 0) & (np.abs(dy) > 0.05 * np.abs(np.diff(z)))
    if np.any(back):
        i = int(np.flatnonzero(back)[0])
        raise ConfigError(
            f"{at(i + 1)}: profile points are not monotonic in y: point {i + 1} "
            f"(y = {y[i + 1] * 1e3:.4f} mm) steps back "
            f"from point {i} (y = {y[i] * 1e3:.4f} mm) (field 'point'). Sort the points along the profile."
        )
    # a sharp turn back along the curve (spike) is also a sign of mis-ordered points
    if len(seg) > 2:
        t = np.c_[np.diff(y), np.diff(z)] / seg[:, None]
        cosang = np.sum(t[1:] * t[:-1], axis=1)
        if np.any(cosang < -0.5):
            i = int(np.flatnonzero(cosang < -0.5)[0]) + 1
            raise ConfigError(
                f"{at(i)}: the profile turns back on itself at point {i} (y = {y[i] * 1e3:.4f} mm) (field 'point')."
            )
    crossing = _first_crossing(y, z)
    if crossing is not None:
        i, j = crossing
        raise ConfigError(f"{at(j)}: the profile crosses itself: segment {j}-{j + 1} intersects segment {i}-{i + 1} "
                          f"(y = {y[i] * 1e3:.4f} mm, line {int(lines[i]) if lines is not None else '?'}) (field "
                          "'point'). Check the order of the points.")


def _first_crossing(y: np.ndarray, z: np.ndarray, block: int = 256) -> tuple[int, int] | None:
    """(i, j), i < j - 1, of the first pair of non-adjacent profile segments that properly intersect, or None.
    Orientation test of both segment pairs (strict signs: touching end points do not count), in blocks of rows so
    that a long profile needs O(block x n) memory."""
    p = np.c_[y, z]
    a, b = p[:-1], p[1:]
    n = len(a)

    def orient(o, q, r):
        return (q[..., 0] - o[..., 0]) * (r[..., 1] - o[..., 1]) - (q[..., 1] - o[..., 1]) * (r[..., 0] - o[..., 0])

    for i0 in range(0, n, block):
        ai, bi = a[i0:i0 + block, None, :], b[i0:i0 + block, None, :]
        d1, d2 = orient(ai, bi, a[None]), orient(ai, bi, b[None])
        d3, d4 = orient(a[None], b[None], ai), orient(a[None], b[None], bi)
        hit = (d1 * d2 < 0) & (d3 * d4 < 0)
        ii, jj = np.nonzero(hit)
        ii = ii + i0
        keep = jj > ii + 1
        if np.any(keep):
            k = int(np.argmin(np.where(keep, jj, n + 1)))
            return int(ii[k]), int(jj[k])
    return None
