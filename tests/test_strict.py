"""Strict configuration loading: every rule of the project's input policy."""

from dataclasses import dataclass
from typing import Literal

import pytest

from railcore.strict import ConfigError, from_mapping, load_toml, param, to_mapping


@dataclass(frozen=True)
class Inner:
    k: float = param(1.0, "N/m", "stiffness", ge=0.0)


@dataclass(frozen=True)
class Outer:
    length: float = param(unit="m", doc="length", gt=0.0)
    n: int = param(3, "-", "count", ge=1)
    mode: Literal["a", "b"] = param("a")
    inner: Inner = param(default_factory=Inner)
    items: tuple[Inner, ...] = param(default_factory=tuple)


def test_valid_round_trip():
    cfg = from_mapping(Outer, {"length": 2, "inner": {"k": 5.0}, "items": [{"k": 1}, {}]})
    assert cfg.length == 2.0 and isinstance(cfg.length, float)
    assert cfg.inner.k == 5.0 and len(cfg.items) == 2
    assert from_mapping(Outer, to_mapping(cfg)) == cfg


@pytest.mark.parametrize(
    "data, fragment",
    [
        ({"length": 1.0, "lenght": 2.0}, "unknown key lenght"),
        ({}, "missing required key length"),
        ({"length": float("nan")}, "length = nan"),
        ({"length": -1.0}, "must be > 0"),
        ({"length": 1.0, "n": 0}, "n = 0"),
        ({"length": 1.0, "n": 1.5}, "must be an integer"),
        ({"length": 1.0, "mode": "c"}, "mode = 'c'"),
        ({"length": 1.0, "inner": {"k": -2}}, "inner.k"),
        ({"length": 1.0, "items": [{"k": 1}, {"kk": 1}]}, "items[1].kk"),
        ({"length": "1"}, "must be a number"),
        ({"length": True}, "must be a number"),
    ],
)
def test_bad_input_names_the_field(data, fragment):
    with pytest.raises(ConfigError) as err:
        from_mapping(Outer, data)
    assert fragment in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_toml(tmp_path / "nope.toml")


def test_malformed_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("a = [1, 2\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_toml(p)


def test_read_numeric_csv_reports_file_line_and_column(tmp_path):
    from railcore.strict import read_numeric_csv

    p = tmp_path / "t.csv"
    p.write_text("# a comment\ns, a\n0, 1.5\n\n# another\n2, -3e-3\n")
    header, cols = read_numeric_csv(p, "missing", "empty")
    assert header == ["s", "a"] and cols == {"s": [0.0, 2.0], "a": [1.5, -3e-3]}
    with pytest.raises(ConfigError, match="^missing$"):
        read_numeric_csv(tmp_path / "none.csv", "missing", "empty")
    (tmp_path / "e.csv").write_text("# only comments\n")
    with pytest.raises(ConfigError, match="e.csv: empty"):
        read_numeric_csv(tmp_path / "e.csv", "missing", "empty")
    p.write_text("s,a\n# skipped\n0,1\n1\n")
    with pytest.raises(ConfigError, match=r"t.csv:4: 1 values, expected 2"):  # the file's line number
        read_numeric_csv(p, "missing", "empty")
    p.write_text("s,a\n0,1\n1,x\n")
    with pytest.raises(ConfigError, match=r"t.csv:3: column 'a' value 'x' is not a number"):
        read_numeric_csv(p, "missing", "empty")
