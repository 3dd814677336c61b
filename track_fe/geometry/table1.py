"""The paper's Table 1 (design geometry of the track centreline and both rails) at any resolution, and its CSV."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from railcore.safe_files import replacing
from railcore.strict import ConfigError

__all__ = ["table1", "write_table1_csv"]


def table1(geo, ds: float) -> dict[str, np.ndarray]:
    """The paper's Table 1 sampled every ``ds`` (m) from s_begin to s_end (end included).

    Keys: s_c (n,), r_c (n,3), xi_c, eta_c, zeta_c (n,3); for r in (lr, rr): s_r (n,), r_r (n,3) rail
    centroid axis, r_head_r (n,3), xi_r, eta_r, zeta_r (n,3) (design, no irregularities); kappa, cross_level,
    grade (n,).
    """
    if not (isinstance(ds, (int, float)) and math.isfinite(ds) and ds > 0):
        raise ConfigError(f"table ds = {ds!r} m must be a positive number.")
    n = max(1, int(math.ceil(geo.length / ds - 1e-9)))
    s = np.minimum(geo.s_begin + ds * np.arange(n + 1), geo.s_end)
    s = np.unique(s)
    r_c, A = geo.centreline(s)
    out = {"s_c": s, "r_c": r_c, "xi_c": A[:, :, 0], "eta_c": A[:, :, 1], "zeta_c": A[:, :, 2]}
    for side, tag in ((0, "lr"), (1, "rr")):
        rp = geo.rail(side, s, irregular=False)
        out[f"s_{tag}"] = rp.s_rail
        out[f"r_{tag}"] = rp.r_centroid_W
        out[f"r_head_{tag}"] = rp.r_head_W
        for k, name in enumerate(("xi", "eta", "zeta")):
            out[f"{name}_{tag}"] = rp.A_rail_W[:, :, k]
    out["kappa"], out["cross_level"], out["grade"] = geo.kappa(s), geo.cross_level(s), geo.grade(s)
    return out


def write_table1_csv(geo, path: str | Path, ds: float = 1.0) -> Path:
    """Write :func:`table1` as CSV (vectors as _x, _y, _z columns, SI units). Returns the path."""
    t = table1(geo, ds)
    cols, data = [], []
    for k, v in t.items():
        if v.ndim == 1:
            cols.append(k)
            data.append(v)
        else:
            for i, ax in enumerate("xyz"):
                cols.append(f"{k}_{ax}")
                data.append(v[:, i])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:  # never through a symbolic link, never half-written
        np.savetxt(tmp, np.column_stack(data), delimiter=",", header=",".join(cols), comments="", fmt="%.15g")
    return path
