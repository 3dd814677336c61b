"""``geometry`` subcommand: Table 1 CSV and geometry PNGs of a design geometry, optionally with irregularities.

``register(subparsers)`` adds it to an argparse parser (for ``railcosim``, called from ``track_fe/cli.py``);
``python -m track_fe.geometry_cli FILE --out DIR`` runs it stand-alone. FILE is a geometry TOML
(:class:`track_fe.geometry.segments.GeometryConfig` fields, e.g. ``track_fe/geometry/data/geometry_suburban.toml``) or a
scenario TOML with a ``[track.geometry]`` table (``include = "suburban"`` etc. resolved by ``track_fe.config``). All
input is validated before anything is written.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

__all__ = ["register", "run", "load_any_geometry", "main"]


def load_any_geometry(path: str | Path):
    """GeometryConfig from a geometry TOML or from the ``[track.geometry]`` table of a scenario TOML."""
    from railcore.strict import ConfigError, load_toml
    from track_fe.geometry.track_geometry import load_geometry_toml

    path = Path(path)
    doc = load_toml(path)
    if "track" in doc:
        from track_fe.config import geometry_config_from_mapping

        track = doc["track"]
        if not isinstance(track, dict) or "geometry" not in track:
            raise ConfigError(f"{path}: [track] has no [track.geometry] table.")
        try:
            return geometry_config_from_mapping(track["geometry"], "track.geometry", base_dir=path.parent)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
    return load_geometry_toml(path)


def register(subparsers) -> None:
    """Add ``geometry`` to the ``railcosim`` subcommands."""
    from track_fe.geometry.psd import SPECTRA

    p = subparsers.add_parser(
        "geometry", help="design geometry: Table 1 CSV and PNG plots (top view, curvature, cross-level)",
        description="Build the track design geometry of FILE (a geometry TOML or a scenario with [track.geometry]) "
                    "and write table1.csv (the paper's Table 1), geometry.png, cross_section_<s>.png and, with "
                    "--spectrum, irregularities.csv, irregularities.png and irregularities_psd.png into DIR.")
    p.add_argument("file", help="geometry or scenario TOML file")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--table-ds", type=float, default=1.0, help="step of table1.csv (m), default 1")
    p.add_argument("--cross-section-at", type=float, action="append", default=None, metavar="S",
                   help="arc length (m) of a cross-section plot (repeatable); default: mid-length")
    p.add_argument("--spectrum", choices=SPECTRA, default=None, help="synthetic irregularities from this PSD")
    p.add_argument("--seed", type=int, default=0, help="random seed of the synthetic irregularities")
    p.add_argument("--wavelengths", type=float, nargs=2, default=(1.0, 120.0), metavar=("MIN", "MAX"),
                   help="wavelength band (m) of the synthetic irregularities, default 1 120")
    p.add_argument("--taper", type=float, default=0.0, help="run-in/run-out length (m) of the irregularities")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from railcore.strict import ConfigError, from_mapping
    from track_fe.geometry.irregularities import IrregularityConfig, with_irregularities
    from track_fe.geometry.track_geometry import TrackGeometry
    from track_fe.io.geometry_plots import plot_cross_section, plot_geometry, plot_irregularities, plot_irregularity_psd

    # everything is validated before the first file is written
    if not (math.isfinite(args.table_ds) and args.table_ds > 0):
        raise ConfigError(f"--table-ds = {args.table_ds!r} m must be a positive number.")
    geo = TrackGeometry.from_config(load_any_geometry(args.file))
    cuts = args.cross_section_at or [geo.s_begin + 0.5 * geo.length]
    for s in cuts:
        if not (math.isfinite(s) and geo.s_begin <= s <= geo.s_end):
            raise ConfigError(f"--cross-section-at {s!r} m is outside the track [{geo.s_begin:g}, {geo.s_end:g}] m.")
    irr_cfg = None
    if args.spectrum:
        irr_cfg = from_mapping(IrregularityConfig, {"spectrum": args.spectrum, "seed": args.seed,
                                                    "wavelength_min": args.wavelengths[0],
                                                    "wavelength_max": args.wavelengths[1],
                                                    "taper": args.taper}, "irregularities")
        geo = with_irregularities(geo, irr_cfg)
    out = Path(args.out)
    written = [geo.write_table_csv(out / "table1.csv", ds=args.table_ds), plot_geometry(geo, out / "geometry.png")]
    for s in cuts:
        written.append(plot_cross_section(geo, s, out / f"cross_section_{s:g}.png"))
    if irr_cfg is not None:
        written += [geo.irregularities.to_csv(out / "irregularities.csv"),
                    plot_irregularities(geo.irregularities, out / "irregularities.png",
                                        title=f"{args.spectrum}, seed {args.seed}"),
                    plot_irregularity_psd(geo.irregularities, out / "irregularities_psd.png", args.spectrum)]
    print(f"{geo!r}\nwrote " + ", ".join(str(p) for p in written))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry: same options as ``railcosim geometry``; exit code 2 on bad input."""
    from railcore.strict import ConfigError

    parser = argparse.ArgumentParser(prog="python -m track_fe.geometry_cli")
    sub = parser.add_subparsers(dest="command")
    register(sub)
    args = parser.parse_args(["geometry"] + list(sys.argv[1:] if argv is None else argv))
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
