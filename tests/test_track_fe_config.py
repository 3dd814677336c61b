"""[track] / [simplified] configuration: shipped scenarios load, defaults are the paper's Tables 2-3, bad input
names the field and nothing is written."""

import math
from pathlib import Path

import numpy as np
import pytest

from railcore.strict import ConfigError
from scenarios.cli import main
from track_fe.analyses.simplified import load_simplified_config
from track_fe.config import load_track_config, track_config_from_mapping
from track_fe.elements.matrices import rayleigh_damping_ratio
from track_fe.mesh.structure import TrackStructure

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"


@pytest.mark.parametrize("name", ["suburban", "suburban-short", "sharp-curves"])
def test_shipped_scenarios_load(name):
    cfg = load_track_config(SCEN / f"{name}.toml")
    sim = load_simplified_config(SCEN / f"{name}.toml")
    geo = cfg.build_geometry()
    for s in sim.observation_points:
        assert geo.s_begin <= s <= geo.s_end
    assert cfg.structure.rail.rayleigh_alpha == 0.94 and cfg.structure.rail.rayleigh_beta == 3.98e-4


def test_suburban_is_the_case_study():
    cfg = load_track_config(SCEN / "suburban.toml")
    geo = cfg.build_geometry()
    assert geo.length == pytest.approx(1460.8) and geo.gauge == pytest.approx(1.668)
    assert geo.kappa(350.0)[0] == pytest.approx(-1 / 300) and geo.kappa(1055.7)[0] == pytest.approx(1 / 300)
    # outer rail raised by 100 mm: left rail in the right curve, right rail in the left curve
    np.testing.assert_allclose(geo.cross_level([350.0, 1055.7]), [0.100, -0.100])
    short = load_track_config(SCEN / "suburban-short.toml").build_geometry()
    assert (short.s_begin, short.s_end) == (150.0, 600.0)
    # the shipped file spells out Tables 2-3: identical to the documented defaults
    assert cfg.structure == TrackStructure()


def test_defaults_are_tables_2_and_3():
    st = TrackStructure()
    assert (st.rail.E, st.rail.A, st.rail.I_yy, st.rail.I_zz, st.rail.rho) == (2.1e11, 7.67e-3, 3.04e-5, 5.12e-6, 7860)
    assert (st.sleeper.E, st.sleeper.A, st.sleeper.J, st.sleeper.rho) == (3.1e10, 5.6e-2, 1.71e-3, 2750)
    np.testing.assert_array_equal(st.pad.k6(), [5e7, 5e7, 2.5e8, 4.69e5, 8.33e5, 2.6e5])
    np.testing.assert_array_equal(st.pad.c6(), [3e4, 3e4, 3e4, 100, 100, 100])
    np.testing.assert_array_equal(st.ballast_below.k6(), [5.5e5, 1e7, 6.19e7, 0, 0, 0])
    np.testing.assert_array_equal(st.ballast_between.k6(), [3.92e7, 4.05e5, 5.5e5, 0, 0, 0])
    assert st.pad.lumped_mass == 2.5 and st.ballast_below.lumped_mass == 226.41
    assert st.mesh.sleeper_spacing == 0.6
    # the damping decision: swapped reading gives 2 % at 10 Hz; the printed one would overdamp 1 Hz
    assert rayleigh_damping_ratio(10.0, st.rail.rayleigh_alpha, st.rail.rayleigh_beta) == pytest.approx(0.02, abs=0.001)
    assert rayleigh_damping_ratio(1.0, 3.98e-4, 0.94) > 1


GEO = {"include": "suburban"}


@pytest.mark.parametrize("track, fragment", [
    ({"pad": {"k_vertt": 1.0}}, "track.pad.k_vertt"),
    ({"pad": {"k_vert": math.nan}}, "track.pad.k_vert"),
    ({"mesh": {"sleeper_spacing": -0.6}}, "track.mesh.sleeper_spacing"),
    ({"mesh": {"rail_elements_per_span": 0}}, "track.mesh.rail_elements_per_span"),
    ({"rail": {"E": 0.0}}, "track.rail.E"),
    ({"sections": [{"s_from": 5.0, "s_to": 1.0, "component": "pad"}]}, "s_to"),
    ({"sections": [{"s_from": 0.0, "s_to": 1.0, "component": "pad", "values": {"E": 1.0}}]}, "values.E"),
    ({"sections": [{"s_from": 0.0, "s_to": 1.0, "component": "rails"}]}, "component"),
    ({"absorbing": {"rail_c6": [1.0, 2.0]}}, "rail_c6"),
    ({"geometry": {"include": "nowhere"}}, "track.geometry.include"),
    ({"geometry": {"include": "suburban", "s_end": 2000.0}}, "s_end"),
    ({"geometry": {"include": "suburban", "gauge": -1.0}}, "gauge"),
    ({"bogus": 1}, "track.bogus"),
    ({"integration": {"method": "fast"}}, "track.integration.method"),
    ({"integration": {"dt": -1e-4}}, "track.integration.dt"),
    ({"irregularities": {"spectrum": "ERRI-medium"}}, "track.irregularities.spectrum"),
])
def test_bad_track_input_names_the_field(track, fragment):
    data = {"geometry": GEO, **track}
    with pytest.raises(ConfigError) as err:
        track_config_from_mapping(data, "track", base_dir=SCEN)
    assert fragment in str(err.value)


def test_irregularities_and_integration_tables():
    cfg = track_config_from_mapping({"geometry": GEO, "irregularities": {"spectrum": "ERRI-low", "seed": 3},
                                     "integration": {"method": "full"}})
    assert cfg.integration.method == "full" and cfg.irregularities.seed == 3
    assert cfg.build_geometry().irregularities is not None
    assert track_config_from_mapping({"geometry": GEO}).build_geometry().irregularities is None


def test_missing_geometry_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="track.geometry"):
        track_config_from_mapping({"mesh": {}})
    with pytest.raises(ConfigError, match="file not found"):
        load_track_config(tmp_path / "nope.toml")


@pytest.mark.parametrize("text, fragment", [
    ("[simplified]\nspeed = -1.0\n", "simplified.speed"),
    ("[simplified]\nobservation_points = [nan]\n", "observation_points"),
    ("[simplified]\ndt = 0.0\n", "simplified.dt"),
    ("[simplified]\nspeeed = 3.0\n", "simplified.speeed"),
])
def test_bad_simplified_input(tmp_path, text, fragment):
    p = tmp_path / "s.toml"
    p.write_text("[track.geometry]\ninclude = \"suburban\"\n" + text)
    with pytest.raises(ConfigError) as err:
        load_simplified_config(p)
    assert fragment in str(err.value)


@pytest.mark.parametrize("cmd", ["mesh", "simplified"])
def test_cli_bad_input_writes_nothing(tmp_path, capsys, cmd):
    p = tmp_path / "bad.toml"
    p.write_text("[track.geometry]\ninclude = \"suburban\"\n[track.mesh]\nsleeper_spacing = -0.6\n")
    out = tmp_path / "out"
    assert main([cmd, str(p), "--out", str(out)]) == 2
    assert "track.mesh.sleeper_spacing" in capsys.readouterr().err
    assert not out.exists()


def test_observation_point_outside_the_window_writes_nothing(tmp_path, capsys):
    p = tmp_path / "o.toml"
    p.write_text("[track.geometry]\ninclude = \"suburban\"\ns_start = 100.0\ns_end = 130.0\n"
                 "[simplified]\nobservation_points = [675.3]\n")
    out = tmp_path / "out"
    assert main(["simplified", str(p), "--out", str(out)]) == 2
    assert "observation_points" in capsys.readouterr().err
    assert not out.exists()
