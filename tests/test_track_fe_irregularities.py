"""Irregularity tables, equation 11 on the rails, CSV validation, and PSD synthesis against its target."""

import math

import numpy as np
import pytest
from rail_point_check import assert_point_path_is_vectorized
from scipy.integrate import quad
from scipy.signal import welch

from railcore.strict import ConfigError, from_mapping
from track_fe.geometry.irregularities import (
    Irregularities,
    IrregularityConfig,
    build_irregularities,
    synthetic_irregularities,
)
from track_fe.geometry.psd import CHANNEL_NAMES, psd, synthesize
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml


@pytest.fixture(scope="module")
def geo():
    return TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))


def test_zero_irregularity_reproduces_design_exactly(geo):
    g = geo.with_irregularities(Irregularities.zero(0.0, geo.s_end))
    s = np.linspace(0, geo.s_end, 311)
    for side in (0, 1):
        a, b = g.rail(side, s), geo.rail(side, s, irregular=False)
        for f in ("r_head_W", "r_centroid_W", "A_rail_W", "dr_ds_W", "s_rail"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def gauge_points(g, s):
    """The EN 13848-1 gauge points of the design rails (offset towards the centre, height along the track normal,
    both in track-aligned axes at the crown), carried rigidly with each rail's own frame: in rail-frame coordinates
    y_p = c q_lat + s q_up, z_p = -s q_lat + c q_up with (c, s) of the rail's roll sigma alpha."""
    pts = []
    gp = g.gauge_point
    for side, sigma in ((0, 1.0), (1, -1.0)):
        p = g.rail(side, s)
        a = sigma * g.inclination
        q_lat, q_up = -sigma * gp.offset, gp.height
        y_p = math.cos(a) * q_lat + math.sin(a) * q_up
        z_p = -math.sin(a) * q_lat + math.cos(a) * q_up
        pts.append(p.r_head_W + y_p * p.A_rail_W[:, :, 1] + z_p * p.A_rail_W[:, :, 2])
    return pts


def test_equation_11_channels(geo):
    s = np.array([100.0, 320.0, 1055.7])  # straight, right curve, left curve (both canted)
    _, A = geo.centreline(s)
    table_s = np.array([0.0, 1460.8])
    one = np.ones(2)
    # alignment / longitudinal level move each rail along eta / zeta of the track frame
    irr = Irregularities.from_arrays(table_s, A_l=0.004 * one, A_r=-0.002 * one, LL_l=0.003 * one,
                                     LL_r=-0.001 * one)
    g = geo.with_irregularities(irr)
    for side, (da, dl) in ((0, (0.004, 0.003)), (1, (-0.002, -0.001))):
        d = g.rail(side, s).r_centroid_W - geo.rail(side, s, irregular=False).r_centroid_W
        np.testing.assert_allclose(np.einsum("ni,ni->n", d, A[:, :, 1]), da, atol=1e-14)
        np.testing.assert_allclose(np.einsum("ni,ni->n", d, A[:, :, 2]), dl, atol=1e-14)
        np.testing.assert_allclose(g.rail(side, s).A_rail_W, geo.rail(side, s).A_rail_W, atol=1e-15)
    # gauge widening: the gauge measured back grows by exactly dG
    g = geo.with_irregularities(Irregularities.from_arrays(table_s, dG=0.006 * one))
    left, right = gauge_points(g, s)
    np.testing.assert_allclose(np.linalg.norm(left - right, axis=1), geo.gauge + 0.006, atol=1e-12)
    # cross-level: extra roll asin(dh/D) of the whole cross-section
    dh = 0.008
    g = geo.with_irregularities(Irregularities.from_arrays(table_s, dh=dh * one))
    zl, zr = g.rail(0, s).r_centroid_W[:, 2], g.rail(1, s).r_centroid_W[:, 2]
    phi = np.arcsin(geo.cross_level(s) / geo.D) + math.asin(dh / geo.D)
    np.testing.assert_allclose(zl - zr, geo.D * np.sin(phi), atol=1e-13)
    left, right = gauge_points(g, s)
    np.testing.assert_allclose(np.linalg.norm(left - right, axis=1), geo.gauge, atol=1e-12)


def test_irregular_dr_ds_and_fast_path(geo):
    irr = synthetic_irregularities("FRA4", 0.0, geo.s_end, seed=7, ds=0.5)
    g = geo.with_irregularities(irr)
    s = np.array([50.1, 230.2, 333.3, 1000.4])  # inside table intervals (slopes constant around s)
    e = 1e-5
    for side in (0, 1):
        fd = (g.rail(side, s + e).r_head_W - g.rail(side, s - e).r_head_W) / (2 * e)
        np.testing.assert_allclose(g.rail(side, s).dr_ds_W, fd, atol=1e-7)
        assert_point_path_is_vectorized(g, side, s, dr_ds_atol=1e-12)
    # irregular=False ignores them
    np.testing.assert_array_equal(g.rail(0, s, irregular=False).r_head_W, geo.rail(0, s).r_head_W)


def test_linear_interpolation_and_outside_zero():
    irr = Irregularities.from_arrays([10.0, 20.0, 40.0], dh=[0.0, 0.002, -0.002], A_r=[0.001, 0.0, 0.0])
    v = irr.values([5.0, 10.0, 15.0, 30.0, 40.0, 41.0])
    np.testing.assert_allclose(v["dh"], [0, 0, 0.001, 0.0, -0.002, 0], atol=1e-15)
    np.testing.assert_allclose(v["A_r"], [0, 0.001, 0.0005, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(v["dh_ds"][2:4], [0.0002, -0.0002], atol=1e-15)
    assert irr.evaluate_scalar(15.0, 1)[:3] == pytest.approx((0.001, 0.0, 0.0005))
    assert irr.evaluate_scalar(50.0, 0) == (0.0,) * 8


def test_csv_roundtrip_and_bad_tables(tmp_path):
    irr = synthetic_irregularities("ERRI-low", 0.0, 50.0, seed=1)
    back = Irregularities.from_csv(irr.to_csv(tmp_path / "irr.csv"))
    np.testing.assert_allclose(back.LL_l, irr.LL_l, atol=1e-14)
    cases = [
        ("s,dh\n0,0\n1,0\n1,0.001\n", "strictly increasing"),
        ("s,dh\n0,0\n1,nan\n", "finite"),
        ("s,dh\n0,0\n1,3\n", "metres"),
        ("s,cant\n0,0\n1,0\n", "unknown channel"),
        ("s,dh\n0,0\n1\n", "expected 2"),
        ("dh\n0\n", "contain 's'"),
    ]
    for text, needle in cases:
        p = tmp_path / "bad.csv"
        p.write_text(text)
        with pytest.raises(ConfigError, match=needle):
            Irregularities.from_csv(p)
    with pytest.raises(ConfigError, match="not found"):
        Irregularities.from_csv(tmp_path / "missing.csv")


def test_config():
    cfg = from_mapping(IrregularityConfig, {"spectrum": "ERRI-high", "seed": 4})
    a = build_irregularities(cfg, 0.0, 100.0)
    b = build_irregularities(cfg, 0.0, 100.0)
    np.testing.assert_array_equal(a.dh, b.dh)
    c = build_irregularities(from_mapping(IrregularityConfig, {"spectrum": "ERRI-high", "seed": 5}), 0.0, 100.0)
    assert np.abs(a.dh - c.dh).max() > 1e-4
    assert build_irregularities(from_mapping(IrregularityConfig, {}), 0.0, 1.0) is None
    for bad, needle in (({"spectrum": "FRA7"}, "spectrum"), ({"seed": -1}, "seed"),
                        ({"wavelength_min": 50.0, "wavelength_max": 10.0}, "wavelength_min"),
                        ({"ds": 2.0}, "ds"), ({"file": "x.csv", "spectrum": "FRA1"}, "not both"),
                        ({"sead": 3}, "sead")):
        with pytest.raises(ConfigError, match=needle):
            from_mapping(IrregularityConfig, bad)


@pytest.mark.parametrize("spectrum, channel", [("FRA4", "vertical"), ("FRA2", "alignment"),
                                               ("FRA5", "cross_level"), ("ERRI-low", "vertical"),
                                               ("ERRI-high", "alignment"), ("ERRI-high", "cross_level"),
                                               ("ERRI-low", "gauge")])
def test_synthesis_matches_target_psd_and_rms(spectrum, channel):
    ds, n, band = 0.25, 80_000, (1.0, 120.0)
    S = lambda w: psd(spectrum, channel, w)  # noqa: E731
    x = synthesize(S, n, ds, band, np.random.default_rng(11))
    f, P = welch(x, fs=1 / ds, nperseg=2048)
    w, Pw = 2 * np.pi * f, P / (2 * np.pi)  # per (cycle/m) -> per (rad/m)
    lo, hi = 2 * np.pi / band[1], 2 * np.pi / band[0]
    # groups of bins a factor 1.25 wide, away from the band edges (window leakage) and the lowest bins
    edges = np.geomspace(max(1.5 * lo, 6 * w[1]), hi / 1.4, 12)
    for a, b in zip(edges[:-1], edges[1:]):
        m = (w >= a) & (w < b)
        ratio = Pw[m].mean() / S(w[m]).mean()
        # about 39 Welch segments x >= 2 bins: relative standard error <= 12 %
        assert 0.7 < ratio < 1.3, (a, b, ratio)
    var = quad(S, lo, hi, limit=400, points=[0.5, 1.0, 2.0])[0]
    assert np.std(x) == pytest.approx(math.sqrt(var), rel=0.06)
    assert abs(np.mean(x)) < 0.1 * math.sqrt(var)


def test_same_seed_same_signal_and_band_limit():
    a = synthetic_irregularities("FRA3", 100.0, 400.0, seed=42)
    b = synthetic_irregularities("FRA3", 100.0, 400.0, seed=42)
    for ch in ("dh", "dG", "LL_l", "A_r"):
        np.testing.assert_array_equal(getattr(a, ch), getattr(b, ch))
    np.testing.assert_array_equal(a.LL_l, a.LL_r)
    assert a.s[0] == 100.0 and a.s[-1] == 400.0
    # nothing outside the band: a 2-10 m band has no energy at 50 m wavelength
    x = synthesize(lambda w: psd("FRA4", "vertical", w), 16384, 0.25, (2.0, 10.0), np.random.default_rng(0))
    X = np.abs(np.fft.rfft(x)) ** 2
    w = 2 * np.pi * np.fft.rfftfreq(x.size, 0.25)
    assert X[(w > 0.02) & (w < 2 * np.pi / 14)].sum() < 1e-3 * X.sum()
    for name in CHANNEL_NAMES:
        assert np.all(psd("ERRI-high", name, [0.1, 1.0]) > psd("ERRI-low", name, [0.1, 1.0]))
    assert np.all(psd("FRA1", "vertical", [0.1, 1.0]) > psd("FRA6", "vertical", [0.1, 1.0]))
    with pytest.raises(ConfigError):
        psd("FRA9", "vertical", 1.0)


def test_irregularity_config_attach(tmp_path, geo):
    irr = Irregularities.from_arrays([0.0, 2000.0], LL_l=[0.001, 0.001])
    irr.to_csv(tmp_path / "irr.csv")
    from track_fe.geometry.irregularities import irregularity_config, with_irregularities

    cfg = irregularity_config({"file": "irr.csv"}, base_dir=tmp_path)

    g = with_irregularities(geo, cfg)
    d = g.rail(0, [500.0]).r_centroid_W - geo.rail(0, [500.0]).r_centroid_W
    assert np.linalg.norm(d) == pytest.approx(0.001, abs=1e-12)
    cfg6 = from_mapping(IrregularityConfig, {"spectrum": "FRA6", "seed": 1, "taper": 20.0})
    syn = with_irregularities(geo, cfg6)
    assert syn.irregularities.s[0] == geo.s_begin and syn.irregularities.s[-1] == geo.s_end
    # a window of the line sees the same irregular rails as the full line
    import dataclasses

    wcfg = dataclasses.replace(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"), s_start=150.0, s_end=600.0)
    win = with_irregularities(TrackGeometry.from_config(wcfg), cfg6)
    s = np.linspace(150.0, 600.0, 37)
    np.testing.assert_allclose(win.rail(1, s).r_head_W, syn.rail(1, s).r_head_W, atol=1e-12)
    assert np.abs(win.rail(1, s).r_head_W - geo.rail(1, s).r_head_W).max() > 1e-4
    with pytest.raises(ConfigError, match="not found"):
        with_irregularities(geo, from_mapping(IrregularityConfig, {"file": str(tmp_path / "none.csv")}))


def test_taper_starts_and_ends_at_zero():
    a = synthetic_irregularities("FRA4", 0.0, 300.0, seed=3)
    b = synthetic_irregularities("FRA4", 0.0, 300.0, seed=3, taper=20.0)
    for ch in ("dh", "dG", "LL_l", "A_l"):
        x, y = getattr(a, ch), getattr(b, ch)
        assert y[0] == 0.0 and y[-1] == 0.0
        mid = (b.s >= 20.0) & (b.s <= 280.0)
        np.testing.assert_array_equal(x[mid], y[mid])
        i = np.flatnonzero(np.isclose(b.s, 10.0))[0]
        assert y[i] == pytest.approx(0.5 * x[i], rel=1e-12)
    with pytest.raises(ConfigError, match="taper"):
        synthetic_irregularities("FRA4", 0.0, 30.0, taper=20.0)
