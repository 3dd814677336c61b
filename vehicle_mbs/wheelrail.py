"""Wheel-rail forces for the four wheelsets, behind one small interface.

``WheelRail.evaluate(kins, rail_state, t) -> PointBatch`` (the arrays of ``contact.wheelset.ContactBatch``: per
wheelset the NSLOT patch slots of :mod:`contact.slots`, slot k on side k // NPATCH holding patch k % NPATCH of
that wheel; forces ON THE WHEEL, N, at ``p_wheel_W``;
totals ``force_W``, ``moment_W`` about the wheelset centre). :func:`wheelset_resultants` gives what the
multibody model applies.

* :class:`ContactWheelRail`: the real ``contact`` package (``contact.wheelset.evaluate_many``), warm-started;
  this is what the delivered vehicle uses (:func:`make_wheel_rail`).
* :class:`PlaceholderAdapter`: the linear test double of :mod:`vehicle_mbs.testing` (tests only).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from contact.slots import NSLOT, slot_index

__all__ = ["Kinematics", "WheelRail", "PointBatch", "PlaceholderAdapter", "ContactWheelRail",
           "wheelset_resultants", "batch_from_points", "make_wheel_rail"]


@dataclass(frozen=True)
class Kinematics:
    """Wheelset state (same field names as ``contact.wheelset.WheelsetKinematics``).

    p_S_W (3,) m centre; A_S_W (3,3) wheelset -> world; v_S_W (3,) m/s; omega_S_W (3,) rad/s (W); s_hint (m)
    centreline arc length near the wheelset."""

    p_S_W: np.ndarray
    A_S_W: np.ndarray
    v_S_W: np.ndarray
    omega_S_W: np.ndarray
    s_hint: float


@dataclass(frozen=True, eq=False)
class PointBatch:
    """Contact results of m wheelsets as arrays, slot axis NSLOT (the patch slots of :mod:`contact.slots`); the
    same fields as ``contact.wheelset.ContactBatch`` (forces ON THE WHEEL, N; moments about the wheelset centre,
    N m). Shapes: (m,NSLOT) scalars, (m,NSLOT,3) vectors, (m,NSLOT,3,3) A_contact_W, (m,3) totals."""

    active: np.ndarray
    s_rail: np.ndarray
    p_wheel_W: np.ndarray
    p_rail_W: np.ndarray
    A_contact_W: np.ndarray
    u_wheel: np.ndarray
    u_rail: np.ndarray
    penetration: np.ndarray
    a: np.ndarray
    b: np.ndarray
    nu_x: np.ndarray
    nu_y: np.ndarray
    phi: np.ndarray
    contact_angle: np.ndarray
    rolling_radius: np.ndarray
    N: np.ndarray
    f_normal_W: np.ndarray
    f_tangent_W: np.ndarray
    force_W: np.ndarray
    moment_W: np.ndarray


_SCALARS = ("s_rail", "u_wheel", "u_rail", "penetration", "a", "b", "nu_x", "nu_y", "phi", "contact_angle",
            "rolling_radius")


def batch_from_points(points_per_ws: Sequence[Sequence[Any]], p_S: np.ndarray) -> PointBatch:
    """PointBatch from per-wheelset lists of ContactPoint-like objects (``side``, ``patch`` attributes: slot
    ``contact.slots.slot_index(side, patch)``)."""
    m = len(points_per_ws)
    d: dict[str, np.ndarray] = {k: np.zeros((m, NSLOT)) for k in _SCALARS + ("N",)}
    d.update(active=np.zeros((m, NSLOT), bool), p_wheel_W=np.zeros((m, NSLOT, 3)), p_rail_W=np.zeros((m, NSLOT, 3)),
             A_contact_W=np.zeros((m, NSLOT, 3, 3)), f_normal_W=np.zeros((m, NSLOT, 3)),
             f_tangent_W=np.zeros((m, NSLOT, 3)))
    for i, pts in enumerate(points_per_ws):
        for p in pts:
            k = slot_index(int(p.side), int(p.patch))
            if not p.active:
                continue
            d["active"][i, k] = True
            for name in _SCALARS:
                d[name][i, k] = float(getattr(p, name, 0.0))
            for name in ("p_wheel_W", "p_rail_W", "A_contact_W", "f_normal_W", "f_tangent_W"):
                d[name][i, k] = getattr(p, name)
            d["N"][i, k] = float(np.linalg.norm(p.f_normal_W))
    f = d["f_normal_W"] + d["f_tangent_W"]
    d["force_W"] = f.sum(axis=1)
    d["moment_W"] = np.cross(d["p_wheel_W"] - p_S[:, None], f).sum(axis=1)
    return PointBatch(**d)


def wheelset_resultants(batch: Any, p_S: np.ndarray, *, normal_only: bool = False):
    """Forces (m,3) N and moments (m,3) N m about the wheelset centres p_S (m,3), ON the wheelsets.

    ``normal_only`` (settling at rest, where creepages are undefined): F = sum f_n, M = sum (p_w - p_S) x f_n."""
    if not normal_only:
        return np.asarray(batch.force_W, dtype=float), np.asarray(batch.moment_W, dtype=float)
    act = np.asarray(batch.active)[..., None]
    fn = np.where(act, batch.f_normal_W, 0.0)
    return fn.sum(axis=1), np.cross(np.asarray(batch.p_wheel_W) - p_S[:, None], fn).sum(axis=1)


class WheelRail:
    """Interface: ``evaluate(kins (4 Kinematics), rail_state callable or None, t) -> PointBatch-like``."""

    def evaluate(self, kins: Sequence[Kinematics], rail_state: Callable | None, t: float) -> Any:
        raise NotImplementedError

    def get_state(self) -> Any:
        """Warm-start state for checkpoint/restore (deep-copyable)."""
        return None

    def set_state(self, state: Any) -> None:
        pass


@dataclass
class PlaceholderAdapter(WheelRail):
    """The test double: :class:`vehicle_mbs.testing.PlaceholderWheelRail` on each wheelset (tests only)."""

    geometry: Any
    model: Any

    def evaluate(self, kins, rail_state, t):
        pts = [self.model.evaluate(self.geometry, k, rail_state) for k in kins]
        return batch_from_points(pts, np.array([k.p_S_W for k in kins]))


class ContactWheelRail(WheelRail):
    """The ``contact`` package: ``contact.wheelset.evaluate_many`` for the 4 wheelsets, warm-started."""

    def __init__(self, model: Any, geometry: Any):
        from contact import wheelset as cw

        self._cw = cw
        self.model = model
        self.geometry = geometry
        self._warm: Any = None

    def evaluate(self, kins, rail_state, t):
        cw = self._cw
        ks = [cw.WheelsetKinematics(p_S_W=k.p_S_W, A_S_W=k.A_S_W, v_S_W=k.v_S_W, omega_S_W=k.omega_S_W,
                                    s_hint=k.s_hint) for k in kins]
        batch, self._warm = cw.evaluate_many(self.model, self.geometry, ks, rail_state=rail_state, warm=self._warm)
        return batch

    def evaluate_arrays(self, p_S, A_S, v_S, w_S, s_hint, rail_state, t):
        """:meth:`evaluate` on stacked arrays, p_S, v_S, w_S (4,3) m, m/s, rad/s, A_S (4,3,3), s_hint (4,) m (W):
        the same call of the contact package without building per-wheelset objects."""
        batch, self._warm = self._cw.evaluate_arrays(self.model, self.geometry, p_S, A_S, v_S, w_S, s_hint,
                                                     rail_state, self._warm)
        return batch

    def get_state(self):
        return copy.deepcopy(self._warm)

    def set_state(self, state):
        self._warm = copy.deepcopy(state)


def make_wheel_rail(vehicle: Any, geometry: Any, contact: Any = None) -> WheelRail:
    """The delivered wheel-rail model for ``vehicle`` (VehicleParams) on ``geometry``: the contact package with
    the vehicle's wheel profile, flange-back spacing, nominal radius and friction coefficient."""
    from .contact_setup import build_contact_model

    return ContactWheelRail(build_contact_model(vehicle, contact), geometry)
