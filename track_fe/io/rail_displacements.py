"""The rail displacements at the observation points as a table and a figure: the same files for every track run
(``displacements.csv.gz`` and ``displacements.png`` of the simplified and the recorded loading).

Layout of the arrays: ``vertical``, ``lateral (k, p, 2)`` m, indexed (time, observation point, rail side 0 left /
1 right); vertical = world z, lateral = z x xi_r (paper section 4.2). matplotlib is imported when the figure is
drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from railcore.safe_files import save_figure

__all__ = ["displacement_columns", "plot_displacements"]


def displacement_columns(obs: Sequence[float], vertical: np.ndarray, lateral: np.ndarray
                         ) -> tuple[list[str], list[np.ndarray]]:
    """Column names ``{left,right}_{vertical,lateral}_{s:g}`` (point-major, then left/right, vertical before
    lateral) and their ``(k,)`` columns (m) for the observation points ``obs (p,)`` m."""
    cols: list[str] = []
    data: list[np.ndarray] = []
    for i, s in enumerate(obs):
        for sd, name in ((0, "left"), (1, "right")):
            cols += [f"{name}_vertical_{s:g}", f"{name}_lateral_{s:g}"]
            data += [vertical[:, i, sd], lateral[:, i, sd]]
    return cols, data


def plot_displacements(path: Path, t: np.ndarray, obs: Sequence[float], vertical: np.ndarray, lateral: np.ndarray,
                       title_suffix: str = "", xlims: Sequence[tuple[float, float] | None] | None = None) -> Path:
    """One row of panels per observation point (vertical left, lateral right; both rails, mm against ``t (k,)``
    s), written as PNG to ``path``. ``xlims``: per point the time range (s) to show, None for all of ``t``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(obs), 2, figsize=(11, 3.2 * len(obs)), squeeze=False)
    for i, s in enumerate(obs):
        for c, (what, arr) in enumerate((("vertical", vertical), ("lateral", lateral))):
            ax = axes[i, c]
            for sd, name in ((0, "left rail"), (1, "right rail")):
                ax.plot(t, 1e3 * arr[:, i, sd], label=name)
            if xlims is not None and xlims[i] is not None:
                ax.set_xlim(*xlims[i])
            ax.set_title(f"{what} rail displacement at s = {s:g} m{title_suffix}")
            ax.set_xlabel("t (s)"), ax.set_ylabel("displacement (mm)"), ax.grid(True, alpha=0.3)
            ax.legend()
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path
