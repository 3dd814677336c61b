"""Contact loads on the rails at one time (:class:`RailLoads`): what :class:`track_fe.loads.simulation.TrackSimulation`
steps under (equations 20-22), with the optional implicit contact dampers of
:mod:`track_fe.dynamics.contact_damping`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["RailLoads"]


@dataclass(frozen=True)
class RailLoads:
    """Contact loads on the rails at one time for ``n`` contact points.

    ``side (n,)`` int (0 left, 1 right); ``s_rail (n,)`` m rail arc length; ``p_contact_W (n,3)`` m point on the
    rail surface; ``f_W (n,3)`` N force ON THE RAIL; ``active (n,)`` bool (default all True; inactive points
    carry no load whatever their force). Values must be finite. Built from a list of
    :class:`track_fe.loads.transfer.RailLoad` by :meth:`from_list`.

    Optional implicit contact dampers (:mod:`track_fe.dynamics.contact_damping`): ``c_W (n,3,3)`` N s/m, the
    linearization ``-d f_W / d v_rail`` of the force on the rail w.r.t. the rail material point velocity, and
    ``v_ref_W (n,3)`` m/s, the rail point velocity ``f_W`` was evaluated with; the track then applies
    ``f_W + c_W (v_ref_W - v_p)`` with its own rail point velocity v_p at the step end (both None: f_W as given).
    Optional interface stiffness Jacobians, likewise: ``k_W (n,3,3)`` N/m, ``-d f_W / d u_rail``, and
    ``u_ref_W (n,3)`` m, the rail point displacement ``f_W`` was evaluated with: ``+ k_W (u_ref_W - u_p)``.
    """

    side: np.ndarray
    s_rail: np.ndarray
    p_contact_W: np.ndarray
    f_W: np.ndarray
    active: np.ndarray | None = None
    c_W: np.ndarray | None = None
    v_ref_W: np.ndarray | None = None
    k_W: np.ndarray | None = None
    u_ref_W: np.ndarray | None = None

    def __post_init__(self):
        side = np.ascontiguousarray(np.atleast_1d(self.side), dtype=np.int64)
        n = side.shape[0]
        s = np.ascontiguousarray(np.atleast_1d(self.s_rail), dtype=np.float64)
        p = np.ascontiguousarray(self.p_contact_W, dtype=np.float64).reshape(-1, 3) if n else np.zeros((0, 3))
        f = np.ascontiguousarray(self.f_W, dtype=np.float64).reshape(-1, 3) if n else np.zeros((0, 3))
        act = np.ones(n, bool) if self.active is None else np.ascontiguousarray(np.atleast_1d(self.active), bool)
        if side.ndim != 1 or s.shape != (n,) or p.shape != (n, 3) or f.shape != (n, 3) or act.shape != (n,):
            raise ValueError(f"RailLoads: inconsistent shapes side {side.shape}, s_rail {s.shape}, p_contact_W "
                             f"{p.shape}, f_W {f.shape}, active {act.shape} (expected (n,), (n,), (n,3), (n,3), (n,))")
        if np.any((side != 0) & (side != 1)):
            raise ValueError(f"RailLoads: side must be 0 (left) or 1 (right), got {np.unique(side)}")
        for name, arr in (("s_rail", s), ("p_contact_W", p), ("f_W", f)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"RailLoads.{name} contains NaN or infinity")
        for name, arr in (("side", side), ("s_rail", s), ("p_contact_W", p), ("f_W", f), ("active", act)):
            object.__setattr__(self, name, arr)
        if (self.c_W is None) != (self.v_ref_W is None):
            raise ValueError("RailLoads: give both c_W and v_ref_W (implicit contact dampers) or neither")
        if (self.k_W is None) != (self.u_ref_W is None):
            raise ValueError("RailLoads: give both k_W and u_ref_W (interface stiffness) or neither")
        for cn, vn in (("c_W", "v_ref_W"), ("k_W", "u_ref_W")):
            if getattr(self, cn) is None:
                continue
            c = (np.ascontiguousarray(getattr(self, cn), dtype=np.float64).reshape(-1, 3, 3) if n
                 else np.zeros((0, 3, 3)))
            vr = np.ascontiguousarray(getattr(self, vn), dtype=np.float64).reshape(-1, 3) if n else np.zeros((0, 3))
            if c.shape != (n, 3, 3) or vr.shape != (n, 3):
                raise ValueError(f"RailLoads: {cn} {c.shape} / {vn} {vr.shape}, expected ({n},3,3) / ({n},3)")
            for name, arr in ((cn, c), (vn, vr)):
                if not np.all(np.isfinite(arr)):
                    raise ValueError(f"RailLoads.{name} contains NaN or infinity")
                object.__setattr__(self, name, arr)

    @property
    def n(self) -> int:
        return int(self.side.shape[0])

    @staticmethod
    def trusted(side, s_rail, p_contact_W, f_W, active, c_W=None, v_ref_W=None, k_W=None, u_ref_W=None) -> RailLoads:
        """Construct without checks or copies from arrays already of the right dtype and shape (e.g. slices of a
        validated :class:`track_fe.analyses.recorded.LoadHistory`): the per-step fast path."""
        obj = object.__new__(RailLoads)
        for name, val in (("side", side), ("s_rail", s_rail), ("p_contact_W", p_contact_W), ("f_W", f_W),
                          ("active", active), ("c_W", c_W), ("v_ref_W", v_ref_W), ("k_W", k_W), ("u_ref_W", u_ref_W)):
            object.__setattr__(obj, name, val)
        return obj

    @staticmethod
    def from_list(loads: Sequence) -> RailLoads:
        """From :class:`track_fe.loads.transfer.RailLoad` objects (one per contact point)."""
        if not loads:
            return RailLoads(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
        return RailLoads(np.array([ld.side for ld in loads]), np.array([ld.s_rail for ld in loads], float),
                         np.array([ld.p_contact_W for ld in loads], float), np.array([ld.f_W for ld in loads], float))
