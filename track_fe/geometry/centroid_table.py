"""Fast rail-centroid positions for the moment arms of equation 20: a table in rail arc length, cubic interpolation.

The reference point of equation 20 is the rail centroid of the loaded section, design + irregularities
(equation 11; the mesh itself carries no irregularities, section 2.3.5). Evaluating ``TrackGeometry`` for every
contact point at every track step is slow; instead :class:`CentroidTable` samples the centroid once on a
uniform grid of rail arc length (``ds``, default 0.01 m) and interpolates with the 4-point cubic Lagrange rule.
Error (against the geometry, tests): < 1e-12 m on smooth stretches
(~ (3/128) ds^4 |d4r/ds4|); at the segment junctions the cant ramp has a kink (the centroid's slope jumps by about
dh/ds / 2), where the error is ~ ds x jump / 8: 4.3e-6 m at ds = 0.01 m on the R = 50 m sharp curves (cant 1:200),
4.6e-6 m with ERRI-low irregularities x 3. Both far below the FE rail's own chord error L^2 kappa / 8
(4e-5 m at L = 0.3 m, R = 300 m). The table is filled lazily in chunks of :attr:`CentroidTable.CHUNK` grid points
(~20 m each) where it is read; chunked values are bitwise those of the whole-table evaluation (the geometry is
vectorized pointwise). Timings: benchmarks/README.md.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CentroidTable"]


class CentroidTable:
    """Rail centroid ``r_centroid_W`` (m) of both rails as a function of rail arc length (m).

    Args: geometry (``TrackGeometry``), ``s_rail_range`` ((2,2): per side the [lo, hi] rail arc length, m, to
    cover), ``ds`` grid step (m), ``irregular`` include the irregularities (equation 11).
    """

    #: grid points per lazily built chunk (~20 m at ds = 0.01 m, ~2 ms of geometry each)
    CHUNK = 2048
    #: smallest batch handed to the geometry: TrackGeometry.s_from_rail takes a scalar path for tiny batches,
    #: so a short last chunk is evaluated with its predecessors (same vectorized arithmetic, same bits)
    MIN_BATCH = 64

    def __init__(self, geometry, s_rail_range, ds: float = 0.01, irregular: bool = True):
        if not (np.isfinite(ds) and ds > 0):
            raise ValueError(f"CentroidTable: ds = {ds!r} must be a positive length in m")
        self.ds = float(ds)
        self._geometry, self._irregular = geometry, irregular
        self.s0, self._hi_g, sizes = [], [], []
        for sd in (0, 1):
            lo_g = float(geometry.s_rail(sd, geometry.s_begin)[0])
            hi_g = float(geometry.s_rail(sd, geometry.s_end)[0])
            lo, hi = (float(x) for x in s_rail_range[sd])
            # one grid step beyond the range (cubic stencil) where the geometry exists; near its ends the
            # stencil becomes one-sided (j is clipped in __call__), still a cubic
            start = max(lo - self.ds, lo_g)
            n = max(int(np.floor((min(hi + self.ds, hi_g) - start) / self.ds + 1e-9)), 3)
            last2 = np.minimum(start + self.ds * np.arange(n - 1, n + 1), hi_g)
            if last2[1] - last2[0] < 0.999 * self.ds:
                raise ValueError(f"CentroidTable: rail {sd} range [{lo:g}, {hi:g}] m too short for ds = {ds:g} m")
            self.s0.append(start)
            self._hi_g.append(hi_g)
            sizes.append(n + 1)
        # both rails in one array (one pass per call, no loop over the sides), filled chunk by chunk on first
        # use: a track-only run touches a few tens of metres of a 1.5 km line (the whole table took 0.36 s)
        self._sizes = sizes
        self._r = np.full((sizes[0] + sizes[1], 3), np.nan)
        self._offset = np.array([0, sizes[0]], np.int64)
        self._s0 = np.array(self.s0, float)
        self._jmax = np.array([sizes[0] - 3, sizes[1] - 3], np.int64)
        n_ch = [-(-sz // self.CHUNK) for sz in sizes]
        self._chunk_offset = np.array([0, n_ch[0]], np.int64)
        self._built = np.zeros(n_ch[0] + n_ch[1], bool)
        self._valid = np.zeros(sizes[0] + sizes[1], bool)  # per grid row: its chunk is built

    def _build_chunks(self, chunks) -> None:
        """Evaluate the geometry (equation 11 centroid, design + irregularities) on the grid of the given global
        chunk indices: grid k of side sd at ``min(s0 + ds k, end of the geometry)`` rail arc length (m)."""
        for c in np.unique(chunks):
            sd = int(c >= self._chunk_offset[1])
            c_loc = int(c - self._chunk_offset[sd])
            k0, k1 = c_loc * self.CHUNK, min((c_loc + 1) * self.CHUNK, self._sizes[sd])
            e0 = max(0, min(k0, k1 - self.MIN_BATCH))
            grid = np.minimum(self.s0[sd] + self.ds * np.arange(e0, k1), self._hi_g[sd])
            s_c = self._geometry.s_from_rail(sd, grid)
            pose = self._geometry.rail(sd, s_c, irregular=self._irregular)
            r = np.asarray(pose.r_centroid_W, float).reshape(-1, 3)
            self._r[self._offset[sd] + k0 : self._offset[sd] + k1] = r[k0 - e0 :]
            self._valid[self._offset[sd] + k0 : self._offset[sd] + k1] = True
            self._built[c] = True

    def __call__(self, side, s_rail) -> np.ndarray:
        """(n,3) centroid positions (m) at ``s_rail (n,)`` m of rail ``side`` (int or (n,)); beyond the table
        the end cubics are extrapolated."""
        s = s_rail if isinstance(s_rail, np.ndarray) and s_rail.dtype == np.float64 and s_rail.ndim == 1 else (
            np.atleast_1d(np.asarray(s_rail, dtype=float)))
        sd = np.asarray(side)
        if sd.shape != s.shape:
            sd = np.broadcast_to(sd, s.shape)
        x = (s - self._s0[sd]) / self.ds
        # truncation = floor for x >= 0; below, both give j <= 0, clipped to 1
        j = np.minimum(np.maximum(x.astype(np.int64), 1), self._jmax[sd])
        u = (x - j)[:, None]  # in [0, 1) inside the range
        idx = (j + self._offset[sd])[:, None] + _STENCIL  # (n,4) rows of nodes j-1, j, j+1, j+2
        if not self._valid[idx].all():
            rows = idx[~self._valid[idx]]
            sdr = (rows >= self._offset[1]).astype(np.int64)
            self._build_chunks(self._chunk_offset[sdr] + (rows - self._offset[sdr]) // self.CHUNK)
        R = self._r[idx]  # (n,4,3)
        # 4-point Lagrange weights on nodes j-1, j, j+1, j+2 (local coordinate u at node j), as the products
        # ((a b) c) / d of the factors D_k = u - node_k: w0 = -u (u-1)(u-2)/6, w1 = (u+1)(u-1)(u-2)/2,
        # w2 = -(u+1) u (u-2)/2, w3 = (u+1) u (u-1)/6 (u - (-1) is u + 1 exactly); an explicit sum (not einsum):
        # element-wise arithmetic, the same bits whatever the batch
        D = u - _STENCIL_F
        W = ((D[:, _F1] * _SIGN) * D[:, _F2]) * D[:, _F3] / _DIV
        P = W[:, :, None] * R
        return (P[:, 0] + P[:, 1]) + (P[:, 2] + P[:, 3])


_STENCIL = np.arange(-1, 3)
_STENCIL_F = _STENCIL.astype(float)
_F1, _F2, _F3 = np.array([1, 0, 0, 0]), np.array([2, 2, 1, 1]), np.array([3, 3, 3, 2])
_SIGN = np.array([-1.0, 1.0, -1.0, 1.0])
_DIV = np.array([6.0, 2.0, 2.0, 6.0])
