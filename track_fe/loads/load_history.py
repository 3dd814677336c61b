"""A recorded contact-load history (:class:`LoadHistory`): the realistic loading of
:func:`track_fe.analyses.recorded.run_recorded` (paper sections 3.2-3.3); its interpolation rule between samples is
described in :mod:`track_fe.analyses.recorded`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.safe_files import open_replacing
from railcore.strict import ConfigError
from track_fe.loads.rail_loads import RailLoads

__all__ = ["LoadHistory"]


@dataclass(frozen=True)
class LoadHistory:
    """Contact loads ON THE RAILS at ``m`` sample times for ``k`` padded contact-point slots.

    ``t (m,)`` s strictly increasing; ``side (m,k)`` int 0 left / 1 right (a (k,) array is broadcast);
    ``s_rail (m,k)`` m rail arc length; ``p_contact_W (m,k,3)`` m point on the rail surface; ``f_W (m,k,3)`` N
    force on the rail; ``active (m,k)`` bool (inactive slots carry no load); ``wheel (k,)`` int wheel index of
    each slot (default: every slot its own wheel), used to record the rail under every wheel. All values finite.
    """

    t: np.ndarray
    side: np.ndarray
    s_rail: np.ndarray
    p_contact_W: np.ndarray
    f_W: np.ndarray
    active: np.ndarray
    wheel: np.ndarray | None = None

    def __post_init__(self):
        t = np.ascontiguousarray(np.atleast_1d(self.t), dtype=np.float64)
        if t.ndim != 1 or t.size < 1:
            raise ConfigError(f"LoadHistory.t must be a non-empty 1-d array, got shape {t.shape}")
        m = t.size
        s = np.ascontiguousarray(self.s_rail, dtype=np.float64)
        if s.ndim != 2 or s.shape[0] != m:
            raise ConfigError(f"LoadHistory.s_rail has shape {s.shape}, expected (m, k) with m = {m}")
        k = s.shape[1]
        side = np.asarray(self.side)
        side = np.ascontiguousarray(np.broadcast_to(side, (m, k)) if side.shape in ((k,), (m, k)) else side,
                                    dtype=np.int64)
        arrays = {"side": (side, (m, k)), "s_rail": (s, (m, k)),
                  "p_contact_W": (np.ascontiguousarray(self.p_contact_W, dtype=np.float64), (m, k, 3)),
                  "f_W": (np.ascontiguousarray(self.f_W, dtype=np.float64), (m, k, 3)),
                  "active": (np.ascontiguousarray(self.active, dtype=bool), (m, k))}
        for name, (arr, shape) in arrays.items():
            if arr.shape != shape:
                raise ConfigError(f"LoadHistory.{name} has shape {arr.shape}, expected {shape} (m = {m}, k = {k})")
            if arr.dtype == np.float64 and not np.all(np.isfinite(arr)):
                i = int(np.argwhere(~np.isfinite(arr))[0][0])
                raise ConfigError(f"LoadHistory.{name} contains NaN or infinity (first at sample {i}, t = {t[i]} s)")
            object.__setattr__(self, name, arr)
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ConfigError("LoadHistory.t must be finite and strictly increasing")
        if np.any((side != 0) & (side != 1)):
            raise ConfigError(f"LoadHistory.side must be 0 (left) or 1 (right), got {np.unique(side)}")
        wheel = np.arange(k) if self.wheel is None else np.ascontiguousarray(self.wheel, dtype=np.int64)
        if wheel.shape != (k,):
            raise ConfigError(f"LoadHistory.wheel has shape {wheel.shape}, expected ({k},)")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "wheel", wheel)
        # per sample: every slot active (the common case; at() then skips the activity bookkeeping)
        object.__setattr__(self, "_all_active", self.active.all(axis=1))

    @property
    def m(self) -> int:
        return int(self.t.size)

    @property
    def k(self) -> int:
        return int(self.s_rail.shape[1])

    def between(self, t_start: float, t_end: float) -> LoadHistory:
        """The samples with ``t_start <= t <= t_end`` (s), e.g. the part of a whole-line history that loads a
        track window; ConfigError if none."""
        sel = (self.t >= t_start) & (self.t <= t_end)
        if not sel.any():
            raise ConfigError(f"load history has no sample in [{t_start:g}, {t_end:g}] s "
                              f"(it spans [{self.t[0]:g}, {self.t[-1]:g}] s)")
        return LoadHistory(self.t[sel], self.side[sel], self.s_rail[sel], self.p_contact_W[sel], self.f_W[sel],
                           self.active[sel], self.wheel)

    def sample(self, i: int) -> RailLoads:
        """The loads of sample ``i`` exactly."""
        return RailLoads.trusted(self.side[i], self.s_rail[i], self.p_contact_W[i], self.f_W[i], self.active[i])

    def at(self, t: float, interpolation: str = "linear") -> RailLoads:
        """Loads at time ``t`` (s) in [t[0], t[-1]]: ``"linear"`` between samples (module docstring) or
        ``"hold"`` (zero-order hold: sample j on [t_j, t_j+1), like a vehicle that evaluates contact at its step
        starts)."""
        tt = self.t
        if not (tt[0] - 1e-9 <= t <= tt[-1] + 1e-9):
            raise ValueError(f"LoadHistory.at: t = {t} s outside the history [{tt[0]}, {tt[-1]}] s")
        if self.m == 1:
            return self.sample(0)
        j = min(max(int(np.searchsorted(tt, t, side="right")) - 1, 0), self.m - 2)
        w = (t - tt[j]) / (tt[j + 1] - tt[j])
        if interpolation == "hold":
            return self.sample(j + 1 if w >= 1.0 else j)
        if interpolation != "linear":
            raise ValueError(f"LoadHistory.at: interpolation must be 'linear' or 'hold', got {interpolation!r}")
        if w <= 0.0:
            return self.sample(j)
        if w >= 1.0:
            return self.sample(j + 1)
        if self._all_active[j] and self._all_active[j + 1]:
            # every slot active at both samples: the general rule below reduces to x0 + w (x1 - x0) everywhere
            # (f * True is f exactly), the same bits with a third of the array operations
            f0, f1 = self.f_W[j], self.f_W[j + 1]
            s0, p0 = self.s_rail[j], self.p_contact_W[j]
            return RailLoads.trusted(self.side[j], s0 + w * (self.s_rail[j + 1] - s0),
                                     p0 + w * (self.p_contact_W[j + 1] - p0), f0 + w * (f1 - f0), self.active[j])
        a0, a1 = self.active[j], self.active[j + 1]
        both = a0 & a1

        def pos(x0, x1):
            shape = a0.shape + (1,) * (x0.ndim - 1)
            return np.where(both.reshape(shape), x0 + w * (x1 - x0), np.where(a0.reshape(shape), x0, x1))

        # the form x0 + w (x1 - x0) of cosim.fields.LoadField, so that a replay through it is bitwise the same
        f0, f1 = self.f_W[j] * a0[:, None], self.f_W[j + 1] * a1[:, None]
        f = f0 + w * (f1 - f0)
        side = np.where(a0 | ~a1, self.side[j], self.side[j + 1])
        return RailLoads.trusted(side, pos(self.s_rail[j], self.s_rail[j + 1]),
                                 pos(self.p_contact_W[j], self.p_contact_W[j + 1]), f, a0 | a1)

    def at_many(self, times, interpolation: str = "linear") -> tuple[np.ndarray, ...]:
        """:meth:`at` for the times ``(n,)`` s at once: ``(side (n,k), s_rail (n,k), p_contact_W (n,k,3),
        f_W (n,k,3), active (n,k))``, row i bit for bit the arrays of ``at(times[i])`` (the same element-wise
        arithmetic; samples exactly at the sample times)."""
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        tt = self.t
        if times.size and not (tt[0] - 1e-9 <= times.min() and times.max() <= tt[-1] + 1e-9):
            bad = times[(times < tt[0] - 1e-9) | (times > tt[-1] + 1e-9)][0]
            raise ValueError(f"LoadHistory.at: t = {bad} s outside the history [{tt[0]}, {tt[-1]}] s")
        if interpolation not in ("linear", "hold"):
            raise ValueError(f"LoadHistory.at: interpolation must be 'linear' or 'hold', got {interpolation!r}")
        if self.m == 1:
            z = np.zeros(times.size, np.int64)
            return self.side[z], self.s_rail[z], self.p_contact_W[z], self.f_W[z], self.active[z]
        j = np.minimum(np.maximum(np.searchsorted(tt, times, side="right") - 1, 0), self.m - 2)
        w = (times - tt[j]) / (tt[j + 1] - tt[j])
        if interpolation == "hold":
            i = np.where(w >= 1.0, j + 1, j)
            return self.side[i], self.s_rail[i], self.p_contact_W[i], self.f_W[i], self.active[i]
        a0, a1 = self.active[j], self.active[j + 1]
        both = a0 & a1
        w2, w3 = w[:, None], w[:, None, None]

        def pos(x, wk, shape):
            x0, x1 = x[j], x[j + 1]
            return np.where(both.reshape(shape), x0 + wk * (x1 - x0), np.where(a0.reshape(shape), x0, x1))

        n, k = j.size, self.k
        f0, f1 = self.f_W[j] * a0[..., None], self.f_W[j + 1] * a1[..., None]
        out = [np.where(a0 | ~a1, self.side[j], self.side[j + 1]), pos(self.s_rail, w2, (n, k)),
               pos(self.p_contact_W, w3, (n, k, 1)), f0 + w3 * (f1 - f0), a0 | a1]
        # at a sample time (w = 0 or 1) the sample itself, as at()
        for sel, i in ((w <= 0.0, j), (w >= 1.0, j + 1)):
            if sel.any():
                for arr, src in zip(out, (self.side, self.s_rail, self.p_contact_W, self.f_W, self.active)):
                    arr[sel] = src[i[sel]]
        return tuple(out)

    def save(self, path: str | Path) -> Path:
        """Write the history as a compressed ``.npz`` (the field names above, SI units)."""
        path = Path(path)
        with open_replacing(path, "wb") as fh:  # never through a symbolic link, never half-written
            np.savez_compressed(fh, t=self.t, side=self.side, s_rail=self.s_rail, p_contact_W=self.p_contact_W,
                                f_W=self.f_W, active=self.active, wheel=self.wheel)
        return path

    @staticmethod
    def load(path: str | Path) -> LoadHistory:
        """Read a history written by :meth:`save`; missing or malformed fields raise ConfigError."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"load history file {path} does not exist")
        with np.load(path) as d:
            missing = {"t", "side", "s_rail", "p_contact_W", "f_W", "active"} - set(d.files)
            if missing:
                raise ConfigError(f"{path}: missing arrays {sorted(missing)} in the load history")
            return LoadHistory(**{n: d[n] for n in d.files if n in LoadHistory.__dataclass_fields__})
