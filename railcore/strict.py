"""Strict, typed configuration: TOML tables -> frozen dataclasses.

Every scenario, vehicle and track parameter file of railcosim is loaded through :func:`from_mapping`.
It enforces the project rules for user input:

* an unknown key is an error that names the key, the table it sits in and the accepted keys;
* a missing required key, a wrong type, a NaN or infinity, or a value outside the range declared in the
  field's metadata is an error that names the field (dotted path), its unit and how to fix it;
* nothing is ever checked with ``assert``; every failure is a :class:`ConfigError` raised *before* any
  model is built or any file is written.

Declare fields with :func:`param`::

    @dataclass(frozen=True)
    class PadProperties:
        k_vertical: float = param(2.5e8, "N/m", "vertical stiffness", ge=0.0)

Nested dataclasses, ``tuple[Dataclass, ...]`` (TOML arrays of tables), ``tuple[float, ...]``,
``Literal[...]`` choices, ``X | None`` optionals and plain ``float/int/bool/str`` are supported.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import MISSING, field
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

T = TypeVar("T")

__all__ = ["ConfigError", "param", "from_mapping", "load_toml", "to_mapping", "check_finite_array",
           "read_numeric_csv"]


class ConfigError(ValueError):
    """A user-input error. The message names the file (if any), the field and the fix."""


def param(
    default: Any = MISSING,
    unit: str = "-",
    doc: str = "",
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    default_factory: Any = MISSING,
) -> Any:
    """A dataclass field with a unit, a description and an allowed range (checked on load)."""
    meta = {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    parts = []
    for key, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if meta.get(key) is not None:
            parts.append(f"{sym} {meta[key]:g}")
    return " and ".join(parts)


def _check_range(value: float, meta: Mapping[str, Any], where: str) -> None:
    unit = meta.get("unit", "-")
    bad = (
        (meta.get("gt") is not None and not value > meta["gt"])
        or (meta.get("ge") is not None and not value >= meta["ge"])
        or (meta.get("lt") is not None and not value < meta["lt"])
        or (meta.get("le") is not None and not value <= meta["le"])
    )
    if bad:
        raise ConfigError(
            f"{where} = {value!r} [{unit}] is out of range: it must be {_range_text(meta)}. "
            f"Fix the value of '{where}'."
        )


def _convert(value: Any, tp: Any, where: str, meta: Mapping[str, Any]) -> Any:
    origin = get_origin(tp)
    unit = meta.get("unit", "-")
    # Optional / union
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, where, meta)
            except ConfigError as exc:  # try the next alternative
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{where}: invalid value {value!r}")
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(
                f"{where} = {value!r} is not one of {', '.join(repr(c) for c in choices)}. Pick one of them."
            )
        return value
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where} must be a table (TOML [section] or inline {{...}}), got {value!r}.")
        return from_mapping(tp, value, where)
    if origin in (tuple, list):
        args = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where} must be an array, got {type(value).__name__} {value!r}.")
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]", meta) for i, v in enumerate(value))
        if origin is tuple and args:
            if len(value) != len(args):
                raise ConfigError(f"{where} must have exactly {len(args)} entries, got {len(value)}.")
            return tuple(_convert(v, a, f"{where}[{i}]", meta) for i, (v, a) in enumerate(zip(value, args)))
        inner = args[0] if args else Any
        return tuple(_convert(v, inner, f"{where}[{i}]", meta) for i, v in enumerate(value))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}.")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer [{unit}], got {value!r}.")
        _check_range(float(value), meta, where)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number [{unit}], got {type(value).__name__} {value!r}.")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where} = {value!r} [{unit}] must be a finite number (no NaN or infinity).")
        _check_range(value, meta, where)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}.")
        return value
    if tp is Path:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a file path string, got {value!r}.")
        return Path(value)
    if tp is Any:
        return value
    raise ConfigError(f"{where}: unsupported field type {tp!r} (a railcosim bug, please report).")


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """Build dataclass ``cls`` from ``data``, strictly. ``where`` is the dotted path used in messages."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or cls.__name__} must be a table, got {data!r}.")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    prefix = f"{where}." if where else ""
    if unknown:
        raise ConfigError(
            f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(prefix + k for k in unknown)}; "
            f"accepted keys in [{where or cls.__name__}]: {', '.join(sorted(fields))}. Remove or rename it."
        )
    kwargs = {}
    for name, f in fields.items():
        path = prefix + name
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], path, f.metadata)
        elif f.default is MISSING and f.default_factory is MISSING:
            unit = f.metadata.get("unit", "-")
            doc = f.metadata.get("doc", "")
            raise ConfigError(f"missing required key {path} [{unit}] ({doc}). Add it to the file.")
    try:
        obj = cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from None
    return obj


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a missing or malformed file is a :class:`ConfigError` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found. Check the path (relative paths are resolved from {Path.cwd()}).")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def to_mapping(obj: Any) -> Any:
    """Inverse of :func:`from_mapping` (for metadata records and round trips): dataclass -> plain dict."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def check_finite_array(arr: Any, where: str, unit: str = "-") -> None:
    """Raise :class:`ConfigError` if a user-supplied array contains NaN or infinity."""
    import numpy as np

    a = np.asarray(arr, dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        idx = int(np.flatnonzero(bad.ravel())[0])
        raise ConfigError(f"{where}[{idx}] = {a.ravel()[idx]!r} [{unit}] must be a finite number (no NaN or infinity).")


def read_numeric_csv(path: str | Path, missing: str, empty: str) -> tuple[list[str], dict[str, list[float]]]:
    """Header and columns (lists of floats, by header name) of a CSV table of numbers with one header row; blank
    rows and rows starting with ``#`` are comments. ``missing``/``empty``: the messages for a missing file and a
    file without rows. Raises ConfigError naming the file, line and column of a short row or a non-number; the
    caller checks the header (names) and the values."""
    import csv

    path = Path(path)
    if not path.is_file():
        raise ConfigError(missing)
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        # (file line number, row): the errors name the line as an editor shows it
        rows = [(reader.line_num, r) for r in reader if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ConfigError(f"{path}: {empty}")
    header = [c.strip() for c in rows[0][1]]
    cols: dict[str, list[float]] = {c: [] for c in header}
    for lineno, row in rows[1:]:
        if len(row) != len(header):
            raise ConfigError(f"{path}:{lineno}: {len(row)} values, expected {len(header)}.")
        for c, v in zip(header, row):
            try:
                cols[c].append(float(v))
            except ValueError:
                raise ConfigError(f"{path}:{lineno}: column {c!r} value {v!r} is not a number.") from None
    return header, cols
