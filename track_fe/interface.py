"""The track as the other packages see it: the one module of ``track_fe`` that ``contact`` and ``vehicle_mbs``
import (``tests/test_import_flow.py`` checks it).

They receive a :class:`TrackGeometry` at run time and call its methods (``centreline``, ``rail``, ``s_rail``,
...; see ``docs/interfaces.md``, "track_fe -> everyone"); they build one only here: from arrays
(``TrackGeometry.from_table``), from a geometry TOML (:func:`load_geometry_toml` + ``TrackGeometry.from_config``,
shipped files in :data:`DATA_DIR`) or from a scenario's ``[track]`` table (:func:`scenario_geometry`).
"""

from __future__ import annotations

from pathlib import Path

from track_fe.config import load_track_config
from track_fe.geometry.segments import parse_inclination
from track_fe.geometry.track_geometry import DATA_DIR, RailPose, TrackGeometry, load_geometry_toml
from track_fe.loads.transfer import RailLoad

__all__ = ["TrackGeometry", "RailPose", "RailLoad", "load_geometry_toml", "DATA_DIR", "parse_inclination",
           "scenario_geometry"]


def scenario_geometry(path: str | Path) -> TrackGeometry:
    """The track geometry (design plus irregularities) of the scenario TOML at ``path``; its whole ``[track]``
    table is validated (``railcore.ConfigError`` naming the field otherwise)."""
    return load_track_config(path).build_geometry()
