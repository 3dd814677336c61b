"""Wheel and rail profiles in railcosim's side-neutral profile conventions (SI units).

Both profile kinds use a **field-side positive** lateral coordinate (SIMPACK's convention for the right-hand side,
which is how the Manchester benchmark files are written):

* :class:`WheelProfile` ``(y, z)``: ``y`` (m) lateral from the profile origin (the tape circle), positive towards
  the field side (away from the flange), ``z`` (m) radial offset from the nominal rolling circle, positive outwards,
  so the wheel radius is ``r(y) = r0 + z(y)`` (this is Netter's S and F(S) for S1002). ``back_offset`` (m) is the
  lateral distance from the origin to the flange back face (70 mm for S1002).
* :class:`RailProfile` ``(y, z)``: un-inclined, ``y`` (m) lateral from the rail's symmetry axis, positive towards
  the field side, ``z`` (m) up with the origin on the crown (so the head has ``z <= 0``).

The per-side rail-frame coordinates of docs/interfaces.md (``y_p`` to the left) follow from these in
:mod:`contact.surfaces`: the left rail has ``y_p = +y``, the right rail ``y_p = -y``; the left wheel sits at
``y_S = +(L + y)``, the right wheel at ``y_S = -(L + y)`` with ``L`` the tape-circle offset from the wheelset centre.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from railcore.strict import ConfigError

from .profile_io import RawProfile, read_profile_file, validate_points

__all__ = [
    "WheelProfile",
    "RailProfile",
    "DATA_DIR",
    "load_wheel_profile",
    "load_rail_profile",
    "s1002_height",
    "s1002_analytic",
    "rotate_profile",
    "uncant_rail",
    "incline",
    "rail_top_and_gauge_point",
    "rail_frame_points",
    "wheelset_frame_points",
    "BENCHMARK_FILE_CANT",
]

DATA_DIR = Path(str(resources.files("contact") / "data"))
#: the Manchester benchmark UIC60 file is canted 1:40 (rad)
BENCHMARK_FILE_CANT = math.atan(1.0 / 40.0)
#: gauge measuring depth below the top of the rail (m), EN 13848-1
GAUGE_DEPTH = 0.014

_BUILTIN = {
    "S1002": "MBench_S1002_v3.prw",
    "UIC60": "MBench_UIC60_v3.prr",
    "60E1": "MBench_UIC60_v3.prr",
}


@dataclass(frozen=True)
class WheelProfile:
    """Wheel profile: y (n,) m lateral from the tape circle, field side positive, increasing; z (n,) m radius
    offset (r = r0 + z); back_offset (m) from the origin to the flange back (> 0); name, source."""

    y: np.ndarray
    z: np.ndarray
    back_offset: float
    name: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        validate_points(self.y, self.z, self.source or self.name or "wheel profile")
        if not np.all(np.diff(self.y) >= 0):
            raise ConfigError(f"{self.source or self.name}: wheel profile y must not decrease along the profile "
                              "(field 'y'; vertical parts are allowed).")
        if not (0 < self.back_offset < 0.2):
            raise ConfigError(
                f"{self.source or self.name}: back_offset = {self.back_offset!r} m must be in (0, 0.2) m "
                "(distance from the tape circle to the flange back face)."
            )


@dataclass(frozen=True)
class RailProfile:
    """Un-inclined rail profile: y (n,) m lateral from the symmetry axis, field side positive, increasing;
    z (n,) m up, origin on the crown; name, source."""

    y: np.ndarray
    z: np.ndarray
    name: str = ""
    source: str = ""

    def __post_init__(self) -> None:
        validate_points(self.y, self.z, self.source or self.name or "rail profile")


# --------------------------------------------------------------------------------------------------------------
# S1002 analytic definition (Netter)


def _netter_coefficients(path: Path | None = None) -> dict[str, float]:
    path = path or DATA_DIR / "s1002_netter_coefficients.txt"
    coeffs: dict[str, float] = {}
    for line in path.read_text().splitlines():
        if line.startswith("#") or line.startswith("Section"):
            continue
        for name, val in re.findall(r"([A-I][A-H])=([-+0-9.eE]+)", line):
            coeffs[name] = float(val)
    return coeffs


def s1002_height(S_mm: np.ndarray) -> np.ndarray:
    """S1002 profile height F(S) (mm) at lateral coordinate S (mm, -70..60, field side positive), EN 13715 after
    Netter: eight sections (A, B polynomial tread, C polynomial flange root, D-H arcs and a line on the flange)."""
    c = _netter_coefficients()
    S = np.asarray(S_mm, dtype=float)
    if np.any((S < -70.0 - 1e-9) | (S > 60.0 + 1e-9)):
        raise ConfigError("s1002_height: S must lie in [-70, 60] mm.")
    F = np.empty_like(S)
    b = [("A", S > 32.15796), ("B", (S <= 32.15796) & (S > -26)), ("C", (S <= -26) & (S > -35)),
         ("D", (S <= -35) & (S > -38.426669071)), ("E", (S <= -38.426669071) & (S > -39.764473993)),
         ("F", (S <= -39.764473993) & (S > -49.662510381)), ("G", (S <= -49.662510381) & (S > -62.764705882)),
         ("H", S <= -62.764705882)]
    for sec, m in b:
        s = S[m]
        if sec == "A":
            F[m] = c["AA"] - c["BA"] * s
        elif sec == "B":
            F[m] = (c["AB"] - c["BB"] * s + c["CB"] * s**2 - c["DB"] * s**3 + c["EB"] * s**4 - c["FB"] * s**5
                    + c["GB"] * s**6 - c["HB"] * s**7 + c["IB"] * s**8)
        elif sec == "C":
            F[m] = (-c["AC"] - c["BC"] * s - c["CC"] * s**2 - c["DC"] * s**3 - c["EC"] * s**4 - c["FC"] * s**5
                    - c["GC"] * s**6 - c["HC"] * s**7)
        elif sec == "D":
            F[m] = c["AD"] - np.sqrt(c["BD"] ** 2 - (s + c["CD"]) ** 2)
        elif sec == "E":
            F[m] = -c["AE"] - c["BE"] * s
        else:
            A, B, C = c["A" + sec], c["B" + sec], c["C" + sec]
            F[m] = A + np.sqrt(np.maximum(B**2 - (s + C) ** 2, 0.0))
    return F


def s1002_analytic(n: int = 651, y_max: float = 0.060) -> WheelProfile:
    """The S1002 wheel profile from the analytic definition, n points from S = -70 mm (flange back) to y_max (m)."""
    S = np.linspace(-70.0, y_max * 1e3, n)
    return WheelProfile(S * 1e-3, s1002_height(S) * 1e-3, 0.070, "S1002 (Netter analytic)",
                        "s1002_netter_coefficients.txt")


# --------------------------------------------------------------------------------------------------------------
# loading and conversion


def _resolve(name_or_path: str | Path) -> Path:
    key = str(name_or_path)
    if key.upper() in _BUILTIN:
        return DATA_DIR / _BUILTIN[key.upper()]
    return Path(name_or_path)


def load_wheel_profile(name_or_path: str | Path, *, back_offset: float | None = None,
                       unit: float = 1e-3) -> WheelProfile:
    """Load a wheel profile: the built-in name ``'S1002'`` or a ``.prw``/CSV path (``unit`` m per file unit for CSV).

    The flange side is detected as the side where the radius offset is largest (the flange tip), and the profile is
    oriented field-side positive with ``z`` = radius offset (SIMPACK wheel files: y field side positive after the
    file's own mirror key, z down = outwards). ``back_offset`` (m) defaults to the lateral distance from the origin
    to the outermost point on the flange side (S1002: the point file stops 0.39 mm short of the vertical back face,
    so the built-in S1002 uses the exact 70 mm).
    """
    path = _resolve(name_or_path)
    raw = read_profile_file(path, unit=unit)
    if raw.kind == "rail":
        raise ConfigError(f"{path}: this is a rail profile (header.type = 0), expected a wheel profile.")
    y, z = raw.y.copy(), raw.z.copy()
    if y[0] > y[-1]:
        y, z = y[::-1], z[::-1]
    # flange tip (largest radius) must be on the negative (inner) side
    if y[int(np.argmax(z))] > 0.5 * (y[0] + y[-1]):
        y, z = -y[::-1], z[::-1]
    if back_offset is None:
        back_offset = 0.070 if str(name_or_path).upper() == "S1002" else float(-y[0])
    if not np.all(np.diff(y) >= 0):
        i = int(np.flatnonzero(np.diff(y) < 0)[0])
        raise ConfigError(f"{path}: wheel profile y must not decrease; point {i + 1} does (field 'point').")
    _check_wheel_coverage(y, z, path)
    return WheelProfile(y, z, float(back_offset), Path(path).stem, str(path))


#: what a wheel profile must cover (m, wheel coordinates: origin on the tape circle, flange side negative): the
#: tread from the flange root to beyond the tape circle, and a flange at least this high above the tape circle
#: (S1002: tread -35..+60 mm, flange 28 mm high at y = -55 mm; worn flanges keep > 20 mm)
WHEEL_TREAD_Y = (-0.030, 0.015)
WHEEL_MIN_FLANGE = 0.015
#: what a rail profile must cover (m, rail coordinates: origin on the crown, field side positive, z up): the head
#: top across +-RAIL_HEAD_Y and, on the gauge side, down to the gauge point 14 mm below the crown (EN 13848-1)
RAIL_HEAD_Y = (-0.025, 0.010)
RAIL_GAUGE_DEPTH = 0.014


def _check_span(y: np.ndarray, span: tuple[float, float], path, what: str, origin: str, part: str) -> None:
    """ConfigError unless the profile's lateral coordinates ``y`` (m, increasing) reach ``span = (lo, hi)`` (m)."""
    lo, hi = span
    if y[0] > lo or y[-1] < hi:
        raise ConfigError(f"{path}: the {what} profile covers y = {y[0] * 1e3:.1f} .. {y[-1] * 1e3:.1f} mm around the "
                          f"{origin}; a {what} profile must cover at least {lo * 1e3:.0f} .. {hi * 1e3:.0f} mm "
                          f"({part}). Is the file cut or partial?")


def _check_wheel_coverage(y: np.ndarray, z: np.ndarray, path) -> None:
    """ConfigError unless the wheel profile covers its tread and its flange (a cut or partial file)."""
    _check_span(y, WHEEL_TREAD_Y, path, "wheel", "tape circle", "flange root to tread")
    flange = float(z.max() - np.interp(0.0, y, z))
    if flange < WHEEL_MIN_FLANGE:
        raise ConfigError(f"{path}: the wheel profile's flange is only {flange * 1e3:.1f} mm above the tape circle "
                          f"(at least {WHEEL_MIN_FLANGE * 1e3:.0f} mm expected): the flange is missing. Is the file "
                          "cut or partial?")


def _check_rail_coverage(y: np.ndarray, z: np.ndarray, path) -> None:
    """ConfigError unless the rail profile covers the head top and the gauge corner (a cut or partial file)."""
    _check_span(y, RAIL_HEAD_Y, path, "rail", "crown", "gauge corner to field side of the head")
    depth = float(-z[y < 0].min())
    if depth < RAIL_GAUGE_DEPTH:
        raise ConfigError(f"{path}: the rail profile's gauge side reaches only {depth * 1e3:.1f} mm below the crown "
                          f"(at least {RAIL_GAUGE_DEPTH * 1e3:.0f} mm: the gauge point) : the gauge corner is "
                          "missing. Is the file cut or partial?")


def rotate_profile(y: np.ndarray, z: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate profile points about the origin by ``angle`` (rad), positive turning +y towards +z."""
    c, s = math.cos(angle), math.sin(angle)
    return c * y - s * z, s * y + c * z


def _crown(y: np.ndarray, z: np.ndarray, half_width: float = 0.009) -> tuple[float, float]:
    """Crown of an (un-inclined) rail head: the top of the least-squares circle through the points within
    ``half_width`` (m) of the highest point. The circle centre marks the symmetry axis of the head."""
    i = int(np.argmax(z))
    m = np.abs(y - y[i]) <= half_width
    A = np.c_[2 * y[m], 2 * z[m], np.ones(m.sum())]
    sol = np.linalg.lstsq(A, y[m] ** 2 + z[m] ** 2, rcond=None)[0]
    yc, zc = sol[0], sol[1]
    R = math.sqrt(sol[2] + yc**2 + zc**2)
    return float(yc), float(zc + R)


def uncant_rail(raw_y: np.ndarray, raw_z_up: np.ndarray, file_cant: float) -> tuple[np.ndarray, np.ndarray]:
    """Remove the cant of a canted rail profile (field side positive, z up): rotate by -file_cant (rad) about the
    file origin (inward cant turns the crown normal towards the gauge side, i.e. towards -y), then move the origin
    to the crown on the head's symmetry axis."""
    y, z = rotate_profile(raw_y, raw_z_up, -file_cant)
    yc, zc = _crown(y, z)
    return y - yc, z - zc


def load_rail_profile(name_or_path: str | Path, *, file_cant: float | None = None, unit: float = 1e-3) -> RailProfile:
    """Load a rail profile as an un-inclined :class:`RailProfile` (origin on the crown, field side positive, z up).

    The built-in ``'UIC60'`` (``'60E1'``) is the Manchester benchmark file, canted 1:40: ``file_cant`` defaults to
    atan(1/40) for it and to 0 otherwise. SIMPACK rail files: y field side positive, z down.
    """
    path = _resolve(name_or_path)
    builtin = str(name_or_path).upper() in _BUILTIN
    if file_cant is None:
        file_cant = BENCHMARK_FILE_CANT if builtin else 0.0
    if not (math.isfinite(file_cant) and abs(file_cant) < 0.2):
        raise ConfigError(f"{path}: file_cant = {file_cant!r} rad must be finite and |file_cant| < 0.2 rad.")
    raw: RawProfile = read_profile_file(path, unit=unit)
    if raw.kind == "wheel":
        raise ConfigError(f"{path}: this is a wheel profile (header.type = 1), expected a rail profile.")
    y, z_up = raw.y, -raw.z
    if y[0] > y[-1]:
        y, z_up = y[::-1], z_up[::-1]
    y, z_up = uncant_rail(y, z_up, file_cant)
    _check_rail_coverage(y, z_up, path)
    return RailProfile(np.ascontiguousarray(y), np.ascontiguousarray(z_up), Path(path).stem, str(path))


def incline(profile: RailProfile, inclination: float) -> tuple[np.ndarray, np.ndarray]:
    """Profile points (y, z) of the rail as laid with ``inclination`` (rad, e.g. atan(1/40)), top turned towards the
    gauge side (-y), in track-aligned axes with the crown origin kept fixed."""
    return rotate_profile(profile.y, profile.z, inclination)


def rail_top_and_gauge_point(
    profile: RailProfile, inclination: float, depth: float = GAUGE_DEPTH
) -> tuple[float, float, float]:
    """(y_top, z_top, y_gauge) (m) of the inclined rail in track-aligned axes, crown origin, field side positive:
    the highest point and the gauge point, the gauge-side (most negative y) point of the head at ``depth`` (m)
    below the top (EN 13848-1: 14 mm). Half the gauge runs from the track centre to y_gauge (y_gauge < 0)."""
    from .spline import ProfileSpline

    sp = ProfileSpline.from_points(profile.y, profile.z)
    u = np.linspace(sp.u0, sp.u1, 20001)
    y, z = rotate_profile(sp.y(u), sp.z(u), inclination)
    i_top = int(np.argmax(z))
    z_top = float(z[i_top])
    zt = z_top - depth
    # walk from the top towards the gauge side until the surface drops below zt
    j = i_top
    while j > 0 and z[j] > zt:
        j -= 1
    if j == 0:
        raise ConfigError(f"{profile.source}: rail profile does not reach {depth * 1e3:g} mm below its top on the "
                          "gauge side; the gauge point cannot be located (field 'point').")
    f = (zt - z[j]) / (z[j + 1] - z[j])
    y_g = float(y[j] + f * (y[j + 1] - y[j]))
    return float(y[i_top]), z_top, y_g


def rail_frame_points(profile: RailProfile, side: int) -> tuple[np.ndarray, np.ndarray]:
    """Profile points (y_p, z_p) (m) in the rail frame of ``side`` (docs/interfaces.md, y_p to the left): the left
    rail (0) has its field side to the left, y_p = +y; the right rail (1) is the mirror image, y_p = -y."""
    if side not in (0, 1):
        raise ValueError(f"side must be 0 (left) or 1 (right), got {side!r}")
    return (profile.y.copy() if side == 0 else -profile.y), profile.z.copy()


def wheelset_frame_points(profile: WheelProfile, side: int, L: float, r0: float) -> tuple[np.ndarray, np.ndarray]:
    """Wheel profile points in the wheelset frame at the lowest generator: (y_S, z_S) (m) with
    y_S = +-(L + y) (left +, right -, L the tape-circle offset) and z_S = -(r0 + z)."""
    if side not in (0, 1):
        raise ValueError(f"side must be 0 (left) or 1 (right), got {side!r}")
    sig = 1.0 if side == 0 else -1.0
    return sig * (L + profile.y), -(r0 + profile.z)
