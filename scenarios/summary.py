"""Summary tables of a case-study run: wheel-rail forces per track section, outer-rail lateral force ratios.

Sections come from the design geometry (``TrackGeometry.pieces``: straights ``kappa = 0``, transitions with a
curvature ramp, curves of constant curvature), clipped to the covered range ``[s_begin, s_end]`` of a window.
A force sample of wheel ``w`` at time ``t`` belongs to the section containing that wheel's own arc length
``s_wheel[t, w]`` (half-open intervals ``[s_from, s_to)``, the last one closed).

Outer rail of a curve (``docs/interfaces.md``: kappa > 0 turns left): the right rail (side 1) of a left curve,
the left rail (side 0) of a right curve. In a curve the lateral force of the outer wheel ON THE RAIL points
outwards: ``+`` (left) in a right curve, ``-`` in a left curve.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.safe_files import open_replacing, write_new_text
from scenarios.records import N_WHEELS, WheelForceHistory, wheel_index

__all__ = ["Section", "track_sections", "outer_side", "section_of", "section_force_rows", "curve_ratio_rows",
           "write_summary", "markdown_table", "FORCE_COLUMNS", "RATIO_COLUMNS"]

WHEEL_NAMES = tuple(f"ws{w // 2}-{'left' if w % 2 == 0 else 'right'}" for w in range(N_WHEELS))


@dataclass(frozen=True)
class Section:
    """A stretch of the design track: ``kind`` straight/transition/curve, ``s_from``, ``s_to`` (m, global arc
    length), ``kappa_max`` (1/m) the signed curvature of largest magnitude in it (0 on a straight)."""

    kind: str
    s_from: float
    s_to: float
    kappa_max: float

    @property
    def direction(self) -> str | None:
        """``"left"``/``"right"`` for a curve or transition (sign of its curvature), None on a straight."""
        if self.kappa_max > 0:
            return "left"
        if self.kappa_max < 0:
            return "right"
        return None

    @property
    def name(self) -> str:
        d = f" {self.direction}" if self.direction else ""
        return f"{self.kind}{d} {self.s_from:.1f}-{self.s_to:.1f} m"


def outer_side(kappa: float) -> int | None:
    """Rail side (0 left, 1 right) on the outside of a curve of signed curvature ``kappa`` (1/m, > 0 left); None
    for ``kappa == 0``."""
    if kappa > 0:
        return 1
    if kappa < 0:
        return 0
    return None


def _piece_kind(k0: float, k1: float, tol: float = 1e-12) -> str:
    if abs(k1) > tol:
        return "transition"
    return "curve" if abs(k0) > tol else "straight"


def track_sections(geometry) -> list[Section]:
    """Straights, transitions and curves of ``geometry`` inside ``[s_begin, s_end]`` in running order.

    Consecutive design pieces of the same kind (and, for curves, the same curvature) are merged.
    """
    P = geometry.pieces
    lo, hi = float(geometry.s_begin), float(geometry.s_end)
    out: list[Section] = []
    for s0, s1, k0, k1 in zip(P.s0, P.s1, P.k0, P.k1):
        a, b = max(float(s0), lo), min(float(s1), hi)
        if b - a <= 1e-9:
            continue
        kind = _piece_kind(float(k0), float(k1))
        ka, kb = k0 + k1 * (a - s0), k0 + k1 * (b - s0)
        kmax = float(ka if abs(ka) >= abs(kb) else kb)
        if out and out[-1].kind == kind and abs(out[-1].s_to - a) < 1e-9 and (
                kind == "straight" or (kind == "curve" and abs(out[-1].kappa_max - kmax) < 1e-12)
                or (kind == "transition" and np.sign(out[-1].kappa_max) == np.sign(kmax))):
            prev = out.pop()
            kmax = prev.kappa_max if abs(prev.kappa_max) >= abs(kmax) else kmax
            a = prev.s_from
        out.append(Section(kind, a, b, kmax))
    return out


def section_of(sections: Sequence[Section], s) -> np.ndarray:
    """Index (same shape as ``s``) of the section containing each arc length ``s`` (m); -1 outside all."""
    s = np.asarray(s, dtype=float)
    edges = np.array([sec.s_from for sec in sections] + [sections[-1].s_to])
    idx = np.searchsorted(edges, s, side="right") - 1
    idx = np.where(np.isclose(s, edges[-1]), len(sections) - 1, idx)
    return np.where((idx >= 0) & (idx < len(sections)) & (s <= edges[-1] + 1e-9), idx, -1)


def _peak(x: np.ndarray) -> float:
    """Signed value of largest magnitude (N)."""
    return float(x[np.argmax(np.abs(x))])


FORCE_COLUMNS = ("analysis", "section", "kind", "s_from_m", "s_to_m", "wheel", "wheelset", "side", "n_samples",
                 "vertical_mean_N", "vertical_peak_N", "lateral_mean_N", "lateral_peak_N")
RATIO_COLUMNS = ("analysis", "section", "s_from_m", "s_to_m", "outer_side", "wheel", "lateral_mean_N",
                 "simplified_lateral_mean_N", "ratio_mean", "lateral_peak_N", "simplified_lateral_peak_N",
                 "ratio_peak")


def section_force_rows(forces: Sequence[WheelForceHistory], sections: Sequence[Section]) -> list[dict]:
    """One row per analysis, section and wheel with samples there: mean and peak (signed value of largest
    magnitude) of the vertical and lateral force ON THE RAIL (N) over the wheel's samples in the section."""
    rows = []
    for rec in forces:
        sec_idx = section_of(sections, rec.s_wheel)  # (n, 8)
        for i, sec in enumerate(sections):
            for w in range(N_WHEELS):
                m = sec_idx[:, w] == i
                if not m.any():
                    continue
                fv, fl = rec.f_vertical[m, w], rec.f_lateral[m, w]
                rows.append({"analysis": rec.label, "section": sec.name, "kind": sec.kind,
                             "s_from_m": sec.s_from, "s_to_m": sec.s_to, "wheel": WHEEL_NAMES[w],
                             "wheelset": w // 2, "side": "left" if w % 2 == 0 else "right",
                             "n_samples": int(m.sum()), "vertical_mean_N": float(fv.mean()),
                             "vertical_peak_N": _peak(fv), "lateral_mean_N": float(fl.mean()),
                             "lateral_peak_N": _peak(fl)})
    return rows


def curve_ratio_rows(forces: Sequence[WheelForceHistory], sections: Sequence[Section],
                     reference: str = "simplified", wheelset: int = 0) -> list[dict]:
    """For every curve and every analysis other than ``reference``: the outer-rail lateral force of the
    ``wheelset``'s outer wheel (mean and peak over its samples in the curve, N) and its ratio to the reference's.

    The ratios are signed: > 1 means the analysis loads the outer rail more than the reference in the same
    direction. Empty if no record is labelled ``reference``.
    """
    ref = [r for r in forces if r.label == reference]
    if not ref:
        return []
    ref = ref[0]

    def stats(rec: WheelForceHistory, i: int, w: int):
        m = section_of(sections, rec.s_wheel[:, w]) == i
        if not m.any():
            return None
        fl = rec.f_lateral[m, w]
        return float(fl.mean()), _peak(fl)

    rows = []
    for i, sec in enumerate(sections):
        if sec.kind != "curve":
            continue
        side = outer_side(sec.kappa_max)
        w = wheel_index(wheelset, side)
        rs = stats(ref, i, w)
        if rs is None:
            continue
        for rec in forces:
            if rec is ref:
                continue
            st = stats(rec, i, w)
            if st is None:
                continue
            rows.append({"analysis": rec.label, "section": sec.name, "s_from_m": sec.s_from, "s_to_m": sec.s_to,
                         "outer_side": "left" if side == 0 else "right", "wheel": WHEEL_NAMES[w],
                         "lateral_mean_N": st[0], "simplified_lateral_mean_N": rs[0],
                         "ratio_mean": st[0] / rs[0] if rs[0] != 0 else float("nan"),
                         "lateral_peak_N": st[1], "simplified_lateral_peak_N": rs[1],
                         "ratio_peak": st[1] / rs[1] if rs[1] != 0 else float("nan")})
    return rows


def _fmt(v) -> str:
    if isinstance(v, float):
        if abs(v) >= 100 or v == 0:
            return f"{v:.0f}" if abs(v) >= 100 else "0"
        return f"{v:.3g}"
    return str(v)


def markdown_table(rows: Sequence[dict], columns: Sequence[str]) -> str:
    """A GitHub Markdown table of ``rows`` (dicts) with ``columns``; forces rounded to 1 N, ratios to 3 digits."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r[c]) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def _write_csv(path: Path, rows: Sequence[dict], columns: Sequence[str]) -> None:
    with open_replacing(path, "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(columns))
        wr.writeheader()
        for r in rows:
            wr.writerow({c: (f"{r[c]:.9g}" if isinstance(r[c], float) else r[c]) for c in columns})


def write_summary(forces: Sequence[WheelForceHistory], geometry, out_dir, reference: str = "simplified"
                  ) -> dict[str, Path]:
    """Write ``summary_forces.csv``, ``summary_ratios.csv`` and ``summary.md`` into ``out_dir``; returns their
    paths (keys ``forces_csv``, ``ratios_csv``, ``markdown``)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sections = track_sections(geometry)
    frows = section_force_rows(forces, sections)
    rrows = curve_ratio_rows(forces, sections, reference=reference)
    paths = {"forces_csv": out / "summary_forces.csv", "ratios_csv": out / "summary_ratios.csv",
             "markdown": out / "summary.md"}
    _write_csv(paths["forces_csv"], frows, FORCE_COLUMNS)
    _write_csv(paths["ratios_csv"], rrows, RATIO_COLUMNS)
    md = ["# Wheel-rail forces per track section", "",
          "Forces ON THE RAIL (N): vertical along world z (negative = pressing down), lateral along z x xi_r "
          "(positive to the left). Peak = signed value of largest magnitude. Wheels `wsK-side`, ws0 = leading "
          "wheelset of the front bogie.", "",
          "## Sections", "", markdown_table([{"section": s.name, "kind": s.kind, "s_from_m": s.s_from,
                                              "s_to_m": s.s_to, "kappa_max_1/m": s.kappa_max} for s in sections],
                                            ("section", "kind", "s_from_m", "s_to_m", "kappa_max_1/m")),
          "## Outer-rail lateral force of the leading wheelset in the curves, relative to the "
          f"{reference} loading", "",
          markdown_table(rrows, RATIO_COLUMNS) if rrows else
          f"(none: no curve where the leading wheelset has samples of both the {reference} and another "
          "analysis)\n",
          "## Per wheel and section", "", markdown_table(frows, FORCE_COLUMNS)]
    write_new_text(paths["markdown"], "\n".join(md))
    return paths
