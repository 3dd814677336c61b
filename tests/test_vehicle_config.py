"""Vehicle parameter files and bad input (issue 4 "Bad input"): errors name the field, before anything is built."""

import math

import pytest

from railcore.strict import ConfigError
from vehicle_mbs.config import DATA_DIR, load_vehicle_config, validate_against_track
from vehicle_mbs.testing import ArcGeometry


def test_manchester_files_load_with_benchmark_values():
    std = load_vehicle_config(DATA_DIR / "manchester_passenger.toml")
    ib = load_vehicle_config("manchester_passenger_iberian")
    v = std.vehicle
    assert (v.car_body.mass, v.car_body.Ixx, v.car_body.Iyy, v.car_body.Izz) == (32000.0, 56800.0, 1.97e6, 1.97e6)
    assert (v.bogie.mass, v.bogie.Ixx, v.bogie.Iyy, v.bogie.Izz) == (2615.0, 1722.0, 1476.0, 3067.0)
    assert (v.wheelset.mass, v.wheelset.Ixx, v.wheelset.Iyy, v.wheelset.Izz) == (1813.0, 1120.0, 112.0, 1120.0)
    assert (v.primary.kx, v.primary.ky, v.primary.kz, v.primary.cz) == (31.391e6, 3.884e6, 1.22e6, 4.0e3)
    assert (v.secondary.kx, v.secondary.ky, v.secondary.kz, v.secondary.cz) == (0.16e6, 0.16e6, 0.43e6, 20e3)
    assert (v.secondary.lateral_damper, v.secondary.anti_roll) == (32e3, 0.94e6)
    assert (v.layout.semi_wheelbase, v.layout.bogie_semi_spacing) == (1.28, 9.5)
    assert v.wheelset.flange_back_spacing == 1.360 and ib.vehicle.wheelset.flange_back_spacing == 1.592
    # everything else identical: a second vehicle is a new file, not new code
    assert ib.vehicle.car_body == v.car_body and ib.vehicle.primary == v.primary
    assert v.total_mass == pytest.approx(32000 + 2 * 2615 + 4 * 1813)


def test_nadal_limit_closed_form():
    v = load_vehicle_config("manchester_passenger").vehicle
    t = math.tan(v.flange_angle)
    assert v.nadal_limit == pytest.approx((t - v.friction) / (1 + v.friction * t), rel=1e-12)
    assert 1.1 < v.nadal_limit < 1.3  # 70 deg flange, mu 0.36


@pytest.mark.parametrize("over, fragment", [
    ({"vehicle": {"car_body": {"mass": -1.0}}}, "vehicle.car_body.mass"),
    ({"vehicle": {"primary": {"kz": -5.0}}}, "vehicle.primary.kz"),
    ({"vehicle": {"secondary": {"ky": -1.0}}}, "vehicle.secondary.ky"),
    ({"vehicle": {"wheelset": {"Iyy": 0.0}}}, "vehicle.wheelset.Iyy"),
    ({"run": {"speed": 0.0}}, "run.speed"),
    ({"run": {"speed": -16.0}}, "run.speed"),
    ({"solver": {"dt": float("nan")}}, "solver.dt"),
    ({"vehicle": {"primary": {"kzz": 1.0}}}, "vehicle.primary.kzz"),
    ({"vehicle": {"layout": {"semi_wheelbase": 10.0}}}, "layout.semi_wheelbase"),
    ({"contact": {"nominal_radius": 0.5}}, "contact.nominal_radius"),
    ({"contact": {"polach": {"mu0": 0.5}}}, "vehicle.friction"),
])
def test_bad_parameters_name_the_field(over, fragment):
    with pytest.raises(ConfigError, match=fragment.replace(".", r"\.")):
        load_vehicle_config("manchester_passenger", over)


def test_missing_file():
    with pytest.raises(ConfigError, match="not found"):
        load_vehicle_config("/nonexistent/vehicle.toml")


def test_wheelset_wider_than_track_and_start_off_track():
    std = load_vehicle_config("manchester_passenger")
    ib = load_vehicle_config("manchester_passenger_iberian")
    narrow = ArcGeometry(gauge=1.435, length=500.0)
    wide = ArcGeometry(gauge=1.668, length=500.0)
    validate_against_track(std, narrow)
    validate_against_track(ib, wide)
    with pytest.raises(ConfigError, match="flange_back_spacing.*wider than the track"):
        validate_against_track(ib, narrow)
    with pytest.raises(ConfigError, match="flange_back_spacing.*too narrow"):
        validate_against_track(std, wide)
    for s in (-1.0, 5.0, 495.0, 1e4):
        cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": abs(s)}})
        with pytest.raises(ConfigError, match="run.s_start"):
            validate_against_track(cfg, narrow)
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 100.0, "s_end": 50.0}})
    with pytest.raises(ConfigError, match="run.s_end"):
        validate_against_track(cfg, narrow)


def test_simulation_refuses_bad_start_before_building():
    from vehicle_mbs.simulation import VehicleSimulation

    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 3.0}})
    with pytest.raises(ConfigError, match="run.s_start"):
        VehicleSimulation(cfg, ArcGeometry(length=500.0), wheel_rail=object())
