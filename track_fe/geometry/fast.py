"""Single-point rail evaluation without numpy per-call overhead (the vehicle asks ~8 times per 1e-4 s step).

:func:`rail_point` computes exactly what :meth:`TrackGeometry.rail` computes (same formulas, see
:mod:`track_fe.geometry.track_geometry`), in plain Python floats on lists cached on the geometry object, and returns a
:class:`RailPoint` with unbatched arrays. Agreement with the vectorized path is tested to 1e-12.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import NamedTuple

import numpy as np

__all__ = ["RailPoint", "rail_point", "rail_rows", "s_from_rail_scalar"]


class RailPoint(NamedTuple):
    """One rail cross-section (immutable): s, s_rail (m, floats); r_head_W, r_centroid_W (3,) m; A_rail_W (3,3);
    dr_ds_W (3,) (-). The arrays are views of one 19-float buffer; copy them before modifying."""

    s: float
    s_rail: float
    r_head_W: np.ndarray
    r_centroid_W: np.ndarray
    A_rail_W: np.ndarray
    dr_ds_W: np.ndarray


def _lists(geo):
    c = geo._cache.get("fast")
    if c is None:
        P = geo.pieces
        c = {
            "node_s": geo.node_s.tolist(),
            "piece": geo.iv_piece.tolist(),
            "coef": geo.coef.transpose(0, 2, 1).reshape(len(geo.iv_piece), 18).tolist(),
            "pc": np.column_stack([P.s0, P.k0, P.k1, P.h0, P.h1, P.g0, P.g1, geo.theta0]).tolist(),
            "srail": geo.srail.tolist(),
            "srail_d": geo.srail_d.tolist(),
        }
        geo._cache["fast"] = c
    return c


def rail_point(geo, side: int, s: float, irregular: bool = True) -> RailPoint:
    """Rail ``side`` (0 left, 1 right) at the centreline arc length ``s`` (m), see TrackGeometry.rail."""
    c = geo._cache.get("fast") or _lists(geo)
    r = np.array(_row(geo, c, side, s, irregular))
    return RailPoint(s, float(r[0]), r[1:4], r[4:7], r[7:16].reshape(3, 3), r[16:19])


def rail_rows(geo, side: int, s, irregular: bool = True) -> np.ndarray:
    """(n, 19) array of rows [s_rail, r_head_W (3), r_centroid_W (3), A_rail_W (9, row-major), dr_ds_W (3)] for
    a few s (m); cheaper than the vectorized path for n <= ~8."""
    c = _lists(geo)
    return np.array([_row(geo, c, side, float(x), irregular) for x in s])


def _row(geo, c, side: int, s: float, irregular: bool) -> tuple:
    ns = c["node_s"]
    if not (ns[0] - 1e-9 <= s <= ns[-1] + 1e-9):
        raise ValueError(f"arc length {s!r} outside the track [{ns[0]:g}, {ns[-1]:g}] m")
    if side == 0:
        sigma = 1.0
    elif side == 1:
        sigma = -1.0
    else:
        raise ValueError(f"side must be 0 (left) or 1 (right), got {side!r}")
    n = len(ns) - 1
    j = bisect_right(ns, s) - 1
    j = 0 if j < 0 else (n - 1 if j >= n else j)
    s0p, k0, k1, h0, h1, g0, g1, th0 = c["pc"][c["piece"][j]]
    t = s - s0p
    kap = k0 + k1 * t
    theta = th0 + (k0 + 0.5 * k1 * t) * t
    g = g0 + g1 * t
    D = geo.D
    sphi = (h0 + h1 * t) / D
    cphi = math.sqrt(1.0 - sphi * sphi)
    psi = math.asin(sphi)
    psip = h1 / (D * cphi)
    sj, sj1 = ns[j], ns[j + 1]
    hj = sj1 - sj
    u = (s - sj) / hj
    cf = c["coef"][j]
    rc = [cf[k] + u * (cf[k + 1] + u * (cf[k + 2] + u * (cf[k + 3] + u * (cf[k + 4] + u * cf[k + 5]))))
          for k in (0, 6, 12)]
    y = sigma * 0.5 * D
    z = dy = dz = 0.0
    irr = geo.irregularities if irregular else None
    if irr is not None:
        dh, dG, A, LL, dh_ds, dG_ds, A_ds, LL_ds = irr.evaluate_scalar(s, side)
        sd = dh / D
        psi += math.asin(sd)
        psip += dh_ds / (D * math.sqrt(1.0 - sd * sd))
        y += sigma * 0.5 * dG + A
        z = LL
        dy = sigma * 0.5 * dG_ds + A_ds
        dz = LL_ds
    ct, st = math.cos(theta), math.sin(theta)
    cb = math.sqrt(1.0 - g * g)
    cp, sp = math.cos(psi), math.sin(psi)
    x0, x1, x2 = ct * cb, st * cb, g
    e0, e1, e2 = -cp * st - sp * ct * g, cp * ct - sp * st * g, sp * cb
    z0, z1, z2 = sp * st - cp * ct * g, -sp * ct - cp * st * g, cp * cb
    cent = (rc[0] + e0 * y + z0 * z, rc[1] + e1 * y + z1 * z, rc[2] + e2 * y + z2 * z)
    a = sigma * geo.inclination
    ca, sa = math.cos(a), math.sin(a)
    er0, er1, er2 = ca * e0 + sa * z0, ca * e1 + sa * z1, ca * e2 + sa * z2
    zr0, zr1, zr2 = -sa * e0 + ca * z0, -sa * e1 + ca * z1, -sa * e2 + ca * z2
    cd = geo.centroid_depth
    head = (cent[0] + cd * zr0, cent[1] + cd * zr1, cent[2] + cd * zr2)
    qy, qz = y - sa * cd, z + ca * cd
    bp = g1 / cb
    wx = g * kap + psip
    wy = -cp * bp + sp * cb * kap
    wz = sp * bp + cp * cb * kap
    q0, q1, q2 = wy * qz - wz * qy, -wx * qz + dy, wx * qy + dz
    dr = (x0 + x0 * q0 + e0 * q1 + z0 * q2, x1 + x1 * q0 + e1 * q1 + z1 * q2, x2 + x2 * q0 + e2 * q1 + z2 * q2)
    f0, f1 = c["srail"][side][j], c["srail"][side][j + 1]
    d0, d1 = c["srail_d"][side][j]
    d0 *= hj
    d1 *= hj
    u2 = u * u
    u3 = u2 * u
    s_rail = f0 * (2 * u3 - 3 * u2 + 1) + d0 * (u3 - 2 * u2 + u) + f1 * (-2 * u3 + 3 * u2) + d1 * (u3 - u2)
    return (s_rail, head[0], head[1], head[2], cent[0], cent[1], cent[2], x0, er0, zr0, x1, er1, zr1, x2, er2, zr2,
            dr[0], dr[1], dr[2])


def s_from_rail_scalar(geo, side: int, s_rail: float) -> float:
    """Centreline s (m) of rail arc length ``s_rail`` (m): bisection in the table, 4 Newton steps on the cubic."""
    c = _lists(geo)
    tab = c["srail"][side]
    if not (tab[0] - 1e-9 <= s_rail <= tab[-1] + 1e-9):
        raise ValueError(f"rail arc length {s_rail!r} outside [{tab[0]:g}, {tab[-1]:g}] m")
    n = len(tab) - 1
    j = bisect_right(tab, s_rail) - 1
    j = 0 if j < 0 else (n - 1 if j >= n else j)
    s0 = c["node_s"][j]
    h = c["node_s"][j + 1] - s0
    f0, f1 = tab[j], tab[j + 1]
    d0, d1 = c["srail_d"][side][j]
    d0 *= h
    d1 *= h
    u = min(1.0, max(0.0, (s_rail - f0) / (f1 - f0)))
    for _ in range(4):
        u2 = u * u
        u3 = u2 * u
        f = f0 * (2 * u3 - 3 * u2 + 1) + d0 * (u3 - 2 * u2 + u) + f1 * (-2 * u3 + 3 * u2) + d1 * (u3 - u2)
        df = f0 * (6 * u2 - 6 * u) + d0 * (3 * u2 - 4 * u + 1) + f1 * (-6 * u2 + 6 * u) + d1 * (3 * u2 - 2 * u)
        u -= (f - s_rail) / df
    return s0 + u * h
