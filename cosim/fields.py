"""Interpolation of exchanged signals inside a macro step.

:class:`RailStateField` gives the vehicle the rail state at any (side, s_rail, t): linear in s between the stations
of a :class:`~cosim.signals.RailStates` sample, then linear in time between the two samples it holds (the start
and end of the macro step for implicit coupling; the two latest samples, extrapolated, for explicit coupling).
The displacement then enters the rail position of equation 11 and the contact model (equation 10 is evaluated by
the track at the stations).

:class:`LoadField` gives the track the contact loads at any t: piecewise linear between load samples, beyond the last
sample held constant or extrapolated linearly from the last two samples.
"""

from __future__ import annotations

from bisect import bisect_right
from typing import Literal

import numpy as np

from railcore.numba_opt import AVAILABLE as _NB_AVAILABLE
from railcore.numba_opt import njit as _njit

from .errors import CosimError
from .signals import ContactLoads, RailStates

__all__ = ["RailStateField", "LoadField", "Extrapolation"]

Extrapolation = Literal["constant", "linear"]
_FIELDS = ("u_W", "theta_W", "du_W", "dtheta_W")


@_njit
def _segment(ss, x):
    """Segment j of the sorted stations ss (k >= 2,) for x and its weight: bisect_right, clipped to the ends."""
    k = ss.shape[0]
    lo, hi = 0, k
    while lo < hi:
        mid = (lo + hi) // 2
        if x < ss[mid]:
            hi = mid
        else:
            lo = mid + 1
    j = min(max(lo - 1, 0), k - 2)
    ds = ss[j + 1] - ss[j]
    return j, ((x - ss[j]) / ds if ds > 0 else 0.0)


@_njit
def _at_side_nb(ssb, datab, ssa, dataa, s, wt, blend, out):
    """:meth:`RailStateField.at_side` in one loop: out (4,q,3) = b, or a + wt (b - a) if ``blend``, with a, b
    linear in s between the stations (ssa, dataa), (ssb, datab) of the two samples (data (4,k,3), k >= 2): the
    arithmetic of :meth:`_Prepared.interp_one` and :meth:`RailStateField.at_one`. Returns the index of the first
    query outside a sample's station span (1e-12 m tolerance), or -1."""
    for i in range(s.shape[0]):
        x = s[i]
        if x < ssb[0] - 1e-12 or x > ssb[ssb.shape[0] - 1] + 1e-12:
            return i
        if blend and (x < ssa[0] - 1e-12 or x > ssa[ssa.shape[0] - 1] + 1e-12):
            return i
        j, w = _segment(ssb, x)
        if blend:
            ja, wa = _segment(ssa, x)
            for f in range(4):
                for c in range(3):
                    b = datab[f, j, c] * (1.0 - w) + datab[f, j + 1, c] * w
                    a = dataa[f, ja, c] * (1.0 - wa) + dataa[f, ja + 1, c] * wa
                    out[f, i, c] = a + wt * (b - a)
        else:
            for f in range(4):
                for c in range(3):
                    out[f, i, c] = datab[f, j, c] * (1.0 - w) + datab[f, j + 1, c] * w
    return -1


class _Prepared:
    """Per-side sorted stations and values of one RailStates sample (built once, queried many times)."""

    def __init__(self, sample: RailStates):
        self.t = sample.t
        data = np.stack([getattr(sample, f) for f in _FIELDS])  # (4, k, 3)
        self.sides: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for sd in np.unique(sample.side):
            idx = np.flatnonzero(sample.side == sd)
            order = np.argsort(sample.s_rail[idx], kind="stable")
            idx = idx[order]
            self.sides[int(sd)] = (sample.s_rail[idx], data[:, idx])
        #: :meth:`RailStateField.at_side` through the compiled loop (numba available, RAILCOSIM_NUMBA not 0)
        self.fast = _NB_AVAILABLE
        # the same per side as Python lists for the one-point queries of the contact model (bisect, no numpy calls)
        self._lists = {sd: (ss.tolist(), data) for sd, (ss, data) in self.sides.items()}

    def interp_one(self, side: int, s: float, clamp: bool = False) -> np.ndarray:
        """(4, 3) of :meth:`interp` at one point, with the same arithmetic (bitwise equal), ~10x cheaper."""
        entry = self._lists.get(side)
        if entry is None:
            raise CosimError(f"rail state for side {side} requested but no station on that side was exchanged")
        ss, data = entry
        k = len(ss)
        if k == 1:
            return data[:, 0].copy()
        lo, hi = ss[0], ss[-1]
        if clamp:
            s = min(max(s, lo), hi)
        elif s < lo - 1e-12 or s > hi + 1e-12:
            raise CosimError(f"rail state wanted at side {side}, s_rail = {s:.6f} m, outside the exchanged "
                             f"stations [{lo:.6f}, {hi:.6f}] m: widen the station window")
        j = min(max(bisect_right(ss, s) - 1, 0), k - 2)
        ds = ss[j + 1] - ss[j]
        w = (s - ss[j]) / ds if ds > 0 else 0.0
        return data[:, j] * (1.0 - w) + data[:, j + 1] * w

    def interp_side(self, side: int, s: np.ndarray, clamp: bool = False) -> np.ndarray:
        """(4, q, 3) of :meth:`interp` at q points of one side, with the same arithmetic (bitwise equal)."""
        entry = self.sides.get(side)
        if entry is None:
            raise CosimError(f"rail state for side {side} requested but no station on that side was exchanged")
        ss, data = entry
        if ss.shape[0] == 1:
            return np.repeat(data[:, :1], s.shape[0], axis=1)
        lo, hi = ss[0], ss[-1]
        if clamp:
            s = np.clip(s, lo, hi)
        elif s.size and (s.min() < lo - 1e-12 or s.max() > hi + 1e-12):
            bad = s[(s < lo - 1e-12) | (s > hi + 1e-12)][0]
            raise CosimError(f"rail state wanted at side {side}, s_rail = {bad:.6f} m, outside the exchanged "
                             f"stations [{lo:.6f}, {hi:.6f}] m: widen the station window")
        j = np.clip(np.searchsorted(ss, s, side="right") - 1, 0, ss.shape[0] - 2)
        ds = ss[j + 1] - ss[j]
        w = np.where(ds > 0, (s - ss[j]) / np.where(ds > 0, ds, 1.0), 0.0)
        return data[:, j] * (1.0 - w)[None, :, None] + data[:, j + 1] * w[None, :, None]

    def interp(self, side: np.ndarray, s: np.ndarray, clamp: bool = False) -> np.ndarray:
        """(4, q, 3) values of u, theta, du, dtheta at the query points, linear in s between stations of a side.

        A side with a single station is taken as constant in s. Queries outside a side's station span raise
        CosimError (the vehicle chose its stations too narrow)."""
        out = np.empty((4, s.shape[0], 3))
        for sd in (np.unique(side) if side.shape[0] > 1 else side):
            q = side == sd
            out[:, q] = self.interp_side(int(sd), s[q], clamp)
        return out


class RailStateField:
    """Rail state at (side, s_rail, t) from one or two :class:`RailStates` samples (see the module docstring).

    ``clamp``: queries outside a sample's station span take the nearest station's value (used only for the
    implicit predictor, whose stations move ahead with the vehicle) instead of raising.
    ``extrapolation`` applies for t beyond the later sample: ``"linear"`` continues the line through the two
    samples, ``"constant"`` holds the later one. With a single sample the state is constant in time.
    """

    def __init__(self, first: RailStates | None, second: RailStates, extrapolation: Extrapolation = "linear",
                 clamp: bool = False):
        self.first, self.second, self.extrapolation, self.clamp = first, second, extrapolation, clamp
        self._a = None if first is None else _Prepared(first)
        self._b = _Prepared(second)

    def _blend(self, t: float) -> float | None:
        """Weight w of the time blend a + w (b - a) of the two samples at t (s), or None where the later sample is
        used as it is (a single sample, t beyond it with constant extrapolation, or coincident sample times)."""
        if self.first is None or (t >= self.second.t and self.extrapolation == "constant"):
            return None
        t0, t1 = self.first.t, self.second.t
        if t1 <= t0:
            return None
        return (t - t0) / (t1 - t0)

    def at(self, side, s_rail, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(u_W, theta_W, du_W, dtheta_W), each (q,3), at sides ``side (q,)``, ``s_rail (q,)`` m and time t (s)."""
        side = np.atleast_1d(np.asarray(side, dtype=np.int64))
        s = np.atleast_1d(np.asarray(s_rail, dtype=np.float64))
        b = self._b.interp(side, s, self.clamp)
        w = self._blend(t)
        if w is None:
            return b[0], b[1], b[2], b[3]
        a = self._a.interp(side, s, self.clamp)
        v = a + w * (b - a)
        return v[0], v[1], v[2], v[3]

    def at_one(self, side: int, s_rail: float, t: float) -> np.ndarray:
        """(4, 3): u_W, theta_W, du_W, dtheta_W at one point (the contact model's per-point query); bitwise the
        values of :meth:`at`."""
        b = self._b.interp_one(int(side), float(s_rail), self.clamp)
        w = self._blend(t)
        if w is None:
            return b
        a = self._a.interp_one(int(side), float(s_rail), self.clamp)
        return a + w * (b - a)

    def at_side(self, side: int, s_rail: np.ndarray, t: float) -> np.ndarray:
        """(4, q, 3): u_W, theta_W, du_W, dtheta_W at q points ``s_rail`` (m) of one side (the vehicle's
        per-rail query); bitwise the values of :meth:`at` and :meth:`at_one` (compiled: one call of
        :func:`_at_side_nb` when numba is available and neither sample has a single station or clamps)."""
        w = self._blend(t)
        if self._b.fast and not self.clamp:
            eb = self._b.sides.get(side)
            ea = self._a.sides.get(side) if w is not None else eb
            if eb is not None and ea is not None and eb[0].shape[0] > 1 and ea[0].shape[0] > 1:
                s = np.ascontiguousarray(s_rail, dtype=np.float64)
                out = np.empty((4, s.shape[0], 3))
                if _at_side_nb(eb[0], eb[1], ea[0], ea[1], s, 0.0 if w is None else w, w is not None, out) < 0:
                    return out
                # an out-of-span query: the numpy path below raises the error that names it
        b = self._b.interp_side(side, s_rail, self.clamp)
        if w is None:
            return b
        a = self._a.interp_side(side, s_rail, self.clamp)
        return a + w * (b - a)

    def states(self, side, s_rail, t: float) -> RailStates:
        """The field sampled at the given stations as a RailStates (used as the implicit predictor)."""
        u, th, du, dth = self.at(side, s_rail, t)
        return RailStates(t, side, s_rail, u, th, du, dth)


def _lerp(h: ContactLoads, ia: int, ib: int, w: float):
    act_a, act_b = h.active[ia], h.active[ib]
    f = h.f_W[ia] + w * (h.f_W[ib] - h.f_W[ia])
    both = act_a & act_b
    p_lin = h.p_contact_W[ia] + w * (h.p_contact_W[ib] - h.p_contact_W[ia])
    # a point that is active in one sample only keeps that sample's position (the other's is meaningless)
    p = np.where(both[:, None], p_lin, np.where(act_a[:, None], h.p_contact_W[ia], h.p_contact_W[ib]))
    s_lin = h.s_rail[ia] + w * (h.s_rail[ib] - h.s_rail[ia])
    s = np.where(both, s_lin, np.where(act_a, h.s_rail[ia], h.s_rail[ib]))
    return s, p, f, act_a | act_b


class LoadField:
    """Contact loads as a function of time from the samples of ``history`` (m >= 1, increasing t)."""

    def __init__(self, history: ContactLoads, extrapolation: Extrapolation = "linear", offset: float = 0.0):
        """``offset`` (s, >= 0): a sample labelled t applies at t + offset (the track's ``[cosim.coupling]
        load_timing = "end"``: the vehicle labels a sample with its step's start, offset = the vehicle step)."""
        self.h, self.extrapolation = history, extrapolation
        self.offset = float(offset)

    def _locate(self, t: float) -> tuple[int, float | None]:
        """(i, None): sample i is used exactly (t equals a sample time, precedes the first, or lies beyond the last
        with constant extrapolation); (i, w): the blend of samples i - 1 and i with weight w (s)."""
        h = self.h
        ts = h.t
        if self.offset:
            t = t - self.offset
            # the sample grid's own times (round-off of t - offset would blend two samples)
            j = int(np.argmin(np.abs(ts - t)))
            if abs(ts[j] - t) <= 1e-9 * max(1.0, abs(t)):
                t = float(ts[j])
        i = int(np.searchsorted(ts, t, side="left"))
        if i < h.m and ts[i] == t:
            return i, None
        if i == 0:
            return 0, None
        if i >= h.m:
            if h.m == 1 or self.extrapolation == "constant":
                return h.m - 1, None
            i = h.m - 1
        return i, float((t - ts[i - 1]) / (ts[i] - ts[i - 1]))

    def arrays_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(s_rail (n,), p_contact_W (n,3), f_W (n,3), active (n,)) at time t (s); exact sample values (bitwise)
        where t equals a sample time, linear in between, constant before the first sample."""
        h = self.h
        i, w = self._locate(t)
        if w is None:
            return h.s_rail[i], h.p_contact_W[i], h.f_W[i], h.active[i]
        return _lerp(h, i - 1, i, w)

    def dampers_at(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(c_W (n,3,3) N s/m, v_ref_W (n,3) m/s) of the implicit contact dampers at time t (s) by the rule of
        :meth:`arrays_at` (c_W linear like the force, zero where inactive; v_ref_W like the position), or None
        when the history carries no dampers."""
        h = self.h
        if h.c_W is None:
            return None
        return self._pair_at(t, h.c_W, h.v_ref_W)

    def stiffness_at(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(k_W (n,3,3) N/m, u_ref_W (n,3) m) of the interface stiffness Jacobians at time t (s), by the rule of
        :meth:`dampers_at`, or None when the history carries none."""
        h = self.h
        if h.k_W is None:
            return None
        return self._pair_at(t, h.k_W, h.u_ref_W)

    def _pair_at(self, t: float, mat: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A linearization (m,n,3,3) blended like the force (zero where inactive) and its reference state
        (m,n,3) blended like the position, at time t (s)."""
        h = self.h
        i, w = self._locate(t)
        if w is None:
            return mat[i], ref[i]
        a, b = i - 1, i
        act_a, act_b = h.active[a], h.active[b]
        ca, cb = mat[a] * act_a[:, None, None], mat[b] * act_b[:, None, None]
        v_lin = ref[a] + w * (ref[b] - ref[a])
        v = np.where((act_a & act_b)[:, None], v_lin, np.where(act_a[:, None], ref[a], ref[b]))
        return ca + w * (cb - ca), v

    def at(self, t: float) -> ContactLoads:
        """Loads (m = 1) at time t (s), see :meth:`arrays_at`."""
        s, p, f, act = self.arrays_at(t)
        d = self.dampers_at(t)
        damp = {} if d is None else {"c_W": d[0][None], "v_ref_W": d[1][None]}
        k = self.stiffness_at(t)
        if k is not None:
            damp["k_W"], damp["u_ref_W"] = k[0][None], k[1][None]
        return ContactLoads(np.array([t]), self.h.side, self.h.wheel, s[None], p[None], f[None], act[None],
                            patch=self.h.patch, **damp)
