"""Vehicle parameters and run settings: strict TOML -> frozen dataclasses.

A vehicle is a parameter file (``vehicle_mbs/data/*.toml``); a second vehicle is a new file, not new code.
The layout is the classical two-bogie passenger car: one car body, two bogie frames, four wheelsets
(7 rigid bodies), a primary suspension per axlebox and a secondary suspension per side of each bogie.

Body frames (all right-handed, x forward, y to the left, z up): the car body, bogie and wheelset frames have
their origin at the body's centre of gravity. Heights are above the top of the rail (the plane through the two
rail crowns). All values SI; the per-field unit is in the field metadata.

:func:`load_vehicle_config` reads a TOML file with the tables ``[vehicle]`` (required) and the optional
``[run]`` and ``[solver]``; :func:`validate_against_track` checks the parts that need the track geometry
(wheelset width against gauge, start position on the track) before anything is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from railcore.strict import ConfigError, from_mapping, load_toml, param

__all__ = [
    "RigidBodyParams",
    "WheelsetParams",
    "LayoutParams",
    "PrimaryParams",
    "SecondaryParams",
    "BumpStopParams",
    "VehicleParams",
    "RunParams",
    "SolverParams",
    "DerailmentParams",
    "VehicleConfig",
    "load_vehicle_config",
    "validate_against_track",
    "DATA_DIR",
]

DATA_DIR = Path(__file__).parent / "data"


@dataclass(frozen=True)
class RigidBodyParams:
    """Mass, principal inertia about the centre of gravity (body axes) and CG height above rail."""

    mass: float = param(unit="kg", doc="mass", gt=0.0)
    Ixx: float = param(unit="kg m^2", doc="roll inertia about the CG", gt=0.0)
    Iyy: float = param(unit="kg m^2", doc="pitch inertia about the CG", gt=0.0)
    Izz: float = param(unit="kg m^2", doc="yaw inertia about the CG", gt=0.0)
    cg_height: float = param(unit="m", doc="height of the CG above the top of rail", gt=0.0)


@dataclass(frozen=True)
class WheelsetParams:
    """Wheelset: inertia (Iyy is the spin inertia), wheels and their profile."""

    mass: float = param(unit="kg", doc="mass", gt=0.0)
    Ixx: float = param(unit="kg m^2", doc="roll inertia", gt=0.0)
    Iyy: float = param(unit="kg m^2", doc="spin inertia about the axle", gt=0.0)
    Izz: float = param(unit="kg m^2", doc="yaw inertia", gt=0.0)
    wheel_radius: float = param(0.46, "m", "nominal rolling radius r0 (axle height above rail)", gt=0.1, lt=1.0)
    flange_back_spacing: float = param(1.360, "m", "distance between the inner faces (flange backs) of the wheels",
                                       gt=0.5, lt=2.5)
    flange_thickness: float = param(0.0325, "m", "flange thickness of the profile (S1002: 32.5 mm), width check",
                                    gt=0.0, lt=0.06)
    wheel_profile: str = param("S1002", "-", "wheel profile name or file understood by the contact package")


@dataclass(frozen=True)
class LayoutParams:
    """Where the bodies and suspension elements sit."""

    bogie_semi_spacing: float = param(9.5, "m", "half the distance between the bogie pivots", gt=0.0)
    semi_wheelbase: float = param(1.28, "m", "half the bogie wheelbase", gt=0.0)
    primary_lateral_semi_spacing: float = param(1.0, "m", "half the lateral distance between axlebox springs",
                                                gt=0.0)
    secondary_lateral_semi_spacing: float = param(1.0, "m", "half the lateral distance between secondary springs",
                                                  gt=0.0)
    secondary_height: float = param(0.8, "m", "height of the secondary spring seats above rail", gt=0.0)


@dataclass(frozen=True)
class PrimaryParams:
    """Primary suspension, per axlebox, in the bogie frame (x forward, y left, z up)."""

    kx: float = param(unit="N/m", doc="longitudinal stiffness", ge=0.0)
    ky: float = param(unit="N/m", doc="lateral stiffness", ge=0.0)
    kz: float = param(unit="N/m", doc="vertical stiffness", gt=0.0)
    cx: float = param(0.0, "N s/m", "longitudinal damping", ge=0.0)
    cy: float = param(0.0, "N s/m", "lateral damping", ge=0.0)
    cz: float = param(0.0, "N s/m", "vertical damping", ge=0.0)


@dataclass(frozen=True)
class SecondaryParams:
    """Secondary suspension, per side of each bogie, in the car-body frame."""

    kx: float = param(unit="N/m", doc="longitudinal stiffness", ge=0.0)
    ky: float = param(unit="N/m", doc="lateral stiffness", ge=0.0)
    kz: float = param(unit="N/m", doc="vertical stiffness", gt=0.0)
    cx: float = param(0.0, "N s/m", "longitudinal damping", ge=0.0)
    cz: float = param(0.0, "N s/m", "vertical damping", ge=0.0)
    lateral_damper: float = param(0.0, "N s/m", "lateral damper (per side)", ge=0.0)
    anti_roll: float = param(0.0, "N m/rad", "anti-roll bar stiffness per bogie (car body - bogie roll)", ge=0.0)


@dataclass(frozen=True)
class BumpStopParams:
    """Lateral secondary bump stop between bogie and car body: zero force inside the clearance, then linear."""

    clearance: float = param(0.04, "m", "free lateral travel before the bump stop engages", ge=0.0)
    stiffness: float = param(2.0e6, "N/m", "bump stop stiffness beyond the clearance", ge=0.0)


@dataclass(frozen=True)
class VehicleParams:
    """A complete two-bogie vehicle."""

    car_body: RigidBodyParams = param(unit="-", doc="car body")
    bogie: RigidBodyParams = param(unit="-", doc="bogie frame (both bogies alike)")
    wheelset: WheelsetParams = param(unit="-", doc="wheelset (all four alike)")
    primary: PrimaryParams = param(unit="-", doc="primary suspension per axlebox")
    secondary: SecondaryParams = param(unit="-", doc="secondary suspension per side")
    name: str = param("vehicle", "-", "name of the vehicle")
    layout: LayoutParams = param(default_factory=LayoutParams, unit="-", doc="geometry of the layout")
    bump_stop: BumpStopParams = param(default_factory=BumpStopParams, unit="-", doc="lateral bump stops")
    friction: float = param(0.36, "-", "wheel-rail friction coefficient mu", gt=0.0, le=1.0)
    flange_angle: float = param(1.2217, "rad", "maximum flange angle (S1002 about 70 deg), for Nadal's limit",
                                gt=0.0, lt=1.5707963)

    def __post_init__(self) -> None:
        lay = self.layout
        if lay.semi_wheelbase >= lay.bogie_semi_spacing:
            raise ConfigError(
                f"layout.semi_wheelbase = {lay.semi_wheelbase} m must be smaller than layout.bogie_semi_spacing = "
                f"{lay.bogie_semi_spacing} m (the bogies would overlap). Fix one of them."
            )

    @property
    def total_mass(self) -> float:
        """Mass of the whole vehicle (kg)."""
        return self.car_body.mass + 2 * self.bogie.mass + 4 * self.wheelset.mass

    @property
    def nadal_limit(self) -> float:
        """Nadal's flange-climb limit (Y/Q)_lim = (tan g - mu) / (1 + mu tan g), g = flange angle (-)."""
        import math

        t = math.tan(self.flange_angle)
        return (t - self.friction) / (1.0 + self.friction * t)


@dataclass(frozen=True)
class RunParams:
    """What the run does: speed, where it starts, how far it goes."""

    speed: float = param(16.666666666666668, "m/s", "constant running speed (60 km/h = 16.667 m/s)", gt=0.0,
                         le=150.0)
    s_start: float = param(30.0, "m", "track arc length of the car body centre at the start", ge=0.0)
    s_end: float | None = param(None, "m", "arc length of the car body centre where the run stops (default: "
                                "the end of the track minus the half length of the car)")
    t_end: float | None = param(None, "s", "simulated time where the run stops (default: from s_end)", gt=0.0)


@dataclass(frozen=True)
class DerailmentParams:
    """When a run is declared derailed and stopped."""

    max_contact_loss_time: float = param(0.05, "s", "a wheel without any contact longer than this derails",
                                         gt=0.0)
    yq_limit: float | None = param(None, "-", "Y/Q flange-climb limit; default: Nadal's limit of the vehicle",
                                   gt=0.0)
    yq_time: float = param(0.05, "s", "Y/Q above the limit for longer than this derails", gt=0.0)


@dataclass(frozen=True)
class SolverParams:
    """Integrator and the settling phase."""

    dt: float = param(5.0e-4, "s", "time step of the vehicle integrator (contact forces frozen over a step; with "
                      "the conformal contact 5e-4 is converged in flange contact: wheel-force percentiles within "
                      "0.2 % of a 5e-5 run, the curving balance within 1 %; the rigid-point Hertz model needs "
                      "1e-4; README 'Known limitations')",
                      gt=0.0, le=5.0e-3)
    contact_sampling: Literal["midpoint", "start"] = param(
        "midpoint", "-", "where the loads frozen over a step are evaluated: \"midpoint\" at the pose predicted "
        "for the middle of the step (the step's mean position p + v h/2 + a h^2/6 and the rotation by "
        "omega h/2 + alpha h^2/8, with the last step's accelerations; no h/2 lag), \"start\" at the step start "
        "(the scheme before 2026-12-17; its lag drives a flange-contact roll oscillation, benchmarks/bench_vehicle.py)")
    integrator: Literal["RK44", "ExplicitMidpoint", "ExplicitEuler"] = param(
        "RK44", "-", "exudyn explicit Lie-group integrator for the bodies")
    settle_time: float = param(2.0, "s", "duration of the damped static settling phase", ge=0.0)
    settle_dt: float = param(5.0e-4, "s", "time step of the settling phase (quasi-static, no creep: it may be "
                             "larger than dt; the larger of the two is used)", gt=0.0, le=1.0e-3)
    settle_damping_ratio: float = param(0.7, "-", "damping ratio of the settling dashpots (relative to 5 Hz)",
                                        ge=0.0, le=5.0)
    speed_gain: float = param(2.0, "1/s", "proportional gain of the speed controller (per unit mass)", gt=0.0)
    speed_integral_gain: float = param(1.0, "1/s^2", "integral gain of the speed controller", ge=0.0)
    record_every: int = param(1, "-", "store outputs every N steps, each record the mean over its N steps "
                              "(body states: the sample at its first step)", ge=1)
    derailment: DerailmentParams = param(default_factory=DerailmentParams, unit="-", doc="derailment detection")


@dataclass(frozen=True)
class VehicleConfig:
    """A vehicle parameter file: [vehicle], optional [run] and [solver]."""

    vehicle: VehicleParams = param(unit="-", doc="the vehicle")
    run: RunParams = param(default_factory=RunParams, unit="-", doc="run settings")
    solver: SolverParams = param(default_factory=SolverParams, unit="-", doc="solver settings")
    contact: Any = param(default_factory=dict, unit="-", doc="extra contact.wheelset.ContactConfig fields "
                         "(profiles and friction come from [vehicle])")


#: keys of a scenario's [vehicle] table besides ``file``: override tables of the vehicle file, and ``friction``
SCENARIO_VEHICLE_KEYS = ("run", "solver", "contact", "friction")


def scenario_vehicle_overrides(table: dict[str, Any], where: str = "vehicle") -> tuple[str, dict[str, Any]]:
    """(vehicle file name or path, overrides for :func:`load_vehicle_config`) of a scenario's [vehicle] table:
    ``file`` (default ``manchester_passenger_iberian``), override tables ``run``, ``solver``, ``contact`` of
    the vehicle file, and ``friction`` (-): the wheel-rail friction coefficient mu, replacing the vehicle file's
    ``[vehicle] friction`` (Polach's mu0 and Nadal's limit), so that a scenario or a sweep point can set it.
    ConfigError naming the key for an unknown key or a friction that is not a number in (0, 1]."""
    import math

    veh = dict(table)
    vfile = veh.pop("file", "manchester_passenger_iberian")
    bad = sorted(set(veh) - set(SCENARIO_VEHICLE_KEYS))
    if bad:
        raise ConfigError(f"unknown key(s) {', '.join(f'{where}.{b}' for b in bad)} in the scenario's [vehicle] "
                          f"table; accepted: file, {', '.join(SCENARIO_VEHICLE_KEYS)}.")
    if "friction" in veh:
        mu = veh.pop("friction")
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu) or not 0.0 < mu <= 1.0:
            raise ConfigError(f"{where}.friction = {mu!r}: the wheel-rail friction coefficient must be a number in "
                              "(0, 1] (e.g. 0.36 dry, 0.2 wet, 0.1 leaves on the rail).")
        veh["vehicle"] = {"friction": float(mu)}
    return vfile, veh


def load_vehicle_config(path: str | Path, overrides: dict[str, Any] | None = None) -> VehicleConfig:
    """Load a vehicle TOML file strictly; ``overrides`` ({"run": {"speed": 10.0}}) are merged table-wise first.

    A bare name ("manchester_passenger") is looked up in ``vehicle_mbs/data``.
    """
    p = Path(path)
    if not p.suffix and not p.exists():
        p = DATA_DIR / f"{p.name}.toml"
    data = load_toml(p)
    if overrides:
        data = _merge(data, overrides)
    try:
        cfg = from_mapping(VehicleConfig, data)
        if not isinstance(cfg.contact, dict):
            raise ConfigError("[contact] must be a table of contact.wheelset.ContactConfig fields.")
        from .contact_setup import contact_config

        contact_config(cfg.vehicle, cfg.contact)  # strict check of the [contact] table now
        return cfg
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def car_half_length(vehicle: VehicleParams) -> float:
    """Distance from the car body centre to the outermost axle (m)."""
    return vehicle.layout.bogie_semi_spacing + vehicle.layout.semi_wheelbase


def validate_against_track(config: VehicleConfig, geometry: Any) -> None:
    """Checks that need the track: wheelset fits the gauge, start and end positions lie on the track.

    Raises :class:`ConfigError` naming the field. ``geometry`` needs ``length`` (m) and ``gauge`` (m).
    """
    ws = config.vehicle.wheelset
    gauge = float(geometry.gauge)
    width = ws.flange_back_spacing + 2.0 * ws.flange_thickness
    if width >= gauge:
        raise ConfigError(
            f"vehicle.wheelset.flange_back_spacing = {ws.flange_back_spacing} m: the wheelset is wider than the "
            f"track: flange-back spacing + 2 x flange thickness = {width:.4f} m >= gauge {gauge:.4f} m. Use a "
            f"flange-back spacing for this gauge (about gauge - 0.075 m, e.g. 1.360 for 1.435, 1.592 for 1.668)."
        )
    if gauge - width > 0.05:
        raise ConfigError(
            f"vehicle.wheelset.flange_back_spacing = {ws.flange_back_spacing} m is far too narrow for gauge "
            f"{gauge:.4f} m (lateral play {1000 * (gauge - width):.0f} mm > 50 mm): the wheels would drop between "
            f"the rails. Use about gauge - 0.075 m."
        )
    half = car_half_length(config.vehicle)
    lo = float(getattr(geometry, "s_begin", 0.0))
    hi = float(getattr(geometry, "s_end", lo + float(geometry.length)))
    run = config.run
    if not lo + half <= run.s_start <= hi - half:
        raise ConfigError(
            f"run.s_start = {run.s_start} m is off the track: the car (axles at +-{half:.2f} m from its centre) "
            f"must fit on the track [{lo:.1f}, {hi:.1f}] m, so s_start must lie in [{lo + half:.2f}, "
            f"{hi - half:.2f}] m. Fix run.s_start."
        )
    if run.s_end is not None and not run.s_start < run.s_end <= hi - half:
        raise ConfigError(
            f"run.s_end = {run.s_end} m must lie in ({run.s_start}, {hi - half:.2f}] m (after s_start, with the "
            f"leading axle still on the track). Fix run.s_end."
        )


#: distance (m) the leading axle keeps from the end of the track at the end of a default run: the contact
#: search expands the rails ahead of the wheels, and the FE mesh ends a little before the geometry
TRACK_END_MARGIN = 5.0


def track_end_for_car(config: VehicleConfig, geometry: Any) -> float:
    """Largest car-body arc length (m) of a default run: the leading axle TRACK_END_MARGIN before the track end."""
    lo = float(getattr(geometry, "s_begin", 0.0))
    hi = float(getattr(geometry, "s_end", lo + float(geometry.length)))
    return hi - car_half_length(config.vehicle) - TRACK_END_MARGIN
