"""How large may the FE track's step be in the coupled run? The rail displacement at an observation point under
the SAME loads with the track at the coupled run's step and at finer steps (issue 17: "the track's own step in the
coupled run as large as its accuracy allows").

One coupled run of the scenario (in process, its ``[cosim]`` / ``[cosim.coupling]`` settings and ``[run]
coupled_vehicle_dt``, from ``--s-start`` for ``--duration`` s) keeps the load samples of every macro step as the
vehicle sent them (forces, contact dampers c_W / v_ref_W, interface stiffness k_W / u_ref_W). The same track is
then driven again by exactly these samples, as ``cosim.schemes.serve_track`` drives it (each macro step's sample
held over the step, the dampers and the stiffness integrated implicitly against the track's own rail state), at
each step of ``--dts``; the first replay at the coupled run's own step must reproduce the run's logged
observation (printed: a check that the replay is the run). Printed per track step: the largest difference of the
vertical and the lateral rail displacement at the observation point (both rails) from the finest step's, relative
to the finest step's peak, and the track's wall time per simulated second; once for the samples as sent (what the
coupled track integrates) and once for their forces alone (dampers and stiffness stripped: the plain "same
loads", where the stiff contact spring does not tie the rail to the coupled run's rail displacement u_ref_W).

    PYTHONPATH=. python benchmarks/bench_coupled_track_dt.py [SCENARIO] [--s-start 165] [--duration 2]
        [--dts 5e-4,2.5e-4,1e-4] [--point 180]

Default: suburban-short from its start (165 m) for 2 s: the whole car passes the 180 m observation point on the
straight. Figures: benchmarks/README.md ("Coupled run over the whole line").
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


class _Keep:
    """A recorder that keeps every macro step's load samples and the track's observation (run_inprocess)."""

    def __init__(self):
        self.loads, self.obs = [], []

    def record_step(self, *, loads, track_obs, **_kw) -> None:
        self.loads.append(loads)
        self.obs.append(np.stack([track_obs["vertical"], track_obs["lateral"]]))


def _forces_only(loads):
    """The samples without their implicit terms (dampers, stiffness): the forces ``f_W`` as given."""
    from cosim.signals import ContactLoads

    return ContactLoads(loads.t, loads.side, loads.wheel, loads.s_rail, loads.p_contact_W, loads.f_W, loads.active,
                        patch=loads.patch)


def replay(case, dt: float, loads0, steps: list, H: float, forces_only: bool = False) -> tuple[np.ndarray, float]:
    """The track at step ``dt`` (s) under the coupled run's samples: (observations (k, 2, p, 2) m: vertical /
    lateral at the points, both rails, at every macro-step end; track wall time s). ``forces_only``: the samples'
    forces alone, without the dampers and the interface stiffness."""
    from cosim.adapters import build_track
    from cosim.fields import LoadField
    from cosim.signals import ContactLoads

    tr = build_track(case, dt)
    if forces_only:
        loads0, steps = _forces_only(loads0), [_forces_only(x) for x in steps]
    tr.start(loads0)
    t0 = float(loads0.t[-1])
    tail = loads0.sample(-1)
    out = []
    c = time.perf_counter()
    for k, new in enumerate(steps):
        hist = new if tail.t[-1] >= new.t[0] else ContactLoads.concat([tail, new])  # as serve_track
        tr.advance(t0 + (k + 1) * H, LoadField(hist, "constant"))
        ob = tr.observe()
        out.append(np.stack([ob["vertical"], ob["lateral"]]))
        tail = new.sample(-1)
    return np.array(out), time.perf_counter() - c


def main() -> None:
    from cosim.adapters import build_track, make_vehicle
    from cosim.runner import run_inprocess
    from scenarios.config import load_scenario
    from scenarios.runner import coupled_case

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "suburban-short.toml"))
    ap.add_argument("--s-start", type=float, default=None, help="car-body arc length at the start (m)")
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time (s)")
    ap.add_argument("--dts", default="5e-4,2.5e-4,1e-4", help="track steps (s), comma separated, the finest last")
    ap.add_argument("--point", type=float, default=None, help="observation point (m; default the scenario's first)")
    a = ap.parse_args()
    scn = load_scenario(a.scenario)
    case, s0, _ = coupled_case(scn, a.s_start)
    point = a.point if a.point is not None else case.cosim.observation_points[0]
    settings = dataclasses.replace(case.cosim.coupling, duration=a.duration)
    case = dataclasses.replace(case, cosim=dataclasses.replace(case.cosim, observation_points=(point,),
                                                               coupling=settings, duration=a.duration))
    dts = [float(x) for x in a.dts.split(",")]
    H = settings.macro_step
    print(f"{scn.path.name}: coupled run from {s0:.1f} m, {a.duration:g} s, {settings.scheme} H = {H * 1e3:g} ms, "
          f"jacobians {settings.interface_jacobians}, track step {case.cosim.track_dt * 1e3:g} ms; observation point "
          f"{point:g} m; load average {os.getloadavg()[0]:.2f}")
    veh = make_vehicle(case, coupled=True)
    loads0 = veh.initial_loads()
    keep = _Keep()
    c = time.perf_counter()
    run_inprocess(veh, build_track(case), settings, "bench", keep)
    print(f"coupled run: {len(keep.loads)} macro steps, {time.perf_counter() - c:.1f} s wall")
    logged = np.array(keep.obs)
    for forces_only in (False, True):
        res = {}
        for dt in dts:
            obs, wall = replay(case, dt, loads0, keep.loads, H, forces_only)
            res[dt] = (obs, wall)
            if not forces_only and abs(dt - case.cosim.track_dt) < 1e-12:
                d = np.abs(obs - logged).max()
                print(f"  replay at the run's own step {dt * 1e3:g} ms against the run's observations: max "
                      f"difference {d:.3e} m")
        ref = res[dts[-1]][0]
        print("  the samples' forces alone (no dampers, no interface stiffness):" if forces_only else
              "  the samples as sent (forces, dampers c_W, interface stiffness k_W; as the coupled track):")
        print(f"  {'track step':>10s} {'vertical':>10s} {'lateral':>10s} {'track wall / s sim':>19s}   (max |u - "
              f"u_ref| / max |u_ref| at {point:g} m, both rails; u_ref: {dts[-1] * 1e3:g} ms)")
        for dt in dts:
            obs, wall = res[dt]
            err = [np.abs(obs[:, q] - ref[:, q]).max() / np.abs(ref[:, q]).max() for q in (0, 1)]
            print(f"  {dt * 1e3:8.3g} ms {100 * err[0]:9.3f} % {100 * err[1]:9.3f} % {wall / a.duration:19.2f}")
        print(f"  peaks of u_ref: vertical {np.abs(ref[:, 0]).max() * 1e3:.4f} mm, lateral "
              f"{np.abs(ref[:, 1]).max() * 1e3:.4f} mm")
    print(f"  load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
