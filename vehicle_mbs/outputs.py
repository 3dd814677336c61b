"""Per-step outputs of the vehicle as plain data: frozen dataclasses and numpy record arrays.

Wheels are numbered ``w = 2 * wheelset + side`` (wheelsets 0..3 front to rear, side 0 left, 1 right).
Contact slots per wheelset: the patch layout of :mod:`contact.slots`, ``NSLOT = 2 * NPATCH`` slots, slot ``k`` on
side ``k // NPATCH`` holding patch ``k % NPATCH`` of that wheel (the Hertz model: patch 0 tread-set point, patch 1
flange-set point, patch 2 inactive). A point record's ``flange`` flag says that the patch is classified as flange
contact: active and ``contact_angle > FLANGE_ANGLE`` (0.35 rad, :data:`contact.slots.FLANGE_ANGLE`).

Wheel loads in the track frame (xi_c, eta_c, zeta_c incl. cant) at the wheelset's arc length, summed over the
wheel's active patches: ``Q = sum f_wheel . zeta_c`` (N, > 0 pressing the wheel on the rail); ``Y`` (N) the
lateral force of the wheel ON THE RAIL, positive towards the outside of that rail (left wheel: +eta_c, right
wheel: -eta_c), so flange contact on either side gives Y > 0 and ``Y/Q`` is the flange-climb ratio compared with
Nadal's limit. ``Y_eta`` (N) is the signed lateral force on the wheel along +eta_c (left positive), for force
balances. ``s_rail`` (m) is the normal-load-weighted mean rail arc length of the wheel's active patches;
``flange``: any of its patches is a flange contact.

Recording rule (anti-aliasing): the vehicle records every ``solver.record_every``-th step, and a record holds the
MEAN over the steps of its interval, not a sample of one step (a contact that switches every ~0.7 ms would alias
in a 1 ms sample). A record labelled ``t`` covers the steps ``t, t + dt, ..., t + (N-1) dt`` (the loads applied
over ``[t, t + N dt)``, N = record_every); :func:`interval_points` and :func:`interval_wheel_loads` state the rule
per quantity: forces and Q, Y the plain means (an inactive step counts as zero force), the point's position and
the other per-point quantities the force-weighted means over its active steps. Body states are the sample at t.
The simulation keeps the open interval as running sums (:class:`IntervalAccumulator`, one compiled call per step)
and the co-simulation's decimated load samples likewise (:class:`LoadSampleAccumulator`); :func:`interval_means`
and ``cosim.adapters.mean_sample`` on the stacked steps are the reference they are tested against.

``RailLoad`` (``track_fe.loads.transfer.RailLoad``, docs/interfaces.md): per active contact patch the force ON THE RAIL
``f_W = -(f_n + f_t)`` (N) at the rail surface point ``p_contact_W`` (m), on ``side`` at ``s_rail`` (m) - what
track_fe needs for eq 20-22.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from contact.slots import FLANGE_ANGLE, NPATCH, NSLOT, SLOT_PATCH, SLOT_SIDE
from track_fe.interface import RailLoad

from . import _records_nb

__all__ = ["RailLoad", "StepOutput", "Recorder", "POINT_DTYPE", "WHEEL_DTYPE", "BODY_DTYPE", "FLANGE_ANGLE",
           "points_to_records", "interval_means", "wheel_loads", "rail_loads", "interval_points",
           "interval_wheel_loads",
           "weighted_mean", "IntervalAccumulator", "LoadSampleAccumulator", "FAST_RECORDS"]


POINT_DTYPE = np.dtype([
    ("active", "?"), ("patch", "i1"), ("flange", "?"), ("side", "i1"), ("s_rail", "f8"),
    ("p_wheel_W", "f8", 3), ("p_rail_W", "f8", 3), ("penetration", "f8"), ("a", "f8"), ("b", "f8"),
    ("nu_x", "f8"), ("nu_y", "f8"), ("phi", "f8"), ("u_wheel", "f8"), ("u_rail", "f8"), ("contact_angle", "f8"),
    ("rolling_radius", "f8"),
    ("f_normal_W", "f8", 3), ("f_tangent_W", "f8", 3),
])
WHEEL_DTYPE = np.dtype([("Q", "f8"), ("Y", "f8"), ("Y_eta", "f8"), ("YQ", "f8"), ("s_rail", "f8"),
                        ("n_active", "i1"), ("flange", "?")])
BODY_DTYPE = np.dtype([("p_W", "f8", 3), ("A_W", "f8", (3, 3)), ("v_W", "f8", 3), ("omega_W", "f8", 3),
                       ("s", "f8")])

#: per-point quantities that are averaged with the force weights over the active steps (interval_points)
#: the records' running sums are compiled (numba present and RAILCOSIM_NUMBA not 0): the simulation and the
#: co-simulation's sampler use IntervalAccumulator / LoadSampleAccumulator, else the stacked numpy means
FAST_RECORDS = _records_nb.AVAILABLE

_STATE_FIELDS = ("s_rail", "p_wheel_W", "p_rail_W", "penetration", "a", "b", "nu_x", "nu_y", "phi", "u_wheel",
                 "u_rail", "contact_angle", "rolling_radius")
_FORCE_FIELDS = ("f_normal_W", "f_tangent_W")


def _packed_floats() -> bool:
    """POINT_DTYPE is four 1-byte flags followed by its float64 fields in the order of
    vehicle_mbs._records_nb's record values (state columns, f_normal_W, f_tangent_W), with no padding."""
    names = [n for n, _ in _records_nb.STATE_COLUMNS] + ["f_normal_W", "f_tangent_W"]
    off = 4
    for n in names:
        dt, o = POINT_DTYPE.fields[n][:2]
        if o != off or dt.base != np.float64:
            return False
        off += dt.itemsize
    return off == POINT_DTYPE.itemsize and POINT_DTYPE.names[4:] == tuple(names)


_PACKED_FLOATS = _packed_floats()


def _finish(rec: np.ndarray) -> np.ndarray:
    """Fill the layout fields (patch, side) and the derived flange flag of point records (..., NSLOT)."""
    rec["patch"] = SLOT_PATCH
    rec["side"] = SLOT_SIDE
    rec["flange"] = rec["active"] & (rec["contact_angle"] > FLANGE_ANGLE)
    return rec


def points_to_records(batch: Any) -> np.ndarray:
    """(m, NSLOT) POINT_DTYPE array from a ContactBatch-like (patch slots of :mod:`contact.slots`); inactive
    slots carry zeros."""
    act = np.asarray(batch.active, dtype=bool)
    rec = np.zeros(act.shape, dtype=POINT_DTYPE)
    rec["active"] = act
    for name in _STATE_FIELDS + _FORCE_FIELDS:
        rec[name] = getattr(batch, name)
    return _finish(rec)


def weighted_mean(x: np.ndarray, w: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Weighted mean over axis 0 of ``x (n, k, ...)`` with weights ``w (n, k)`` >= 0 over the entries where
    ``active (n, k)``: ``sum w x / sum w``; entries never active give 0, one active entry gives its value exactly,
    active ones with zero total weight the plain mean over their active entries."""
    x = np.asarray(x, dtype=float)
    act = np.asarray(active, dtype=bool)
    tail = (1,) * (x.ndim - act.ndim)
    w = np.where(act, w, 0.0)
    W = w.sum(axis=0)
    cnt = act.sum(axis=0)
    plain = (W <= 0.0) & (cnt > 0)
    if plain.any():  # no weight but active: every active step counts once
        w = np.where(plain & act, 1.0, w)
        W = np.where(plain, cnt, W)
    num = (w.reshape(w.shape + tail) * x).sum(axis=0)
    single = np.where(act.reshape(act.shape + tail), x, 0.0).sum(axis=0)   # x + 0 + ... = x: exact
    c = cnt.reshape(cnt.shape + tail)
    Wd = W.reshape(W.shape + tail)
    return np.where(c == 1, single, np.where(c > 0, num / np.where(Wd > 0, Wd, 1.0), 0.0))


def _mean_fields(F: dict) -> np.ndarray:
    """Interval-mean point record (..., NSLOT) from per-step field arrays F[name] (N, ..., NSLOT[, 3]), the rule of
    :func:`interval_points`; the state fields are averaged in one packed call."""
    act = F["active"]
    n = act.shape[0]
    f = F["f_normal_W"] + F["f_tangent_W"]
    w = np.sqrt((f * f).sum(axis=-1))
    cols = [np.asarray(F[k], dtype=float).reshape(act.shape + (-1,)) for k in _STATE_FIELDS]
    X = weighted_mean(np.concatenate(cols, axis=-1), w, act)
    out = np.zeros(act.shape[1:], dtype=POINT_DTYPE)
    out["active"] = act.any(axis=0)
    for name in _FORCE_FIELDS:
        out[name] = np.where(act[..., None], F[name], 0.0).sum(axis=0) / n
    j = 0
    for name, c in zip(_STATE_FIELDS, cols):
        k = c.shape[-1]
        out[name] = X[..., j] if k == 1 else X[..., j:j + k]
        j += k
    return _finish(out)


def interval_points(recs: np.ndarray) -> np.ndarray:
    """One point record (..., NSLOT) POINT_DTYPE from the per-step records ``recs (N, ..., NSLOT)`` of an interval.

    Rule, per slot: ``active`` = active at any step; ``f_normal_W``, ``f_tangent_W`` = the mean over all N steps
    (an inactive step counts as zero force, so the impulse of the interval is kept); every other quantity (the
    position s_rail, p_wheel_W, p_rail_W of a moving point load, penetration, semi-axes, creepages, profile
    coordinates, contact angle, rolling radius) = the mean over the active steps weighted by the contact force
    magnitude |f_normal_W + f_tangent_W| (N) (:func:`weighted_mean`); ``flange`` is derived from the mean contact
    angle. N = 1 returns the record itself."""
    recs = np.asarray(recs)
    if recs.shape[0] == 1:
        return recs[0].copy()
    return _mean_fields({k: recs[k] for k in ("active",) + _STATE_FIELDS + _FORCE_FIELDS})


def interval_means(batches: list, frames: np.ndarray, s_rail_ws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The record of an interval from its N steps' ContactBatch-likes (m = 4 wheelsets) and track frames at the
    wheelsets ``frames (N, 4, 3, 3)``: (points (4, NSLOT) POINT_DTYPE by :func:`interval_points`, wheels (8,)
    WHEEL_DTYPE by :func:`interval_wheel_loads`), from one stack per field (no per-step conversion)."""
    if len(batches) == 1:
        rec = points_to_records(batches[0])
        return rec, wheel_loads(rec, frames[0], s_rail_ws)
    # np.array of a list of equal-shape arrays stacks them (about twice as fast as np.stack on these small ones)
    F = {k: np.array([getattr(b, k) for b in batches], dtype=float) for k in _STATE_FIELDS + _FORCE_FIELDS}
    F["active"] = np.array([b.active for b in batches], dtype=bool)
    rec = _mean_fields(F)
    return rec, interval_wheel_loads(F, frames, s_rail_ws, rec)


class _RunningSums:
    """Running sums of steps: the step count n, per-slot counts cnt and one float buffer _buf holding every sum
    (reset, checkpoint state and its restore shared by the accumulators below)."""

    n: int
    cnt: np.ndarray
    _buf: np.ndarray

    def reset(self) -> None:
        self.n = 0
        self.cnt[:] = 0
        self._buf[:] = 0.0

    def state(self) -> tuple:
        return (self.n, self.cnt.copy(), self._buf.copy())

    def set_state(self, st: tuple) -> None:
        self.n = st[0]
        self.cnt[:] = st[1]
        self._buf[:] = st[2]


class IntervalAccumulator(_RunningSums):
    """The record of an interval as running sums over its steps (the rule of :func:`interval_means`, compiled:
    :mod:`vehicle_mbs._records_nb`): :meth:`add` one step's ContactBatch-like (m = 4 wheelsets) and track frames
    at the wheelsets (4,3,3) (one compiled call, nothing allocated), :meth:`finish` gives (points (4, NSLOT)
    POINT_DTYPE, wheels (8,) WHEEL_DTYPE) as :func:`interval_means` of the same steps does (state columns and
    forces bit for bit, Q and Y to round-off) for intervals of 2 steps or more (a slot never active in the
    interval gets zeros, where :func:`points_to_records` of a single step keeps what the batch holds there).
    :meth:`state` / :meth:`set_state` copy the open interval (checkpoints)."""

    def __init__(self, m: int = 4):
        self._R = R = _records_nb
        ns = R.NSTATE
        self.n = 0
        self.cnt = np.zeros((m, NSLOT), dtype=np.int64)
        # the float sums in one buffer, zeroed by one call at every interval start
        sizes = (m * NSLOT, m * NSLOT * ns, m * NSLOT * ns, m * NSLOT * 3, m * NSLOT * 3, m * 4)
        self._buf = np.zeros(sum(sizes))
        cut = np.cumsum((0,) + sizes)
        v = [self._buf[cut[i]:cut[i + 1]] for i in range(len(sizes))]
        self.W = v[0].reshape(m, NSLOT)
        self.SWX, self.SX = v[1].reshape(m, NSLOT, ns), v[2].reshape(m, NSLOT, ns)
        self.FN, self.FT = v[3].reshape(m, NSLOT, 3), v[4].reshape(m, NSLOT, 3)
        self.QY = v[5].reshape(m, 2, 2)
        self._V = np.empty((m, NSLOT, R.NVALUE))
        self._act = np.empty((m, NSLOT), dtype=np.bool_)
        self._QYm = np.empty((m, 2, 2))
        self._nact = np.empty((m, 2), dtype=np.int64)
        self._fl = np.empty((m, 2), dtype=np.bool_)
        self._srw = np.empty((m, 2))
        self._any = np.empty((m, 2), dtype=np.bool_)

    def add(self, batch: Any, frames: np.ndarray) -> None:
        f8 = np.float64
        self._R.record_step(
            np.asarray(batch.active, dtype=np.bool_), np.asarray(batch.f_normal_W, f8),
            np.asarray(batch.f_tangent_W, f8),
            np.asarray(batch.s_rail, f8), np.asarray(batch.p_wheel_W, f8), np.asarray(batch.p_rail_W, f8),
            np.asarray(batch.penetration, f8), np.asarray(batch.a, f8), np.asarray(batch.b, f8),
            np.asarray(batch.nu_x, f8), np.asarray(batch.nu_y, f8), np.asarray(batch.phi, f8),
            np.asarray(batch.u_wheel, f8), np.asarray(batch.u_rail, f8), np.asarray(batch.contact_angle, f8),
            np.asarray(batch.rolling_radius, f8), np.asarray(frames, f8), self.cnt, self.W, self.SWX, self.SX,
            self.FN, self.FT, self.QY)
        self.n += 1

    def finish(self, s_rail_ws) -> tuple[np.ndarray, np.ndarray]:
        """(points, wheels) of the steps added since the last :meth:`reset`; ``s_rail_ws`` () -> (4, 2) m: the
        rail arc lengths under the wheels from the geometry, called only if a wheel had no active patch."""
        V, act = self._V, self._act
        R = self._R
        R.record_finish(self.n, self.cnt, self.W, self.SWX, self.SX, self.FN, self.FT, self.QY, V, act, self._QYm,
                        self._nact, self._fl, self._srw, self._any)
        rec = np.zeros(act.shape, dtype=POINT_DTYPE)
        if _PACKED_FLOATS:  # the float fields in one copy (their bytes follow the four 1-byte flags)
            rec.view(np.uint8).reshape(act.shape + (POINT_DTYPE.itemsize,))[..., 4:].view(np.float64)[...] = V
        else:
            j = 0
            for name, k in R.STATE_COLUMNS + (("f_normal_W", 3), ("f_tangent_W", 3)):
                rec[name] = V[..., j] if k == 1 else V[..., j:j + k]
                j += k
        rec["active"] = act
        _finish(rec)
        out = np.zeros(8, dtype=WHEEL_DTYPE)
        _set_forces(out, self._QYm[..., 0], self._QYm[..., 1])
        out["n_active"] = self._nact.ravel()
        out["flange"] = self._fl.ravel()
        out["s_rail"] = (self._srw if self._any.all() else np.where(self._any, self._srw, s_rail_ws())).ravel()
        return rec, out


class LoadSampleAccumulator(_RunningSums):
    """The co-simulation's decimated load sample (``cosim.adapters.mean_sample``: per contact point the force ON
    THE RAIL f_W = -(f_n + f_t) (N) summed over the active steps / N, s_rail and p_rail_W (m) weighted by |f_W| over
    them, active at any step) as running sums over n = 4 NSLOT flattened slots: :meth:`add` one step's
    ContactBatch-like (one compiled call, :func:`vehicle_mbs._records_nb.sample_step`), :meth:`finish` the sample
    (s_rail (n,) m, p_rail_W (n,3) m, f_W (n,3) N, active (n,)) of the steps added since :meth:`reset`."""

    def __init__(self, n: int):
        self._R = _records_nb
        self.n = 0
        self.cnt = np.zeros(n, dtype=np.int64)
        self._buf = np.zeros(n * 12)  # W (n), SWX (n,4), SX (n,4), F (n,3): one buffer, zeroed by one call
        b = self._buf
        self.W, self.SWX, self.SX, self.F = b[:n], b[n:5 * n].reshape(n, 4), b[5 * n:9 * n].reshape(n, 4), \
            b[9 * n:].reshape(n, 3)

    def add(self, batch) -> None:
        m = self.cnt.shape[0]
        f8 = np.float64
        self._R.sample_step(
            np.asarray(batch.active, dtype=np.bool_).reshape(m), np.asarray(batch.f_normal_W, f8).reshape(m, 3),
            np.asarray(batch.f_tangent_W, f8).reshape(m, 3), np.asarray(batch.s_rail, f8).reshape(m),
            np.asarray(batch.p_rail_W, f8).reshape(m, 3), self.cnt, self.W, self.SWX, self.SX, self.F)
        self.n += 1

    def finish(self) -> tuple:
        m = self.cnt.shape[0]
        s, p, f, a = np.empty(m), np.empty((m, 3)), np.empty((m, 3)), np.empty(m, dtype=bool)
        self._R.sample_finish(self.n, self.cnt, self.W, self.SWX, self.SX, self.F, s, p, f, a)
        return s, p, f, a


def _wheel_forces(rec: np.ndarray, A_track_ws: np.ndarray):
    """Q, Y_eta (4, 2) N of point records (4, NSLOT) in the track frames (4,3,3), summed over each wheel's patches."""
    act = rec["active"].reshape(4, 2, NPATCH)
    f = np.where(act[..., None], (rec["f_normal_W"] + rec["f_tangent_W"]).reshape(4, 2, NPATCH, 3), 0.0).sum(axis=2)
    return np.einsum("ksi,ki->ks", f, A_track_ws[:, :, 2]), np.einsum("ksi,ki->ks", f, A_track_ws[:, :, 1])


def _set_forces(out: np.ndarray, Q: np.ndarray, Ye: np.ndarray) -> None:
    out["Q"] = Q.ravel()
    out["Y_eta"] = Ye.ravel()
    Y = Ye * np.array([-1.0, 1.0])[None, :]
    out["Y"] = Y.ravel()
    out["YQ"] = np.where(Q > 1.0, Y / np.where(Q > 1.0, Q, 1.0), 0.0).ravel()


def wheel_loads(rec: np.ndarray, A_track_ws: np.ndarray, s_rail_ws: np.ndarray) -> np.ndarray:
    """(8,) WHEEL_DTYPE from point records (4, NSLOT) and the track frames (4,3,3) at the wheelsets (module doc).

    ``s_rail_ws`` (4, 2): rail arc length under each wheel from the geometry (used where no patch is active)."""
    return _wheel_record(rec, *_wheel_forces(rec, A_track_ws), s_rail_ws)


def _wheel_record(rec: np.ndarray, Q: np.ndarray, Ye: np.ndarray, s_rail_ws: np.ndarray) -> np.ndarray:
    """(8,) WHEEL_DTYPE from Q, Y_eta (4, 2) N and the point records (4, NSLOT) (patch counts, flange, s_rail)."""
    out = np.zeros(8, dtype=WHEEL_DTYPE)
    _set_forces(out, Q, Ye)
    act = rec["active"].reshape(4, 2, NPATCH)
    out["n_active"] = act.sum(axis=2).ravel()
    out["flange"] = rec["flange"].reshape(4, 2, NPATCH).any(axis=2).ravel()
    fn = rec["f_normal_W"].reshape(4, 2, NPATCH, 3)
    N = np.sqrt((fn * fn).sum(axis=-1))
    # load-weighted mean over the wheel's patches (patch axis first for weighted_mean)
    sr = weighted_mean(np.moveaxis(rec["s_rail"].reshape(4, 2, NPATCH), 2, 0), np.moveaxis(N, 2, 0),
                       np.moveaxis(act, 2, 0))
    out["s_rail"] = np.where(act.any(axis=2), sr, s_rail_ws).ravel()
    return out


def interval_wheel_loads(recs, frames: np.ndarray, s_rail_ws: np.ndarray, mean_rec: np.ndarray | None = None
                         ) -> np.ndarray:
    """(8,) WHEEL_DTYPE of an interval from its per-step point records ``recs (N, 4, NSLOT)`` (or a dict of their
    fields) and track frames ``frames (N, 4, 3, 3)``: Q, Y, Y_eta the means of the per-step values (each in its
    step's frame), YQ = mean Y / mean Q (the ratio of the interval means), s_rail, n_active and flange those of
    the interval's mean point record (``mean_rec``, else :func:`interval_points`). N = 1 is :func:`wheel_loads`
    of that step."""
    act = np.asarray(recs["active"], dtype=bool)
    n = act.shape[0]
    if n == 1 and mean_rec is None:
        return wheel_loads(np.asarray(recs)[0], frames[0], s_rail_ws)
    if mean_rec is None:
        mean_rec = interval_points(recs)
    f = np.where(act[..., None], recs["f_normal_W"] + recs["f_tangent_W"], 0.0).reshape(n, 4, 2, NPATCH, 3)
    f = f.sum(axis=3)                                                  # (n, 4, 2, 3) per wheel and step
    Q = (f * frames[:, :, None, :, 2]).sum(axis=(0, 3)) / n
    Ye = (f * frames[:, :, None, :, 1]).sum(axis=(0, 3)) / n
    return _wheel_record(mean_rec, Q, Ye, s_rail_ws)


def rail_loads(rec: np.ndarray) -> list[RailLoad]:
    """RailLoad per active contact patch (force ON THE RAIL) from point records (4, NSLOT)."""
    out = []
    for r in rec.reshape(-1):
        if r["active"]:
            out.append(RailLoad(side=int(r["side"]), s_rail=float(r["s_rail"]), p_contact_W=r["p_rail_W"].copy(),
                                f_W=-(r["f_normal_W"] + r["f_tangent_W"])))
    return out


@dataclass(frozen=True)
class StepOutput:
    """One vehicle step: time t (s), car body speed (m/s) along the track, bodies (7,) BODY_DTYPE,
    wheels (8,) WHEEL_DTYPE, points (4, NSLOT) POINT_DTYPE, rail_loads (list of RailLoad)."""

    t: float
    speed: float
    bodies: np.ndarray
    wheels: np.ndarray
    points: np.ndarray
    rail_loads: list


class Recorder:
    """Collects StepOutputs into growing numpy arrays: ``t (n,)``, ``speed (n,)``, ``bodies (n,7)``,
    ``wheels (n,8)``, ``points (n,4,NSLOT)``."""

    def __init__(self) -> None:
        self._t: list[float] = []
        self._v: list[float] = []
        self._b: list[np.ndarray] = []
        self._w: list[np.ndarray] = []
        self._p: list[np.ndarray] = []

    def add(self, out: StepOutput) -> None:
        self._t.append(out.t)
        self._v.append(out.speed)
        self._b.append(out.bodies)
        self._w.append(out.wheels)
        self._p.append(out.points)

    def __len__(self) -> int:
        return len(self._t)

    def truncate(self, n: int) -> None:
        """Keep the first ``n`` records (restore of a checkpoint)."""
        for lst in (self._t, self._v, self._b, self._w, self._p):
            del lst[n:]

    def arrays(self) -> dict[str, np.ndarray]:
        if not self._t:
            return {"t": np.zeros(0), "speed": np.zeros(0), "bodies": np.zeros((0, 7), BODY_DTYPE),
                    "wheels": np.zeros((0, 8), WHEEL_DTYPE), "points": np.zeros((0, 4, NSLOT), POINT_DTYPE)}
        return {"t": np.array(self._t), "speed": np.array(self._v), "bodies": np.stack(self._b),
                "wheels": np.stack(self._w), "points": np.stack(self._p)}


def patch_normal_stiffness(batch) -> np.ndarray:
    """Tangent normal stiffness ``k_n = n_exp N / delta`` (4,NSLOT) N/m of every contact patch of a batch (zero
    where inactive, unloaded or not penetrating): the stiffness of the vehicle's own contact springs
    (:func:`vehicle_mbs.linearization.stiffness_penetration`: Hertz 1.5 N / delta, the conformal patch its own
    exponent), what the co-simulation's interface Jacobians hand to the track."""
    from .linearization import stiffness_penetration

    pen = stiffness_penetration(batch)
    fn = np.asarray(batch.f_normal_W, dtype=float)
    N = np.sqrt((fn * fn).sum(axis=-1))
    ok = np.asarray(batch.active, dtype=bool) & (pen > 1e-9) & (N > 0.0)
    return np.where(ok, 1.5 * N / np.where(ok, pen, 1.0), 0.0)
