"""The two track modes behind one interface: rigid, and flexible with the rail state supplied from outside.

The vehicle asks its track mode once per vehicle step for a ``rail_state(side, s_rail)`` callable valid at
simulated run time ``t`` (the contact package's hook, docs/interfaces.md: a ``RailSectionState``-like object with
the rail centroid's displacement ``u_W`` (m), small rotation ``theta_W`` (rad) and their rates (m/s, rad/s), all
(3,) in W, or ``None`` where the rail is undeformed).

* :class:`RigidTrack`: the rail is where the geometry says: ``rail_state_at(t)`` is ``None``.
* :class:`FlexibleTrack`: a :class:`RailStateProvider` (the co-simulation, or a prescribed field in tests)
  answers ``rail_state(side, s_rail, t)``; the co-simulation interpolates inside its macro step. Whatever it
  returns is normalized to :class:`RailState`, which carries every field spelling in use (``v_W``/``omega_W`` of
  ``track_fe.loads.transfer.RailSectionState``, ``u_dot_W``/``theta_dot_W`` read by ``contact``).
  The loads the vehicle puts on the rail come back as ``RailLoad`` records from the simulation's outputs.

:class:`PrescribedRailMotion` is a provider from a Python function (tests, what-if studies).

The callable a :class:`FlexibleTrack` hands out is a :class:`RailStateQuery`: besides the one-point call it has
``many(side, s_rail (n,)) -> (u_W, theta_W, v_W, omega_W)`` (each (n,3), zeros where undeformed), which the
contact model and the linearization use for all their points at once. A provider with a vectorized
``rail_states(side, s_rail (n,), t)`` (the co-simulation's) answers it without a Python object per point;
otherwise ``many`` asks ``rail_state`` point by point. Both give the same numbers (tests/test_rail_state_queries.py).
A provider may also say that the rails are undeformed everywhere right now (``is_undeformed()`` True: the
co-simulation's provider before any field is set, i.e. the rigid-track extraction); the query is then ``None``, as
for :class:`RigidTrack`, which gives the same contact and loads (zero displacements and rates add nothing) without
asking for zeros at every contact point of every step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = ["RailState", "as_rail_state", "RailStateProvider", "TrackMode", "RigidTrack", "FlexibleTrack",
           "RailStateQuery", "PrescribedRailMotion"]


@dataclass(frozen=True)
class RailState:
    """Rail cross-section state at the centroid (equation 10): ``side``, ``s_rail`` (m), ``u_W`` (3,) m,
    ``theta_W`` (3,) rad, ``v_W`` (3,) m/s, ``omega_W`` (3,) rad/s, all in the world frame; aliases
    ``u_dot_W``/``du_W`` = v_W and ``theta_dot_W``/``dtheta_W`` = omega_W."""

    side: int
    s_rail: float
    u_W: np.ndarray
    theta_W: np.ndarray
    v_W: np.ndarray
    omega_W: np.ndarray

    @property
    def u_dot_W(self) -> np.ndarray:
        return self.v_W

    @property
    def theta_dot_W(self) -> np.ndarray:
        return self.omega_W

    @property
    def du_W(self) -> np.ndarray:
        return self.v_W

    @property
    def dtheta_W(self) -> np.ndarray:
        return self.omega_W


def as_rail_state(st: Any, side: int, s_rail: float) -> RailState | None:
    """Normalize any RailSectionState-like object (or None) to :class:`RailState`."""
    if st is None or isinstance(st, RailState):
        return st

    def pick(*names):
        for n in names:
            v = getattr(st, n, None)
            if v is not None:
                return np.asarray(v, dtype=float).reshape(3)
        return np.zeros(3)

    return RailState(side, float(s_rail), pick("u_W"), pick("theta_W"), pick("v_W", "u_dot_W", "du_W"),
                     pick("omega_W", "theta_dot_W", "dtheta_W"))


class RailStateProvider(Protocol):
    """Supplies the rail displacement and velocity at any rail arc length and time (co-simulation side)."""

    def rail_state(self, side: int, s_rail: float, t: float) -> Any | None:
        """State of rail ``side`` (0 left, 1 right) at ``s_rail`` (m), run time ``t`` (s); None if undeformed.

        Optional: ``is_undeformed() -> bool``, True when every rail state is None (or zero) at any s and t for
        now; :meth:`FlexibleTrack.rail_state_at` then hands out None (the rigid track's query)."""


class TrackMode(Protocol):
    geometry: Any

    def rail_state_at(self, t: float) -> Callable[[int, float], Any] | None:
        """The ``rail_state(side, s_rail)`` callable for the contact at run time ``t`` (s), or None (rigid)."""


@dataclass
class RigidTrack:
    """Rigid rails exactly where the geometry puts them."""

    geometry: Any

    def rail_state_at(self, t: float):
        return None


@dataclass
class FlexibleTrack:
    """Rails displaced by ``provider.rail_state(side, s_rail, t)`` (m, m/s in W at the rail centroid)."""

    geometry: Any
    provider: RailStateProvider

    def rail_state_at(self, t: float) -> RailStateQuery | None:
        undeformed = getattr(self.provider, "is_undeformed", None)
        if undeformed is not None and undeformed():
            return None  # rails undeformed everywhere now: the rigid track's query (module doc)
        return RailStateQuery(self.provider, t)


class RailStateQuery:
    """The rail state at run time ``t`` (s): ``query(side, s_rail)`` -> :class:`RailState` or None (one point),
    ``query.many(side, s_rail (n,))`` -> (u_W, theta_W, v_W, omega_W), each (n,3) in m, rad, m/s, rad/s (W)."""

    __slots__ = ("provider", "t", "_many")

    def __init__(self, provider: RailStateProvider, t: float):
        self.provider, self.t = provider, float(t)
        self._many = getattr(provider, "rail_states", None)

    def __call__(self, side: int, s_rail: float) -> RailState | None:
        return as_rail_state(self.provider.rail_state(side, s_rail, self.t), side, s_rail)

    def many(self, side: int, s_rail: np.ndarray):
        s_rail = np.asarray(s_rail, dtype=float)
        if self._many is not None:
            return self._many(int(side), s_rail, self.t)
        from contact.surfaces import section_states

        return section_states(self.__call__, side, s_rail)  # the bound method has no ``many``: point by point


@dataclass
class PrescribedRailMotion:
    """Provider from ``func(side, s_rail, t) -> (u_W (3,), v_W (3,))`` (m, m/s) or None; rotations zero."""

    func: Callable[[int, float, float], Any]

    def rail_state(self, side: int, s_rail: float, t: float):
        r = self.func(side, s_rail, t)
        if r is None:
            return None
        u, du = r
        z = np.zeros(3)
        return RailState(side, float(s_rail), np.asarray(u, dtype=float), z, np.asarray(du, dtype=float), z)
