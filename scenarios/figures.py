"""Figures of a case-study run in the spirit of the paper's Figures 10-13 (matplotlib, Agg backend).

Every function takes records (:mod:`scenarios.records`), writes one PNG when ``path`` is given and returns the
matplotlib ``Figure`` (closed from pyplot's registry, so it can be inspected without leaking memory). One curve per
record and quantity, in the order given (e.g. simplified, realistic, coupled). Force-vs-s plots shade the
transitions (light) and curves (darker) of the design geometry when a ``TrackGeometry`` is given. A few isolated
spikes (more than 4x the 0.2-99.8 % percentile range) are left off the force axes, with their count in the
panel's label; the summary tables keep them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from railcore.safe_files import save_figure
from scenarios.records import RailDisplacementHistory, WheelForceHistory, wheel_index
from scenarios.summary import outer_side, track_sections

__all__ = ["plot_net_forces", "plot_wheelset_forces", "plot_rail_displacements", "rail_roles", "passage_times",
           "write_figures"]

_SHADE = {"transition": 0.08, "curve": 0.18}
_STYLE = {"simplified": dict(color="tab:blue", lw=1.4), "realistic": dict(color="tab:red", lw=1.0),
          "coupled": dict(color="tab:green", lw=1.0)}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _style(label: str, **extra) -> dict:
    d = dict(_STYLE.get(label, {}))
    d.update(extra)
    return d


def _shade(ax, geometry, s_lo: float, s_hi: float) -> None:
    """Grey bands over transitions and curves inside [s_lo, s_hi] (m); labelled once for the legend."""
    if geometry is None:
        return
    seen = set()
    for sec in track_sections(geometry):
        if sec.kind == "straight" or sec.s_to < s_lo or sec.s_from > s_hi:
            continue
        label = sec.kind + "s" if sec.kind not in seen else None
        seen.add(sec.kind)
        ax.axvspan(sec.s_from, sec.s_to, color="k", alpha=_SHADE[sec.kind], lw=0, label=label)


def _finish(fig, path) -> object:
    plt = _pyplot()
    fig.tight_layout()
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_figure(fig, path, dpi=120)  # never through a symbolic link
    plt.close(fig)
    return fig


def _robust_ylim(ax, ys: Sequence[np.ndarray], ratio: float = 4.0, q: float = 0.2) -> int:
    """Keep a few spikes (e.g. the contact impacts of a rigid-track run) from flattening the curves: if the full
    range of ``ys`` exceeds ``ratio`` times its ``q``..``100-q`` percentile range, limit the axis to the latter
    (padded by 20 %). Returns the number of samples left outside the axis (0 if the axis is untouched)."""
    y = np.concatenate([np.ravel(v) for v in ys]) if ys else np.zeros(0)
    y = y[np.isfinite(y)]
    if y.size < 10:
        return 0
    lo, hi = np.percentile(y, [q, 100.0 - q], method="nearest")
    span = max(hi - lo, 1e-9 * max(abs(lo), abs(hi), 1.0))
    if (y.max() - y.min()) <= ratio * span:
        return 0
    ax.set_ylim(lo - 0.2 * span, hi + 0.2 * span)
    return int(np.count_nonzero((y < lo - 0.2 * span) | (y > hi + 0.2 * span)))


def _s_range(forces: Sequence[WheelForceHistory], s_of) -> tuple[float, float]:
    lo = min(float(np.min(s_of(f))) for f in forces)
    hi = max(float(np.max(s_of(f))) for f in forces)
    return lo, hi


def plot_net_forces(forces: Sequence[WheelForceHistory], geometry=None, path=None):
    """Figure 10: net vertical and lateral force on the rails (kN, sum over the 8 wheels at each instant)
    against the car position ``s_car`` (m, mean wheel arc length); one curve per record in each of 2 panels."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    lo, hi = _s_range(forces, lambda f: f.s_car)
    for ax, what in zip(axes, ("vertical", "lateral")):
        _shade(ax, geometry, lo, hi)
        ys = []
        for rec in forces:
            y = rec.net_vertical if what == "vertical" else rec.net_lateral
            ax.plot(rec.s_car, 1e-3 * y, label=rec.label, **_style(rec.label))
            ys.append(1e-3 * y)
        out = _robust_ylim(ax, ys)
        ax.set_ylabel(f"net {what} force (kN)" + (f"\n({out} samples off the axis)" if out else ""))
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0].set_title("net force on the rails (sum over the 8 wheels; vertical down < 0, lateral left > 0)")
    axes[1].set_xlabel("car-centre arc length s (m)")
    axes[1].set_xlim(lo, hi)
    return _finish(fig, path)


def plot_wheelset_forces(forces: Sequence[WheelForceHistory], wheelset: int = 0, geometry=None, path=None):
    """Figures 11-12: vertical (top) and lateral (bottom) force ON THE RAIL (kN) of the left (left column) and
    right (right column) wheel of ``wheelset`` (0 front bogie leading, 1 front bogie trailing) against that
    wheel's arc length (m); one curve per record in each of the 4 panels."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(13, 6.5), sharex=True)
    lo, hi = _s_range(forces, lambda f: f.s_wheel[:, 2 * wheelset:2 * wheelset + 2])
    for c, side in enumerate(("left", "right")):
        w = wheel_index(wheelset, c)
        for r, what in enumerate(("vertical", "lateral")):
            ax = axes[r, c]
            _shade(ax, geometry, lo, hi)
            ys = []
            for rec in forces:
                y = rec.f_vertical[:, w] if what == "vertical" else rec.f_lateral[:, w]
                ax.plot(rec.s_wheel[:, w], 1e-3 * y, label=rec.label, **_style(rec.label))
                ys.append(1e-3 * y)
            out = _robust_ylim(ax, ys)
            ax.set_title(f"{what} force, {side} wheel" + (f" ({out} samples off the axis)" if out else ""),
                         fontsize=10)
            ax.set_ylabel("force on the rail (kN)")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[1, c].set_xlabel("wheel arc length s (m)")
        axes[1, c].set_xlim(lo, hi)
    name = {0: "leading", 1: "trailing"}.get(wheelset, f"wheelset {wheelset}")
    fig.suptitle(f"wheel-rail forces of the front bogie's {name} wheelset" if wheelset < 2
                 else f"wheel-rail forces of wheelset {wheelset}")
    return _finish(fig, path)


def rail_roles(geometry, s_obs: float, tol: float = 1e-9) -> dict[int, str]:
    """Names of the two rails at ``s_obs`` (m): ``{side: "outer"/"inner"}`` in a curve or transition (from the
    sign of kappa), ``{0: "left", 1: "right"}`` on a straight or without a geometry."""
    if geometry is None:
        return {0: "left", 1: "right"}
    k = float(np.asarray(geometry.kappa(np.array([s_obs])))[0])
    out = outer_side(k) if abs(k) > tol else None
    if out is None:
        return {0: "left", 1: "right"}
    return {out: "outer", 1 - out: "inner"}


def passage_times(forces: Sequence[WheelForceHistory], s_obs) -> dict[str, np.ndarray]:
    """``{label: (k,) s}``: the time at which each record's car centre (mean wheel arc length) passes each of
    ``s_obs (k,)`` m (linear interpolation; NaN where the car never gets there)."""
    s_obs = np.atleast_1d(np.asarray(s_obs, dtype=float))
    out = {}
    for rec in forces:
        sc = rec.s_car
        if rec.n < 2 or np.any(np.diff(sc) < 0):
            continue  # not a monotonic run: no unique passage time
        tp = np.interp(s_obs, sc, rec.t)
        out[rec.label] = np.where((s_obs >= sc[0]) & (s_obs <= sc[-1]), tp, np.nan)
    return out


def _row_offsets(disps, i: int, passage) -> dict[int, float] | None:
    """Time shift per record (by position) for row ``i``: its passage time there, if every record has one."""
    if not passage:
        return None
    out = {}
    for n, rec in enumerate(disps):
        tp = passage.get(rec.label)
        if tp is None or np.size(tp) <= i or not np.isfinite(np.ravel(tp)[i]):
            return None
        out[n] = float(np.ravel(tp)[i])
    return out


def _passage_window(disps, s: float, shift=None, pad: float = 0.5, frac: float = 0.02):
    """(t0, t1) s around the times when any record's displacement at ``s`` exceeds ``frac`` of its peak
    (times minus ``shift[record position]`` when given)."""
    t0, t1 = np.inf, -np.inf
    for n, rec in enumerate(disps):
        j = int(np.argmin(np.abs(rec.s_obs - s)))
        if abs(rec.s_obs[j] - s) > 1e-6 or rec.t.size == 0:
            continue
        mag = np.maximum(np.abs(rec.vertical[:, j]).max(axis=1), np.abs(rec.lateral[:, j]).max(axis=1))
        if mag.max() <= 0:
            continue
        hit = rec.t[mag >= frac * mag.max()] - (shift[n] if shift else 0.0)
        t0, t1 = min(t0, hit[0] - pad), max(t1, hit[-1] + pad)
    return (t0, t1) if t1 > t0 else None


def plot_rail_displacements(disps: Sequence[RailDisplacementHistory], geometry=None, path=None,
                            zoom: bool = True, passage: dict | None = None):
    """Figure 13: vertical (left column) and lateral (right column) rail displacement (mm) against time (s) at
    each observation point (one row per point of the first record); per record two curves (inner/outer rail,
    or left/right on a straight: solid outer/left, dashed inner/right).

    ``zoom``: limit each row's time axis to the passage of the car (displacement above 2 % of its peak,
    +- 0.5 s). ``passage`` (``{label: (k,) s}`` of :func:`passage_times`, at the first record's points): plot
    against the time since the car centre passed the point, so analyses started at different positions line up;
    used for a row only if every record in it has a passage time there.
    """
    plt = _pyplot()
    s_obs = disps[0].s_obs
    fig, axes = plt.subplots(len(s_obs), 2, figsize=(12, 3.3 * len(s_obs)), squeeze=False)
    for i, s in enumerate(s_obs):
        roles = rail_roles(geometry, float(s))
        order = sorted(roles, key=lambda sd: roles[sd] not in ("outer", "left"))
        shift = _row_offsets(disps, i, passage)
        for c, what in enumerate(("vertical", "lateral")):
            ax = axes[i, c]
            for n, rec in enumerate(disps):
                j = int(np.argmin(np.abs(rec.s_obs - s)))
                if abs(rec.s_obs[j] - s) > 1e-6:
                    continue  # this record has no such point
                arr = rec.vertical if what == "vertical" else rec.lateral
                x = rec.t - (shift[n] if shift else 0.0)
                for sd, ls in zip(order, ("-", "--")):
                    ax.plot(x, 1e3 * arr[:, j, sd], ls, label=f"{rec.label}, {roles[sd]} rail",
                            **_style(rec.label))
            win = _passage_window(disps, float(s), shift) if zoom else None
            if win is not None:
                ax.set_xlim(*win)
            ax.set_title(f"{what} rail displacement at s = {s:g} m", fontsize=10)
            ax.set_xlabel("t - t(car centre at s) (s)" if shift else "t (s)")
            ax.set_ylabel("displacement (mm)")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
    return _finish(fig, path)


def write_figures(forces: Sequence[WheelForceHistory], disps: Sequence[RailDisplacementHistory], geometry,
                  out_dir) -> dict[str, Path]:
    """All figures of a run into ``out_dir``: ``net_forces.png``, ``wheelset0_forces.png`` (front bogie leading),
    ``wheelset1_forces.png`` (trailing), ``rail_displacements.png`` (against the time since the car passed each
    point when the force records give the car positions of every analysis). Empty inputs skip their figures.
    Returns ``{name: path}``."""
    out = Path(out_dir)
    paths: dict[str, Path] = {}
    if forces:
        paths["net_forces_png"] = out / "net_forces.png"
        plot_net_forces(forces, geometry, paths["net_forces_png"])
        for ws in (0, 1):
            paths[f"wheelset{ws}_forces_png"] = out / f"wheelset{ws}_forces.png"
            plot_wheelset_forces(forces, ws, geometry, paths[f"wheelset{ws}_forces_png"])
    if disps:
        paths["rail_displacements_png"] = out / "rail_displacements.png"
        passage = passage_times(forces, disps[0].s_obs) if forces else None
        plot_rail_displacements(disps, geometry, paths["rail_displacements_png"], passage=passage)
    return paths
