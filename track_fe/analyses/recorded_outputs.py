"""Files of a recorded-loading track run (:func:`track_fe.analyses.recorded.run_recorded`): CSV, PNG, JSON and VTK.

``displacements.csv.gz`` (gzip-compressed CSV, :mod:`railcore.tables`) has the columns of
:func:`track_fe.analyses.simplified.run_simplified`'s file (``t`` then ``{left,right}_{vertical,lateral}_{s:g}`` in m)
without its ``s_car`` column, so both read alike.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from railcore.safe_files import save_figure, write_new_text
from railcore.tables import table_path, write_table
from track_fe.io.export import write_rail_series
from track_fe.io.rail_displacements import displacement_columns, plot_displacements
from track_fe.loads.simulation import vertical_lateral

__all__ = ["write_recorded_outputs", "net_rail_forces"]


def net_rail_forces(sim, history) -> dict[str, np.ndarray]:
    """Net vertical and lateral force (N) on each rail at the history samples (m,): sums over the active slots of
    f_z and f . (z x xi_r) with xi_r the rail element axis under the point (section 4.2 directions)."""
    out = {}
    tot_v, tot_l = np.zeros(history.m), np.zeros(history.m)
    for sd, name in ((0, "left"), (1, "right")):
        sel = history.active & (history.side == sd) & sim.model.on_rail(sd, history.s_rail)
        xi = np.zeros(history.f_W.shape)
        if sel.any():
            e, _ = sim.model.locate(sd, history.s_rail[sel])
            xi[sel] = sim.mesh.rail_A_e_W[sd, e][:, :, 0]
        xi[~sel] = (1.0, 0.0, 0.0)  # unused (zero force), keeps the normalization finite
        v, lat = vertical_lateral(history.f_W * sel[..., None], xi)
        out[f"net_vertical_{name}"], out[f"net_lateral_{name}"] = v.sum(1), lat.sum(1)
        tot_v += v.sum(1)
        tot_l += lat.sum(1)
    out["net_vertical"], out["net_lateral"] = tot_v, tot_l
    return out


def write_recorded_outputs(out: Path, sim, history, result, frames, frame_t, frame_ranges=None) -> dict[str, Path]:
    """Write the files listed in :func:`track_fe.analyses.recorded.run_recorded` into ``out``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    t = result.t
    cols, data = displacement_columns(result.observation_points, result.obs_vertical, result.obs_lateral)
    paths["displacements_csv"] = write_table(table_path(out, "displacements"), ["t"] + cols,
                                             np.column_stack([t] + data))

    cols, data = ["t"], [t]
    for j, w in enumerate(result.wheel):
        side = ("left", "right")[int(result.wheel_side[j])]
        cols += [f"wheel{w}_{side}_s_rail", f"wheel{w}_{side}_vertical", f"wheel{w}_{side}_lateral"]
        data += [result.wheel_s_rail[:, j], result.wheel_vertical[:, j], result.wheel_lateral[:, j]]
    paths["wheel_displacements_csv"] = write_table(table_path(out, "wheel_displacements"), cols,
                                                   np.column_stack(data))

    forces = net_rail_forces(sim, history)
    paths["forces_csv"] = write_table(table_path(out, "forces"), ["t"] + list(forces),
                                      np.column_stack([history.t] + list(forces.values())))

    paths["displacements_png"] = plot_displacements(out / "displacements.png", t, result.observation_points,
                                                    result.obs_vertical, result.obs_lateral, " (recorded loading)")

    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for c, what in enumerate(("vertical", "lateral")):
        ax = axes[c]
        for name in ("left", "right"):
            ax.plot(history.t, 1e-3 * forces[f"net_{what}_{name}"], label=f"{name} rail")
        ax.set_ylabel(f"net {what} force (kN)"), ax.grid(True, alpha=0.3), ax.legend()
    axes[0].set_title("net force on the rails (recorded loading)")
    axes[1].set_xlabel("t (s)")
    fig.tight_layout()
    paths["forces_png"] = out / "forces.png"
    save_figure(fig, paths["forces_png"], dpi=120)
    plt.close(fig)

    if frames:
        paths["pvd"] = write_rail_series(sim.mesh, np.array(frame_t), frames, out / "vtk",
                                         out / "rail_displacement.pvd", ranges=frame_ranges)
    paths["summary_json"] = out / "summary.json"
    write_new_text(paths["summary_json"], json.dumps(result.summary, indent=2))
    return paths
