"""Geometry plots are written as PNG files; the geometry command (``python -m track_fe.geometry_cli``) writes the
three outputs."""

import numpy as np
from png_content import assert_png_plot

from track_fe.geometry.irregularities import synthetic_irregularities
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
from track_fe.geometry_cli import main
from track_fe.io.geometry_plots import (
    plot_cross_section,
    plot_geometry,
    plot_irregularities,
    plot_irregularity_psd,
)

PNG = b"\x89PNG\r\n\x1a\n"


def test_plots_write_png(tmp_path):
    g = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_sharp_curves.toml"))
    for p in (plot_geometry(g, tmp_path / "a" / "geo.png", marks=(150.0,)),
              plot_cross_section(g, 150.0, tmp_path / "xs.png", profile=np.array([[-0.03, -0.01], [0.0, 0.0],
                                                                                   [0.03, -0.01]])),
              plot_irregularities(synthetic_irregularities("FRA5", 0.0, 50.0, seed=2), tmp_path / "irr.png"),
              plot_irregularity_psd(synthetic_irregularities("ERRI-low", 0.0, 2000.0, seed=2), tmp_path / "p.png",
                                    spectrum="ERRI-low")):
        data = p.read_bytes()
        assert data[:8] == PNG
        assert_png_plot(p)  # decoded: not blank, coloured curves drawn (a header passes a blank figure)


def test_main(tmp_path, capsys):
    assert main([str(DATA_DIR / "geometry_suburban.toml"), "--out", str(tmp_path)]) == 0
    for name in ("geometry.png", "cross_section_730.4.png", "table1.csv"):
        assert (tmp_path / name).stat().st_size > 1000
    for name in ("geometry.png", "cross_section_730.4.png"):
        assert_png_plot(tmp_path / name)
    bad = tmp_path / "bad.toml"
    bad.write_text("gauge = 1.4\n")
    assert main([str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "segments" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_geometry_cli_scenario_with_irregularities(tmp_path):
    import argparse

    from track_fe.geometry_cli import main as cli_main
    from track_fe.geometry_cli import register

    scen = tmp_path / "scen.toml"
    scen.write_text('[track.geometry]\ninclude = "suburban"\ns_start = 150.0\ns_end = 600.0\n[vehicle]\nx = 1\n')
    out = tmp_path / "out"
    assert cli_main([str(scen), "--out", str(out), "--spectrum", "ERRI-low", "--seed", "3", "--taper", "10",
                     "--cross-section-at", "300", "--table-ds", "5"]) == 0
    t1 = np.genfromtxt(out / "table1.csv", delimiter=",", names=True)
    assert t1["s_c"][0] == 150.0 and t1["s_c"][-1] == 600.0 and len(t1) == 91
    for name in ("geometry.png", "cross_section_300.png", "irregularities.csv", "irregularities.png",
                 "irregularities_psd.png"):
        assert (out / name).stat().st_size > 1000
    # bad input: nothing written
    for bad in (["--cross-section-at", "700"], ["--table-ds", "0"], ["--spectrum", "ERRI-low", "--taper", "1e4"]):
        assert cli_main([str(scen), "--out", str(tmp_path / "bad")] + bad) == 2
        assert not (tmp_path / "bad").exists()
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    assert parser.parse_args(["geometry", "x.toml", "--out", "o"]).func.__name__ == "run"
