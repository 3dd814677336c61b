"""Track design geometry (paper section 2.1, Table 1, Figures 1-3) and the rails placed on it (equation 11).

Input: :class:`track_fe.geometry.segments.GeometryConfig` (TOML field names: ``gauge``, ``inclination``,
``gauge_point_offset`` (optional), ``centroid_depth``, ``segments`` = [[segments]] tables with ``kind``, ``length``,
``radius``, ``direction``, ``cant``, ``grade``, ``start``; or ``table`` (CSV s, curvature, cross_level, grade);
``s_start``, ``s_end``, ``origin``, ``heading``, ``table_ds``). Shipped data:
``track_fe/geometry/data/geometry_suburban.toml`` (paper Figure 9) and
``track_fe/geometry/data/geometry_sharp_curves.toml`` (Figure 6), see :func:`load_geometry_toml`.

Model (conventions of docs/interfaces.md):

* kappa(s), h(s), g(s) piecewise linear (:class:`track_fe.geometry.segments.Pieces`); heading theta' = kappa, so theta
  is piecewise quadratic and evaluated exactly; pitch beta = asin(g) (s is the 3D arc length, dz/ds = g).
* Track frame  A_T = Rz(theta) Ry(-beta) Rx(phi),  phi = asin(h / D)  (columns xi_c, eta_c, zeta_c), exact.
* Centreline r_c(s) = origin + int xi_c ds: 8-point Gauss-Legendre per table interval (<= ``table_ds``, interval
  ends at every piece boundary) and a quintic Hermite interpolant (r, r' = xi_c, r'' = d xi_c/ds exact) between
  them, error < 1e-9 m at 1 m spacing (tests/test_track_fe_geometry_accuracy.py).
  r_c is the midpoint of the two rail centroid axes, the reference point of equation 11.
* Rail ``side`` (0 left, sigma = +1; 1 right, sigma = -1): centroid r_c + A_T (0, sigma D/2, 0); rail frame
  A_R = A_T Rx(sigma alpha) (top turned to the track centre, alpha = atan(inclination)); head (profile origin)
  = centroid + A_R (0, 0, centroid_depth).
  D = G + 2 (gauge_point_offset + centroid_depth sin alpha)  (:func:`rail_distance_D`): the gauge G runs between
  the EN 13848-1 gauge points, 14 mm below the top of the laid (inclined) rails, horizontally in the track plane
  (:class:`track_fe.geometry.rail_section.GaugePoint`; UIC60 computed from its profile file at the inclination).
* Rail arc length s_rail along the centroid axis (the FE rail beam axis), integrated from the line's start
  (global even in a window) with the closed-form speed |d r_centroid/ds|, cubic Hermite between samples.
* h is the height difference of the rail centroid axes (D sin phi); the crowns differ by
  D sin phi - 2 centroid_depth sin(phi) sin(alpha) cos(beta) (0.5 mm less than h for 100 mm at 1:20).
* Irregularities by equation 11:  r = r_c + A_T Rx(dphi) (0, sigma (D/2 + dG/2) + A_side, LL_side),
  dphi = asin(dh/D), the rail frame also rolled by dphi; zero irregularity gives the design rails exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from railcore.strict import ConfigError, from_mapping
from track_fe.geometry.fast import rail_point, rail_rows, s_from_rail_scalar
from track_fe.geometry.kernels import _GL_W, _GL_X, _frame, _hermite5, _omega
from track_fe.geometry.rail_section import GaugePoint
from track_fe.geometry.segments import (
    GeometryConfig,
    Pieces,
    load_geometry_toml,
    pieces_from_segments,
    pieces_from_table,
    rail_distance_D,
    read_geometry_csv,
    validate_table,
)
from track_fe.geometry.table1 import table1, write_table1_csv

__all__ = ["TrackGeometry", "RailPose", "load_geometry_toml", "DATA_DIR"]  # load_geometry_toml: from .segments

DATA_DIR = Path(__file__).with_name("data")

#: batches up to this size use the plain-float path of track_fe.geometry.fast
_SMALL_BATCH = 12


@dataclass(frozen=True, eq=False)
class RailPose:
    """Pose of a rail cross-section at centreline arc lengths ``s`` (n,) (m).

    s_rail (n,) m: arc length along the rail's centroid axis; r_head_W (n,3) m: profile origin (crown);
    r_centroid_W (n,3) m: rail beam axis; A_rail_W (n,3,3): rail frame -> world (columns xi_r, eta_r, zeta_r);
    dr_ds_W (n,3) (-): d r_head_W / ds (w.r.t. the centreline s).
    """

    s: np.ndarray
    s_rail: np.ndarray
    r_head_W: np.ndarray
    r_centroid_W: np.ndarray
    A_rail_W: np.ndarray
    dr_ds_W: np.ndarray


@dataclass(frozen=True, eq=False)
class TrackGeometry:
    """Tabulated design geometry of one track (see the module docstring). Build with :meth:`from_config`.

    Scalars: gauge G (m), D (m) between rail centroid axes, inclination alpha (rad), centroid_depth (m),
    gauge_point (:class:`track_fe.geometry.rail_section.GaugePoint`: the EN gauge point of the laid rails, offset/height
    in m from the crown in track-aligned axes, with its source), s_begin/s_end (m, global arc lengths of the covered
    range). Arrays: the pieces (design functions), the table nodes ``node_s`` (N+1,), per-interval piece index and
    quintic coefficients ``coef`` (N,6,3) of r_c, and per side the rail arc length at the nodes with one-sided
    derivatives.
    """

    gauge: float
    D: float
    inclination: float
    centroid_depth: float
    gauge_point: GaugePoint
    s_begin: float
    s_end: float
    heading0: float
    pieces: Pieces
    theta0: np.ndarray          # heading at each piece start (rad), (m,)
    node_s: np.ndarray          # (N+1,)
    iv_piece: np.ndarray        # (N,) int
    coef: np.ndarray            # (N,6,3)
    srail: np.ndarray           # (2, N+1) m
    srail_d: np.ndarray         # (2, N, 2) d s_rail / ds at interval start/end (one-sided)
    irregularities: Any = None  # track_fe.geometry.irregularities.Irregularities or None
    _cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(cls, cfg: GeometryConfig, irregularities: Any = None) -> TrackGeometry:
        """Build from a validated :class:`GeometryConfig` (raises ConfigError on inconsistent input)."""
        if cfg.table is not None:
            t = read_geometry_csv(cfg.table)
            return cls.from_table(t["s"], t["curvature"], t["cross_level"], t["grade"], cfg=cfg,
                                  irregularities=irregularities)
        return cls._build(pieces_from_segments(cfg.segments), cfg, irregularities)

    @classmethod
    def from_table(cls, s, curvature, cross_level, grade, cfg: GeometryConfig | None = None,
                   irregularities: Any = None, **overrides) -> TrackGeometry:
        """Build from arrays (n,) of s (m), curvature (1/m), cross_level (m), grade (-), linear between rows.

        ``cfg`` supplies gauge, inclination, rail section and window (its segments/table are ignored);
        ``overrides`` are GeometryConfig field values (e.g. gauge=1.668, inclination="1/20").
        """
        t = {"s": np.asarray(s, float), "curvature": np.asarray(curvature, float),
             "cross_level": np.asarray(cross_level, float), "grade": np.asarray(grade, float)}
        shapes = {k: v.shape for k, v in t.items()}
        if len(set(shapes.values())) != 1 or t["s"].ndim != 1:
            raise ConfigError(f"design table columns must be 1-D arrays of equal length, got {shapes}.")
        base = {} if cfg is None else {k: getattr(cfg, k) for k in (
            "gauge", "inclination", "gauge_point_offset", "centroid_depth", "s_start", "s_end", "origin",
            "heading", "table_ds")}
        base.update(overrides)
        base["segments"] = ()
        base["table"] = Path("<array>")
        cfg2 = from_mapping(GeometryConfig, {k: (str(v) if isinstance(v, Path) else v) for k, v in base.items()
                                             if v is not None})
        validate_table(t, "design table", gauge=cfg2.gauge)
        return cls._build(pieces_from_table(t), cfg2, irregularities)

    @classmethod
    def _build(cls, P: Pieces, cfg: GeometryConfig, irregularities: Any) -> TrackGeometry:
        alpha = math.atan(cfg.inclination_ratio)
        gp = cfg.gauge_point
        D = rail_distance_D(cfg.gauge, alpha, gp.offset, cfg.centroid_depth)
        hmax = float(np.max(np.abs(np.concatenate([P.h0, P.h0 + P.h1 * (P.s1 - P.s0)]))))
        if not hmax < cfg.gauge:
            raise ConfigError(f"cross-level {hmax:g} m is not smaller than the gauge {cfg.gauge:g} m.")
        kmax = float(np.max(np.abs(np.concatenate([P.k0, P.k0 + P.k1 * (P.s1 - P.s0)]))))
        if not kmax * D < 1.0:
            raise ConfigError(f"curvature {kmax:g} 1/m (radius {1 / kmax:g} m) is too sharp: the radius must exceed "
                              f"the rail distance D = {D:g} m, or the inner rail folds. Fix the radius/curvature.")
        line0, line1 = float(P.s0[0]), float(P.s1[-1])
        sa = line0 if cfg.s_start is None else cfg.s_start
        sb = line1 if cfg.s_end is None else cfg.s_end
        if not (line0 <= sa < sb <= line1 + 1e-9):
            raise ConfigError(f"window s_start = {sa:g} m, s_end = {sb:g} m must lie inside the line "
                              f"[{line0:g}, {line1:g}] m with s_start < s_end.")
        sb = min(sb, line1)
        L = P.s1 - P.s0
        theta0 = cfg.heading + np.concatenate([[0.0], np.cumsum(P.k0 * L + 0.5 * P.k1 * L * L)])[:-1]
        # table nodes: every piece split into intervals <= table_ds, plus the window ends
        nodes = [P.s0[0]]
        for a, b in zip(P.s0, P.s1):
            n = max(1, int(math.ceil((b - a) / cfg.table_ds - 1e-9)))
            nodes.extend(a + (b - a) * np.arange(1, n + 1) / n)
        nodes = np.unique(np.concatenate([nodes, [sa, sb]]))
        nodes = nodes[np.concatenate([[True], np.diff(nodes) > 1e-9])]
        mid = 0.5 * (nodes[:-1] + nodes[1:])
        ivp = np.clip(np.searchsorted(P.s0, mid, "right") - 1, 0, len(L) - 1)
        geo = cls(gauge=cfg.gauge, D=D, inclination=alpha, centroid_depth=cfg.centroid_depth,
                  gauge_point=gp, s_begin=float(sa), s_end=float(sb),
                  heading0=cfg.heading, pieces=P, theta0=theta0, node_s=nodes, iv_piece=ivp,
                  coef=np.zeros((len(mid), 6, 3)), srail=np.zeros((2, len(nodes))),
                  srail_d=np.zeros((2, len(mid), 2)), irregularities=irregularities)
        geo._integrate(np.asarray(cfg.origin, float))
        return geo._restrict(sa, sb)

    def _design(self, s, p):
        """Design functions at s (n,) on pieces p (n,): theta, kappa, g, g', phi, phi'."""
        P = self.pieces
        t = s - P.s0[p]
        kap = P.k0[p] + P.k1[p] * t
        theta = self.theta0[p] + (P.k0[p] + 0.5 * P.k1[p] * t) * t
        g = P.g0[p] + P.g1[p] * t
        sphi = (P.h0[p] + P.h1[p] * t) / self.D
        cphi = np.sqrt(1.0 - sphi * sphi)
        return theta, kap, g, P.g1[p], np.arcsin(sphi), P.h1[p] / (self.D * cphi)

    def _xi_and_dxi(self, s, p):
        theta, kap, g, gp, _, _ = self._design(s, p)
        A0 = _frame(theta, g, np.zeros_like(theta))
        cb = np.sqrt(1.0 - g * g)
        dxi = (cb * kap)[:, None] * A0[:, :, 1] + (gp / cb)[:, None] * A0[:, :, 2]
        return A0[:, :, 0], dxi

    def _rail_speed(self, s, p, sigma):
        theta, kap, g, gp, phi, phip = self._design(s, p)
        wx, _, wz = _omega(kap, g, gp, phi, phip)
        y = sigma * 0.5 * self.D
        return np.sqrt((1.0 - wz * y) ** 2 + (wx * y) ** 2)

    def _integrate(self, origin):
        s0, s1 = self.node_s[:-1], self.node_s[1:]
        h = s1 - s0
        n = len(h)
        sq = (s0[:, None] + h[:, None] * _GL_X[None, :]).ravel()
        pq = np.repeat(self.iv_piece, len(_GL_X))
        xi_q, _ = self._xi_and_dxi(sq, pq)
        dr = (xi_q.reshape(n, -1, 3) * _GL_W[None, :, None]).sum(axis=1) * h[:, None]
        r = origin + np.concatenate([np.zeros((1, 3)), np.cumsum(dr, axis=0)])
        xa, dxa = self._xi_and_dxi(s0, self.iv_piece)
        xb, dxb = self._xi_and_dxi(s1, self.iv_piece)
        self.coef[...] = _hermite5(r[:-1], xa, dxa, r[1:], xb, dxb, h)
        for side, sigma in ((0, 1.0), (1, -1.0)):
            v = self._rail_speed(sq, pq, sigma).reshape(n, -1)
            ds_r = (v * _GL_W[None, :]).sum(axis=1) * h
            self.srail[side] = np.concatenate([[0.0], np.cumsum(ds_r)]) + self.node_s[0]
            self.srail_d[side, :, 0] = self._rail_speed(s0, self.iv_piece, sigma)
            self.srail_d[side, :, 1] = self._rail_speed(s1, self.iv_piece, sigma)

    def _restrict(self, sa, sb):
        i0 = int(np.searchsorted(self.node_s, sa - 1e-9))
        i1 = int(np.searchsorted(self.node_s, sb + 1e-9)) - 1
        if i0 == 0 and i1 == len(self.node_s) - 1:
            return self
        return replace(self, node_s=self.node_s[i0:i1 + 1].copy(), iv_piece=self.iv_piece[i0:i1].copy(),
                       coef=self.coef[i0:i1].copy(), srail=self.srail[:, i0:i1 + 1].copy(),
                       srail_d=self.srail_d[:, i0:i1].copy(), _cache={})

    def __repr__(self) -> str:
        return (f"TrackGeometry(s {self.s_begin:g}..{self.s_end:g} m, gauge {self.gauge:g} m, D {self.D:.5f} m, "
                f"inclination {self.inclination:.5f} rad, {len(self.pieces.s0)} pieces, "
                f"{len(self.iv_piece)} intervals, irregularities {'yes' if self.irregularities else 'no'})")

    def with_irregularities(self, irregularities: Any) -> TrackGeometry:
        """A copy carrying ``irregularities`` (:class:`track_fe.geometry.irregularities.Irregularities` or None)."""
        return replace(self, irregularities=irregularities, _cache={})

    # ------------------------------------------------------------------ evaluation
    @property
    def length(self) -> float:
        """Length of the covered centreline (m)."""
        return self.s_end - self.s_begin

    def _locate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            s = s.ravel()
        lo, hi = self.node_s[0], self.node_s[-1]
        if s.size:
            mn, mx = s.min(), s.max()
            if not (mn >= lo - 1e-9 and mx <= hi + 1e-9):  # also catches NaN
                raise ValueError(f"arc length outside the track [{lo:g}, {hi:g}] m: min {mn:g}, max {mx:g}")
        # searching the interior nodes gives the interval index in [0, N-1] without clipping
        j = np.searchsorted(self.node_s[1:-1], s, "right")
        return s, j, self.iv_piece[j]

    def _position(self, s, j):
        h = self.node_s[j + 1] - self.node_s[j]
        u = ((s - self.node_s[j]) / h)[:, None]
        c = self.coef[j]
        return c[:, 0] + u * (c[:, 1] + u * (c[:, 2] + u * (c[:, 3] + u * (c[:, 4] + u * c[:, 5]))))

    def kappa(self, s) -> np.ndarray:
        """Signed curvature (1/m), positive to the left, (n,)."""
        s, j, p = self._locate(s)
        return self.pieces.k0[p] + self.pieces.k1[p] * (s - self.pieces.s0[p])

    def cross_level(self, s) -> np.ndarray:
        """Signed cross-level h (m), left rail over right rail, (n,)."""
        s, j, p = self._locate(s)
        return self.pieces.h0[p] + self.pieces.h1[p] * (s - self.pieces.s0[p])

    def grade(self, s) -> np.ndarray:
        """Grade dz/ds (-), (n,)."""
        s, j, p = self._locate(s)
        return self.pieces.g0[p] + self.pieces.g1[p] * (s - self.pieces.s0[p])

    def heading(self, s) -> np.ndarray:
        """Heading theta (rad) of the centreline tangent from the world x axis, (n,)."""
        s, j, p = self._locate(s)
        return self._design(s, p)[0]

    def centreline(self, s):
        """(r_c_W (n,3) m, A_track_W (n,3,3)): midpoint of the rail centroid axes and the track frame."""
        s, j, p = self._locate(s)
        theta, _, g, _, phi, _ = self._design(s, p)
        return self._position(s, j), _frame(theta, g, phi)

    def rail(self, side: int, s, *, irregular: bool = True) -> RailPose:
        """Rail ``side`` (0 left, 1 right) at centreline arc lengths ``s`` (float or (n,), m).

        Design: centroid = r_c + A_T (0, sigma D/2, 0). With irregularities (equation 11):
        centroid = r_c + A_T Rx(dphi) (0, sigma (D/2 + dG/2) + A_side, LL_side), dphi = asin(dh/D).
        Frame A_rail = A_T Rx(dphi) Rx(sigma alpha); head = centroid + A_rail (0, 0, centroid_depth).
        """
        if side not in (0, 1):
            raise ValueError(f"side must be 0 (left) or 1 (right), got {side!r}")
        if np.ndim(s) == 0 or len(s) <= _SMALL_BATCH:
            # a few points: the plain-float path (same formulas) beats ~60 small numpy operations
            s = np.atleast_1d(np.asarray(s, dtype=float))
            if s.size:
                R = rail_rows(self, side, s, irregular)
                return RailPose(s=s, s_rail=R[:, 0], r_head_W=R[:, 1:4], r_centroid_W=R[:, 4:7],
                                A_rail_W=R[:, 7:16].reshape(-1, 3, 3), dr_ds_W=R[:, 16:19])
        return self.rail_vectorized(side, s, irregular=irregular)

    def rail_vectorized(self, side: int, s, *, irregular: bool = True) -> RailPose:
        """:meth:`rail` always through numpy (what :meth:`rail` uses for more than 12 points)."""
        if side not in (0, 1):
            raise ValueError(f"side must be 0 (left) or 1 (right), got {side!r}")
        sigma = 1.0 if side == 0 else -1.0
        s, j, p = self._locate(s)
        theta, kap, g, gp, phi, phip = self._design(s, p)
        r_c = self._position(s, j)
        y = np.full_like(s, sigma * 0.5 * self.D)
        z = np.zeros_like(s)
        dy = dz = 0.0
        psi, psip = phi, phip
        irr = self.irregularities if irregular else None
        if irr is not None:
            v = irr.evaluate(s, side)
            sd = v["dh"] / self.D
            cd = np.sqrt(1.0 - sd * sd)
            psi = phi + np.arcsin(sd)
            psip = phip + v["dh_ds"] / (self.D * cd)
            y = y + sigma * 0.5 * v["dG"] + v["A"]
            z = v["LL"]
            dy = sigma * 0.5 * v["dG_ds"] + v["A_ds"]
            dz = v["LL_ds"]
        A_i = _frame(theta, g, psi)
        r_cent = r_c + A_i[:, :, 1] * y[:, None] + A_i[:, :, 2] * z[:, None]
        a = sigma * self.inclination
        ca, sa = math.cos(a), math.sin(a)
        A_r = np.empty_like(A_i)
        A_r[:, :, 0] = A_i[:, :, 0]
        A_r[:, :, 1] = ca * A_i[:, :, 1] + sa * A_i[:, :, 2]
        A_r[:, :, 2] = -sa * A_i[:, :, 1] + ca * A_i[:, :, 2]
        c = self.centroid_depth
        r_head = r_cent + c * A_r[:, :, 2]
        # head offset q in the A_i frame, d r/ds = xi + A_i (omega x q + q')
        qy, qz = y - sa * c, z + ca * c
        wx, wy, wz = _omega(kap, g, gp, psi, psip)
        dr = (A_i[:, :, 0] * (1.0 + wy * qz - wz * qy)[:, None] + A_i[:, :, 1] * (dy - wx * qz)[:, None]
              + A_i[:, :, 2] * (wx * qy + dz)[:, None])
        return RailPose(s=s, s_rail=self._srail(side, s, j), r_head_W=r_head, r_centroid_W=r_cent, A_rail_W=A_r,
                        dr_ds_W=dr)

    def _srail(self, side, s, j):
        s0 = self.node_s[j]
        h = self.node_s[j + 1] - s0
        u = (s - s0) / h
        f0, f1 = self.srail[side, j], self.srail[side, j + 1]
        d0, d1 = self.srail_d[side, j, 0] * h, self.srail_d[side, j, 1] * h
        u2 = u * u
        u3 = u2 * u
        return (f0 * (2 * u3 - 3 * u2 + 1) + d0 * (u3 - 2 * u2 + u) + f1 * (-2 * u3 + 3 * u2)
                + d1 * (u3 - u2))

    def s_rail(self, side: int, s) -> np.ndarray:
        """Rail arc length (m) along the centroid axis of ``side`` at centreline s (n,)."""
        s, j, _ = self._locate(s)
        return self._srail(side, s, j)

    def s_from_rail(self, side: int, s_rail) -> np.ndarray:
        """Inverse of :meth:`s_rail`: centreline arc length s (n,) m for rail arc lengths (n,) m (Newton)."""
        sr = np.atleast_1d(np.asarray(s_rail, dtype=float))
        if sr.size <= _SMALL_BATCH:
            return np.array([s_from_rail_scalar(self, side, float(x)) for x in sr])
        tab = self.srail[side]
        if sr.size and (sr.min() < tab[0] - 1e-9 or sr.max() > tab[-1] + 1e-9):
            raise ValueError(f"rail arc length outside [{tab[0]:g}, {tab[-1]:g}] m")
        j = np.clip(np.searchsorted(tab, sr, "right") - 1, 0, len(self.iv_piece) - 1)
        s0 = self.node_s[j]
        h = self.node_s[j + 1] - s0
        f0, f1 = tab[j], tab[j + 1]
        d0, d1 = self.srail_d[side, j, 0] * h, self.srail_d[side, j, 1] * h
        u = np.clip((sr - f0) / (f1 - f0), 0.0, 1.0)
        for _ in range(4):
            u2, u3 = u * u, u * u * u
            f = f0 * (2 * u3 - 3 * u2 + 1) + d0 * (u3 - 2 * u2 + u) + f1 * (-2 * u3 + 3 * u2) + d1 * (u3 - u2)
            df = f0 * (6 * u2 - 6 * u) + d0 * (3 * u2 - 4 * u + 1) + f1 * (-6 * u2 + 6 * u) + d1 * (3 * u2 - 2 * u)
            u = u - (f - sr) / df
        return s0 + u * h

    def rail_point(self, side: int, s: float, *, irregular: bool = True):
        """Fast single-point :meth:`rail` (plain floats, ~10x cheaper): a :class:`RailPoint` with (3,), (3,3)
        arrays and float s_rail. Use :meth:`rail` with an (n,) array for batches."""
        return rail_point(self, side, float(s), irregular)

    def rail_length(self, side: int) -> float:
        """Length (m) of rail ``side`` over the covered range."""
        return float(self.srail[side, -1] - self.srail[side, 0])

    # ------------------------------------------------------------------ Table 1
    def table(self, ds: float) -> dict[str, np.ndarray]:
        """The paper's Table 1 every ``ds`` (m), see :func:`track_fe.geometry.table1.table1`."""
        return table1(self, ds)

    def write_table_csv(self, path: str | Path, ds: float = 1.0) -> Path:
        """Write Table 1 as CSV, see :func:`track_fe.geometry.table1.write_table1_csv`. Returns the path."""
        return write_table1_csv(self, path, ds)
