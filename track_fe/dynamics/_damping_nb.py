"""Optional numba kernel of the Woodbury correction of :mod:`track_fe.dynamics.contact_damping` (the same arithmetic as
its numpy path, fused into one compiled call: the per-step cost of the numpy path is ~20 small-array operations).

``AVAILABLE`` is False when numba is not installed or ``RAILCOSIM_NUMBA=0`` is set before import; the caller then
uses the numpy path. Both are tested to agree (tests/test_track_fe_contact_damping.py).
"""

from __future__ import annotations

import numpy as np

from railcore.numba_opt import AVAILABLE, njit

__all__ = ["AVAILABLE", "woodbury_correct"]


def _woodbury_correct(y, pool, slot, loc, ok, W, C, c1):  # pragma: no cover - compiled
    """x = y - Z s with s = (I + D U^T Z)^{-1} D U^T y (track_fe.dynamics.contact_damping.woodbury_solve).

    y (n,); pool (size, 6, n) node influence rows; slot (c, 2) pool slot of each point's two nodes; loc (c, 12)
    local DOF indices, ok (c, 12) valid; W (c, 12, 3); C (c, 3, 3); c1 = 2 / h."""
    c = W.shape[0]
    n = y.shape[0]
    Wm = np.zeros((c, 12, 3))
    for i in range(c):
        for a in range(12):
            if ok[i, a]:
                for l in range(3):
                    Wm[i, a, l] = W[i, a, l]
    UtZ = np.zeros((3 * c, 3 * c))
    for i in range(c):
        for j in range(c):
            for h in range(2):
                G = pool[slot[j, h]]
                # R[a, b] = G[b, loc[i, a]]; T[a, m] = sum_b R[a, b] W_j[6h + b, m]
                for a in range(12):
                    if not ok[i, a]:
                        continue
                    la = loc[i, a]
                    for m in range(3):
                        t = 0.0
                        for b in range(6):
                            t += G[b, la] * Wm[j, 6 * h + b, m]
                        for l in range(3):
                            UtZ[3 * i + l, 3 * j + m] += Wm[i, a, l] * t
    Uty = np.zeros(3 * c)
    for i in range(c):
        for a in range(12):
            if ok[i, a]:
                ya = y[loc[i, a]]
                for l in range(3):
                    Uty[3 * i + l] += Wm[i, a, l] * ya
    S = np.eye(3 * c)
    rhs = np.zeros(3 * c)
    for i in range(c):
        for l in range(3):
            for k in range(3):
                d = c1 * C[i, l, k]
                rhs[3 * i + l] += d * Uty[3 * i + k]
                for q in range(3 * c):
                    S[3 * i + l, q] += d * UtZ[3 * i + k, q]
    s = np.linalg.solve(S, rhs)
    size = pool.shape[0]
    z = np.zeros((size, 6))
    used = np.zeros(size, np.bool_)
    for j in range(c):
        for h in range(2):
            sl = slot[j, h]
            used[sl] = True
            for b in range(6):
                t = 0.0
                for m in range(3):
                    t += Wm[j, 6 * h + b, m] * s[3 * j + m]
                z[sl, b] += t
    x = y.copy()
    for sl in range(size):
        if used[sl]:
            G = pool[sl]
            for b in range(6):
                zb = z[sl, b]
                if zb != 0.0:
                    for r in range(n):
                        x[r] -= zb * G[b, r]
    return x


woodbury_correct = njit(_woodbury_correct) if AVAILABLE else None
