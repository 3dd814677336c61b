"""PNG plots of the design geometry (the paper's Figures 1 and 9), the rail cross-section and irregularities.

matplotlib with the Agg backend, imported inside the functions. Each function returns the written path.
Command line: ``python -m track_fe.geometry_cli FILE --out DIR`` (or ``railcosim geometry``, see geometry_cli).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.signal import welch

from railcore.safe_files import save_figure
from track_fe.geometry.psd import psd

__all__ = ["plot_geometry", "plot_cross_section", "plot_irregularities", "plot_irregularity_psd"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _breaks(geo) -> np.ndarray:
    """Arc lengths (m) where the design functions change slope (segment ends) inside the covered range."""
    s = np.concatenate([geo.pieces.s0, geo.pieces.s1[-1:]])
    return s[(s > geo.s_begin + 1e-9) & (s < geo.s_end - 1e-9)]


def plot_geometry(geo, path: str | Path, marks: tuple[float, ...] = (), ds: float = 0.5,
                  title: str | None = None) -> Path:
    """Top view (centreline, both rails, segment ends, ``marks`` in m), curvature (1/km), cross-level (mm) and
    elevation (m) against s, like the paper's Figure 9."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    s = np.linspace(geo.s_begin, geo.s_end, max(2, int(geo.length / ds) + 1))
    r_c, _ = geo.centreline(s)
    fig, ax = plt.subplots(4, 1, figsize=(10, 12), gridspec_kw={"height_ratios": [3, 1, 1, 1]})
    ax[0].plot(r_c[:, 0], r_c[:, 1], "k-", lw=0.6, label="centreline")
    for side, name in ((0, "left rail"), (1, "right rail")):
        r = geo.rail(side, s, irregular=False).r_centroid_W
        ax[0].plot(r[:, 0], r[:, 1], lw=0.8, label=name)
    b = _breaks(geo)
    if b.size:
        rb, _ = geo.centreline(b)
        ax[0].plot(rb[:, 0], rb[:, 1], "|", color="0.4", ms=10, label="segment ends")
    if marks:
        rm, _ = geo.centreline(np.asarray(marks, float))
        ax[0].plot(rm[:, 0], rm[:, 1], "ro", ms=4, label="observation points")
        for m, p in zip(marks, rm):
            ax[0].annotate(f"{m:g} m", p[:2], textcoords="offset points", xytext=(4, 4), fontsize=8)
    r0, _ = geo.centreline(geo.s_begin)
    ax[0].annotate(f"s = {geo.s_begin:g} m", r0[0, :2], textcoords="offset points", xytext=(4, -12), fontsize=8)
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set_xlabel("x (m)")
    ax[0].set_ylabel("y (m)")
    ax[0].legend(fontsize=8)
    ax[0].set_title(title or f"track top view, gauge {geo.gauge * 1e3:g} mm, inclination "
                              f"1:{1 / np.tan(geo.inclination):.0f}, D = {geo.D * 1e3:.1f} mm")
    ax[1].plot(s, 1e3 * geo.kappa(s))
    ax[1].set_ylabel("curvature (1/km)\n+ left")
    ax[2].plot(s, 1e3 * geo.cross_level(s))
    ax[2].set_ylabel("cross-level (mm)\nleft over right")
    ax[3].plot(s, r_c[:, 2])
    ax[3].set_ylabel("centreline z (m)")
    ax[3].set_xlabel("s (m)")
    for a in ax:
        a.grid(True, alpha=0.3)
    for a in ax[1:]:
        for x in b:
            a.axvline(x, color="0.7", lw=0.5)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)  # never through a symbolic link, never half-written
    plt.close(fig)
    return path


def plot_cross_section(geo, s: float, path: str | Path, profile: np.ndarray | None = None) -> Path:
    """Cross-section at ``s`` (m) in the horizontal-normal plane: rail frames, centroids, crowns and gauge points
    (``profile``: optional (n,2) rail profile (y_p, z_p) in m, drawn in both rail frames)."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    r_c, A = geo.centreline(s)
    r_c, A = r_c[0], A[0]
    t = A[:, 0]
    n0 = np.cross([0.0, 0.0, 1.0], t)
    n0 /= np.linalg.norm(n0)
    up = np.cross(t, n0)

    def yz(p):
        d = np.asarray(p) - r_c
        return d @ n0, d @ up

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.5), gridspec_kw={"width_ratios": [1, 2, 1]})
    for side, sigma, col in ((0, 1.0, "C0"), (1, -1.0, "C1")):
        p = geo.rail_point(side, s, irregular=False)
        c, h = yz(p.r_centroid_W), yz(p.r_head_W)
        # EN 13848-1 gauge point: offset towards the centre in the track plane, height along its normal (drawn
        # at -depth when only the offset is known)
        gp = geo.gauge_point
        height = -gp.depth if gp.height is None else gp.height
        gpt = yz(p.r_head_W - sigma * gp.offset * A[:, 1] + height * A[:, 2])
        zoom = axes[2 - 2 * side]  # left rail on the right panel (looking forward, left is +y)
        for ax in (axes[1], zoom):
            ax.plot(*c, "o", color=col, label=f"{'left' if side == 0 else 'right'} centroid")
            ax.plot(*h, "^", color=col)
            ax.plot(*gpt, "x", color=col)
        for k in (1, 2):
            tip = yz(p.r_head_W + 0.025 * p.A_rail_W[:, k])
            zoom.annotate("", xy=tip, xytext=h, arrowprops={"arrowstyle": "->", "color": col})
        if profile is not None:
            pts = p.r_head_W + profile[:, :1] * p.A_rail_W[:, 1] + profile[:, 1:] * p.A_rail_W[:, 2]
            q = np.array([yz(x) for x in pts])
            zoom.plot(q[:, 0], q[:, 1], "-", color=col, lw=0.8)
        zoom.set_xlim(c[0] - 0.08, c[0] + 0.08)
        zoom.set_ylim(c[1] - 0.05, c[1] + 0.11)
        zoom.set_title(f"{'left' if side == 0 else 'right'} rail (arrows: eta_r, zeta_r)", fontsize=9)
    axes[1].plot(0, 0, "k+", ms=10, label="centreline r_c")
    axes[1].legend(fontsize=8)
    axes[1].set_title(f"s = {s:g} m: cross-level {1e3 * geo.cross_level(s)[0]:.1f} mm, D = {geo.D * 1e3:.1f} mm\n"
                      f"(o centroid, ^ crown, x gauge point)", fontsize=9)
    for ax in axes:
        ax.set_aspect("equal", adjustable="box" if ax is not axes[1] else "datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("lateral, to the left (m)")
    axes[0].set_ylabel("up (m)")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)  # never through a symbolic link, never half-written
    plt.close(fig)
    return path


def plot_irregularities(irr, path: str | Path, title: str = "track irregularities") -> Path:
    """The six irregularity channels (mm) against s (m), as in the paper's Figure 3a."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    ax[0].plot(irr.s, 1e3 * irr.LL_l, lw=0.7, label="LL_l")
    ax[0].plot(irr.s, 1e3 * irr.LL_r, lw=0.7, label="LL_r")
    ax[1].plot(irr.s, 1e3 * irr.A_l, lw=0.7, label="A_l")
    ax[1].plot(irr.s, 1e3 * irr.A_r, lw=0.7, label="A_r")
    ax[2].plot(irr.s, 1e3 * irr.dh, lw=0.7, label="dh")
    ax[3].plot(irr.s, 1e3 * irr.dG, lw=0.7, label="dG")
    for a, lab in zip(ax, ("longitudinal level (mm)", "alignment (mm)", "cross-level (mm)", "gauge (mm)")):
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    ax[0].set_title(title)
    ax[-1].set_xlabel("s (m)")
    fig.tight_layout()
    save_figure(fig, path, dpi=120)  # never through a symbolic link, never half-written
    plt.close(fig)
    return path


def plot_irregularity_psd(irr, path: str | Path, spectrum: str | None = None, nperseg: int = 1024) -> Path:
    """Welch one-sided PSDs (m^2/(rad/m)) of the vertical (LL_l), alignment (A_l), cross-level (dh) and gauge (dG)
    channels against wavelength, with the target spectrum of :mod:`track_fe.geometry.psd` when ``spectrum`` is given
    (dh is compared on the 1.5 m base, i.e. assuming rail_distance = 1.5 m)."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds = float(np.median(np.diff(irr.s)))
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, (ch, name) in zip(axes.ravel(), (("LL_l", "vertical"), ("A_l", "alignment"), ("dh", "cross_level"),
                                              ("dG", "gauge"))):
        x = np.interp(np.arange(irr.s[0], irr.s[-1], ds), irr.s, getattr(irr, ch))
        f, P = welch(x, fs=1.0 / ds, nperseg=min(nperseg, x.size))
        w, Pw = 2 * np.pi * f[1:], P[1:] / (2 * np.pi)
        ax.loglog(2 * np.pi / w, Pw, lw=0.8, label=f"{ch} (Welch)")
        if spectrum:
            target = psd(spectrum, name, w)
            ax.loglog(2 * np.pi / w, target, "k--", lw=1.0, label=f"{spectrum} target")
            ax.set_ylim(target.min() / 30, target.max() * 30)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("wavelength (m)")
        ax.set_ylabel("S (m^2/(rad/m))")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)  # never through a symbolic link, never half-written
    plt.close(fig)
    return path
