"""The ``[track]`` table of a scenario file as one typed, strict :class:`TrackConfig`.

It assembles the tables of the rooms: ``[track.geometry]`` (:class:`track_fe.geometry.segments.GeometryConfig`,
with ``include`` of a shipped or a relative geometry file), the structure (the other keys of ``[track]``:
:class:`track_fe.mesh.structure.TrackStructure`, whose docstring lists the defaults and decisions),
``[track.irregularities]`` (:class:`track_fe.geometry.irregularities.IrregularityConfig`) and
``[track.integration]`` (:class:`track_fe.dynamics.integration.IntegrationConfig`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from railcore.strict import ConfigError, from_mapping, load_toml
from track_fe.dynamics.integration import IntegrationConfig
from track_fe.geometry.irregularities import irregularity_config, with_irregularities
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry
from track_fe.mesh.structure import TrackStructure

__all__ = ["TrackConfig", "load_track_config", "track_config_from_mapping", "geometry_config_from_mapping"]


@dataclass(frozen=True)
class TrackConfig:
    """The whole ``[track]`` table: the design geometry (``track_fe.geometry.segments.GeometryConfig``), the
    structure, the optional ``[track.irregularities]`` (``track_fe.geometry.irregularities.IrregularityConfig`` or
    None) and the time integration ``[track.integration]`` (``track_fe.dynamics.integration.IntegrationConfig``)."""

    geometry: Any
    structure: TrackStructure
    irregularities: Any = None
    integration: Any = None

    def build_geometry(self):
        """The tabulated ``TrackGeometry`` of this configuration, carrying its irregularities (if any)."""
        geo = TrackGeometry.from_config(self.geometry)
        if self.irregularities is not None:
            geo = with_irregularities(geo, self.irregularities)
        return geo


def geometry_config_from_mapping(data: Any, where: str = "track.geometry", base_dir: Path | None = None):
    """Strictly build the ``GeometryConfig`` from ``[track.geometry]``.

    ``include = "suburban"`` (a shipped ``track_fe/geometry/data/geometry_<name>.toml``) or
    ``include = "path.toml"`` (relative to the scenario file) loads a base geometry; the other keys of the
    table override its fields (e.g. the window ``s_start``/``s_end``). Without ``include`` the table holds the
    geometry itself.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"[{where}] must be a table.")
    data = dict(data)
    base_dir = Path.cwd() if base_dir is None else Path(base_dir)
    inc = data.pop("include", None)
    if inc is not None:
        if not isinstance(inc, str):
            raise ConfigError(f"{where}.include must be a string (a shipped name like \"suburban\" or a path).")
        shipped = DATA_DIR / f"geometry_{inc}.toml"
        path = shipped if shipped.is_file() else (base_dir / inc)
        if not path.is_file():
            names = sorted(p.stem.removeprefix("geometry_") for p in DATA_DIR.glob("geometry_*.toml"))
            raise ConfigError(f"{where}.include = {inc!r}: neither a shipped geometry ({', '.join(names)}) "
                              f"nor a file {path}. Fix the name or path.")
        base = load_toml(path)
        if isinstance(base.get("table"), str) and not Path(base["table"]).is_absolute():
            base["table"] = str(path.parent / base["table"])
        base.update(data)
        data = base
    elif isinstance(data.get("table"), str) and not Path(data["table"]).is_absolute():
        data["table"] = str(base_dir / data["table"])
    return from_mapping(GeometryConfig, data, where)


def track_config_from_mapping(data: dict, where: str = "track", base_dir: Path | None = None) -> TrackConfig:
    """Strictly build a :class:`TrackConfig` from the ``[track]`` mapping (with its ``geometry`` sub-table)."""
    if not isinstance(data, dict):
        raise ConfigError(f"[{where}] must be a table.")
    data = dict(data)
    if "geometry" not in data:
        raise ConfigError(f"missing table [{where}.geometry] (the design geometry). Add it to the file.")
    geo_data = data.pop("geometry")
    irr_data = data.pop("irregularities", None)
    int_data = data.pop("integration", {})
    structure = from_mapping(TrackStructure, data, where)
    geometry = geometry_config_from_mapping(geo_data, f"{where}.geometry", base_dir=base_dir)
    irregularities = None
    if irr_data is not None:
        irregularities = irregularity_config(irr_data, f"{where}.irregularities", base_dir=base_dir)
    integration = from_mapping(IntegrationConfig, int_data, f"{where}.integration")
    return TrackConfig(geometry=geometry, structure=structure, irregularities=irregularities,
                       integration=integration)


def load_track_config(path: str | Path) -> TrackConfig:
    """Read only the ``[track]`` table of a scenario file (other top-level tables belong to other packages)."""
    path = Path(path)
    doc = load_toml(path)
    if "track" not in doc:
        raise ConfigError(f"{path}: no [track] table. Add one (see scenarios/suburban.toml).")
    try:
        return track_config_from_mapping(doc["track"], "track", base_dir=path.parent)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None

