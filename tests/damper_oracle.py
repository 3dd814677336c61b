"""Shared pieces of the contact-damper and interface-stiffness tests: the short suburban track model they step and
the independent oracle of the low-rank term, assembled explicitly as a sparse matrix."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from track_fe.config import load_track_config
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model

ROOT = Path(__file__).resolve().parents[1]


def short_model(s_start: float = 300.0, s_end: float = 380.0):
    """The TrackModel of scenarios/suburban-short.toml on the centreline window [s_start, s_end] (m)."""
    cfg = load_track_config(ROOT / "scenarios" / "suburban-short.toml")
    cfg = dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=s_start, s_end=s_end))
    return build_model(build_mesh(cfg.structure, cfg.build_geometry()))


def dense_low_rank(model, d, mats) -> sp.csr_matrix:
    """``sum_i E_i W_i mats_i W_i^T E_i^T`` (n, n) of the point dampers ``d`` (``mats`` = ``d.C`` N s/m or ``d.K``
    N/m per point, (c,3,3)), scattered into the free DOFs one entry at a time: the term the Woodbury step applies
    without forming it."""
    n = model.K.shape[0]
    rows, cols, vals = [], [], []
    for i in range(d.c):
        G = d.W[i] @ mats[i] @ d.W[i].T
        ok = d.dofs[i] >= 0
        dd = d.dofs[i][ok]
        r, c_ = np.meshgrid(dd, dd, indexing="ij")
        rows.append(r.ravel()), cols.append(c_.ravel()), vals.append(G[np.ix_(ok, ok)].ravel())
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
