"""scenarios/suburban-irregular.toml: the PSD irregularities of [track.irregularities] move the rails by equation 11.

Oracle: the generated table (s, dh, dG, LL, A) interpolated here with numpy.interp and put into equation 11 by hand,
``r_centroid = r_c + A_T Rx(dphi) (0, sigma (D/2 + dG/2) + A_side, LL_side)``, dphi = asin(dh / D).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from railcore.strict import load_toml
from track_fe.config import load_track_config, track_config_from_mapping
from track_fe.geometry.irregularities import irregularity_config, with_irregularities

PATH = Path("scenarios/suburban-irregular.toml")


@pytest.fixture(scope="module")
def geometries():
    doc = load_toml(PATH)
    track = dict(doc["track"])
    irr_cfg = irregularity_config(track.pop("irregularities"), base_dir=PATH.parent)
    design = track_config_from_mapping(track, "track", base_dir=PATH.parent).build_geometry()
    return design, with_irregularities(design, irr_cfg), irr_cfg


def test_same_track_as_the_short_scenario(geometries):
    design, _, _ = geometries
    short = load_toml(Path("scenarios/suburban-short.toml"))
    doc = load_toml(PATH)
    doc["track"] = {k: v for k, v in doc["track"].items() if k != "irregularities"}
    for table in ("track", "simplified"):
        assert doc.get(table) == short.get(table), (
            f"[{table}] of {PATH} differs from scenarios/suburban-short.toml: copy the short scenario's table "
            "(the irregular scenario is the short one plus [track.irregularities])")
    assert (design.s_begin, design.s_end) == (150.0, 600.0)


def test_irregularities_are_millimetres(geometries):
    _, geo, cfg = geometries
    irr = geo.irregularities
    # generated over the whole line (0-1460.8 m) so that the window sees the full line's irregularities
    assert cfg.spectrum == "ERRI-low" and irr.s[0] == pytest.approx(0.0) and irr.s[-1] == pytest.approx(1460.8)
    window = (irr.s >= 150.0) & (irr.s <= 600.0)
    for name in ("LL_l", "A_l", "dh", "dG"):
        rms = float(np.sqrt(np.mean(getattr(irr, name)[window] ** 2)))
        assert 2e-5 < rms < 5e-3, (name, rms)
        # tapered to zero at the line ends (20 m cosine run-in/run-out)
        assert abs(getattr(irr, name)[0]) < 1e-12 and abs(getattr(irr, name)[-1]) < 1e-12


@pytest.mark.parametrize("side", [0, 1])
def test_rails_move_by_equation_11(geometries, side):
    design, geo, _ = geometries
    irr = geo.irregularities
    s = np.array([212.3, 300.0, 351.7, 444.4, 530.05])  # clothoid, curve, curve, curve, straight
    sigma = 1.0 if side == 0 else -1.0
    ch = {n: np.interp(s, irr.s, getattr(irr, n)) for n in ("dh", "dG", "LL_l", "LL_r", "A_l", "A_r")}
    A = ch["A_l"] if side == 0 else ch["A_r"]
    LL = ch["LL_l"] if side == 0 else ch["LL_r"]
    dphi = np.arcsin(ch["dh"] / design.D)
    y = sigma * (design.D / 2 + ch["dG"] / 2) + A
    eta = y * np.cos(dphi) - LL * np.sin(dphi)
    zeta = y * np.sin(dphi) + LL * np.cos(dphi)
    r_c, A_T = design.centreline(s)
    expected = r_c + A_T[:, :, 1] * eta[:, None] + A_T[:, :, 2] * zeta[:, None]
    got = geo.rail_vectorized(side, s).r_centroid_W
    np.testing.assert_allclose(got, expected, atol=1e-9)
    moved = np.linalg.norm(got - design.rail_vectorized(side, s, irregular=False).r_centroid_W, axis=1)
    assert np.all(moved > 1e-5)  # the rails actually move (tenths of a millimetre or more)
    # irregular=False still gives the design rail
    np.testing.assert_allclose(geo.rail_vectorized(side, s, irregular=False).r_centroid_W,
                               design.rail_vectorized(side, s).r_centroid_W, atol=1e-12)


def test_load_track_config_and_scenario_loader_read_the_irregularities(geometries):
    from scenarios.config import load_scenario

    _, geo, _ = geometries
    s = np.array([160.0, 333.3, 590.0])
    for cfg in (load_track_config(PATH), load_scenario(PATH).section("track")):
        g = cfg.build_geometry()
        assert g.irregularities is not None
        for side in (0, 1):
            np.testing.assert_array_equal(g.rail_vectorized(side, s).r_centroid_W,
                                          geo.rail_vectorized(side, s).r_centroid_W)
