"""Benchmark of the exudyn car alone on the rigid case-study track (issues 4 and 16 "Performance").

Prints, for the Iberian-gauge Manchester car at 60 km/h on the case-study line of ``scenarios/suburban.toml``:

1. the real-time factor (wall time / simulated time) of the realistic loading's vehicle part, i.e. what
   ``railcosim run scenarios/suburban.toml --only realistic`` reports as ``wall_vehicle``: the scenario's
   extraction (``cosim.modes.extract``: the car settled on rigid rails, then driven with its contact loads
   sampled every ``[cosim] extract_interval`` and written to MCAP) at dt = 0.25 ms (the shipped step) and 0.5 ms.
   By default for a representative stretch (``--sim-time`` s from the scenario's start, default 4 s: the first
   straight, the first transition and the start of the R = 300 m curve) and extrapolated to the whole line
   (labelled as such); ``--full`` runs the whole line (85.8 s simulated). Per step the split: exudyn's
   integration (the solver's wall time outside the pre-step function), the contact (``contact`` package), the
   rest of the pre-step (states, kinematics, suspension and bump-stop loads, linearization springs, loads written
   back, records, the extraction's load samples) and the rest of the extraction (MCAP logging); wall and CPU
   time (the machine is shared: the CPU time is what the process itself used); settling per step and per
   simulated second against the run; the peak resident memory (``resource.getrusage``);
2. a same-run baseline: the same exudyn model stepped with frozen constant loads and no pre-step function, and
   with an empty Python pre-step function (the cost of exudyn calling back into Python every step), and the
   ratio of the full step to the baseline;
3. the accuracy study justifying the step: wheel loads Q and lateral forces Y of the leading wheelset (a) through
   the first transition (s = 190 ... 223 m, 2 s) for dt = 2.5e-4, 5e-4, 1e-3 s against dt = 1.25e-4 s (RMS and
   peak differences of the time histories resampled on a common time base, relative to the static wheel load);
   (b) :func:`curve_convergence`: in the steady R = 300 m curve with sustained flange contact on the leading outer
   wheel (released at s = 300 m, window 3 ... 6 s, ``--curve-time``) for dt = 1e-4, 2.5e-4, 5e-4, 1e-3 s against
   5e-5 s (``--curve-dts``, the first the reference): the 1 / 50 / 99 % percentiles of Q and Y of that wheel, their
   largest relative difference from the reference, and the curving force balance (the car's net lateral wheel
   force over M (V^2/R - g h/e)). ``--sampling start`` runs both with the loads sampled at the step start (the
   scheme before mid-step sampling, ``solver.contact_sampling``); ``--skip-speed`` runs only the studies.

The curve study's figures (conformal contact, the shipped step 0.5 ms) are in the README ("Known limitations") and
benchmarks/README.md. What follows is the history of the rigid-point (Hertz) model.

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

exudyn's own step, measured 2026-12-21 (issue 16) on the frozen-load baseline model (CPU time, minimum of 6 x
2000 steps, load average 12): 92 us per step with the defaults, 89 with
``explicitIntegration.computeMassMatrixInversePerBody``, 89 with ``reuseConstantMassMatrix`` (already exudyn's
default), 90 with both: no gain beyond noise. The solver is explicit (no Newton iterations, no discontinuous
iterations, the pre-step function is called exactly once per step: ``timing["steps"]`` = steps); restarting it for
every 10 ms chunk costs ~7 us per chunk (InitializeSolverInitialConditions 1 us, the state copy 6 us). Sending
per step 8 spring offsets, 8 load vectors, 4 damper offsets and 8 6x6 stiffnesses costs 39 us inside the
pre-step and nothing in exudyn's step. What bounds exudyn: RK44's 4 right-hand sides of 7 bodies and ~30
generic connectors (~22 us each); an explicit method with fewer stages is outside the contact springs' stability
(RK33 above), so getting past ~90 us per step needs fewer exudyn objects (e.g. the 8 contact springs and 4 spin
dampers as one user-defined compiled connector) or the bodies integrated in the compiled step itself. In the full
run exudyn's part is ~2x the baseline (the Python pre-step between its steps evicts its caches).

``--split`` prints instead the CPU time per step of every part of the extraction's vehicle step (each function
wrapped with a CPU-time counter, :func:`split_run`): the table in benchmarks/README.md.

Usage: ``.venv/bin/python benchmarks/bench_vehicle.py [--sim-time 6] [--s-start 170] [--full] [--skip-accuracy]
[--skip-speed] [--split] [--curve-time 6] [--curve-dts 5e-5 1e-4 ...] [--sampling midpoint|start]
[--normal-model conformal|hertz]`` (the curve study's 0.05 ms run takes ~10 minutes on an idle core).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

NORMAL_MODEL = "conformal"


def _setup(s_start: float, dt: float, settle: float = 1.0, sampling: str = "midpoint"):
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
    from vehicle_mbs.config import load_vehicle_config

    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    # records are the means over their interval (vehicle_mbs.outputs): 1 ms at every step size
    cfg = load_vehicle_config("manchester_passenger_iberian", {"run": {"s_start": s_start},
                                                               "solver": {"dt": dt, "settle_time": settle,
                                                                          "contact_sampling": sampling,
                                                                          "record_every": max(1, round(1e-3 / dt))},
                                                               "contact": {"normal_model": NORMAL_MODEL}})
    return cfg, geo


SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "suburban.toml"


def _case(dt: float, s_start: float | None, sampling: str = "midpoint"):
    """The scenario's RealCase with the vehicle step dt (s) (records every 1 ms, load samples every max(dt, the
    scenario's extract_interval)) and optionally another car start s_start (m)."""
    import copy
    import dataclasses

    from cosim.adapters import case_from_scenario
    from cosim.config import cosim_section_from_mapping

    case = case_from_scenario(SCENARIO)
    doc = copy.deepcopy(case.doc)
    veh = doc.setdefault("vehicle", {})
    veh.setdefault("solver", {}).update(dt=dt, record_every=max(1, round(1e-3 / dt)), contact_sampling=sampling)
    veh.setdefault("contact", {})["normal_model"] = NORMAL_MODEL
    if s_start is not None:
        veh.setdefault("run", {})["s_start"] = s_start
    iv = float(doc.get("cosim", {}).get("extract_interval", 0.0))
    if iv > 0:
        doc["cosim"]["extract_interval"] = dt * max(1, round(iv / dt))
    return dataclasses.replace(case, doc=doc, cosim=cosim_section_from_mapping(doc.get("cosim", {})))


def extraction_run(dt: float, sim_time: float | None, s_start: float | None, sampling: str = "midpoint") -> dict:
    """The realistic loading's vehicle part (cosim.modes.extract, as scenarios.runner runs it) for sim_time s
    (None: the whole line) from s_start (None: the scenario's); wall and CPU times (s) of the build + settling and
    of the run, the run's split and the settling's per-step cost."""
    import tempfile

    from cosim.adapters import make_vehicle
    from cosim.modes import extract, vehicle_duration

    case = _case(dt, s_start, sampling)
    w0, c0 = time.perf_counter(), time.process_time()
    veh = make_vehicle(case)  # builds the car and settles it on rigid rails (the extraction's start)
    w1, c1 = time.perf_counter(), time.process_time()
    sim = veh.sim
    settle = {"wall": w1 - w0, "cpu": c1 - c0, "steps": sim.timing["steps"], "prestep": sim.timing["prestep"],
              "contact": sim.timing["contact"], "sim_time": sim.t_offset}
    for k in ("contact", "prestep", "steps"):
        sim.timing[k] = 0
    if sim_time is None:
        from scenarios.config import load_scenario
        from scenarios.runner import _vehicle_run_time

        sim_time = _vehicle_run_time(load_scenario(SCENARIO)) if s_start is None else vehicle_duration(case, sim)
    with tempfile.TemporaryDirectory() as tmp:
        w2, c2 = time.perf_counter(), time.process_time()
        ex = extract(case, Path(tmp) / "extract", duration=sim_time, progress=False, vehicle=veh)
        w3, c3 = time.perf_counter(), time.process_time()
    tm = sim.timing
    return {"dt": dt, "sim_time": sim.t, "wall": w3 - w2, "cpu": c3 - c2, "steps": tm["steps"],
            "contact": tm["contact"], "prestep": tm["prestep"], "advance": ex.wall["vehicle"],
            "logging": ex.wall["logging"], "settle": settle, "note": f" (stopped: {ex.info['derailment']})"
            if "derailment" in ex.info else ""}


#: what :func:`split_run` times: (module, attribute, label) of every function of the vehicle step worth a line
_SPLIT = (
    ("vehicle_mbs.simulation", "VehicleSimulation._prestep", "pre-step (everything exudyn calls back into)"),
    ("vehicle_mbs.simulation", "VehicleSimulation._step_state", "  states: exudyn reads + compiled state kernel"),
    ("contact.conformal", "evaluate", "  contact (contact.conformal.evaluate), of which:"),
    ("contact._kernels", "pipeline_patches", "    compiled search, strips, patches"),
    ("contact._polach_numba", "fused_strips", "    compiled force laws (strip-wise tangential)"),
    ("contact._kernels", "assemble_slots", "    compiled slot assembly"),
    ("contact.conformal", "_rigid_expansions", "    rail expansions (renewals every 5 cm)"),
    ("contact.wheelset", "ContactBatch", "    the ContactBatch object"),
    ("vehicle_mbs.simulation", "VehicleSimulation._force_terms", "  frozen loads: compiled force kernel + arguments"),
    ("vehicle_mbs.linearization", "ContactLinearization.apply_springs", "  exudyn: spring offsets, stiffnesses"),
    ("vehicle_mbs.linearization", "ContactLinearization.apply_spin_dampers", "  exudyn: spin dampers"),
    ("vehicle_mbs.simulation", "VehicleSimulation._set_loads", "  exudyn: load vectors"),
    ("vehicle_mbs.outputs", "IntervalAccumulator.add", "  records: compiled running sums"),
    ("vehicle_mbs.simulation", "VehicleSimulation._make_output", "  records: finishing a record (every 2nd step)"),
    ("vehicle_mbs.simulation", "VehicleSimulation._check_derailment", "  records: derailment check"),
    ("cosim.adapters", "VehicleAdapter._sample", "  extraction: the step's load sample (cosim)"),
    ("cosim.adapters", "VehicleAdapter._loads", "extraction: stacking a chunk's samples (cosim)"),
)


def split_run(sim_time: float, s_start: float, dt: float = 5e-4) -> None:
    """The CPU time of every part of the extraction's vehicle step (``--split``): each function of :data:`_SPLIT`
    wrapped with a CPU-time counter (``time.thread_time``, ~1 us per call added), ``sim_time`` s from
    ``s_start`` m; prints per step (run and settling steps together) each part's CPU time and the calls per
    step, exudyn's integration as the solver's CPU time outside the pre-step."""
    import importlib
    from collections import defaultdict

    acc, cnt = defaultdict(float), defaultdict(int)
    clk = time.thread_time
    undo = []

    def wrap(owner, name, label):
        f = getattr(owner, name)

        def g(*a, **k):
            t0 = clk()
            try:
                return f(*a, **k)
            finally:
                acc[label] += clk() - t0
                cnt[label] += 1

        setattr(owner, name, g)
        undo.append((owner, name, f))

    extraction_run(dt, 0.01, s_start)  # warm-up: numba's cached kernels load at their first call
    for mod, attr, label in _SPLIT:
        owner = importlib.import_module(mod)
        *path, name = attr.split(".")
        for part in path:
            owner = getattr(owner, part)
        if hasattr(owner, name):  # (an older version of the code may lack a part)
            wrap(owner, name, label)
    from vehicle_mbs.simulation import VehicleSimulation

    wrap(VehicleSimulation, "_solve_steps", "_solve")
    c0 = time.process_time()
    try:
        r = extraction_run(dt, sim_time, s_start)
    finally:
        for owner, name, f in reversed(undo):
            setattr(owner, name, f)
    cpu = time.process_time() - c0
    n = r["steps"] + r["settle"]["steps"]
    print(f"\nCPU split of the extraction's vehicle step (dt = {dt * 1e3:g} ms, {r['steps']} run + "
          f"{r['settle']['steps']} settling steps from s = {s_start:g} m; whole process {1e6 * cpu / n:.0f} us CPU "
          "per step):")
    solve = acc.pop("_solve")
    pre = acc[_SPLIT[0][2]]
    print(f"   {'exudyn integration (solver outside the pre-step)':52s} {1e6 * (solve - pre) / n:7.1f} us")
    for _, _, label in _SPLIT:
        if cnt[label]:
            print(f"   {label:52s} {1e6 * acc[label] / n:7.1f} us  ({cnt[label] / n:.2f} calls per step)")


def baseline_exudyn(n_steps: int, dt: float, empty_prestep: bool = False) -> float:
    """Wall time per step (s) of the same exudyn model with constant loads and no pre-step function (or, with
    ``empty_prestep``, a Python pre-step function that returns at once)."""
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
    mbs.SetPreStepUserFunction((lambda mbs, t: True) if empty_prestep else 0)
    sim.mode = "run"
    t0 = time.perf_counter()
    sim._solve_steps(n_steps)
    return (time.perf_counter() - t0) / n_steps


def print_extraction(r: dict, full_time: float, extrapolated: bool) -> None:
    n = max(r["steps"], 1)
    us = 1e6 / n
    rtf = r["wall"] / max(r["sim_time"], 1e-9)
    exu_t = r["advance"] - r["prestep"]
    rest_ex = r["wall"] - r["advance"]
    print(f" dt = {r['dt'] * 1e3:g} ms: simulated {r['sim_time']:.2f} s in {r['wall']:.2f} s wall ({r['cpu']:.2f} s "
          f"CPU): real-time factor {rtf:.2f} (CPU {r['cpu'] / max(r['sim_time'], 1e-9):.2f}){r['note']}")
    if extrapolated:
        print(f"   whole line ({full_time:.1f} s simulated) EXTRAPOLATED from this stretch: "
              f"{rtf * full_time:.0f} s wall")
    print(f"   per step {us * r['wall']:.0f} us wall ({us * r['cpu']:.0f} us CPU): exudyn {us * exu_t:.0f} us "
          f"({100 * exu_t / r['wall']:.0f} %), contact {us * r['contact']:.0f} us "
          f"({100 * r['contact'] / r['wall']:.0f} %), rest of the pre-step {us * (r['prestep'] - r['contact']):.0f} "
          f"us ({100 * (r['prestep'] - r['contact']) / r['wall']:.0f} %), logging and the rest of the extraction "
          f"{us * rest_ex:.0f} us ({100 * rest_ex / r['wall']:.0f} %)")
    st = r["settle"]
    ns = max(st["steps"], 1)
    print(f"   settling: {st['steps']} steps ({st['sim_time']:.2f} s simulated) in {st['wall']:.2f} s wall with the "
          f"build ({st['cpu']:.2f} s CPU); its pre-step {1e6 * st['prestep'] / ns:.0f} us per step (contact "
          f"{1e6 * st['contact'] / ns:.0f}), {st['prestep'] / max(st['sim_time'], 1e-9):.2f} s per simulated s "
          f"against the run's {r['prestep'] / max(r['sim_time'], 1e-9):.2f}")


def _settled_run(s_start: float, dt: float, t_end: float, sampling: str):
    """The car settled at s_start (m), then run with step dt (s) to t_end (s): (sim, geometry, sim.results(),
    wall time of the run after settling (s), status "ok" or where it derailed)."""
    from vehicle_mbs.simulation import Derailment, VehicleSimulation

    cfg, geo = _setup(s_start, dt, sampling=sampling)
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    t0 = time.perf_counter()
    status = "ok"
    try:
        sim.advance(t_end)
    except Derailment as exc:
        status = f"derailed at t = {exc.info['t']:.2f} s"
    return sim, geo, sim.results(), time.perf_counter() - t0, status


def accuracy(dts=(1.25e-4, 2.5e-4, 5e-4, 1e-3), t_end: float = 2.0, s_start: float = 190.0,
             label: str = "first transition", sampling: str = "midpoint") -> None:
    hist = {}
    for dt in dts:
        _, _, r, wall, status = _settled_run(s_start, dt, t_end, sampling)
        hist[dt] = (r["t"], r["wheels"]["Q"][:, :2], r["wheels"]["Y"][:, :2], wall, status)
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


#: the curve study's window (s after the release at s = 300 m): the car's lateral equilibrium settles in ~3 s
CURVE_WINDOW_START = 3.0


def curve_run(dt: float, t_end: float, s_start: float = 300.0, sampling: str = "midpoint") -> dict:
    """One run of the car released at s_start (m) in the R = 300 m curve with step dt (s), 1 ms records (interval
    means) to t_end (s): t (n,) s, the leading outer (left) wheel's Q, Y (n,) N, the sum of the lateral wheel
    forces Y_eta (n,) N, speed (n,) m/s, the closed-form unbalanced centrifugal force's factor M (kg) and the
    rail distance e = geometry.D (m), wall time (s), status."""
    sim, geo, r, wall, status = _settled_run(s_start, dt, t_end, sampling)
    return {"t": r["t"], "Q": r["wheels"]["Q"][:, 0], "Y": r["wheels"]["Y"][:, 0],
            "Y_eta": r["wheels"]["Y_eta"].sum(axis=1), "speed": r["speed"], "M": sim.vehicle.total_mass,
            "e": geo.D, "wall": wall, "status": status}


def curve_statistics(run: dict, t0: float = CURVE_WINDOW_START, R: float = 300.0, cant: float = 0.100) -> dict:
    """Percentiles 1/50/99 (N) of the leading outer wheel's Q and Y over t > t0 (s), and the curving balance:
    |mean sum Y_eta| / (M (V^2 / R - g h / e)) (V the mean speed; R (m), cant h (m): the first curve of
    geometry_suburban.toml)."""
    late = run["t"] > t0
    if not late.any():
        return {}
    V = float(np.mean(run["speed"][late]))
    expected = run["M"] * (V**2 / R - 9.81 * cant / run["e"])
    return {"Q": np.percentile(run["Q"][late], [1, 50, 99]), "Y": np.percentile(run["Y"][late], [1, 50, 99]),
            "balance": abs(float(np.mean(run["Y_eta"][late]))) / expected}


def curve_convergence(dts=(5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3), t_end: float = 6.0, sampling: str = "midpoint"
                      ) -> None:
    """The step study in the steady R = 300 m curve (flange contact on the leading outer wheel): per step the
    percentiles 1/50/99 of its Q and Y over 3 s ... t_end, their largest relative difference from the first
    (shortest) step's run, and the curving force balance."""
    print(f"\nCurve study: released at s = 300 m in the R = 300 m curve, 60 km/h, window {CURVE_WINDOW_START:g}-"
          f"{t_end:g} s; leading outer wheel, percentiles 1/50/99 (kN); dQ, dY: largest relative difference of the "
          f"six percentiles from dt = {dts[0]:g} s; balance = |sum Y_eta| / M (V^2/R - g h/e)")
    print(f"{'dt (s)':>10} {'wall (s)':>9} {'Q 1/50/99':>17} {'Y 1/50/99':>17} {'dQ %':>6} {'dY %':>6} "
          f"{'balance':>8}  status")
    ref = None
    for dt in dts:
        run = curve_run(dt, t_end, sampling=sampling)
        st = curve_statistics(run)
        if not st:
            print(f"{dt:>10g} {run['wall']:>9.1f}  (too short)  {run['status']}")
            continue
        ref = st if ref is None else ref
        dq = 100 * np.abs(st["Q"] / ref["Q"] - 1).max()
        dy = 100 * np.abs(st["Y"] / ref["Y"] - 1).max()
        pq = "/".join(f"{x / 1e3:.1f}" for x in st["Q"])
        py = "/".join(f"{x / 1e3:.1f}" for x in st["Y"])
        print(f"{dt:>10g} {run['wall']:>9.1f} {pq:>17} {py:>17} {dq:>6.2f} {dy:>6.2f} {st['balance']:>8.4f}  "
              f"{run['status']}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim-time", type=float, default=6.0, help="simulated seconds of the representative stretch")
    ap.add_argument("--s-start", type=float, default=170.0,
                    help="car-body centre (m) where the stretch starts (default 170 m: 30 m of straight, the "
                         "first transition, the start of the first R = 300 m curve)")
    ap.add_argument("--full", action="store_true",
                    help="the whole line from the scenario's start (85.8 s simulated) instead of the stretch")
    ap.add_argument("--skip-accuracy", action="store_true")
    ap.add_argument("--split", action="store_true",
                    help="only the CPU split of the step by function (--sim-time s from --s-start)")
    ap.add_argument("--skip-speed", action="store_true", help="only the accuracy studies")
    ap.add_argument("--curve-time", type=float, default=6.0, help="simulated seconds of each curve-study run")
    ap.add_argument("--curve-dts", type=float, nargs="+", default=[5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3],
                    help="steps of the curve study (s), the first the reference")
    ap.add_argument("--sampling", choices=("midpoint", "start"), default="midpoint",
                    help="solver.contact_sampling of the runs (default: midpoint, the shipped default)")
    ap.add_argument("--normal-model", choices=("conformal", "hertz"), default="conformal",
                    help="contact.normal_model of the runs (default: conformal, the shipped default)")
    args = ap.parse_args()
    global NORMAL_MODEL
    NORMAL_MODEL = args.normal_model
    import os
    import resource

    if args.split:
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        split_run(args.sim_time, args.s_start)
        return

    print(f"Vehicle alone on the rigid case-study track ({SCENARIO.name}: Manchester car, Iberian gauge, 60 km/h, "
          f"{NORMAL_MODEL} normal contact); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if not args.skip_speed:
        from scenarios.config import load_scenario
        from scenarios.runner import _vehicle_run_time

        full_time = _vehicle_run_time(load_scenario(SCENARIO))
        per_step = {}
        # warm-up: numba loads its cached kernels at their first call (~1 s), which would land in the first settling
        extraction_run(5e-4, 0.01, args.s_start, args.sampling)
        for dt in (2.5e-4, 5e-4):
            if args.full:
                r = extraction_run(dt, None, None, args.sampling)
            else:
                r = extraction_run(dt, args.sim_time, args.s_start, args.sampling)
            per_step[dt] = r["wall"] / max(r["steps"], 1)
            print_extraction(r, full_time, not args.full)
        for dt in per_step:
            base = baseline_exudyn(2000, dt)
            empty = baseline_exudyn(2000, dt, empty_prestep=True)
            print(f" baseline (same run), dt = {dt * 1e3:g} ms: exudyn alone with frozen loads {1e6 * base:.0f} "
                  f"us/step, with an empty Python pre-step {1e6 * empty:.0f} us/step; full step / baseline = "
                  f"{per_step[dt] / base:.1f}x; load average now {os.getloadavg()[0]:.1f}")
        # exudyn's module without range checks (its documented switch EXUDYN_MODULE=fast, or sys.exudynFast = True
        # before the first import): the same baseline in a fresh process
        import subprocess
        import sys

        root = str(SCENARIO.parents[1])
        code = (f"import sys; sys.path.insert(0, {root!r}); sys.argv = ['x']; from benchmarks.bench_vehicle import "
                "baseline_exudyn; print(' '.join(str(baseline_exudyn(2000, dt)) for dt in (2.5e-4, 5e-4)))")
        for mod in ("", "fast"):
            r = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, EXUDYN_MODULE=mod),
                               capture_output=True, text=True)
            vals = r.stdout.strip().splitlines()[-1].split() if r.returncode == 0 and r.stdout.strip() else []
            name = "exudynCPPfast (EXUDYN_MODULE=fast)" if mod else "exudynCPP (the default)"
            if len(vals) == 2:
                print(f" baseline in a fresh process, exudyn module {name}: {1e6 * float(vals[0]):.0f} / "
                      f"{1e6 * float(vals[1]):.0f} us per step at 0.25 / 0.5 ms")
        print(f" peak resident memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    if not args.skip_accuracy:
        accuracy(sampling=args.sampling)
        curve_convergence(tuple(args.curve_dts), args.curve_time, sampling=args.sampling)


if __name__ == "__main__":
    main()
