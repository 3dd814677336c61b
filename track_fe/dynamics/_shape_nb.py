"""Optional numba kernels of equation 10 at many rail points (:func:`track_fe.dynamics.region_io.rail_states`): gather
the element nodal values from the state vectors, rotate them into the element frame, apply the shape functions and
rotate back, for every point and every requested state vector (u, v, ...) in one compiled call.

Same equations as :func:`track_fe.elements.shape._point_state_np` (the numpy twin, used when ``AVAILABLE`` is False,
i.e. numba missing or ``RAILCOSIM_NUMBA=0``); the shape-function values are evaluated as the polynomials themselves
instead of the coefficient-table products, so the two agree to round-off, not bit for bit (tested to 1e-12). Every point
is computed on its own (no sums across points): a point's result does not depend on the batch.
"""

from __future__ import annotations

import numpy as np

from railcore.numba_opt import AVAILABLE, njit

__all__ = ["AVAILABLE", "rail_states_gather", "rail_states_q", "damper_W"]


def _shape_values(xi, L):  # pragma: no cover - compiled
    """The beam's shape-function values at xi for an element of length L (m): linear l0, l1, Hermite H1..H4 and
    the rotation rows d1..d4 (their derivatives / L), as in :func:`track_fe.elements.shape._local_N`."""
    x2 = xi * xi
    x3 = x2 * xi
    H1, H2, H3, H4 = 1.0 - 3.0 * x2 + 2.0 * x3, L * (xi - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, L * (x3 - x2)
    d1, d2 = (-6.0 * xi + 6.0 * x2) / L, 1.0 - 4.0 * xi + 3.0 * x2
    d3, d4 = (6.0 * xi - 6.0 * x2) / L, 3.0 * x2 - 2.0 * xi
    return 1.0 - xi, xi, H1, H2, H3, H4, d1, d2, d3, d4


_shape_values = njit(_shape_values)


def _eq10(xi, L, A, q, out):  # pragma: no cover - compiled
    """Equation 10 at one point: ``out (6,) = [u; theta]_W`` from ``q (12,)`` in W, ``A (3,3)`` element -> world."""
    ql = np.empty((4, 3))
    for b in range(4):  # A^T q_b
        for c in range(3):
            ql[b, c] = q[3 * b] * A[0, c] + q[3 * b + 1] * A[1, c] + q[3 * b + 2] * A[2, c]
    l0, l1, H1, H2, H3, H4, d1, d2, d3, d4 = _shape_values(xi, L)
    loc = np.empty(6)
    loc[0] = l0 * ql[0, 0] + l1 * ql[2, 0]
    loc[1] = H1 * ql[0, 1] + H2 * ql[1, 2] + H3 * ql[2, 1] + H4 * ql[3, 2]
    loc[2] = H1 * ql[0, 2] - H2 * ql[1, 1] + H3 * ql[2, 2] - H4 * ql[3, 1]
    loc[3] = l0 * ql[1, 0] + l1 * ql[3, 0]
    loc[4] = -d1 * ql[0, 2] + d2 * ql[1, 1] - d3 * ql[2, 2] + d4 * ql[3, 1]
    loc[5] = d1 * ql[0, 1] + d2 * ql[1, 2] + d3 * ql[2, 1] + d4 * ql[3, 2]
    for blk in range(2):  # A [u; theta]_local
        for r in range(3):
            out[3 * blk + r] = A[r, 0] * loc[3 * blk] + A[r, 1] * loc[3 * blk + 1] + A[r, 2] * loc[3 * blk + 2]


_eq10 = njit(_eq10)


def _rail_states_gather(fe, xi, Lt, At, Dt, lo, x0, x1, k, out):  # pragma: no cover - compiled
    """Equation 10 at the points ``fe (m,)`` (flat rail element index), ``xi (m,)`` for ``k`` (1 or 2) state
    vectors ``x0``, ``x1`` (region arrays starting at global DOF ``lo``; x1 ignored when k = 1) into ``out (k,m,6)``.
    ``Lt (2ne,)``, ``At (2ne,3,3)``, ``Dt (2ne,12)`` the flat rail tables. Fixed DOFs (-1) read 0. Returns False
    (out incomplete) when a DOF lies outside the region: the caller then gathers with the buffers' field."""
    m = fe.shape[0]
    n = x0.shape[0]
    for p in range(m):
        for a in range(12):
            d = Dt[fe[p], a]
            if d >= 0 and not (0 <= d - lo < n):
                return False
    q = np.empty(12)
    for w in range(k):
        x = x0 if w == 0 else x1
        for p in range(m):
            e = fe[p]
            for a in range(12):
                d = Dt[e, a]
                q[a] = x[d - lo] if d >= 0 else 0.0
            _eq10(xi[p], Lt[e], At[e], q, out[w, p])
    return True


def _rail_states_q(fe, xi, Lt, At, q, out):  # pragma: no cover - compiled
    """As :func:`_rail_states_gather` with the nodal values given: ``q (k,m,12)`` -> ``out (k,m,6)``."""
    for w in range(q.shape[0]):
        for p in range(fe.shape[0]):
            e = fe[p]
            _eq10(xi[p], Lt[e], At[e], q[w, p], out[w, p])


rail_states_gather = njit(_rail_states_gather)
rail_states_q = njit(_rail_states_q)


def _eq22(xi, L, A, g, out):  # pragma: no cover - compiled
    """Equation 22 at one point: nodal ``out (12,) = [f_i, n_i, f_j, n_j]_W`` of ``g (6,) = [f; n]_W``, the exact
    transpose of :func:`_eq10` (virtual work)."""
    gl = np.empty(6)
    for blk in range(2):  # A^T f, A^T n
        for c in range(3):
            gl[3 * blk + c] = A[0, c] * g[3 * blk] + A[1, c] * g[3 * blk + 1] + A[2, c] * g[3 * blk + 2]
    l0, l1, H1, H2, H3, H4, d1, d2, d3, d4 = _shape_values(xi, L)
    ql = np.empty((4, 3))  # N^T g_local: node i force, moment, node j force, moment
    ql[0, 0], ql[2, 0] = l0 * gl[0], l1 * gl[0]
    ql[1, 0], ql[3, 0] = l0 * gl[3], l1 * gl[3]
    ql[0, 1], ql[2, 1] = H1 * gl[1] + d1 * gl[5], H3 * gl[1] + d3 * gl[5]
    ql[0, 2], ql[2, 2] = H1 * gl[2] - d1 * gl[4], H3 * gl[2] - d3 * gl[4]
    ql[1, 1], ql[3, 1] = -H2 * gl[2] + d2 * gl[4], -H4 * gl[2] + d4 * gl[4]
    ql[1, 2], ql[3, 2] = H2 * gl[1] + d2 * gl[5], H4 * gl[1] + d4 * gl[5]
    for b in range(4):  # A times each 3-block
        for r in range(3):
            out[3 * b + r] = A[r, 0] * ql[b, 0] + A[r, 1] * ql[b, 1] + A[r, 2] * ql[b, 2]


_eq22 = njit(_eq22)


def _damper_W(fe, xi, Lt, At, arm, W):  # pragma: no cover - compiled
    """``W (c,12,3)`` of :func:`track_fe.dynamics.contact_damping.point_dampers`: column l the nodal loads of a unit
    force e_l at the point and its moment ``arm x e_l`` (equations 20-22)."""
    g = np.empty(6)
    col = np.empty(12)
    for p in range(fe.shape[0]):
        e = fe[p]
        a0, a1, a2 = arm[p, 0], arm[p, 1], arm[p, 2]
        for l in range(3):
            for r in range(3):
                g[r] = 1.0 if r == l else 0.0
            # arm x e_l: the columns of [a]x
            if l == 0:
                g[3], g[4], g[5] = 0.0, a2, -a1
            elif l == 1:
                g[3], g[4], g[5] = -a2, 0.0, a0
            else:
                g[3], g[4], g[5] = a1, -a0, 0.0
            _eq22(xi[p], Lt[e], At[e], g, col)
            for j in range(12):
                W[p, j, l] = col[j]


damper_W = njit(_damper_W)
