"""The vehicle side of the interface Jacobians: a local model of the rail under each wheel (issue 17).

With the interface Jacobians the track integrates the contact stiffness ``k_W`` and dampers ``c_W`` of every
contact patch implicitly (:mod:`track_fe.dynamics.contact_damping`), i.e. it sees the wheel through the input
``g = f_W + k_W u_ref_W + c_W v_ref_W`` that depends on the rail only to second order. The vehicle, holding the
last exchanged rail state over a Gauss-Seidel macro step, would see a rigid rail within the step (the stiff
rail-on-contact mode, ~1 kHz, then jumps at every exchange: the macro-step sawtooth of cosim/README.md). Here the
vehicle integrates, per wheel, the condensed track at the wheel's contact point:

    w_{n+1} = sum_{j=0}^{L-1} H_j F_{n-j},     v_{n+1} = sum_{j=0}^{L-1} Hv_j F_{n-j}                      (IM1)

with ``F_n (3,)`` N the wheel's force on the rail in vehicle step n (applied by the track at the step's end,
``[cosim.coupling] load_timing = "end"``), ``H_j, Hv_j (3,3)`` m/N, m/(s N) the track's discrete impulse response of
the rail material point displacement and velocity j track steps after a unit load sample (computed by the track
at the start, :meth:`cosim.adapters.TrackAdapter.interface_kernel`: the bare track, without contact Jacobians),
``L`` = ``interface_taps``. The contact of step n reads the rail at the step's middle, u = (w_n + w_{n+1}) / 2
(v likewise); the force it will produce is linearized with the wheel's contact stiffness ``K`` and damper ``C``
(the sums of ``k_W``, ``c_W`` over its patches) about the last step,

    (I + (K H_0 + C Hv_0) / 2) F_n = F_{n-1} + dg - K (A_n - u_{n-1}) - C (Av_n - v_{n-1})                  (IM2)

``A_n = (w_n + P_n) / 2``, ``P_n = sum_{j>=1} H_j F_{n-j}`` (Av, Pv likewise), ``u_{n-1}``, ``v_{n-1}`` the rail
state the last step's contact saw and ``dg`` zero by default (``interface_increment = true``: the wheel-driven
force increment of the last step, ``F_n - F_{n-1} + K (u_n - u_{n-1}) + C (v_n - v_{n-1})``, held; exact for an
input linear in time, tests/test_cosim_interface_model.py, but on the real car, where the creep forces saturate
and the flange patches switch, it fed each step's prediction error into the next and drove the lateral forces
into an oscillation). The solution gives the rail the
contact sees, ``u = A_n + H_0 F_n / 2``: the stiff contact is implicit in the vehicle step as it is in the track's
step, and its predictor is consistent with what the track integrates. After the step the model takes the force the
contact actually produced (IM1). The wheel sees the held rail state of the last exchange plus the model's motion
since then, ``u_field + (u - u_ref)``; at every exchange ``u_ref`` is reset to the model's state, so the track's
reply corrects what the model misses (the other wheels, the truncated tail of the impulse response, the
position of the wheel in the sleeper bay, which the single kernel does not follow). The model starts from the
settled loads as if they had always acted (no start transient).
"""

from __future__ import annotations

import numpy as np

__all__ = ["InterfaceModel"]


class InterfaceModel:
    """Per-wheel model (IM1-IM2) of ``n`` wheels with the kernels ``H (L,3,3)`` m/N and ``Hv (L,3,3)`` m/(s N)."""

    def __init__(self, H: np.ndarray, Hv: np.ndarray, n: int = 8):
        H = np.asarray(H, dtype=float)
        Hv = np.asarray(Hv, dtype=float)
        if H.ndim != 3 or H.shape[1:] != (3, 3) or Hv.shape != H.shape or H.shape[0] < 1:
            raise ValueError(f"InterfaceModel: kernels must be (L,3,3), got {H.shape} and {Hv.shape}")
        if not (np.isfinite(H).all() and np.isfinite(Hv).all()):
            raise ValueError("InterfaceModel: the kernels contain NaN or infinity")
        self.H, self.Hv, self.n = H, Hv, int(n)
        self.L = H.shape[0]
        #: force history F_{n-1}, F_{n-2}, ... (newest first) (L, n, 3) N
        self.F = np.zeros((self.L, self.n, 3))
        self.w = np.zeros((self.n, 3))    # model rail point displacement at the current step start (m)
        self.wv = np.zeros((self.n, 3))   # ... velocity (m/s)
        self.ref = np.zeros((self.n, 3))  # the model's state (mid-step) the last exchanged rail state stands for
        self.refv = np.zeros((self.n, 3))
        self.u_prev = np.zeros((self.n, 3))  # the rail state the last step's contact saw (model part, m)
        self.v_prev = np.zeros((self.n, 3))
        self.dg = np.zeros((self.n, 3))   # wheel-driven force increment of the last step (N)
        self.K = np.zeros((self.n, 3, 3))  # the wheels' contact stiffness (N/m) and damper (N s/m), last step
        self.C = np.zeros((self.n, 3, 3))
        self._pred: tuple | None = None   # (t, u, v, u - ref, v - refv), each (n,3), of the current step
        self._marks: dict = {}            # run time (s) -> (w, wv) at the last macro-step ends
        self.jump = np.zeros((self.n, 3))  # the seen rail's jump at the last exchange (m, m/s), until the next step
        self.jumpv = np.zeros((self.n, 3))
        self.started = False
        #: predict the step's force with the last step's wheel-driven increment dg (IM2; False: dg = 0)
        self.increment = False
        #: the contact dampers C act on the model's rail velocity (False: C = 0 in IM2)
        self.dampers = True

    # ------------------------------------------------------------------------------------------------ state
    def _conv(self, F: np.ndarray, first: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """sum_{j>=first} (H_j, Hv_j) F[j - first] over the history F (newest first)."""
        k = self.L - first
        return (np.einsum("jab,jwb->wa", self.H[first:], F[:k]),
                np.einsum("jab,jwb->wa", self.Hv[first:], F[:k]))

    def start(self, F0: np.ndarray) -> None:
        """Start from the force ``F0 (n,3)`` N having acted for ever (the settled car: no start transient)."""
        F0 = np.asarray(F0, dtype=float).reshape(self.n, 3)
        self.F[:] = F0[None]
        self.w, self.wv = self._conv(self.F)
        self.ref, self.refv = self.w.copy(), self.wv.copy()
        self.u_prev, self.v_prev = self.w.copy(), self.wv.copy()
        self.dg[:] = 0.0
        self._pred = None
        self.started = True

    def remember(self, t: float) -> None:
        """Keep the model's state at run time ``t`` (s, a macro-step end) for :meth:`mark_exchange`."""
        self._marks[round(float(t), 9)] = (self.w.copy(), self.wv.copy())
        while len(self._marks) > 4:
            self._marks.pop(next(iter(self._marks)))

    def mark_exchange(self, t: float | None = None) -> None:
        """A new exchanged rail state, the track's at run time ``t`` (s; None: now), holds from now: the model's
        motion is counted from its state at that time (kept by :meth:`remember`; the pipelined scheme's state is
        a macro step old)."""
        hit = None if t is None else self._marks.get(round(float(t), 9))
        w, wv = hit if hit is not None else (self.w, self.wv)
        self.ref, self.refv = w.copy(), wv.copy()

    def exchange_jump(self, du: np.ndarray, dv: np.ndarray) -> None:
        """The rail the wheels see jumps by ``du, dv (n,3)`` (m, m/s) at this exchange (the change of the held
        state minus the change of the model's reference): the next step's force prediction (IM2) accounts for it."""
        self.jump = np.asarray(du, dtype=float).reshape(self.n, 3)
        self.jumpv = np.asarray(dv, dtype=float).reshape(self.n, 3)

    def state(self) -> tuple:
        return tuple(np.array(x, copy=True) for x in (self.F, self.w, self.wv, self.ref, self.refv, self.u_prev,
                                                       self.v_prev, self.dg, self.K, self.C)) + \
            (self.started, dict(self._marks))

    def set_state(self, st: tuple) -> None:
        (self.F, self.w, self.wv, self.ref, self.refv, self.u_prev, self.v_prev, self.dg, self.K,
         self.C) = (np.array(x, copy=True) for x in st[:10])
        self.started = bool(st[10])
        self._marks = dict(st[11])
        self._pred = None

    # ------------------------------------------------------------------------------------------------ steps
    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The rail point displacement and velocity deviations ``(n,3)`` (m, m/s) the contact of the step read at
        run time ``t`` (s) sees on top of the held exchanged state (IM2; computed once per step)."""
        if self._pred is not None and abs(self._pred[0] - t) <= 1e-9:
            return self._pred[3], self._pred[4]
        P, Pv = self._conv(self.F[:-1], 1)
        A, Av = 0.5 * (self.w + P), 0.5 * (self.wv + Pv)
        K, C = self.K, (self.C if self.dampers else np.zeros_like(self.C))
        M = np.eye(3)[None] + 0.5 * (K @ self.H[0] + C @ self.Hv[0])
        rhs = self.F[0] + (self.dg if self.increment else 0.0) \
            - np.einsum("wab,wb->wa", K, A - self.u_prev + self.jump) \
            - np.einsum("wab,wb->wa", C, Av - self.v_prev + self.jumpv)
        Fn = np.linalg.solve(M, rhs[..., None])[..., 0]
        u = A + 0.5 * np.einsum("ab,wb->wa", self.H[0], Fn)
        v = Av + 0.5 * np.einsum("ab,wb->wa", self.Hv[0], Fn)
        self._pred = (float(t), u, v, u - self.ref, v - self.refv)
        return self._pred[3], self._pred[4]

    def commit(self, F: np.ndarray, K: np.ndarray, C: np.ndarray) -> None:
        """The step's actual wheel forces on the rail ``F (n,3)`` N and the wheels' contact stiffness ``K`` and
        damper ``C (n,3,3)`` (N/m, N s/m): advance the model by one step (IM1)."""
        if self._pred is None:
            raise RuntimeError("InterfaceModel.commit without predict (the contact did not read the rail)")
        u, v = self._pred[1], self._pred[2]
        F = np.asarray(F, dtype=float).reshape(self.n, 3)
        K = np.asarray(K, dtype=float).reshape(self.n, 3, 3)
        C = np.asarray(C, dtype=float).reshape(self.n, 3, 3)
        self.dg = F - self.F[0] + np.einsum("wab,wb->wa", K, u - self.u_prev + self.jump) + \
            np.einsum("wab,wb->wa", C, v - self.v_prev + self.jumpv)
        self.jump, self.jumpv = np.zeros((self.n, 3)), np.zeros((self.n, 3))
        self.F = np.concatenate([F[None], self.F[:-1]])
        self.w, self.wv = self._conv(self.F)
        self.u_prev, self.v_prev = u, v
        self.K, self.C = K, C
        self._pred = None
