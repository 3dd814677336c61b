"""One scenario option selects the track time integration: the full-length Newmark solution (the reference) or
the moving active region (the default), with the same calls for both.

``[track.integration]`` (strict TOML, :class:`IntegrationConfig`)::

    method = "active"      # or "full"
    dt = 1.0e-4            # s, track step (may exceed the vehicle step: multi-rate, see frequency_report)
    ahead = 10.0           # m, region margin ahead of the first wheel
    behind = 10.0          # m, region margin behind the last wheel
    condense = 60.0        # m, quiescent track statically condensed onto each region edge
    jump = 6.0             # m, minimum forward move of the region
    tol = 1.0e-3           # -, leaving state is dropped only below tol * max |u| of the region

Defaults (ahead, behind, condense, jump) = (10, 10, 60, 6) m, chosen from the margin study that
``benchmarks/bench_recorded_run.py --margins`` prints: the largest |active - full| over time and rail points,
relative to the full solution's peak, on a straight, an R = 300 m and an R = 50 m curve under moving and
recorded-like loads, is below the 1 % goal in every case (the table: benchmarks/README.md). The condensed length
stays 60 m (shorter buffers lose accuracy in the sharp curves); ``jump = 6`` m moves the region half as often as
3 m (each move rebuilds it, most of it the condensation) for a 3 m longer region whose margins never fall below
``ahead``/``behind``. (:class:`track_fe.dynamics.active_region.ActiveRegionIntegrator` keeps ``jump = 3`` m as its own
default.)

:func:`make_integrator` returns a :class:`TrackIntegrator` with ``initial_state(f0)`` and ``step(state, f)``;
loads are full (n_free,) vectors or :class:`track_fe.dynamics.active_region.SparseLoad`; states work with
:func:`track_fe.dynamics.active_region.rail_displacement` / ``interpolate_rail`` either way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from railcore.strict import param
from track_fe.dynamics.active_region import ActiveRegionIntegrator
from track_fe.dynamics.newmark import Newmark, NewmarkState, multirate_report, static_solve
from track_fe.dynamics.region_io import SparseLoad

__all__ = ["IntegrationConfig", "TrackIntegrator", "make_integrator"]


@dataclass(frozen=True)
class IntegrationConfig:
    """``[track.integration]``: full-length or moving-active-region Newmark trapezoidal integration."""

    method: Literal["active", "full"] = param("active", "-", "active: moving region (fast); full: whole track")
    dt: float = param(1.0e-4, "s", "track time step (trapezoidal rule)", gt=0.0, le=0.05)
    ahead: float = param(10.0, "m", "active region margin ahead of the first loaded wheel (error vs full: "
                         "module docstring; <= 8e-5 of the peak on the study tracks with the other defaults)",
                         gt=0.0)
    behind: float = param(10.0, "m", "active region margin behind the last loaded wheel (5 m: the leaving "
                          "state exceeds tol under dynamic loads and the region grows to the 10 m size)", gt=0.0)
    tol: float = param(1.0e-3, "-", "leaving state dropped only below tol x max |u| in the region", gt=0.0, lt=1.0)
    jump: float = param(6.0, "m", "minimum forward move of the region (whole sleepers; each move rebuilds the "
                        "region, ~50 ms with 60 m buffers: 6 m instead of 3 m is 5-10 % faster at 0.5-1 ms steps, "
                        "the region 3 m longer)", gt=0.0)
    edge_dashpots: bool = param(True, "-", "Lysmer rail dashpots at the region edges (equations 8-9 impedances)")
    condense: float = param(60.0, "m", "quiescent track statically condensed onto each region edge (0: at rest; "
                            "R = 50 m curves, 10 m margins: lateral error 2.9e-5 of the peak with 60 m, 1.9e-4 "
                            "with 30 m, 1.6e-3 clamped)", ge=0.0)
    solver: str = param("auto", "-", "factorization backend (track_fe.model.solvers: auto, pardiso, qdldl, splu ...)")


class TrackIntegrator:
    """Uniform front end of :class:`Newmark` (method "full") and :class:`ActiveRegionIntegrator` ("active")."""

    def __init__(self, model, cfg: IntegrationConfig):
        self.model, self.cfg = model, cfg
        self.dt = cfg.dt
        if cfg.method == "full":
            self.impl = Newmark(model, cfg.dt, solver=cfg.solver)
        else:
            self.impl = ActiveRegionIntegrator(model, cfg.dt, ahead=cfg.ahead, behind=cfg.behind, tol=cfg.tol,
                                               jump=cfg.jump, edge_dashpots=cfg.edge_dashpots, solver=cfg.solver,
                                               condense=cfg.condense)

    def _dense(self, f) -> np.ndarray:
        if isinstance(f, SparseLoad):
            out = np.zeros(self.model.n_dofs)
            np.add.at(out, f.dofs, f.values)
            return out
        return np.asarray(f, float)

    def initial_state(self, f0, t0: float = 0.0, static: bool = True):
        """State at t0: the static equilibrium under f0 (``static``) or rest; velocities and accelerations 0."""
        if isinstance(self.impl, ActiveRegionIntegrator):
            return self.impl.initial_state(f0, t0=t0, static=static)
        n = self.model.n_dofs
        u0 = static_solve(self.model.K, self._dense(f0), solver=self.cfg.solver) if static else np.zeros(n)
        return NewmarkState(t0, u0, np.zeros(n), np.zeros(n))

    def step(self, state, f_next, damper=None):
        """Advance by dt under the load at t + dt (full vector or SparseLoad); ``damper``: implicit contact
        dampers (:class:`track_fe.dynamics.contact_damping.PointDampers`) or None."""
        if isinstance(self.impl, ActiveRegionIntegrator):
            return self.impl.step(state, f_next, damper=damper)
        return self.impl.step(state, self._dense(f_next), damper=damper)

    def frequency_report(self, dt_vehicle: float, f_hz=(20.0, 50.0, 100.0, 200.0, 500.0)) -> dict:
        """Trapezoidal frequency errors of the vehicle and track steps (see ``multirate_report``)."""
        return multirate_report(dt_vehicle, self.dt, f_hz)


def make_integrator(model, cfg: IntegrationConfig | None = None) -> TrackIntegrator:
    """The track integrator chosen by ``cfg`` (default: active region with the defaults above)."""
    return TrackIntegrator(model, IntegrationConfig() if cfg is None else cfg)
