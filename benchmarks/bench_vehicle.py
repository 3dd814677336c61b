"""Benchmark of the exudyn car alone on the rigid case-study track (issue 4 "Performance").

Prints, for the Iberian-gauge Manchester car at 60 km/h on ``track_fe/data/geometry_suburban.toml``:

1. wall time vs simulated time (real-time factor) for a representative stretch (default: 10 s from s = 30 m,
   the first straight; ``--full`` runs the whole line, about 84 s), with the split between the contact evaluation
   (``contact``),
   the rest of the Python pre-step (reading states, linearization, loads, outputs) and exudyn (the remainder);
2. a same-run baseline: the same exudyn model stepped with frozen constant loads (no contact, no Python
   pre-step work), and the ratio of the full step to it;
3. the accuracy study justifying the step: wheel loads Q and lateral forces Y of the leading wheelset (a) through
   the first transition (s = 190 ... 223 m, 2 s) for dt = 2.5e-4, 5e-4, 1e-3 s against dt = 1.25e-4 s (RMS and
   peak differences of the time histories resampled on a common time base, relative to the static wheel load);
   (b) in the R = 300 m curve with sustained flange contact on the outer wheel (s = 300 ... 335 m) for
   dt = 1e-4, 2.5e-4, 5e-4 s against 5e-5 s: the same differences and the 1 / 50 / 99 % percentiles of Q and Y of
   the outer wheel. ``--sampling start`` runs it with the loads sampled at the step start (the scheme before
   mid-step sampling, ``solver.contact_sampling``).

Accuracy, measured 2026-12-17 (afternoon), outer wheel of the leading wheelset in the R = 300 m curve, percentiles
1 / 50 / 99 % after 0.6 s, kN (of records sampled every 1 ms; since the records are interval means the study
records 1 ms means at every step size, which smooths the sub-millisecond chatter: re-measure before comparing) (the
converged values: start sampling at 2.5e-5 s Q 24 / 72 / 76, Y 27 / 29 / 41;
mid-step sampling at 5e-5 s Q 24 / 70 / 75, Y 27 / 29 / 41):

===========  ==============================  ==============================
dt           start of the step: Q | Y        middle of the step: Q | Y
===========  ==============================  ==============================
0.1 ms       23 / 75 / 85 | 25 / 28 / 42     24 / 71 / 76 | 27 / 29 / 41
0.25 ms      32 / 61 / 120 | 11 / 26 / 60    24 / 72 / 80 | 27 / 28 / 41
0.5 ms       24 / 60 / 133 | 4 / 13 / 102    21 / 75 / 99 | 23 / 28 / 46
===========  ==============================  ==============================

Sampled at the step start the frozen loads lag the motion by h/2, which drives a ~180 Hz roll oscillation of the
flanging wheelset at 0.25 and 0.5 ms and still shows at 0.1 ms (Q rms 14.6 kN in 100-300 Hz against 5.0
converged); mid-step sampling removes it (7.5 kN at 0.1 ms). What remains at 0.25-0.5 ms is the single-point
flange contact's root/flank switching, which the larger step turns from a fast small chatter (~440 Hz) into a
slower 30-40 Hz one (Q rms 0-100 Hz: 3.9 kN converged, 5.6 at 0.1 ms, 12 at 0.25 ms, 18 at 0.5 ms). In the first
transition (tread contact) mid-step sampling at 0.5 ms is within 0.4 % (RMS, 20 Hz low-pass) of the static load,
at 1 ms 2.7 %. tests/test_vehicle_midpoint.py checks the 0.25 ms flange statistics against a 0.1 ms run for both
schemes. The shipped step stays 0.1 ms (flange peaks within 1-2 % of the converged ones); 0.25 ms with mid-step
sampling keeps the percentiles within 5 % at half the cost.

Per-step cost, measured 2026-12-17 with ``nice ... --sim-time 1 --skip-accuracy`` on the shared 2-core machine
(other engineers' jobs running), same-run pairs of the code before (commit b59f9ce) and after the pre-step
rework (one compiled force kernel, states from the coordinate vectors, loads and damping sent only when they
change, contact on stacked arrays; vehicle_mbs/simulation.py module doc). At load average 0.7-1.2:

* dt 0.1 ms: before 1115 us per step (contact 218, other Python pre-step 700, exudyn 196), real-time factor
  11.2, 10.2x the baseline (109 us); after 505 us (145 / 190 / 170), real-time factor 5.05, 5.1x the baseline
  (100 us);
* dt 0.5 ms: before 920 us (219 / 537 / 164), real-time factor 1.84, 8.5x; after 522 us (179 / 179 / 164),
  real-time factor 1.04, 5.2x.

At load average 1.8-1.9 the same pair gave 1476 -> 709 us at 0.1 ms (other Python 924 -> 275 us, real-time factor
14.8 -> 7.1; 0.5 ms: 3.07 -> 1.61), at 3.2-3.8 1762 -> 786 and 2918 -> 1579 us (other Python 1117 -> 309,
1798 -> 635 us). The same-run baseline is the exudyn model stepped with frozen loads and no pre-step function.
What remains of "other Python" (~190 us quiet) is mostly exudyn's Python API: per step 2 coordinate reads and 7
rotation matrices (~35 us), 8 spring offsets, 4 + 4 spin-damper values and ~9 load vectors (1.3-1.7 us per call in
the baseline model, more inside the run), the kernel call (~15 us) and the records every 10th step (~15 us per
step). The exudyn part of a full step (~170 us quiet) is above the baseline (100 us): an empty pre-step callback
alone costs ~9 us per step; the rest presumably cache effects of the Python work in between. Real time at 0.1 ms
needs <= 100 us per step in all: about what exudyn alone takes for the 7 bodies with frozen loads (100 us quiet,
150-170 us under load), and less than the contact evaluation alone (145 us quiet). It would take the whole step
(bodies, suspension, contact) in compiled code with one call per step.

Tried on 2026-12-17 (evening) and not kept:

* a two-point flange set (the flange set's two deepest minima, root and flank, as two Hertz points) to make a
  longer step accurate: both minima end one near-conformal interpenetration arc, so the flange stiffness was
  counted twice and the leading outer wheel bounced (R = 300 m curve, 0.1 ms, 0.6-2.1 s: Q 1/50/99 % 23/60/165 kN
  against 24/71/76 single-point; the tread lost contact intermittently);
* exudyn settings, the baseline model above with 4000 steps, alternating, on the loaded machine:
  ``explicitIntegration.computeMassMatrixInversePerBody`` 113 against 112 us per step (no gain),
  ``reuseConstantMassMatrix`` 124-165 against 136-152 (noise), RK33 82-123 against 136-152 us. RK33 would save
  ~50 us of the ~505 us step, but its stability limit on the imaginary axis is sqrt(3) against 2.83 for RK44,
  below the h omega <= 2 that the contact springs' stiffness cap assumes: it would need a lower cap and a new
  accuracy study.

Usage: ``.venv/bin/python benchmarks/bench_vehicle.py [--sim-time 10] [--full] [--skip-accuracy]
[--sampling midpoint|start]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

NORMAL_MODEL = "conformal"


def _setup(s_start: float, dt: float, settle: float = 1.0, sampling: str = "midpoint"):
    from track_fe.geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    # records are the means over their interval (vehicle_mbs.outputs): 1 ms at every step size
    cfg = load_vehicle_config("manchester_passenger_iberian", {"run": {"s_start": s_start},
                                                               "solver": {"dt": dt, "settle_time": settle,
                                                                          "contact_sampling": sampling,
                                                                          "record_every": max(1, round(1e-3 / dt))},
                                                               "contact": {"normal_model": NORMAL_MODEL}})
    return cfg, geo


def speed_run(sim_time: float, full: bool, dt: float, sampling: str = "midpoint") -> dict:
    from vehicle_mbs.simulation import Derailment, VehicleSimulation

    cfg, geo = _setup(30.0, dt, sampling=sampling)
    if full:
        from vehicle_mbs.config import track_end_for_car

        sim_time = (track_end_for_car(cfg, geo) - 30.0) / cfg.run.speed
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    for k in ("contact", "prestep", "steps"):
        sim.timing[k] = 0
    t0 = time.perf_counter()
    note = ""
    try:
        sim.advance(sim_time)
    except Derailment as exc:
        note = f" (stopped: {exc})"
    wall = time.perf_counter() - t0
    n = sim.timing["steps"]
    return {"sim_time": sim.t, "wall": wall, "steps": n, "contact": sim.timing["contact"],
            "prestep": sim.timing["prestep"], "note": note}


def baseline_exudyn(n_steps: int, dt: float) -> float:
    """Wall time per step (s) of the same exudyn model with constant loads and no pre-step function."""
    from vehicle_mbs.simulation import VehicleSimulation
    from vehicle_mbs.testing import ArcGeometry, PlaceholderWheelRail
    from vehicle_mbs.wheelrail import PlaceholderAdapter

    cfg, _ = _setup(30.0, dt)
    geo = ArcGeometry(length=500.0, gauge=1.668, inclination=float(np.arctan(1 / 20)))
    sim = VehicleSimulation(cfg, geo, wheel_rail=PlaceholderAdapter(geo, PlaceholderWheelRail(e=0.866)))
    mbs = sim.m.mbs
    W = sim.vehicle.total_mass * 9.81 / 4
    for k in range(4):  # hold the wheelsets up with their static loads
        mbs.SetLoadParameter(sim.m.load_force[3 + k], "loadVector", [0.0, 0.0, W])
    for obj in sim.m.holds:
        mbs.SetObjectParameter(obj, "activeConnector", True)
    mbs.SetPreStepUserFunction(0)
    sim.mode = "run"
    t0 = time.perf_counter()
    sim._solve_steps(n_steps)
    return (time.perf_counter() - t0) / n_steps


def accuracy(dts=(1.25e-4, 2.5e-4, 5e-4, 1e-3), t_end: float = 2.0, s_start: float = 190.0,
             label: str = "first transition", sampling: str = "midpoint") -> None:
    from vehicle_mbs.simulation import Derailment, VehicleSimulation

    hist = {}
    for dt in dts:
        cfg, geo = _setup(s_start, dt, sampling=sampling)
        sim = VehicleSimulation(cfg, geo)
        sim.settle()
        t0 = time.perf_counter()
        status = "ok"
        try:
            sim.advance(t_end)
        except Derailment as exc:
            status = f"derailed at t = {exc.info['t']:.2f} s"
        r = sim.results()
        hist[dt] = (r["t"], r["wheels"]["Q"][:, :2], r["wheels"]["Y"][:, :2], time.perf_counter() - t0, status)
    ref_dt = dts[0]
    tr, Qr, Yr, _, _ = hist[ref_dt]
    Q0 = float(np.mean(Qr[: max(1, len(tr) // 20)]))
    print(f"\nAccuracy study: leading wheelset, s = {s_start:g} m + {t_end:g} s at 60 km/h ({label}), "
          f"reference dt = {ref_dt:g} s; differences relative to the static wheel load {Q0:.0f} N; percentiles "
          f"1/50/99 % of Q and Y (kN) of the left (outer in the curve) wheel after 0.6 s")
    print(f"{'dt (s)':>10} {'wall (s)':>9} {'RMS dQ':>8} {'max dQ':>8} {'RMS dY':>8} {'max dY':>8} "
          f"{'Q 1/50/99':>14} {'Y 1/50/99':>14}  status")
    for dt in dts:
        t, Q, Y, wall, status = hist[dt]
        tt = np.linspace(0.05, min(t[-1], tr[-1]), 400)
        if len(t) < 2 or tt[-1] <= tt[0]:
            print(f"{dt:>10g} {wall:>9.1f}  (too short)  {status}")
            continue
        dQ = np.array([np.interp(tt, t, Q[:, k]) - np.interp(tt, tr, Qr[:, k]) for k in range(2)]) / Q0
        dY = np.array([np.interp(tt, t, Y[:, k]) - np.interp(tt, tr, Yr[:, k]) for k in range(2)]) / Q0
        late = t > 0.6
        pq = "/".join(f"{x / 1e3:.0f}" for x in np.percentile(Q[late, 0], [1, 50, 99]))
        py = "/".join(f"{x / 1e3:.0f}" for x in np.percentile(Y[late, 0], [1, 50, 99]))
        print(f"{dt:>10g} {wall:>9.1f} {np.sqrt(np.mean(dQ**2)):>8.4f} {np.abs(dQ).max():>8.4f} "
              f"{np.sqrt(np.mean(dY**2)):>8.4f} {np.abs(dY).max():>8.4f} {pq:>14} {py:>14}  {status}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim-time", type=float, default=10.0, help="simulated seconds of the speed run")
    ap.add_argument("--full", action="store_true", help="the whole case-study line (~84 s simulated)")
    ap.add_argument("--skip-accuracy", action="store_true")
    ap.add_argument("--sampling", choices=("midpoint", "start"), default="midpoint",
                    help="solver.contact_sampling of the runs (default: midpoint, the shipped default)")
    ap.add_argument("--normal-model", choices=("conformal", "hertz"), default="conformal",
                    help="contact.normal_model of the runs (default: conformal, the shipped default)")
    args = ap.parse_args()
    global NORMAL_MODEL
    NORMAL_MODEL = args.normal_model
    import os

    print(f"Vehicle alone on the rigid case-study track (Manchester car, Iberian gauge, 60 km/h, {NORMAL_MODEL} "
          "normal contact); load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    per_step = {}
    for dt in (1e-4, 5e-4):
        r = speed_run(args.sim_time, args.full, dt, args.sampling)
        n = max(r["steps"], 1)
        per_step[dt] = r["wall"] / n
        exu_t = r["wall"] - r["prestep"]
        print(f" dt = {dt:g} s: simulated {r['sim_time']:.2f} s in {r['wall']:.2f} s wall: real-time factor "
              f"{r['wall'] / max(r['sim_time'], 1e-9):.2f}{r['note']}")
        print(f"   per step {1e6 * r['wall'] / n:.0f} us: contact {1e6 * r['contact'] / n:.0f} us "
              f"({100 * r['contact'] / r['wall']:.0f} %), other Python pre-step "
              f"{1e6 * (r['prestep'] - r['contact']) / n:.0f} us "
              f"({100 * (r['prestep'] - r['contact']) / r['wall']:.0f} %),"
              f" exudyn {1e6 * exu_t / n:.0f} us ({100 * exu_t / r['wall']:.0f} %)")
    base = baseline_exudyn(2000, dt)
    print(f" baseline (same run): exudyn alone with frozen loads {1e6 * base:.0f} us/step; full step / baseline = "
          + ", ".join(f"{per_step[h] / base:.1f}x (dt = {h:g} s)" for h in per_step)
          + f"; load average now {os.getloadavg()[0]:.1f}")
    if not args.skip_accuracy:
        accuracy(sampling=args.sampling)
        accuracy((5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3), 2.1, 300.0, "R = 300 m curve, flange contact", args.sampling)


if __name__ == "__main__":
    main()
