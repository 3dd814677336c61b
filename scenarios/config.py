"""A scenario file: one TOML document whose top-level tables belong to the packages.

| table          | owner                      | parsed by                                   |
|----------------|----------------------------|---------------------------------------------|
| ``[track]``    | track_fe                   | ``track_fe.config.track_config_from_mapping`` |
| ``[simplified]`` | track_fe (EN 1991-2 loads) | ``track_fe.analyses.simplified.SimplifiedConfig``    |
| ``[vehicle]``  | vehicle_mbs                | ``vehicle_mbs.config``                      |
| ``[cosim]``    | cosim                      | ``cosim.config``                            |
| ``[run]``      | scenarios (this module)    | :class:`RunConfig`                          |

:func:`load_scenario` checks the top-level keys strictly and parses every table it knows *before* anything runs,
so a typo anywhere in the file is an error naming the field, and nothing is written.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from railcore.strict import ConfigError, from_mapping, load_toml, param

__all__ = ["RunConfig", "Scenario", "load_scenario", "SECTION_PARSERS"]

Mode = Literal["simplified", "realistic", "coupled"]


@dataclass(frozen=True)
class RunConfig:
    """``[run]``: which of the case-study analyses ``railcosim run`` performs, and how."""

    modes: tuple[Mode, ...] = param(("simplified", "realistic", "coupled"), "-",
                                    "analyses to run: simplified (EN 1991-2 moving loads), realistic (rigid-track "
                                    "vehicle run, extracted loads on the FE track), coupled (co-simulation)")
    progress: bool = param(True, "-", "show progress bars")
    coupled_s_start: float | None = param(None, "m", "car-body centre arc length where the coupled run starts "
                                          "(default: [vehicle.run] s_start); it runs for [cosim] duration, or "
                                          "(duration 0) to the end of the vehicle run: by default the coupled run "
                                          "covers the realistic loading's whole range", ge=0.0)
    coupled_vehicle_dt: float | None = param(None, "s", "vehicle time step of the coupled run (default: "
                                             "[vehicle.solver] dt); one vehicle step per macro step with the "
                                             "interface Jacobians (0.5 ms), about 1e-4 s with the plain explicit "
                                             "exchange", gt=0.0)

    def __post_init__(self) -> None:
        if not self.modes:
            raise ConfigError("run.modes is empty: list at least one of 'simplified', 'realistic', 'coupled'.")
        if len(set(self.modes)) != len(self.modes):
            raise ConfigError(f"run.modes = {list(self.modes)} lists a mode twice. Remove the duplicate.")


def _parse_track(data: Any, path: Path) -> Any:
    from track_fe.config import track_config_from_mapping

    return track_config_from_mapping(data, "track", base_dir=path.parent)


def _parse_simplified(data: Any, path: Path) -> Any:
    from track_fe.analyses.simplified import SimplifiedConfig

    return from_mapping(SimplifiedConfig, data, "simplified")


def _parse_vehicle(data: Any, path: Path) -> Any:
    # The [vehicle] table names a vehicle file and overrides of its [run], [solver], [contact] tables; the
    # vehicle package resolves and validates it (also against the scenario's track).
    from vehicle_mbs.run import load_case

    config, _geometry = load_case(path)
    return config


def _parse_cosim(data: Any, path: Path) -> Any:
    from cosim.config import cosim_section_from_mapping

    return cosim_section_from_mapping(data, base_dir=path.parent)


def _parse_run(data: Any, path: Path) -> Any:
    return from_mapping(RunConfig, data, "run")


#: top-level table -> parser(data, scenario path). Order is the order of validation.
SECTION_PARSERS: dict[str, Callable[[Any, Path], Any]] = {
    "track": _parse_track,
    "simplified": _parse_simplified,
    "vehicle": _parse_vehicle,
    "cosim": _parse_cosim,
    "run": _parse_run,
}

_TOP_LEVEL_VALUES = {"name", "description"}


def _modes_of(doc: dict) -> tuple:
    run = doc.get("run", {})
    modes = run.get("modes", RunConfig().modes) if isinstance(run, dict) else ()
    return tuple(modes) if isinstance(modes, (list, tuple)) else ()


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file. ``sections`` maps table name -> that package's frozen config object."""

    path: Path
    name: str
    description: str
    raw: dict
    sections: dict
    sha256: str

    def section(self, name: str) -> Any:
        if name not in self.sections:
            raise ConfigError(f"{self.path}: no [{name}] table, which this analysis needs. Add it "
                              f"(see scenarios/suburban.toml).")
        return self.sections[name]

    @property
    def run(self) -> RunConfig:
        return self.sections.get("run", RunConfig())


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a whole scenario file (all tables) into a :class:`Scenario`."""
    path = Path(path)
    doc = load_toml(path)
    unknown = sorted(set(doc) - set(SECTION_PARSERS) - _TOP_LEVEL_VALUES)
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {', '.join(unknown)}; accepted: "
                          f"{', '.join(sorted(set(SECTION_PARSERS) | _TOP_LEVEL_VALUES))}.")
    for key in _TOP_LEVEL_VALUES:
        if key in doc and not isinstance(doc[key], str):
            raise ConfigError(f"{path}: {key} must be a string.")
    if "track" not in doc:
        raise ConfigError(f"{path}: no [track] table. Every scenario needs one (see scenarios/suburban.toml).")
    sections = {}
    if "realistic" in _modes_of(doc) or "coupled" in _modes_of(doc):
        doc.setdefault("vehicle", {})  # these analyses need the vehicle: validate its (default) file now
    for key, parser in SECTION_PARSERS.items():
        if key in doc:
            try:
                sections[key] = parser(doc[key], path)
            except ConfigError as exc:
                raise ConfigError(f"{path}: {exc}") from None
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return Scenario(path=path, name=doc.get("name", path.stem), description=doc.get("description", ""),
                    raw=doc, sections=sections, sha256=digest)
