"""Files of a simplified-loading track run (:func:`track_fe.analyses.simplified.run_simplified`): CSV, PNG and VTK.

``displacements.csv.gz`` (gzip-compressed CSV, :mod:`railcore.tables`: ``t``, ``s_car``, then per observation
point and rail ``{left,right}_{vertical,lateral}_{s:g}`` in m), ``forces.csv.gz`` (net vertical/lateral force
on each rail and in total against time and car position, N), ``displacements.png``, ``forces.png`` and, with
``[simplified] vtk``, ``rail_displacement.pvd`` + ``vtk/*.vtu``. matplotlib is imported when the figures are
drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from railcore.safe_files import save_figure
from railcore.tables import table_path, write_table
from track_fe.io.export import write_rail_series
from track_fe.io.rail_displacements import displacement_columns, plot_displacements
from track_fe.loads.simulation import vertical_lateral

__all__ = ["write_simplified_outputs"]


def write_simplified_outputs(out: Path, cfg, model, t, s_car, obs, disp, W, frames, frame_t, ranges
                             ) -> dict[str, Path]:
    """Write the tables, figures and VTK series of :func:`track_fe.analyses.simplified.run_simplified` into
    ``out``; returns their paths.

    ``t (k,)`` s and ``s_car (k,)`` m the step times and car-centre positions, ``obs`` the observation points
    (m), ``disp (k, p, 2, 2)`` m the rail displacements (time, point, side, [vertical, lateral]), ``W`` the
    :func:`track_fe.analyses.simplified.wheel_loads` of the run, ``frames`` / ``frame_t`` / ``ranges`` the
    rail-node displacement frames of the VTK series (written when ``cfg.vtk``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: dict[str, Path] = {}
    cols, data = displacement_columns(obs, disp[..., 0], disp[..., 1])
    paths["displacements_csv"] = write_table(table_path(out, "displacements"), ["t", "s_car"] + cols,
                                             np.column_stack([t, s_car] + data))
    vert, lat = vertical_lateral(W["f_W"], W["xi_W"])  # (k,4,2)
    fcols = ["t", "s_car", "net_vertical_left", "net_lateral_left", "net_vertical_right", "net_lateral_right",
             "net_vertical", "net_lateral", "wheel_vertical_leading_left", "wheel_lateral_leading_left"]
    fdata = [t, s_car, vert[:, :, 0].sum(1), lat[:, :, 0].sum(1), vert[:, :, 1].sum(1), lat[:, :, 1].sum(1),
             vert.sum((1, 2)), lat.sum((1, 2)), vert[:, 0, 0], lat[:, 0, 0]]
    paths["forces_csv"] = write_table(table_path(out, "forces"), fcols, np.column_stack(fdata))

    xlims = []
    for s in obs:
        near = np.flatnonzero(np.abs(s_car - s) < 20.0)  # the passage of the car (+-20 m)
        xlims.append((t[near[0]], t[near[-1]]) if near.size > 1 else None)
    paths["displacements_png"] = plot_displacements(out / "displacements.png", t, obs, disp[..., 0], disp[..., 1],
                                                    xlims=xlims)

    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for c, (what, arr) in enumerate((("vertical", vert), ("lateral", lat))):
        ax = axes[c]
        ax.plot(s_car, 1e-3 * arr[:, :, 0].sum(1), label="left rail")
        ax.plot(s_car, 1e-3 * arr[:, :, 1].sum(1), label="right rail")
        ax.set_ylabel(f"net {what} force (kN)"), ax.grid(True, alpha=0.3), ax.legend()
    axes[0].set_title("net force on the rails (simplified loading, EN 1991-2)")
    axes[1].set_xlabel("car-centre arc length s (m)")
    fig.tight_layout()
    paths["forces_png"] = out / "forces.png"
    save_figure(fig, paths["forces_png"], dpi=120)
    plt.close(fig)

    if cfg.vtk and frames:
        paths["pvd"] = write_rail_series(model.mesh, np.array(frame_t), frames, out / "vtk",
                                         out / "rail_displacement.pvd", ranges=ranges)
    return paths
