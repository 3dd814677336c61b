"""``[cosim]`` table of a scenario (strict TOML): coupling scheme, transport, stations, logging.

::

    [cosim]
    transport = "zenoh"            # or "inprocess" (one process, no network)
    station_half_width = 0.5       # m, rail-state stations from s_wheel - w to s_wheel + w (+ travel)
    station_spacing = 0.1          # m
    observation_points = [180.0, 350.0]   # m centreline arc lengths: logged rail displacements
    log_flush_sim = 0.5            # s simulated time between MCAP chunk flushes
    log_every = 1                  # rail and vehicle states every N macro steps (1: all)
    track_dt = 1.0e-4              # s FE track step inside the macro step (0: the track's [track.integration] dt)
    scene = false                  # true: the Foxglove scene topics (cosim.scene) in the run's log too

    [cosim.coupling]               # cosim.schemes.CouplingSettings
    scheme = "gauss-seidel"        # gauss-seidel | jacobi | implicit | pipelined
    macro_step = 1.0e-3            # s, integer multiple of the vehicle step
    acceleration = "iqn-ils"       # implicit: none | constant | aitken | iqn-ils
    interface_jacobians = false    # true: the track integrates the contact stiffness implicitly (cosim/README.md;
                                   # with extrapolation = "constant" on the real car, Gauss-Seidel at 0.5 ms)
    interface_model = false        # true (with interface_jacobians, Gauss-Seidel): the vehicle integrates a local
                                   # model of the rail under each wheel (cosim.interface_model)
    load_timing = "start"          # "end": the track applies a vehicle step's load at the step's end

    [cosim.zenoh]                  # cosim.zenoh_settings.ZenohSettings (default: loopback peers)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from railcore.strict import ConfigError, from_mapping, param

from .schemes import CouplingSettings
from .zenoh_settings import ZenohSettings

__all__ = ["CosimConfig", "cosim_section_from_mapping"]


@dataclass(frozen=True)
class CosimConfig:
    """The ``[cosim]`` table (see the module docstring)."""

    transport: Literal["zenoh", "inprocess"] = param("zenoh", "-", "zenoh: two OS processes; inprocess: threads")
    station_half_width: float = param(0.5, "m", "rail-state stations reach this far around each wheel", gt=0.0)
    station_spacing: float = param(0.1, "m", "distance between rail-state stations", gt=0.0)
    observation_points: tuple[float, ...] = param((), "m", "centreline arc lengths of logged rail displacements")
    log_flush_sim: float = param(0.5, "s", "simulated time between MCAP chunk flushes", gt=0.0, le=1.0)
    log_every: int = param(1, "-", "log the rail states and vehicle states every N macro steps (loads, "
                           "observations, residuals and timing are logged at every step)", ge=1)
    track_dt: float = param(0.0, "s", "FE track step in coupled runs (0: [track.integration] dt)", ge=0.0)
    extract_interval: float = param(0.0, "s", "sample interval of the extracted load history, a multiple of the "
                                    "vehicle step (0: every vehicle step)", ge=0.0, le=0.01)
    duration: float = param(0.0, "s", "coupled run length (0: the vehicle's run.t_end / s_end)", ge=0.0)
    scene: bool = param(False, "-", "also write the Foxglove scene topics of cosim.scene (/tf, /scene/*, /plot/*) "
                        "into the extract and coupled logs (else: railcosim scene LOG.mcap afterwards)")
    coupling: CouplingSettings = field(default_factory=CouplingSettings,
                                       metadata={"unit": "-", "doc": "coupling scheme ([cosim.coupling])"})
    zenoh: ZenohSettings = field(default_factory=ZenohSettings,
                                 metadata={"unit": "-", "doc": "network ([cosim.zenoh])"})

    def __post_init__(self) -> None:
        if self.station_spacing > self.station_half_width:
            raise ConfigError(f"station_spacing = {self.station_spacing} m must not exceed "
                              f"station_half_width = {self.station_half_width} m.")
        if self.coupling.interface_jacobians and not self.coupling.contact_dampers:
            raise ConfigError("cosim.coupling.interface_jacobians = true needs cosim.coupling.contact_dampers = "
                              "true (the stiffness Jacobians travel with the dampers); set both or neither.")


def cosim_section_from_mapping(data: Any, base_dir: Path | None = None) -> CosimConfig:
    """Parse the ``[cosim]`` table (the hook of ``scenarios.config.SECTION_PARSERS``)."""
    return from_mapping(CosimConfig, data if data is not None else {}, "cosim")
