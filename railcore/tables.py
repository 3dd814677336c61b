"""Numeric result tables (time series) as gzip-compressed CSV: ``NAME.csv.gz``.

The time-series tables of the track runs (``displacements``, ``wheel_displacements``, ``forces``) hold tens of
thousands of rows of 9-digit numbers; gzip makes them 3.3x smaller (the demo's 15.6 MB of CSV -> 4.7 MB) and
numpy (``np.loadtxt``, ``np.genfromtxt``) and pandas (``read_csv``) read ``.csv.gz`` directly (``gunzip`` gives
the plain CSV). The gzip header carries no time stamp, so the same table gives the same bytes. Runs written
before keep their plain ``NAME.csv``: :func:`find_table` takes either.
"""

from __future__ import annotations

import gzip
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from railcore.safe_files import open_replacing

__all__ = ["TABLE_SUFFIX", "table_path", "find_table", "write_table", "read_table"]

TABLE_SUFFIX = ".csv.gz"


def table_path(folder: str | Path, stem: str) -> Path:
    """Where the table ``stem`` of ``folder`` is written: ``folder/stem.csv.gz``."""
    return Path(folder) / f"{stem}{TABLE_SUFFIX}"


def find_table(folder: str | Path, stem: str) -> Path | None:
    """The table ``stem`` in ``folder``: ``stem.csv.gz``, else a plain ``stem.csv`` (earlier runs), else None."""
    for suffix in (TABLE_SUFFIX, ".csv"):
        p = Path(folder) / f"{stem}{suffix}"
        if p.is_file():
            return p
    return None


def write_table(path: str | Path, columns: Sequence[str], data: np.ndarray, fmt: str = "%.9g") -> Path:
    """``data (rows, len(columns))`` as CSV with a header line of ``columns`` into ``path`` (gzip if it ends in
    ``.gz``), never through a symbolic link and never half-written (:func:`railcore.safe_files.replacing`)."""
    path = Path(path)
    data = np.asarray(data)
    if data.ndim != 2 or data.shape[1] != len(columns):
        raise ValueError(f"{path}: {data.shape} data for {len(columns)} columns")
    with open_replacing(path, "wb") as fh:
        if path.suffix == ".gz":
            with gzip.GzipFile(filename="", mode="wb", fileobj=fh, mtime=0) as gz:
                np.savetxt(gz, data, delimiter=",", header=",".join(columns), comments="", fmt=fmt)
        else:
            np.savetxt(fh, data, delimiter=",", header=",".join(columns), comments="", fmt=fmt)
    return path


def read_table(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(header names, data (rows, columns)) of a table :func:`write_table` wrote (``.csv`` or ``.csv.gz``)."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} columns but {len(header)} names in the header")
    return header, data
