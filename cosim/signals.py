"""Plain data exchanged between the vehicle and the track (frozen dataclasses of numpy arrays, SI units).

``ContactLoads`` is what the vehicle sends: the wheel-rail loads of all its contact points (a fixed set: the
``NPATCH`` patch slots of every wheel, :mod:`contact.slots`; inactive points carry zero force) at ``m`` sample
times inside one macro step.
It carries what the track needs for equations 20-22 of the paper: the rail ``side``, the rail arc length
``s_rail`` of the contact point (equation 10 natural coordinate), the point on the rail surface ``p_contact_W`` (so the
track forms the lever arm s = p_contact_W - r_centroid_W of equation 20) and the force on the rail ``f_W``.

``RailStates`` is what the track sends: displacement ``u_W``, small rotation ``theta_W`` and their time derivatives
of the rail centroid (equation 10) at ``k`` stations (side, s_rail) chosen by the vehicle around its wheels, at one
time. The vehicle interpolates them in s and in time inside a macro step and adds them to the design rail position
(equation 11).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import ProtocolError

__all__ = ["ContactLoads", "RailStates", "Stations", "all_finite", "order_in_wheel"]

_ZEROS: dict[int, np.ndarray] = {}  # read-only zero vectors by length, for all_finite
# 0 * inf in all_finite sets the invalid flag: that is how it detects infinity, not something to warn about
warnings.filterwarnings("ignore", message="invalid value encountered in dot", category=RuntimeWarning,
                        module=__name__)


def all_finite(a: np.ndarray) -> bool:
    """True when the C-contiguous float64 array ``a`` holds no NaN and no infinity.

    Why a dot product with zeros: in IEEE 754 arithmetic 0 * x is (+-)0 for every finite x and NaN for NaN or
    +-inf, so sum(0 * a) is exactly 0 for finite data (it cannot overflow, unlike sum(a)) and NaN as soon as one
    element is not finite. That is one BLAS call instead of ``np.isfinite(a).all()`` (a temporary bool array and
    a reduction): about half the time at the ~10 small arrays checked per macro-step exchange."""
    n = a.size
    z = _ZEROS.get(n)
    if z is None:
        if len(_ZEROS) > 256:
            _ZEROS.clear()
        z = _ZEROS[n] = np.zeros(n)
        z.flags.writeable = False
    try:
        return math.isfinite(a.ravel().dot(z))
    except (FloatingPointError, RuntimeWarning):  # 0 * inf under np.seterr(invalid="raise") or -W error
        return False


def order_in_wheel(wheel: np.ndarray) -> np.ndarray:
    """(n,) int: the rank of every point among the points of its wheel, in array order (0, 1, ... per wheel)."""
    wheel = np.asarray(wheel, dtype=np.int64).reshape(-1)
    out = np.zeros(wheel.shape, np.int64)
    seen: dict[int, int] = {}
    for i, w in enumerate(wheel.tolist()):
        out[i] = seen.get(w, 0)
        seen[w] = out[i] + 1
    return out


def _increasing(t: np.ndarray) -> bool:
    """t[i] < t[i+1] for all i (False if any comparison involves NaN)."""
    if t.size <= 32:  # the usual 1-10 samples: Python floats beat three numpy calls
        tl = t.tolist()
        return all(a < b for a, b in zip(tl, tl[1:]))
    return bool((t[1:] > t[:-1]).all())


def _float_array(owner: str, name: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``shape`` with finite values, else ProtocolError."""
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ProtocolError(f"{owner}.{name} has shape {arr.shape}, expected {shape}")
    if not all_finite(arr):
        raise ProtocolError(f"{owner}.{name} contains NaN or infinity; refusing to use it")
    return arr


def _set_stations(obj, owner: str) -> np.ndarray:
    """Check and set ``obj.side (k,)`` int and ``obj.s_rail (k,)`` m (equal 1-d shapes, finite arc lengths) of a
    frozen dataclass; ``owner`` prefixes the error (``"stations: "``, ``"RailStates."``). Returns the side array."""
    side = np.ascontiguousarray(obj.side, dtype=np.int64)
    s = np.ascontiguousarray(obj.s_rail, dtype=np.float64)
    if side.ndim != 1 or s.shape != side.shape:
        raise ProtocolError(f"{owner}side {side.shape} and s_rail {s.shape} must be equal 1-d shapes")
    if not all_finite(s):
        raise ProtocolError(f"{owner}s_rail contains NaN or infinity; refusing to use it")
    object.__setattr__(obj, "side", side)
    object.__setattr__(obj, "s_rail", s)
    return side


@dataclass(frozen=True)
class Stations:
    """Where the vehicle needs the rail state: ``side (k,)`` int (0 left, 1 right), ``s_rail (k,)`` m."""

    side: np.ndarray
    s_rail: np.ndarray

    def __post_init__(self):
        _set_stations(self, "stations: ")


@dataclass(frozen=True)
class ContactLoads:
    """Loads ON THE RAILS at ``m`` times for ``n`` contact points.

    Fields: ``t (m,)`` s; ``side (n,)`` int 0 left / 1 right; ``wheel (n,)`` int wheel index (for logs);
    ``patch (n,)`` int the point's patch index on its wheel (default None: the order of the wheel's points,
    0, 1, ...; equations 20-22 treat every point alike, the index is for records and figures);
    ``s_rail (m,n)`` m rail arc length of the contact point; ``p_contact_W (m,n,3)`` m contact point on the rail
    surface; ``f_W (m,n,3)`` N force on the rail; ``active (m,n)`` bool (inactive points have zero force).
    Optional, together (the implicit contact dampers of :mod:`track_fe.dynamics.contact_damping`): ``c_W (m,n,3,3)``
    N s/m, ``-d f_W / d v_rail`` (:mod:`contact.rail_damping`), and ``v_ref_W (m,n,3)`` m/s, the rail material
    point velocity f_W was evaluated with; the track applies ``f_W + c_W (v_ref_W - v_rail)``.
    Optional, together (the interface stiffness Jacobians, ``[cosim.coupling] interface_jacobians``):
    ``k_W (m,n,3,3)`` N/m, ``-d f_W / d u_rail`` (the patch's tangent normal stiffness ``n_exp N / delta`` along
    its normal, :func:`vehicle_mbs.linearization.stiffness_penetration`), and ``u_ref_W (m,n,3)`` m, the rail
    material point displacement f_W was evaluated with; the track applies ``f_W + k_W (u_ref_W - u_rail)``
    (implicitly, :mod:`track_fe.dynamics.contact_damping`) besides the damper term.
    """

    t: np.ndarray
    side: np.ndarray
    wheel: np.ndarray
    s_rail: np.ndarray
    p_contact_W: np.ndarray
    f_W: np.ndarray
    active: np.ndarray
    c_W: np.ndarray | None = None
    v_ref_W: np.ndarray | None = None
    patch: np.ndarray | None = None
    k_W: np.ndarray | None = None
    u_ref_W: np.ndarray | None = None

    def __post_init__(self):
        t = np.atleast_1d(np.ascontiguousarray(self.t, dtype=np.float64))
        side = np.ascontiguousarray(self.side, dtype=np.int64)
        wheel = np.ascontiguousarray(self.wheel, dtype=np.int64)
        if t.ndim != 1 or side.ndim != 1 or wheel.shape != side.shape:
            raise ProtocolError(f"ContactLoads: t {t.shape}, side {side.shape}, wheel {wheel.shape} inconsistent")
        patch = order_in_wheel(wheel) if self.patch is None else np.ascontiguousarray(self.patch, dtype=np.int64)
        if patch.shape != side.shape:
            raise ProtocolError(f"ContactLoads: patch {patch.shape} and side {side.shape} inconsistent")
        object.__setattr__(self, "patch", patch)
        m, n = t.shape[0], side.shape[0]
        if not all_finite(t):
            raise ProtocolError(f"ContactLoads.t contains NaN or infinity; refusing to use it (t = {t})")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "side", side)
        object.__setattr__(self, "wheel", wheel)
        for name, shape in (("s_rail", (m, n)), ("p_contact_W", (m, n, 3)), ("f_W", (m, n, 3))):
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if arr.shape != shape:
                raise ProtocolError(f"ContactLoads.{name} has shape {arr.shape}, expected {shape} (m={m}, n={n})")
            if not all_finite(arr):
                raise ProtocolError(f"ContactLoads.{name} contains NaN or infinity; refusing to use it")
            object.__setattr__(self, name, arr)
        active = np.ascontiguousarray(self.active, dtype=np.bool_)
        if active.shape != (m, n):
            raise ProtocolError(f"ContactLoads.active has shape {active.shape}, expected {(m, n)} (m={m}, n={n})")
        object.__setattr__(self, "active", active)
        if m > 1 and not _increasing(t):
            raise ProtocolError(f"ContactLoads.t must increase strictly, got {t}")
        if (self.c_W is None) != (self.v_ref_W is None):
            raise ProtocolError("ContactLoads: c_W and v_ref_W (contact dampers) come together or not at all")
        if self.c_W is not None:
            for name, shape in (("c_W", (m, n, 3, 3)), ("v_ref_W", (m, n, 3))):
                object.__setattr__(self, name, _float_array("ContactLoads", name, getattr(self, name), shape))
        if (self.k_W is None) != (self.u_ref_W is None):
            raise ProtocolError("ContactLoads: k_W and u_ref_W (interface stiffness) come together or not at all")
        if self.k_W is not None:
            for name, shape in (("k_W", (m, n, 3, 3)), ("u_ref_W", (m, n, 3))):
                object.__setattr__(self, name, _float_array("ContactLoads", name, getattr(self, name), shape))

    def _optional(self, sl) -> dict:
        """The optional arrays (dampers, stiffness) of the samples ``sl`` (a slice), as keyword arguments."""
        out = {}
        for a, b in (("c_W", "v_ref_W"), ("k_W", "u_ref_W")):
            if getattr(self, a) is not None:
                out[a], out[b] = getattr(self, a)[sl], getattr(self, b)[sl]
        return out

    @property
    def m(self) -> int:
        return int(self.t.shape[0])

    @property
    def n(self) -> int:
        return int(self.side.shape[0])

    def sample(self, i: int) -> ContactLoads:
        """The i-th sample time alone (m = 1)."""
        sl = slice(i, i + 1) if i >= 0 else slice(self.m + i, self.m + i + 1)
        return ContactLoads(self.t[sl], self.side, self.wheel, self.s_rail[sl], self.p_contact_W[sl],
                            self.f_W[sl], self.active[sl], patch=self.patch, **self._optional(sl))

    @staticmethod
    def concat(parts: list[ContactLoads]) -> ContactLoads:
        """Join batches of the same contact points along time."""
        first = parts[0]
        damp = {}
        for a, b in (("c_W", "v_ref_W"), ("k_W", "u_ref_W")):
            if all(getattr(p, a) is not None for p in parts):
                damp[a] = np.concatenate([getattr(p, a) for p in parts])
                damp[b] = np.concatenate([getattr(p, b) for p in parts])
        return ContactLoads(
            np.concatenate([p.t for p in parts]), first.side, first.wheel,
            np.concatenate([p.s_rail for p in parts]), np.concatenate([p.p_contact_W for p in parts]),
            np.concatenate([p.f_W for p in parts]), np.concatenate([p.active for p in parts]), patch=first.patch,
            **damp,
        )

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: getattr(self, k) for k in ("t", "side", "wheel", "patch", "s_rail", "p_contact_W", "f_W", "active")}
        if self.c_W is not None:
            out["c_W"], out["v_ref_W"] = self.c_W, self.v_ref_W
        if self.k_W is not None:
            out["k_W"], out["u_ref_W"] = self.k_W, self.u_ref_W
        return out


@dataclass(frozen=True)
class RailStates:
    """Rail centroid state (equation 10) at ``k`` stations at time ``t`` (s).

    ``side (k,)`` int, ``s_rail (k,)`` m, ``u_W (k,3)`` m displacement, ``theta_W (k,3)`` rad small rotation,
    ``du_W (k,3)`` m/s and ``dtheta_W (k,3)`` rad/s their time derivatives, all in the world frame.
    """

    t: float
    side: np.ndarray
    s_rail: np.ndarray
    u_W: np.ndarray
    theta_W: np.ndarray
    du_W: np.ndarray
    dtheta_W: np.ndarray

    def __post_init__(self):
        t = float(self.t)
        if not math.isfinite(t):
            raise ProtocolError(f"RailStates.t is {t}; refusing to use it")
        object.__setattr__(self, "t", t)
        side = _set_stations(self, "RailStates.")
        shape = (side.shape[0], 3)
        for name in ("u_W", "theta_W", "du_W", "dtheta_W"):
            object.__setattr__(self, name, _float_array("RailStates", name, getattr(self, name), shape))

    @property
    def k(self) -> int:
        return int(self.side.shape[0])

    def vector(self, velocity_scale: float = 1.0) -> np.ndarray:
        """The interface vector used by the implicit scheme: [u, theta, scale*du, scale*dtheta] flattened (4k*3,)."""
        return np.concatenate([self.u_W.ravel(), self.theta_W.ravel(),
                               velocity_scale * self.du_W.ravel(), velocity_scale * self.dtheta_W.ravel()])

    def with_vector(self, x: np.ndarray, velocity_scale: float = 1.0) -> RailStates:
        k3 = 3 * self.k
        parts = [x[i * k3:(i + 1) * k3].reshape(self.k, 3) for i in range(4)]
        return RailStates(self.t, self.side, self.s_rail, parts[0], parts[1],
                          parts[2] / velocity_scale, parts[3] / velocity_scale)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in ("side", "s_rail", "u_W", "theta_W", "du_W", "dtheta_W")}
