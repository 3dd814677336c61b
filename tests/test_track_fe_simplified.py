"""Simplified EN 1991-2 loading (section 3.1): loads against equations 12-13 by hand, and a short run on the
case-study line whose straight-track response is left/right symmetric and close to the static solution."""

import dataclasses

import numpy as np
import pytest

from railcore.strict import ConfigError
from track_fe.analyses.simplified import SimplifiedConfig, run_simplified, wheel_loads
from track_fe.config import track_config_from_mapping
from track_fe.dynamics.newmark import static_solve
from track_fe.loads.transfer import LoadAssembler, rail_section_state
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model


@pytest.fixture(scope="module")
def line():
    cfg = track_config_from_mapping({"geometry": {"include": "suburban"}})
    return cfg, cfg.build_geometry()


def test_loads_against_equations_12_and_13(line):
    _, geo = line
    cfg = SimplifiedConfig()
    M = 32000 + 2 * 2615 + 4 * 1813
    assert cfg.wheel_load == pytest.approx(M * 9.81 / 8)
    np.testing.assert_allclose(cfg.axle_offsets, [10.78, 8.22, -8.22, -10.78])
    W = wheel_loads(geo, cfg, np.array([350.0, 675.3]))  # mid right curve (all axles in it), mid straight
    fz = -M * 9.81 / 8
    v = 60 / 3.6
    f_eta_curve = 1.0 * (-1 / 300) * v**2 / 9.81 * fz  # eq 12, > 0: to the left = outwards of a right curve
    assert f_eta_curve > 0
    np.testing.assert_allclose(W["f_zeta"], fz)
    np.testing.assert_allclose(W["f_eta"][0], f_eta_curve, rtol=1e-12)
    np.testing.assert_allclose(W["f_eta"][1], 0.0, atol=1e-9)
    for side in (0, 1):
        xi = W["xi_W"][0, 0, side]
        lat = np.cross([0, 0, 1.0], xi)
        lat /= np.linalg.norm(lat)
        np.testing.assert_allclose(W["f_W"][0, 0, side], f_eta_curve * lat + fz * np.array([0, 0, 1.0]), atol=1e-9)
    # the wheels lie on both rails at the right arc lengths
    np.testing.assert_allclose(W["s"][0], 350.0 + cfg.axle_offsets)
    np.testing.assert_allclose(W["s_rail"][0, :, 1], geo.s_rail(1, 350.0 + cfg.axle_offsets))


def test_short_run_symmetric_and_quasi_static(tmp_path):
    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 90.0, "s_end": 140.0}})
    cfg = SimplifiedConfig(dt=4e-3, observation_points=(115.2,), output_interval=0.2)
    paths = run_simplified(track, cfg, tmp_path, progress=False)
    for key in ("displacements_csv", "forces_csv", "displacements_png", "forces_png", "pvd", "summary_json"):
        assert paths[key].stat().st_size > 0
    d = np.genfromtxt(paths["displacements_csv"], delimiter=",", names=True)
    lv, rv = d["left_vertical_1152"], d["right_vertical_1152"]
    ll, rl = d["left_lateral_1152"], d["right_lateral_1152"]
    # straight track, identical loads on both rails: mirror symmetry (vertical equal, lateral opposite)
    assert np.abs(lv - rv).max() <= 1e-6 * np.abs(lv).max()
    assert np.abs(ll + rl).max() <= 1e-6 * np.abs(ll).max() + 1e-12
    # a ~0.55 mm static wheel deflection, superposed from the axles of a bogie
    assert 3e-4 < -lv.min() < 1.5e-3
    # 60 km/h is far below the critical speed: the response at the moment of the largest deflection is within
    # 5 % of the static solution for the same wheel positions
    k = int(np.argmin(lv))
    geo = track.build_geometry()
    model = build_model(build_mesh(track.structure, geo))
    W = wheel_loads(geo, cfg, np.array([d["s_car"][k]]))
    f = LoadAssembler(model).vector_from_equivalent(np.tile([0, 1], 4), W["s_rail"][0].ravel(),
                                                    W["f_W"][0].reshape(8, 3), np.zeros((8, 3)))
    u = static_solve(model.K, f)
    w_static = rail_section_state(model, 0, float(geo.s_rail(0, 115.2)[0]), u).u_W[2]
    assert lv[k] == pytest.approx(w_static, rel=0.05)
    # VTK frames: the rails within vtk_window (50 m) of the outer axles, displacement in metres
    import re

    import meshio

    first = re.findall(r'file="([^"]+)"', paths["pvd"].read_text())[0]
    fr = meshio.read(paths["pvd"].parent / first)
    x = fr.points[:, 0]  # this stretch of the line runs along +x from s = 0
    assert x.min() >= d["s_car"][0] - 10.78 - 50.0 - 0.31 and x.max() <= d["s_car"][0] + 10.78 + 50.0 + 0.31
    assert 3e-4 < -fr.point_data["displacement"][:, 2].min() < 1.5e-3
    forces = np.genfromtxt(paths["forces_csv"], delimiter=",", names=True)
    np.testing.assert_allclose(forces["net_vertical"], -8 * cfg.wheel_load, rtol=1e-9)


def test_vehicle_outside_the_track_fails_before_writing(tmp_path):
    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 90.0, "s_end": 140.0}})
    cfg = SimplifiedConfig(observation_points=(115.0,), s_vehicle_start=95.0)
    with pytest.raises(ConfigError, match="s_vehicle_start"):
        run_simplified(track, cfg, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError, match="observation_points"):
        dataclasses.replace(cfg, observation_points=(float("nan"),))


def test_active_region_run_matches_full_run(tmp_path):
    """The default active-region integration reproduces the full-length reference at the observation point
    (1 % of the peak, max norm over the time history)."""
    import dataclasses

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 60.0, "s_end": 200.0}})
    cfg = SimplifiedConfig(dt=4e-3, observation_points=(130.2,), vtk=False, s_vehicle_start=80.0,
                           s_vehicle_end=150.0)
    runs = {}
    for method in ("full", "active"):
        tc = dataclasses.replace(track, integration=dataclasses.replace(track.integration, method=method))
        p = run_simplified(tc, cfg, tmp_path / method, progress=False)
        runs[method] = np.genfromtxt(p["displacements_csv"], delimiter=",", names=True)
    for col in ("left_vertical_1302", "right_lateral_1302"):
        a, b = runs["active"][col], runs["full"][col]
        assert np.abs(a - b).max() <= 0.01 * np.abs(b).max()


def test_vehicle_range_defaults_and_errors():
    from track_fe.analyses.simplified import vehicle_range

    cfg = SimplifiedConfig()  # axle offsets +-10.78 m
    s0, s1 = vehicle_range(cfg, 100.0, 300.0)
    # by default the outer axles stand 1 m inside the meshed track at both ends
    assert s0 + cfg.axle_offsets.min() == pytest.approx(101.0)
    assert s1 + cfg.axle_offsets.max() == pytest.approx(299.0)
    assert vehicle_range(dataclasses.replace(cfg, s_vehicle_start=150.0), 100.0, 300.0)[0] == 150.0
    with pytest.raises(ConfigError, match="simplified.s_vehicle_start = 105"):
        vehicle_range(dataclasses.replace(cfg, s_vehicle_start=105.0), 100.0, 300.0)
    with pytest.raises(ConfigError, match="simplified.s_vehicle_end = 295"):
        vehicle_range(dataclasses.replace(cfg, s_vehicle_end=295.0), 100.0, 300.0)
    with pytest.raises(ConfigError, match="too short for the vehicle"):
        vehicle_range(cfg, 100.0, 123.5)  # both ends fit, but the end comes before the start
