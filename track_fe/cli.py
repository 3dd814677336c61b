"""``railcosim mesh`` and ``railcosim simplified``: the FE track generator and the EN 1991-2 moving-load run
(plus ``railcosim geometry`` from :mod:`track_fe.geometry_cli`).

As in every command module, the handlers import what they run when they are called, so that ``railcosim --help``
stays fast.
"""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(subparsers) -> None:
    """Add the track_fe subcommands to the ``railcosim`` parser."""
    p = subparsers.add_parser("mesh", help="generate the FE track of a scenario: VTK, NPZ, Table 1 CSV, PNGs",
                              description="Build the FE track mesh of SCENARIO's [track] table and write "
                                          "mesh.vtu (ParaView), mesh.npz (rebuildable model), table1.csv, "
                                          "geometry.png, mesh.png and mesh_summary.json into DIR.")
    p.add_argument("scenario", help="scenario TOML file (its [track] table is used)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--table-ds", type=float, default=1.0, help="step of table1.csv (m), default 1")
    p.set_defaults(func=_mesh)
    q = subparsers.add_parser("simplified", help="EN 1991-2 simplified moving loads on the FE track",
                              description="Run the simplified loading (paper section 3.1) of SCENARIO's [track] "
                                          "and [simplified] tables; CSV, PNG and VTK outputs into DIR.")
    q.add_argument("scenario", help="scenario TOML file")
    q.add_argument("--out", required=True, help="output folder")
    q.add_argument("--no-progress", action="store_true", help="no progress bar")
    q.set_defaults(func=_simplified)
    # the design-geometry subcommand lives in track_fe.geometry_cli (scenarios.cli only imports track_fe.cli)
    from track_fe import geometry_cli

    geometry_cli.register(subparsers)


def _mesh(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    from railcore.safe_files import write_new_text
    from railcore.strict import ConfigError
    from track_fe.config import load_track_config
    from track_fe.io.export import export_npz, plot_mesh_png, write_mesh_vtu
    from track_fe.io.geometry_plots import plot_geometry
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import build_model

    if not args.table_ds > 0:
        raise ConfigError(f"--table-ds = {args.table_ds} must be > 0 m.")
    cfg = load_track_config(args.scenario)
    t0 = time.perf_counter()
    geometry = cfg.build_geometry()
    mesh = build_mesh(cfg.structure, geometry)
    t1 = time.perf_counter()
    model = build_model(mesh)
    t2 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = [write_mesh_vtu(mesh, out / "mesh.vtu"), export_npz(mesh, out / "mesh.npz"),
               geometry.write_table_csv(out / "table1.csv", args.table_ds),
               plot_geometry(geometry, out / "geometry.png"), plot_mesh_png(mesh, out / "mesh.png")]
    summary = {"scenario": str(args.scenario), "n_nodes": mesh.n_nodes, "n_free_dofs": model.n_dofs,
               "n_beams": int(mesh.beam_nodes.shape[0]), "n_springs": int(mesh.spring_nodes.shape[0]),
               "n_sleepers": mesh.info["n_sleepers"], "half_bandwidth": model.bandwidth, "nnz_K": int(model.K.nnz),
               "mesh_time_s": t1 - t0, "assembly_time_s": t2 - t1}
    write_new_text(out / "mesh_summary.json", json.dumps(summary, indent=2))
    written.append(out / "mesh_summary.json")
    print(f"mesh: {mesh.n_nodes} nodes, {model.n_dofs} free DOFs, half bandwidth {model.bandwidth}, "
          f"mesh {t1 - t0:.2f} s, assembly {t2 - t1:.2f} s")
    for w in written:
        print(f"  wrote {w}")
    return 0


def _simplified(args: argparse.Namespace) -> int:
    from track_fe.analyses.simplified import load_simplified_config, run_simplified
    from track_fe.config import load_track_config

    cfg = load_track_config(args.scenario)
    scfg = load_simplified_config(args.scenario)
    paths = run_simplified(cfg, scfg, args.out, progress=not args.no_progress)
    for name, p in paths.items():
        print(f"  {name}: {p}")
    return 0
