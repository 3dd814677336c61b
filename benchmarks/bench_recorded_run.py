"""Track-only realistic-loading run (run_recorded): moving active region vs the full-length solution, same run.

Run: ``nice .venv/bin/python benchmarks/bench_recorded_run.py [--s-start 0 --s-end 1460.8] [--travel 5]
[--ahead A --behind B --condense C --jump J]``. The EN 1991-2 loads of the car (history_from_simplified, with a
+-20 % 40 Hz dynamic part like a recorded history) over ``--travel`` metres around the middle of the track window,
track step ``--dt``. Each run is end to end from the built model (TrackSimulation with its integrator and, for
"full", its factorization; run_recorded with the static start, the steps, region moves and recording). The short
active run is repeated twice before and twice after the long full run (the machine's load changes meanwhile):
printed are the four active ms/step and their median, the full ms/step, the ratio full / median active in wall
time (issue 6 goal >= 20 on the case-study line) with its range over the four, the same ratio in CPU time, and the
active-region error at the observation point and under every wheel relative to the peak of the full solution
(issue 6 goal < 1 %). ``--margins`` runs the margin study instead (STUDY_TRACKS x STUDY_MARGINS, moving and
recorded-like loads; results in track_fe.dynamics.integration's docstring).

Measured 2026-12-13 (load average ~5), whole line 146088 DOFs, dt 1 ms, 20 m of travel (1200 steps): active
4.3 ms/step, full 28.9 ms/step, ratio 6.8; active error 2.9e-10 of the peak.

Measured 2026-12-17 with ``--travel 20`` on the shared 2-core machine while other engineers ran tests and
benchmarks (load average 1.6-3.8 over the day, i.e. at least one core busy besides this run):

* before the changes of that day: active 4.2-5.4 ms/step, full 22-25 ms/step, ratio 4.6-5.6 at load ~1.3-2; the
  morning's code (a git archive taken before this work's first commit) at 11:16 next to the run below, load ~1:
  active 4.71, full 16.9 ms/step, ratio 3.6; error 2.6e-10 / 2.9e-10 of the peak (observation point / under the
  wheels).
* after, at the default settings (ahead/behind/condense/jump = 10/10/60/6 m, region 4.9k DOFs instead of 7.7k):
  ratio 25.1 at load ~1.2 (active median 0.687 ms/step, the four runs 0.65-0.69; full 17.2 ms/step; 25.1 in CPU
  time), 25.5 and 26.9 at load 1.6-1.8 (active 0.71 and 0.67, single runs 0.55-0.87; full 18.0 and 18.1);
  error 1.2e-9 / 3.5e-9 of the peak. With ``--dt 5e-4`` (the case-study realistic step, 2400 steps): 24.6
  (active 0.74, full 18.3 ms/step). The 20x goal is met at the default settings. Before the last fix (BLAS
  threads, below) the ratio was 16.7-18.1 at load 2.3-3.8; under such load single active runs vary by 2x.

What the active run costs (0.55-0.85 ms/step): the integrator step itself (ActiveRegionIntegrator.step, whose
arithmetic this work left alone: the qdldl solve of the 4.9k-DOF region ~0.25 ms, its two CSR products ~0.12 ms,
the vector updates ~0.05 ms), the region moves (3 moves + the start in 1200 steps; a rebuild ~30 ms with the two
60 m condensations reused from the previous move on this straight, ~65 ms without; the static start's
factorization ~40 ms) and run_recorded's own work (the loads, their equation-20/22 nodal loads and the wheels'
equation-10 rows formed 256 steps at once; per step one SparseLoad, one gather and a small product), 0.1-0.15 ms
per step each. The largest single fix: no BLAS matrix products on the path (the buffers' -X u_b, the batched shape
matrices, the condensation's Schur product): each woke OpenBLAS's threads, which then spin ~0.1 s and slowed every
following step by 25 % (a dense (24 x 6000) (6000 x 24) product took 200 ms under load instead of 0.5 ms).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

#: margin study: (name, scenario file, window (m), car-centre start (m))
STUDY_TRACKS = (
    ("case-study straight", "suburban.toml", (450.0, 800.0), 600.0),
    ("case-study R=300 m curve", "suburban.toml", (820.0, 1200.0), 1000.0),
    ("sharp curves R=50 m", "sharp-curves.toml", (0.0, 387.0), 150.0),
)
#: (ahead, behind, condense, jump) in m
STUDY_MARGINS = ((5.0, 5.0, 60.0, 3.0), (10.0, 10.0, 0.0, 3.0), (10.0, 10.0, 30.0, 3.0), (10.0, 10.0, 60.0, 3.0),
                 (10.0, 10.0, 60.0, 6.0), (20.0, 30.0, 60.0, 3.0))


def _errors(ra, rf) -> tuple[float, float]:
    """Active-region error of a run_recorded result against the full-length one: max over time, over the rail
    points (observation points on both rails and under every wheel) of |active - full|, vertical and lateral
    separately, each relative to the peak |full| of its own component over the same points (-)."""
    out = []
    for a_o, f_o, a_w, f_w in ((ra.obs_vertical, rf.obs_vertical, ra.wheel_vertical, rf.wheel_vertical),
                               (ra.obs_lateral, rf.obs_lateral, ra.wheel_lateral, rf.wheel_lateral)):
        peak = max(np.abs(f_o).max(), np.nanmax(np.abs(f_w)))
        err = max(np.abs(a_o - f_o).max(), np.nanmax(np.abs(a_w - f_w)))
        out.append(err / peak)
    return out[0], out[1]


def margin_study(steps: int = 600, dt: float = 1e-3) -> None:
    """Active-region error against the full-length solution vs the region margins and condensed buffer length
    (module docstring), for a moving load (EN 1991-2, constant) and a recorded-like history (+-20 % at 40 Hz and
    +-10 % at 70 Hz per wheel, sampled at dt / 2 and interpolated), car at 60 km/h for ``steps`` steps."""
    from pathlib import Path

    from track_fe.analyses.recorded import history_from_simplified, run_recorded
    from track_fe.analyses.simplified import SimplifiedConfig
    from track_fe.config import load_track_config
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.simulation import TrackSimulation, replace_window

    root = Path(__file__).resolve().parents[1]
    print("track | load | ahead/behind/condense/jump (m) | vertical err | lateral err | active ms/step | region DOFs")
    for name, scen, (s0, s1), car0 in STUDY_TRACKS:
        track = replace_window(load_track_config(root / "scenarios" / scen), s0, s1)
        speed = 60.0 / 3.6
        sim_f = TrackSimulation(track, IntegrationConfig(method="full", dt=dt))
        obs = (car0 + 3.0, car0 + 14.0)
        for load in ("moving", "recorded"):
            scfg = SimplifiedConfig(speed=speed, dt=dt / 2 if load == "recorded" else dt, s_vehicle_start=car0,
                                    s_vehicle_end=car0 + speed * dt * steps)
            hist = history_from_simplified(track, scfg, geometry=sim_f.geometry, mesh=sim_f.mesh)
            if load == "recorded":
                ph = np.random.default_rng(0).uniform(0, 2 * np.pi, size=(2, 8))
                t = hist.t[:, None, None]
                mod = 1 + 0.2 * np.sin(2 * np.pi * 40 * t + ph[0][None, :, None]) + 0.1 * np.sin(
                    2 * np.pi * 70 * t + ph[1][None, :, None])
                hist = dataclasses.replace(hist, f_W=hist.f_W * mod)
            rf = run_recorded(track, hist, None, observation_points=obs, progress=False, sim=sim_f)
            for ahead, behind, condense, jump in STUDY_MARGINS:
                icfg = IntegrationConfig(method="active", dt=dt, ahead=ahead, behind=behind, condense=condense,
                                         jump=jump)
                sim_a = TrackSimulation(track, icfg, geometry=sim_f.geometry, mesh=sim_f.mesh, model=sim_f.model)
                t0 = time.perf_counter()
                ra = run_recorded(track, hist, None, observation_points=obs, progress=False, sim=sim_a)
                ms = 1e3 * (time.perf_counter() - t0) / (ra.t.size - 1)
                ev, el = _errors(ra, rf)
                r = sim_a.integrator.impl.region
                print(f"{name} | {load} | {ahead:g}/{behind:g}/{condense:g}/{jump:g} | {ev:.1e} | {el:.1e} | "
                      f"{ms:.2f} | "
                      f"{r.hi - r.lo}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--s-start", type=float, default=0.0, help="track window start (m)")
    ap.add_argument("--s-end", type=float, default=1460.8, help="track window end (m)")
    ap.add_argument("--travel", type=float, default=5.0, help="car travel (m)")
    ap.add_argument("--dt", type=float, default=1e-3, help="track step (s)")
    ap.add_argument("--ahead", type=float, default=None, help="active region margin ahead (m; default: "
                    "IntegrationConfig's)")
    ap.add_argument("--behind", type=float, default=None, help="active region margin behind (m)")
    ap.add_argument("--condense", type=float, default=None, help="condensed buffer length (m)")
    ap.add_argument("--jump", type=float, default=None, help="minimum region move (m)")
    ap.add_argument("--margins", action="store_true", help="run the margin study instead (STUDY_TRACKS, "
                    "STUDY_MARGINS; ~10 min)")
    args = ap.parse_args()
    if args.margins:
        margin_study(dt=args.dt)
        return

    from track_fe.analyses.recorded import history_from_simplified, run_recorded
    from track_fe.analyses.simplified import SimplifiedConfig
    from track_fe.config import track_config_from_mapping
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.simulation import TrackSimulation

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": args.s_start,
                                                    "s_end": args.s_end}})
    mid = 0.5 * (args.s_start + args.s_end)
    scfg = SimplifiedConfig(dt=args.dt, s_vehicle_start=mid - 0.5 * args.travel,
                            s_vehicle_end=mid + 0.5 * args.travel)
    t0 = time.perf_counter()
    geometry = track.build_geometry()
    over = {k: getattr(args, k) for k in ("ahead", "behind", "condense", "jump") if getattr(args, k) is not None}
    icfg = IntegrationConfig(method="active", dt=args.dt, **over)
    first = TrackSimulation(track, icfg, geometry=geometry)
    mesh, model = first.mesh, first.model
    t_build = time.perf_counter() - t0
    hist = history_from_simplified(track, scfg, geometry=geometry, mesh=mesh)
    mod = 1 + 0.2 * np.sin(2 * np.pi * 40.0 * hist.t[:, None, None] + np.arange(8)[None, :, None])
    hist = dataclasses.replace(hist, f_W=hist.f_W * mod)
    obs = (mid,)

    def run(cfg):
        """End to end from the built model: TrackSimulation (integrator, factorization of the full method)
        and run_recorded (static start, steps, region moves, recording); returns (result, wall s, CPU s)."""
        t0, c0 = time.perf_counter(), time.process_time()
        sim = TrackSimulation(track, cfg, geometry=geometry, mesh=mesh, model=model)
        res = run_recorded(track, hist, None, observation_points=obs, progress=False, sim=sim)
        return res, time.perf_counter() - t0, time.process_time() - c0

    # the short active runs twice before and twice after the long full run (the machine's load changes); each
    # a fresh TrackSimulation (cold: region builds, factorizations, centroid table); the median of the four
    act = [run(icfg) for _ in range(2)]
    rf, t_full, c_full = run(IntegrationConfig(method="full", dt=args.dt, solver=icfg.solver))
    act += [run(icfg) for _ in range(2)]
    ra = act[0][0]
    t_act, c_act = np.array([a[1] for a in act]), np.array([a[2] for a in act])
    t_active, c_active = float(np.median(t_act)), float(np.median(c_act))

    n = ra.t.size - 1
    peak_obs = np.abs(rf.obs_vertical).max()
    err_obs = max(np.abs(ra.obs_vertical - rf.obs_vertical).max(), np.abs(ra.obs_lateral - rf.obs_lateral).max())
    peak_w = np.nanmax(np.abs(rf.wheel_vertical))
    err_w = max(np.nanmax(np.abs(ra.wheel_vertical - rf.wheel_vertical)),
                np.nanmax(np.abs(ra.wheel_lateral - rf.wheel_lateral)))
    info = ra.summary["integrator_info"]
    print(f"track {args.s_start:g}-{args.s_end:g} m: {model.n_dofs} DOFs (model build {t_build:.1f} s), "
          f"{n} steps of {args.dt:g} s ({args.travel:g} m of travel); active region ahead/behind/condense/jump = "
          f"{icfg.ahead:g}/{icfg.behind:g}/{icfg.condense:g}/{icfg.jump:g} m")
    print(f"  active region : {1e3 * t_active / n:8.3f} ms/step (median wall of 4 runs: "
          f"{', '.join(f'{1e3 * x / n:.3f}' for x in t_act)}; CPU {1e3 * c_active / n:.3f}; {info})")
    print(f"  full length   : {1e3 * t_full / n:8.3f} ms/step  ({t_full:.2f} s incl. its factorization; CPU "
          f"{1e3 * c_full / n:.3f})")
    print(f"  ratio full / active: {t_full / t_active:.1f} wall (min-max over the active runs "
          f"{t_full / t_act.max():.1f}-{t_full / t_act.min():.1f}), {c_full / c_active:.1f} CPU time")
    print(f"  active error / full peak: observation point {err_obs / peak_obs:.2e}, under the wheels "
          f"{err_w / peak_w:.2e} (max over time of vertical and lateral)")


if __name__ == "__main__":
    main()
