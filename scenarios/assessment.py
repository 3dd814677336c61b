"""Running-safety and track-loading quantities of one run, after the conventions of EN 14363 (pure functions).

Every function here takes numpy arrays and returns numbers or arrays; nothing reads files or runs a model
(:mod:`scenarios.point_signals` turns a run's outputs into the arrays, :mod:`scenarios.sweep` calls
:func:`assess`). The definitions, with the limits they are compared with, are in docs/assessment.md.

Signals are functions of the distance travelled: ``x (n,)`` m, the wheelset's centreline arc length, strictly
increasing. A signal is taken as piecewise linear between its samples, so :func:`sliding_mean` is the exact mean
over the window of that interpolant (trapezoidal integration with the window ends interpolated), whatever the
sample spacing.

Conventions (:mod:`vehicle_mbs.outputs`): wheels ``w = 2 * wheelset + side`` (side 0 left, 1 right); ``Q`` (N)
the wheel load, ``Y`` (N) the lateral force of the wheel on the rail, positive towards the outside of that rail
(so flange contact on either side gives Y > 0), ``Y/Q`` the derailment quotient; the lateral force on the track
of wheelset k along +eta_c (to the left) is ``Y[2k] - Y[2k + 1]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "LIMITS",
    "QUANTITIES",
    "AssessmentSettings",
    "assess",
    "max_flange_angle",
    "nadal_limit",
    "prudhomme_limit",
    "quantile",
    "sliding_mean",
    "track_shift_force",
    "unloading",
]

#: EN 14363 defaults: 2 m sliding mean, evaluated every 0.5 m, 99.85 % quantile
WINDOW = 2.0
STEP = 0.5
QUANTILE = 0.9985


@dataclass(frozen=True)
class AssessmentSettings:
    """How the quantities are evaluated: ``window`` (m) of the sliding mean, ``step`` (m) between its centres,
    ``quantile`` (-) of the sliding means, the wheelset arc-length range ``s_from``..``s_to`` (m, None: all)
    assessed, ``alpha`` (-) the Prud'homme factor (1.0 passenger vehicles, 0.85 freight wagons)."""

    window: float = WINDOW
    step: float = STEP
    quantile: float = QUANTILE
    s_from: float | None = None
    s_to: float | None = None
    alpha: float = 1.0


def _check_x(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {x.shape}")
    if x.size >= 2 and not np.all(np.diff(x) > 0):
        raise ValueError("x (m) must increase strictly (a signal along the distance travelled)")
    return x


def _integral_at(x: np.ndarray, y: np.ndarray, F: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Exact integral of the piecewise-linear y(x) from x[0] to each xq (x[0] <= xq <= x[-1]); y (n, ...)."""
    i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
    h = (xq - x[i])
    frac = (h / (x[i + 1] - x[i])).reshape((-1,) + (1,) * (y.ndim - 1))
    yq = y[i] + (y[i + 1] - y[i]) * frac
    return F[i] + h.reshape(frac.shape) * 0.5 * (y[i] + yq)


def sliding_mean(x, y, window: float = WINDOW, step: float | None = STEP) -> tuple[np.ndarray, np.ndarray]:
    """Sliding mean of ``y(x)`` over ``window`` (m): ``m(c) = (1/L) int_{c-L/2}^{c+L/2} y dx``, y piecewise linear.

    Centres ``c`` run from ``x[0] + L/2`` to ``x[-1] - L/2`` every ``step`` m (None: at the samples that far
    inside), so every window lies inside the data. Returns ``(c (m,), m (m, ...))``; both empty when the data
    span less than one window. ``x (n,)`` m strictly increasing, ``y (n, ...)``.
    """
    x = _check_x(x)
    y = np.asarray(y, dtype=float)
    if y.shape[:1] != x.shape:
        raise ValueError(f"y has {y.shape[:1]} samples along x, x has {x.shape}")
    if not (window > 0 and math.isfinite(window)):
        raise ValueError(f"window = {window!r} m must be positive")
    empty = (np.zeros(0), np.zeros((0,) + y.shape[1:]))
    if x.size < 2 or x[-1] - x[0] < window:
        return empty
    lo, hi = x[0] + 0.5 * window, x[-1] - 0.5 * window
    if step is None:
        c = x[(x >= lo) & (x <= hi)]
    else:
        if not (step > 0 and math.isfinite(step)):
            raise ValueError(f"step = {step!r} m must be positive")
        c = lo + step * np.arange(math.floor((hi - lo) / step + 1e-9) + 1)
    if c.size == 0:
        return empty
    dx = np.diff(x).reshape((-1,) + (1,) * (y.ndim - 1))
    F = np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(0.5 * (y[1:] + y[:-1]) * dx, axis=0)])
    a = _integral_at(x, y, F, np.clip(c - 0.5 * window, x[0], x[-1]))
    b = _integral_at(x, y, F, np.clip(c + 0.5 * window, x[0], x[-1]))
    return c, (b - a) / window


def quantile(values, q: float = QUANTILE) -> float:
    """The ``q`` quantile (-, 0..1) of ``values``, linear between order statistics (numpy's default, the
    Hazen-type rank ``q (n - 1)``); NaN for no values."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    return float(np.quantile(v, q)) if v.size else float("nan")


def nadal_limit(flange_angle: float, mu: float) -> float:
    """Nadal's flange-climb limit ``(Y/Q)_lim = (tan g - mu) / (1 + mu tan g)`` (-), flange angle g (rad),
    friction coefficient mu (-)."""
    t = math.tan(flange_angle)
    return (t - mu) / (1.0 + mu * t)


def prudhomme_limit(axle_load: float, alpha: float = 1.0) -> float:
    """Prud'homme's track-shift-force limit ``alpha (10 kN + P / 3)`` (N) for the static axle load P (N).

    (EN 14363 writes it ``alpha (10 + 2 Q0 / 3)`` kN with 2 Q0 = P in kN; in newtons 10 kN + P/3 is the same.)"""
    return alpha * (10.0e3 + axle_load / 3.0)


def max_flange_angle(y, z) -> float:
    """Largest flange angle (rad) of a wheel profile: ``max atan(-dz/dy)`` over the flange flank, from the flange
    tip (largest radius offset z) towards the tread. ``y (n,)`` m lateral (field side positive, flange at
    negative y, as :class:`contact.profiles.WheelProfile`), ``z (n,)`` m radius offset."""
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    tip = int(np.argmax(z))
    dy, dz = np.diff(y[tip:]), np.diff(z[tip:])
    ok = dy > 0
    if not ok.any():
        raise ValueError("the wheel profile has no flank between its flange tip and the tread")
    return float(np.max(np.arctan2(-dz[ok], dy[ok])))


def track_shift_force(Y_left, Y_right) -> np.ndarray:
    """Lateral force of a wheelset on the track along +eta_c (N): ``Y_left - Y_right`` (each Y positive
    towards the outside of its rail)."""
    return np.asarray(Y_left, dtype=float) - np.asarray(Y_right, dtype=float)


def unloading(Q, Q0) -> np.ndarray:
    """Wheel unloading ``dQ / Q0 = (Q0 - Q) / Q0`` (-): 1 for a lifted wheel, < 0 for an extra load."""
    Q0 = np.asarray(Q0, dtype=float)
    return (Q0 - np.asarray(Q, dtype=float)) / Q0


#: quantity -> (unit, definition in one line); docs/assessment.md has the full definitions
QUANTITIES = {
    "YQ_max": ("-", "max over wheels and positions of the 2 m sliding mean of Y/Q"),
    "YQ_q": ("-", "max over wheels of the 99.85 % quantile of the 2 m sliding mean of Y/Q"),
    "YQ_wheel": ("-", "wheel (2 wheelset + side) of YQ_max"),
    "YQ_limit": ("-", "Nadal's limit for the wheel profile's largest flange angle and the friction coefficient"),
    "sumY_max": ("N", "max over wheelsets of |2 m sliding mean of Y_left - Y_right| (track shift force)"),
    "sumY_q": ("N", "max over wheelsets of the 99.85 % quantile of |2 m sliding mean of the track shift force|"),
    "sumY_wheelset": ("-", "wheelset of sumY_max"),
    "sumY_limit": ("N", "Prud'homme's limit alpha (10 kN + P/3) for the smallest static axle load P"),
    "Q_max": ("N", "max over wheels and samples of the wheel load Q"),
    "Q_q": ("N", "max over wheels of the 99.85 % quantile of Q"),
    "dQ_Q0_max": ("-", "max over wheels and samples of the unloading (Q0 - Q) / Q0"),
    "dQ_Q0_limit": ("-", "0.6, EN 14363's wheel-unloading limit of the quasi-static twist test (a reference)"),
    "rail_vertical_max": ("m", "max |vertical displacement| of the rails under the wheels (FE track)"),
    "rail_lateral_max": ("m", "max |lateral displacement| of the rails under the wheels (FE track)"),
    "obs_vertical_max": ("m", "max |vertical rail displacement| at the observation points (FE track)"),
    "obs_lateral_max": ("m", "max |lateral rail displacement| at the observation points (FE track)"),
    "pad_vertical_max": ("N", "max |vertical force| of a rail pad (FE track)"),
    "pad_lateral_max": ("N", "max |lateral force| of a rail pad (FE track)"),
    "ballast_vertical_max": ("N", "max |vertical force| of a ballast spring below a sleeper (FE track)"),
    "ballast_lateral_max": ("N", "max |lateral force| of a ballast spring below a sleeper (FE track)"),
}

#: quantity -> the quantity holding its limit (drawn in the plots)
LIMITS = {"YQ_max": "YQ_limit", "YQ_q": "YQ_limit", "sumY_max": "sumY_limit", "sumY_q": "sumY_limit",
          "dQ_Q0_max": "dQ_Q0_limit"}

#: EN 14363's limit of the wheel unloading in the quasi-static twist test (-)
UNLOADING_LIMIT = 0.6


_TRACK_PREFIXES = ("rail_", "obs_", "pad_", "ballast_")


def _in_range(x: np.ndarray, settings: AssessmentSettings) -> np.ndarray:
    m = np.ones(x.shape, bool)
    if settings.s_from is not None:
        m &= x >= settings.s_from
    if settings.s_to is not None:
        m &= x <= settings.s_to
    return m


def assess(s_ws, Q, Y, YQ, Q0, *, flange_angle: float, mu: float,
           settings: AssessmentSettings = AssessmentSettings()) -> dict[str, float]:
    """The vehicle quantities of :data:`QUANTITIES` from one run's wheel signals.

    Args:
        s_ws: (n, 4) m centreline arc length of each wheelset, increasing in time.
        Q, Y, YQ: (n, 8) wheel loads (N), lateral forces (N), derailment quotients (-) (conventions above).
        Q0: (8,) N static wheel loads.
        flange_angle: rad, the wheel profile's largest flange angle; mu: friction coefficient (-).
    Each wheel is assessed over the samples where its wheelset lies in ``settings.s_from``..``s_to``; the
    sliding means are taken along its wheelset's arc length. Quantities without samples are NaN.
    """
    s_ws, Q, Y, YQ = (np.asarray(a, dtype=float) for a in (s_ws, Q, Y, YQ))
    Q0 = np.asarray(Q0, dtype=float)
    out = {k: float("nan") for k in QUANTITIES if not k.startswith(_TRACK_PREFIXES)}
    out["YQ_limit"] = nadal_limit(flange_angle, mu)
    P = Q0.reshape(4, 2).sum(axis=1)
    out["sumY_limit"] = prudhomme_limit(float(P.min()), settings.alpha)
    out["dQ_Q0_limit"] = UNLOADING_LIMIT
    yq_max, yq_q, sy_max, sy_q = [], [], [], []
    q_max, q_q, dq = [], [], []
    for k in range(4):
        x = s_ws[:, k]
        keep = _in_range(x, settings)
        # the distance travelled must increase: drop samples of a standing or reversing wheelset
        keep &= np.concatenate([[True], x[1:] > np.maximum.accumulate(x)[:-1]])
        xk = x[keep]
        for side in (0, 1):
            w = 2 * k + side
            if xk.size:
                q_max.append(float(Q[keep, w].max()))
                q_q.append(quantile(Q[keep, w], settings.quantile))
                dq.append(float(unloading(Q[keep, w], Q0[w]).max()))
            else:
                q_max.append(float("nan")), q_q.append(float("nan")), dq.append(float("nan"))
            _, m = sliding_mean(xk, YQ[keep, w], settings.window, settings.step)
            yq_max.append(float(m.max()) if m.size else float("nan"))
            yq_q.append(quantile(m, settings.quantile))
        _, m = sliding_mean(xk, track_shift_force(Y[keep, 2 * k], Y[keep, 2 * k + 1]), settings.window,
                            settings.step)
        sy_max.append(float(np.abs(m).max()) if m.size else float("nan"))
        sy_q.append(quantile(np.abs(m), settings.quantile))

    def worst(vals):
        v = np.asarray(vals, dtype=float)
        return (float(np.nanmax(v)), int(np.nanargmax(v))) if np.isfinite(v).any() else (float("nan"), -1)

    for w in range(8):  # per wheel and per wheelset as well: the columns <quantity>_w<w>, <quantity>_ws<k>
        out[f"YQ_max_w{w}"], out[f"YQ_q_w{w}"] = yq_max[w], yq_q[w]
    for k in range(4):
        out[f"sumY_max_ws{k}"], out[f"sumY_q_ws{k}"] = sy_max[k], sy_q[k]
    out["YQ_max"], out["YQ_wheel"] = worst(yq_max)
    out["YQ_q"], _ = worst(yq_q)
    out["sumY_max"], out["sumY_wheelset"] = worst(sy_max)
    out["sumY_q"], _ = worst(sy_q)
    out["Q_max"], _ = worst(q_max)
    out["Q_q"], _ = worst(q_q)
    out["dQ_Q0_max"], _ = worst(dq)
    return out


def assess_track(wheel_vertical=None, wheel_lateral=None, obs_vertical=None, obs_lateral=None,
                 spring_peaks: dict | None = None) -> dict[str, float]:
    """Track quantities: the largest absolute rail displacement (m) under the wheels (arrays of any shape, NaN
    where a wheel carried no load) and at the observation points, and the largest pad and ballast forces (N) from
    ``spring_peaks`` (``track_fe.analyses.spring_forces.SpringForcePeaks.summary()``: type -> axis -> N); NaN for
    what is not given."""

    def amax(a):
        if a is None:
            return float("nan")
        a = np.abs(np.asarray(a, dtype=float))
        return float(np.nanmax(a)) if np.isfinite(a).any() else float("nan")

    sp = spring_peaks or {}

    def peak(kind, axis):
        v = sp.get(kind, {}).get(axis)
        return float(v) if isinstance(v, (int, float)) else float("nan")

    return {"rail_vertical_max": amax(wheel_vertical), "rail_lateral_max": amax(wheel_lateral),
            "obs_vertical_max": amax(obs_vertical), "obs_lateral_max": amax(obs_lateral),
            "pad_vertical_max": peak("pad", "vertical"), "pad_lateral_max": peak("pad", "lateral"),
            "ballast_vertical_max": peak("ballast_below", "vertical"),
            "ballast_lateral_max": peak("ballast_below", "lateral")}
