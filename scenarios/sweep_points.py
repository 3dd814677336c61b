"""One point of a sweep (:mod:`scenarios.sweep_config`) as a scenario document: dotted-key overrides
(:func:`set_dotted`), the scenario's file names made absolute (:func:`absolute_paths`), its TOML text
(:func:`point_toml`), its identity hash (:func:`point_hash`) and its validation as a whole scenario
(:func:`validate_point`)."""

from __future__ import annotations

import hashlib
import json
import tempfile
from pathlib import Path
from typing import Any

from railcore.strict import ConfigError

__all__ = ["absolute_paths", "point_hash", "point_toml", "set_dotted", "validate_point"]


def set_dotted(doc: dict, key: str, value: Any, where: str) -> None:
    """Set ``doc[a][b][c] = value`` for ``key = "a.b.c"``, creating missing tables; a value on the way is an
    error (the path would go through it)."""
    parts = key.split(".")
    node = doc
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ConfigError(f"{where}: bad dotted path {key!r}: {'.'.join(parts[:i + 1])} is a value, not a "
                              f"table, so it has no key {parts[i + 1]!r}.")
        node = nxt
    if isinstance(node.get(parts[-1]), dict):
        raise ConfigError(f"{where}: bad dotted path {key!r} names a table; name one of its keys "
                          f"({', '.join(sorted(node[parts[-1]]))}).")
    node[parts[-1]] = value


def absolute_paths(doc: dict, base_dir: Path) -> list[Path]:
    """Make the file names of a scenario absolute (it is rewritten elsewhere) and return the files it names."""
    from track_fe.geometry.track_geometry import DATA_DIR as TRACK_DATA
    from vehicle_mbs.config import DATA_DIR as VEHICLE_DATA

    files: list[Path] = []
    track = doc.get("track") if isinstance(doc.get("track"), dict) else {}
    geo = track.get("geometry") if isinstance(track.get("geometry"), dict) else {}
    inc = geo.get("include")
    if isinstance(inc, str):
        shipped = TRACK_DATA / f"geometry_{inc}.toml"
        if shipped.is_file():
            files.append(shipped)
        elif not Path(inc).is_absolute():
            geo["include"] = str((base_dir / inc).resolve())
            files.append(Path(geo["include"]))
    for tbl, name in ((geo, "table"), (track.get("irregularities"), "file")):
        if isinstance(tbl, dict) and isinstance(tbl.get(name), str):
            if not Path(tbl[name]).is_absolute():
                tbl[name] = str((base_dir / tbl[name]).resolve())
            files.append(Path(tbl[name]))
    veh = doc.get("vehicle")
    if isinstance(veh, dict):
        vfile = veh.get("file", "manchester_passenger_iberian")
        if isinstance(vfile, str):
            p = Path(vfile)
            if not p.is_absolute() and (base_dir / p).is_file():
                veh["file"] = str((base_dir / p).resolve())
                files.append(Path(veh["file"]))
            elif (VEHICLE_DATA / f"{vfile}.toml").is_file():
                files.append(VEHICLE_DATA / f"{vfile}.toml")
            elif p.is_file():
                files.append(p)
    return files


def point_toml(doc: dict) -> str:
    """The scenario document ``doc`` as TOML text (what a point's run directory records)."""
    import tomli_w

    return tomli_w.dumps(doc)


def point_hash(doc: dict, files: list[Path], analyses: tuple[str, ...]) -> str:
    """SHA-256 (hex) of the scenario ``doc``, the analyses and the bytes of the ``files`` it names: a point's
    identity (a sweep resumes the points whose hash it has already run)."""
    h = hashlib.sha256()
    h.update(json.dumps({"doc": doc, "analyses": sorted(analyses)}, sort_keys=True, default=str).encode())
    for f in sorted(set(files)):
        if f.is_file():
            h.update(str(f).encode())
            h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def validate_point(doc: dict, analyses: tuple[str, ...], where: str) -> None:
    """Build the point's scenario (and its vehicle case for the ``vehicle`` analysis) as a run would: a
    ConfigError names the field, prefixed by ``where``."""
    from scenarios.config import load_scenario

    with tempfile.TemporaryDirectory(prefix="railcosim-sweep-") as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(point_toml(doc))
        try:
            load_scenario(path)
            if "vehicle" in analyses:
                from vehicle_mbs.run import load_case

                load_case(path)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {str(exc).replace(str(path) + ': ', '')}") from None
