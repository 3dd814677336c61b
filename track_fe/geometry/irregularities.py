"""Track irregularities as tables of arc length (paper section 2.1, Figure 3a, equation 11).

Channels, all in m, functions of the centreline arc length s (m), linearly interpolated between rows and zero
outside the table (the design track there):

* ``dh``  cross-level: extra height of the left rail over the right rail, applied as the roll dphi = asin(dh/D);
* ``dG``  gauge: widening, each rail moves out by dG/2;
* ``LL_l, LL_r`` longitudinal level of the left/right rail, up positive (along zeta of the rolled track frame);
* ``A_l, A_r`` alignment of the left/right rail, to the left positive (along eta of the rolled track frame).

:meth:`track_fe.geometry.track_geometry.TrackGeometry.rail` applies them by equation 11. CSV format: header row with
``s`` and any subset of the channel names (missing channels are zero), SI units. TOML: :class:`IrregularityConfig`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from railcore.safe_files import replacing
from railcore.strict import ConfigError, from_mapping, param, read_numeric_csv
from track_fe.geometry.psd import CHANNEL_NAMES, ERRI_B, psd, synthesize

__all__ = ["CHANNELS", "Irregularities", "synthetic_irregularities", "IrregularityConfig", "build_irregularities",
           "irregularity_config", "with_irregularities"]

CHANNELS = ("dh", "dG", "LL_l", "LL_r", "A_l", "A_r")
#: largest accepted |irregularity| (m): real values are millimetres, this catches mm/m mix-ups
MAX_IRREGULARITY = 0.1


@dataclass(frozen=True, eq=False)
class Irregularities:
    """Irregularity table: ``s`` (n,) m strictly increasing and the six channels (n,) m. Build with
    :meth:`from_arrays` or :meth:`from_csv` (both validate)."""

    s: np.ndarray
    dh: np.ndarray
    dG: np.ndarray
    LL_l: np.ndarray
    LL_r: np.ndarray
    A_l: np.ndarray
    A_r: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_arrays(cls, s, where: str = "irregularities", **channels) -> Irregularities:
        """Validated table from arrays; omitted channels are zero. Raises ConfigError naming the column."""
        unknown = sorted(set(channels) - set(CHANNELS))
        if unknown:
            raise ConfigError(f"{where}: unknown channel(s) {unknown}; accepted: s, {', '.join(CHANNELS)}.")
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or s.size < 2:
            raise ConfigError(f"{where}: column 's' needs at least 2 rows (1-D).")
        cols = {}
        for name in ("s",) + CHANNELS:
            a = s if name == "s" else np.asarray(channels.get(name, np.zeros_like(s)), dtype=float)
            if a.shape != s.shape:
                raise ConfigError(f"{where}: column {name!r} has shape {a.shape}, expected {s.shape}.")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise ConfigError(f"{where}: column {name!r} row {bad[0] + 1} is {a[bad[0]]!r}; must be finite.")
            if name != "s" and (np.abs(a) > MAX_IRREGULARITY).any():
                i = int(np.argmax(np.abs(a)))
                raise ConfigError(f"{where}: column {name!r} row {i + 1} = {a[i]:g} m exceeds "
                                  f"{MAX_IRREGULARITY} m; irregularities are in metres (1 mm = 0.001).")
            cols[name] = a.copy()
        d = np.diff(s)
        if (d <= 0).any():
            i = int(np.flatnonzero(d <= 0)[0])
            raise ConfigError(f"{where}: column 's' must be strictly increasing; row {i + 2} (s = {s[i + 1]:g} m) "
                              f"does not exceed row {i + 1} (s = {s[i]:g} m).")
        return cls(**cols)

    @classmethod
    def from_csv(cls, path: str | Path) -> Irregularities:
        """Read a CSV with header ``s`` + any of dh, dG, LL_l, LL_r, A_l, A_r (m); ``#`` lines are comments."""
        path = Path(path)
        header, data = read_numeric_csv(path, f"irregularity file {str(path)!r} not found.",
                                        "empty; it needs a header row with s and channel names.")
        if "s" not in header or len(set(header)) != len(header):
            raise ConfigError(f"{path}: header {header} must contain 's' once plus channels from {CHANNELS}.")
        s = data.pop("s")
        return cls.from_arrays(s, where=str(path), **data)

    @classmethod
    def zero(cls, s_start: float, s_end: float) -> Irregularities:
        """All channels zero on [s_start, s_end] (m)."""
        return cls.from_arrays([s_start, s_end])

    def to_csv(self, path: str | Path) -> Path:
        """Write the table (header s, dh, dG, LL_l, LL_r, A_l, A_r; m)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arr = np.column_stack([self.s] + [getattr(self, c) for c in CHANNELS])
        with replacing(path) as tmp:  # never through a symbolic link, never half-written
            np.savetxt(tmp, arr, delimiter=",", header=",".join(("s",) + CHANNELS), comments="", fmt="%.12g")
        return path

    # --------------------------------------------------------------- interpolation
    def _tables(self):
        c = self._cache.get("tab")
        if c is None:
            V = np.stack([getattr(self, ch) for ch in CHANNELS])  # (6, n)
            dV = np.diff(V, axis=1) / np.diff(self.s)              # (6, n-1)
            c = (V, dV)
            self._cache["tab"] = c
        return c

    def values(self, s) -> dict[str, np.ndarray]:
        """All channels and their slopes (``<name>_ds``, per m) at s (n,); zero outside the table."""
        V, dV = self._tables()
        s = np.atleast_1d(np.asarray(s, dtype=float))
        n = self.s.size
        k = np.clip(np.searchsorted(self.s, s, "right") - 1, 0, n - 2)
        inside = (s >= self.s[0]) & (s <= self.s[-1])
        t = s - self.s[k]
        val = (V[:, k] + dV[:, k] * t) * inside
        slope = dV[:, k] * inside
        out = {ch: val[i] for i, ch in enumerate(CHANNELS)}
        out.update({ch + "_ds": slope[i] for i, ch in enumerate(CHANNELS)})
        return out

    def evaluate(self, s, side: int) -> dict[str, np.ndarray]:
        """For rail ``side`` (0 left, 1 right): dh, dG, A, LL (m) and dh_ds, dG_ds, A_ds, LL_ds (-) at s (n,)."""
        v = self.values(s)
        tag = "_l" if side == 0 else "_r"
        return {"dh": v["dh"], "dG": v["dG"], "A": v["A" + tag], "LL": v["LL" + tag], "dh_ds": v["dh_ds"],
                "dG_ds": v["dG_ds"], "A_ds": v["A" + tag + "_ds"], "LL_ds": v["LL" + tag + "_ds"]}

    def evaluate_scalar(self, s: float, side: int):
        """Plain-float :meth:`evaluate`: (dh, dG, A, LL, dh_ds, dG_ds, A_ds, LL_ds) for one s (m)."""
        c = self._cache.get("scalar")
        if c is None:
            V, dV = self._tables()
            c = (self.s.tolist(), V.T.tolist(), dV.T.tolist())
            self._cache["scalar"] = c
        st, rows, slopes = c
        if not st[0] <= s <= st[-1]:
            return (0.0,) * 8
        k = bisect_right(st, s) - 1
        k = min(max(k, 0), len(st) - 2)
        t = s - st[k]
        r, d = rows[k], slopes[k]
        a, ll = (4, 2) if side == 0 else (5, 3)
        return (r[0] + d[0] * t, r[1] + d[1] * t, r[a] + d[a] * t, r[ll] + d[ll] * t, d[0], d[1], d[a], d[ll])



def synthetic_irregularities(spectrum: str, s_start: float, s_end: float, *, ds: float = 0.25, seed: int = 0,
                             wavelengths: tuple[float, float] = (1.0, 120.0), rail_distance: float = 1.5,
                             scale: float = 1.0, taper: float = 0.0):
    """:class:`track_fe.geometry.irregularities.Irregularities` on [s_start, s_end] (m) sampled every ``ds`` (m).

    Four independent channels from ``spectrum``: vertical profile -> LL_l = LL_r, alignment -> A_l = A_r,
    cross-level -> dh (scaled from the 1.5 m base to ``rail_distance`` D, m), gauge -> dG; all times ``scale``.
    ``taper`` (m): cosine ramps 0.5 (1 - cos(pi x / taper)) over the first and last ``taper`` metres, so the
    irregularities start and end at zero (a smooth run-in for a vehicle). Same seed -> same signal.
    """
    if not (math.isfinite(s_start) and math.isfinite(s_end) and s_end > s_start):
        raise ConfigError(f"synthetic irregularities need s_end > s_start, got {s_start!r}, {s_end!r}.")
    if not wavelengths[0] < wavelengths[1]:
        raise ConfigError(f"wavelength band {wavelengths} must be (min, max) with min < max.")
    n = int(math.ceil((s_end - s_start) / ds)) + 1
    s = s_start + ds * np.arange(n)
    s[-1] = min(s[-1], s_end) if n > 1 else s[-1]
    if s[-1] < s_end:
        s = np.append(s, s_end)
    if not (math.isfinite(taper) and 0.0 <= 2 * taper <= s_end - s_start):
        raise ConfigError(f"taper = {taper!r} m must be >= 0 and at most half the length {s_end - s_start:g} m.")
    win = np.ones_like(s)
    if taper > 0:
        for x in (s - s_start, s_end - s):
            m = x < taper
            win[m] *= 0.5 * (1.0 - np.cos(np.pi * x[m] / taper))
    rng = np.random.default_rng(seed)
    ch = {}
    for name in CHANNEL_NAMES:
        ch[name] = win * scale * synthesize(lambda w, name=name: psd(spectrum, name, w), s.size, ds, wavelengths,
                                            rng)
    return Irregularities.from_arrays(s, where=f"synthetic {spectrum}",
                                      dh=ch["cross_level"] * (rail_distance / (2 * ERRI_B)), dG=ch["gauge"],
                                      LL_l=ch["vertical"], LL_r=ch["vertical"], A_l=ch["alignment"],
                                      A_r=ch["alignment"])


@dataclass(frozen=True)
class IrregularityConfig:
    """Irregularities of a scenario: a CSV ``file``, or a synthetic ``spectrum`` with a ``seed`` (or none)."""

    file: Path | None = param(None, "-", "CSV with s and channels dh, dG, LL_l, LL_r, A_l, A_r (m)")
    spectrum: Literal["none", "FRA1", "FRA2", "FRA3", "FRA4", "FRA5", "FRA6", "ERRI-low", "ERRI-high"] = param(
        "none", "-", "synthetic one-sided PSD (track_fe.geometry.psd); ignored when 'file' is given")
    seed: int = param(0, "-", "random seed of the synthetic irregularities", ge=0)
    wavelength_min: float = param(1.0, "m", "shortest synthesized wavelength", gt=0.0)
    wavelength_max: float = param(120.0, "m", "longest synthesized wavelength", gt=0.0)
    ds: float = param(0.25, "m", "sample spacing of the synthetic table", gt=0.0, le=5.0)
    scale: float = param(1.0, "-", "factor applied to every synthetic channel", ge=0.0, le=10.0)
    taper: float = param(0.0, "m", "cosine run-in/run-out length of the synthetic irregularities (e.g. 20)", ge=0.0)

    def __post_init__(self) -> None:
        if not self.wavelength_min < self.wavelength_max:
            raise ConfigError(f"wavelength_min = {self.wavelength_min:g} m must be below wavelength_max = "
                              f"{self.wavelength_max:g} m.")
        if not self.ds <= 0.5 * self.wavelength_min:
            raise ConfigError(f"ds = {self.ds:g} m must be at most half of wavelength_min = "
                              f"{self.wavelength_min:g} m (Nyquist).")
        if self.file is not None and self.spectrum != "none":
            raise ConfigError("give either 'file' or 'spectrum', not both.")


def build_irregularities(cfg: IrregularityConfig, s_start: float, s_end: float,
                         rail_distance: float = 1.5) -> Irregularities | None:
    """Irregularities for the range [s_start, s_end] (m) from ``cfg``; None when there are none."""
    if cfg.file is not None:
        return Irregularities.from_csv(cfg.file)
    if cfg.spectrum == "none":
        return None
    return synthetic_irregularities(cfg.spectrum, s_start, s_end, ds=cfg.ds, seed=cfg.seed,
                                    wavelengths=(cfg.wavelength_min, cfg.wavelength_max),
                                    rail_distance=rail_distance, scale=cfg.scale, taper=cfg.taper)


def irregularity_config(data, where: str = "track.irregularities", base_dir: Path | None = None) -> IrregularityConfig:
    """Strict :class:`IrregularityConfig` from a TOML table; a relative ``file`` is resolved against ``base_dir``
    (the scenario file's folder)."""
    if not isinstance(data, dict):
        raise ConfigError(f"[{where}] must be a table.")
    data = dict(data)
    if isinstance(data.get("file"), str) and base_dir is not None and not Path(data["file"]).is_absolute():
        data["file"] = str(Path(base_dir) / data["file"])
    return from_mapping(IrregularityConfig, data, where)


def with_irregularities(geo, cfg: IrregularityConfig):
    """``geo`` (TrackGeometry) carrying the irregularities of ``cfg`` (synthetic ones use its D).

    Synthetic irregularities are generated over the whole line (``geo.pieces``), not only the window
    [s_begin, s_end], so a window (e.g. suburban-short) sees the same irregularities as the full line."""
    line0, line1 = float(geo.pieces.s0[0]), float(geo.pieces.s1[-1])
    return geo.with_irregularities(build_irregularities(cfg, line0, line1, rail_distance=geo.D))
