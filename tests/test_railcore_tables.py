"""railcore.tables: gzip CSV tables read back by numpy alike, the same bytes for the same table, plain CSV of
earlier runs found too, never written through a symbolic link (a link at the path is replaced)."""

import gzip

import numpy as np
import pytest

from railcore.safe_files import UnsafeOutputError
from railcore.tables import find_table, read_table, table_path, write_table


def test_gzip_table_round_trip_and_determinism(tmp_path):
    data = np.column_stack([np.arange(1000) * 2e-3, np.sin(np.arange(1000)) * 3.4e-4])
    p = write_table(table_path(tmp_path, "d"), ["t", "u"], data)
    assert p.name == "d.csv.gz"
    header, back = read_table(p)
    assert header == ["t", "u"]
    np.testing.assert_allclose(back, data, rtol=5e-9)  # 9 significant digits
    ref = np.genfromtxt(p, delimiter=",", names=True)  # numpy reads the .gz directly
    np.testing.assert_array_equal(ref["u"], back[:, 1])
    first = p.read_bytes()
    write_table(p, ["t", "u"], data)
    assert p.read_bytes() == first  # no time stamp in the gzip header
    plain = gzip.decompress(first).decode()
    assert plain.splitlines()[0] == "t,u" and len(first) < 0.5 * len(plain)


def test_find_table_prefers_gzip_then_plain_csv(tmp_path):
    assert find_table(tmp_path, "d") is None
    write_table(tmp_path / "d.csv", ["a"], np.ones((2, 1)))
    assert find_table(tmp_path, "d") == tmp_path / "d.csv" and read_table(tmp_path / "d.csv")[0] == ["a"]
    write_table(table_path(tmp_path, "d"), ["a"], np.ones((2, 1)))
    assert find_table(tmp_path, "d") == tmp_path / "d.csv.gz"


def test_never_through_a_link_and_shape_checked(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("keep me")
    (tmp_path / "d.csv.gz").symlink_to(victim)
    write_table(tmp_path / "d.csv.gz", ["a"], np.ones((2, 1)))  # the link is replaced, never followed
    assert victim.read_text() == "keep me" and not (tmp_path / "d.csv.gz").is_symlink()
    assert read_table(tmp_path / "d.csv.gz")[0] == ["a"]
    (tmp_path / "e.csv.gz").mkdir()
    with pytest.raises(UnsafeOutputError, match="not a regular file"):
        write_table(tmp_path / "e.csv.gz", ["a"], np.ones((2, 1)))
    with pytest.raises(ValueError, match="columns"):
        write_table(tmp_path / "f.csv.gz", ["a", "b"], np.ones((2, 3)))
