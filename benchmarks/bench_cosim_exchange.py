"""Cost of one macro-step exchange through zenoh between two processes, next to a bare zenoh query measured in
the same run, and (unless --no-real) the real-time factor split of a short coupled run of the real vehicle and
FE track: the macro-step cost split (vehicle, contact, track, exchange, logging) and the real-time factor with
the scenario's exchange settings (the whole-line run's: Gauss-Seidel at 0.5 ms with the interface Jacobians), next
to the explicit exchange at 0.1 ms as the same-run baseline.

One exchange = the vehicle encodes and sends a LOADS message (16 contact points x 2 vehicle steps, 88 rail-state
stations requested), the track process decodes and checks it, builds and sends a RAIL_STATE reply at the 88
stations with ``meta["wall_track"]`` (as ``serve_track`` does), the vehicle receives, decodes and checks it.
Goal: <= 200 us median.

Measured in the same run, round by round interleaved (exchange, raw, bare, exchange, ...) so that a change of the
machine's load hits all three alike:

* raw frames: a frame of the LOADS size echoed by the track as a frame of the same size through the same
  :class:`~cosim.transport_zenoh.ZenohTransport` (no codec): the transport's own floor;
* bare query: an empty zenoh query answered by an empty reply from a queryable callback in the track process,
  both express (without express the query waits ~1 ms for zenoh's batching when interleaved with the other
  traffic: 1180-1230 us median measured);
* codec: encode + decode + checks of both messages in one process, hot caches (best of 5 blocks): a lower bound
  of what the codec costs inside the exchange, where it runs after every wake-up with cold caches (~2x).

Measured 2026-12-17 ~10:28 UTC on the project's shared 2-core VM while another engineer's pytest kept both cores
busy (load average 2.1-2.4, ~20 % steal), ``--n 2000 --no-real``, medians; "before" is commit 74cabd3 (protocol
1, callback + queue.Queue receive) run with this same harness right before "after" (two runs each):

==========================  ===================  ===================
                            before (74cabd3)     after (protocol 2)
==========================  ===================  ===================
exchange                    987-1119 us          682-704 us
bare zenoh query            460-493 us           443-446 us
raw frames                  397-410 us           324-338 us
codec (one process)         312-539 us           121-156 us
exchange / bare query       2.15-2.27            1.53-1.59
==========================  ===================  ===================

(Earlier the same day at load average ~0.8: codec 247-301 us before and 126-135 us after in one run; raw frames
209 us after.) The 200 us goal is NOT met: on this machine the transport alone (raw frames 320-340 us, a bare
zenoh query 440 us under this load, ~215 us on a quiet machine) is at or above the goal before any codec work.
What is left of the exchange above the raw frames is the Python codec and checks (~15 numpy arrays per exchange,
~1 us each hot) running with cold caches after each wake-up.

Authentication (issue 15: every zenoh message tagged with HMAC-SHA256 and checked, ``cosim.auth``; on by default,
``--no-auth`` for the baseline), measured 2026-12-21 16:00-16:35 UTC on the saturated shared machine (load
average 11-16, every number several times its quiet value), ``--n 500`` and ``--n 1000 --no-real``, alternating
runs with and without: the MAC's own cost per exchange (tag + check of both messages, one process, best of 5)
122-302 us against the codec's 340-1024 us in the same runs, i.e. 0.2-0.36 of the codec; exchange medians with
auth 9.1-13.5 ms, without 7.6-10.4 ms (the spread of the medians under this load is larger than the MAC). On a
quieter machine (codec 121-156 us) that scales to ~30-55 us, 5-9 % of the ~600 us exchange. SHA-256 is the
fastest stdlib MAC hash here (the CPU has SHA-NI: 59 us per 14 kB at load 10, against 100-106 us for
HMAC-SHA512, HMAC-BLAKE2b and keyed BLAKE2b).

zenoh transport settings (``[cosim.zenoh] lowlatency = true``, ``shared_memory = false``, the defaults since
commit 4fba912), measured 2026-12-17 ~13:18 UTC, same machine, other engineers' jobs keeping the load average at
2.1-2.9, ``--n 2000 --no-real``, medians, three back-to-back pairs (defaults, then ``--zenoh lowlatency=false
--zenoh shared_memory=true``, i.e. zenoh's default transport as before, repeated three times):

==========================  =====================  =====================
                            zenoh default          lowlatency, no shm
==========================  =====================  =====================
exchange                    693-747 us             559-652 us
bare zenoh query            453-510 us             386-415 us
raw frames                  331-363 us             239-244 us
exchange / bare query       1.46-1.53              1.45-1.57
==========================  =====================  =====================

(``--dampers``, one pair at load 2.5-2.6: exchange 726 -> 621 us, raw frames 317 -> 261 us.) The bare query runs
on the same session, so it gains too. The transport's floor drops by a quarter to a third; the exchange by
90-140 us; the 200 us goal is still NOT met: the raw frames alone take ~240 us under this load (~190-200 us at load
0.5 in the standalone two-process test of cosim/transport_zenoh.py's docstring; a bare Python TCP socket echo of
the same sizes took ~50 us at load 1.2, so zenoh's own receive and hand-off threads cost ~150 us per round trip), and
the codec and checks running with cold caches after each wake-up add ~300-400 us on top. Tried and not adopted
(same docstring): polling ``try_recv`` before blocking (slower on 2 cores), query/reply, priority REAL_TIME,
congestion control DROP, batching off, a unix-socket endpoint; and one receive thread instead of zenoh's two
(``ZENOH_RUNTIME='(rx: (worker_threads: 1))'``, process-wide, not a session setting): three back-to-back pairs
at load ~2, exchange 554-603 vs 598-633 us, raw frames 223-244 vs 245-267 us, within the noise.

Run: ``.venv/bin/python benchmarks/bench_cosim_exchange.py [--n 2000] [--no-real] [--duration 0.05] [--no-baseline]
[--dampers] [--zenoh KEY=VALUE]``
(the real runs: use ``--duration 0.5`` or more; a 0.05 s run of 100 macro steps is dominated by the first steps'
one-time costs, e.g. 300 ms per macro step of the vehicle at load 10 on 2026-12-21 22:45; ``--dampers``: LOADS
also carries the optional contact dampers c_W, v_ref_W that the coupled run now sends by
default; ``--zenoh``: a ``[cosim.zenoh]`` setting for both processes, repeatable, e.g. ``--zenoh lowlatency=false``)
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time

import numpy as np


def _messages():
    from cosim.signals import ContactLoads, RailStates, Stations

    m, n, k = 2, 16, 88
    rng = np.random.default_rng(0)
    # BENCH_DAMPERS=1: LOADS also carries the optional contact dampers c_W (m,n,3,3) and v_ref_W (m,n,3), as the
    # coupled run does with [cosim.coupling] contact_dampers (an environment variable so the served child sees it)
    damp = {"c_W": rng.random((m, n, 3, 3)), "v_ref_W": rng.random((m, n, 3))} if os.environ.get("BENCH_DAMPERS") \
        else {}
    loads = ContactLoads(np.array([1e-3, 1.5e-3]), np.tile([0, 0, 1, 1], 4), np.repeat(np.arange(8), 2),
                         rng.random((m, n)), rng.random((m, n, 3)), rng.random((m, n, 3)), np.ones((m, n), bool),
                         **damp)
    st = Stations(np.repeat([0, 1], k // 2), np.linspace(0, 10, k))
    rail = RailStates(1.5e-3, st.side, st.s_rail, *(rng.random((k, 3)) for _ in range(4)))
    return loads, st, rail


def zenoh_settings(port: int, overrides: list[str]):
    """ZenohSettings on loopback ``port`` with ``--zenoh KEY=VALUE`` overrides (VALUE parsed as JSON if it can be,
    e.g. ``lowlatency=false``), checked like a ``[cosim.zenoh]`` table."""
    import json

    from cosim.transport_zenoh import ZenohSettings
    from railcore.strict import from_mapping

    table = {"port": port}
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--zenoh {item!r}: expected KEY=VALUE, e.g. lowlatency=false")
        try:
            table[key] = json.loads(value)
        except json.JSONDecodeError:
            table[key] = value
    return from_mapping(ZenohSettings, table, "cosim.zenoh")


def serve(port: int, overrides: list[str]) -> None:
    from cosim.protocol import Kind, parse_loads, rail_state_message
    from cosim.transport import Channel
    from cosim.transport_zenoh import ZenohTransport

    _, _, rail = _messages()
    tr = ZenohTransport("track", zenoh_settings(port, overrides), "bench", secret=_secret())
    q = tr._session.declare_queryable("railcosim/bench/query",
                                      lambda query: query.reply(query.key_expr, b"", express=True))
    ch = Channel(tr, 30.0)
    ch.handshake("bench", {})
    while True:
        frame = tr.recv(30.0)
        if frame[:4] == b"PING":  # bare transport echo
            tr.send(frame)
            continue
        from cosim.protocol import decode

        msg = ch._rx.check(decode(frame))
        if msg.kind == Kind.STOP:
            ch.stop()
            break
        t0 = time.perf_counter()
        loads, stations = parse_loads(msg)
        # like serve_track: the reply carries the track's compute time, so its meta differs every step
        ch.send(rail_state_message(rail, msg.step, msg.iter, meta={"wall_track": time.perf_counter() - t0}))
    q.undeclare()
    tr.close()


def exchange_benchmark(n: int, warmup: int = 100, overrides: list[str] = ()) -> dict:
    """Medians/p90/p99 (us) of the exchange, a raw frame echo of the same sizes and a bare zenoh query.

    The three are interleaved round by round (exchange, raw, bare, exchange, ...), so a change of the machine's
    load during the run hits all three alike and their ratio stays meaningful."""
    from cosim.protocol import Kind, encode, loads_message, parse_rail_state, rail_state_message
    from cosim.runner import free_port
    from cosim.transport import Channel
    from cosim.transport_zenoh import ZenohTransport

    port = free_port()
    zs = zenoh_settings(port, list(overrides))
    child = subprocess.Popen([sys.executable, __file__, "--serve", str(port)]
                             + [f"--zenoh={o}" for o in overrides], env=dict(os.environ))
    try:
        tr = ZenohTransport("vehicle", zs, "bench", secret=_secret())
        ch = Channel(tr, 30.0)
        ch.handshake("bench", {})
        loads, st, _ = _messages()
        ping = b"PING" + bytes(len(encode_probe(loads, st)) - 4)
        querier = tr._session.declare_querier("railcosim/bench/query", express=True)
        while not querier.matching_status.matching:
            time.sleep(0.001)
        ex, raw, bare = np.zeros(n), np.zeros(n), np.zeros(n)
        perf = time.perf_counter
        for i in range(n + warmup):
            t0 = perf()
            ch.send(loads_message(loads, st, i + 1))
            parse_rail_state(ch.expect(Kind.RAIL_STATE, i + 1, 0))
            t1 = perf()
            tr.send(ping)
            tr.recv(30.0)
            t2 = perf()
            for reply in querier.get():
                _ = reply.ok  # decode the reply
            t3 = perf()
            if i >= warmup:
                ex[i - warmup], raw[i - warmup], bare[i - warmup] = t1 - t0, t2 - t1, t3 - t2
        querier.undeclare()
        ch.stop()
        ch.expect(Kind.STOP)
        size = (len(encode_probe(loads, st)),
                len(encode(rail_state_message(_messages()[2], 1, 0, meta={"wall_track": 1e-5}), 0)))
        tr.close()
    finally:
        child.wait(timeout=20)
    return {"exchange_us": np.percentile(ex, [50, 90, 99]) * 1e6,
            "bare_query_us": np.percentile(bare, [50, 90, 99]) * 1e6,
            "raw_us": np.percentile(raw, [50, 90, 99]) * 1e6, "bytes": size}


def _secret() -> bytes | None:
    """The benchmark's secret (both processes; BENCH_NO_AUTH=1: unauthenticated, for the same-harness baseline)."""
    return None if os.environ.get("BENCH_NO_AUTH") else b"bench-secret-not-for-real-runs-0"


def auth_cost(n: int = 2000, repeat: int = 5) -> float:
    """HMAC-SHA256 tag + check of both messages of one exchange (cosim.auth.MessageAuth, what the two
    ZenohTransports add per exchange), us, one process, best of ``repeat`` blocks of ``n``."""
    from cosim.auth import MessageAuth
    from cosim.protocol import encode, rail_state_message

    loads, st, rail = _messages()
    frames = [encode_probe(loads, st), encode(rail_state_message(rail, 1, 0, meta={"wall_track": 1e-5}), 0)]
    key = _secret() or b"x" * 32
    a, b = MessageAuth(key, "bench", "vehicle", "track"), MessageAuth(key, "bench", "track", "vehicle")
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            b.check(frames[0], a.tag(frames[0]))
            a.check(frames[1], b.tag(frames[1]))
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def encode_probe(loads, st) -> bytes:
    from cosim.protocol import encode, loads_message

    return encode(loads_message(loads, st, 1), 0)


def codec_cost(n: int = 400, repeat: int = 5) -> float:
    """Encode + decode + validation of both messages in one process (us per exchange, best of ``repeat`` blocks of
    ``n``: the least disturbed by other work on the machine; hot caches, so a lower bound of the in-run cost)."""
    from cosim.protocol import decode, encode, loads_message, parse_loads, parse_rail_state, rail_state_message

    loads, st, rail = _messages()
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i in range(n):
            parse_loads(decode(encode(loads_message(loads, st, i), i)))
            parse_rail_state(decode(encode(rail_state_message(rail, i, 0, meta={"wall_track": 1e-5 * i}), i)))
        best = min(best, (time.perf_counter() - t0) / n * 1e6)
    return best


def real_split(duration: float, baseline: bool = True) -> list[tuple[str, dict, float]]:
    """Short coupled runs of suburban-short from s = 200 m over zenoh: the scenario's own exchange (its [cosim] and
    [cosim.coupling] settings and [run] coupled_vehicle_dt, what the whole-line run uses) and, with
    ``baseline``, the explicit exchange at 0.1 ms (vehicle, track and macro step 0.1 ms, no Jacobians: the
    coupled run before issue 17) in the same run. Returns [(name, scenarios.runner.coupled_cost figures, H)]."""
    import dataclasses
    import tempfile

    from cosim.config import cosim_section_from_mapping
    from cosim.modes import run_coupled
    from scenarios.config import load_scenario
    from scenarios.runner import coupled_case, coupled_cost

    case, _, _ = coupled_case(load_scenario("scenarios/suburban-short.toml"), 200.0)
    case.doc["cosim"]["observation_points"] = [205.0]
    cases = [("scenario's exchange", case)]
    if baseline:
        doc = {**case.doc, "vehicle": {**case.doc["vehicle"], "solver": {**case.doc["vehicle"].get("solver", {}),
                                                                           "dt": 1e-4}},
               "cosim": {**case.doc["cosim"], "track_dt": 1e-4,
                         "coupling": {**case.doc["cosim"].get("coupling", {}), "macro_step": 1e-4,
                                      "interface_jacobians": False, "extrapolation": "linear"}}}
        cases.append(("baseline: explicit, 0.1 ms", dataclasses.replace(case, doc=doc)))
    out = []
    for name, c in cases:
        c = dataclasses.replace(c, cosim=cosim_section_from_mapping(c.doc["cosim"]))
        with tempfile.TemporaryDirectory() as tmp:
            res = run_coupled(c, tmp, transport="zenoh", duration=duration, progress=False)
        out.append((name, coupled_cost(res, duration), c.cosim.coupling.macro_step))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--serve", type=int, default=0)
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--no-real", action="store_true")
    ap.add_argument("--duration", type=float, default=0.05, help="simulated time of the real coupled runs (s)")
    ap.add_argument("--no-baseline", action="store_true", help="real runs: skip the explicit 0.1 ms baseline")
    ap.add_argument("--dampers", action="store_true", help="LOADS with the optional contact dampers c_W, v_ref_W")
    ap.add_argument("--no-auth", action="store_true", help="unauthenticated zenoh messages (baseline of the MAC's "
                    "cost; real runs are always authenticated)")
    ap.add_argument("--zenoh", action="append", default=[], metavar="KEY=VALUE",
                    help="a [cosim.zenoh] setting for both processes, e.g. lowlatency=false (repeatable)")
    args = ap.parse_args()
    if args.dampers:
        os.environ["BENCH_DAMPERS"] = "1"
    if args.no_auth:
        os.environ["BENCH_NO_AUTH"] = "1"
    if args.serve:
        serve(args.serve, args.zenoh)
        return
    zenoh_settings(1, args.zenoh)  # bad overrides fail here, before the child starts
    r = exchange_benchmark(args.n, overrides=args.zenoh)
    e, b = r["exchange_us"], r["bare_query_us"]
    print(f"macro-step exchange (LOADS {r['bytes'][0]:.0f} B -> RAIL_STATE {r['bytes'][1]:.0f} B), {args.n} round trips"
          f"{', zenoh ' + ' '.join(args.zenoh) if args.zenoh else ''}, load average {os.getloadavg()[0]:.2f}")
    print(f"  exchange    median {e[0]:7.1f} us   p90 {e[1]:7.1f} us   p99 {e[2]:7.1f} us   (goal <= 200 us)")
    print(f"  bare query  median {b[0]:7.1f} us   p90 {b[1]:7.1f} us   p99 {b[2]:7.1f} us")
    w = r["raw_us"]
    print(f"  raw frames  median {w[0]:7.1f} us   p90 {w[1]:7.1f} us   p99 {w[2]:7.1f} us   (same transport, no codec)")
    print(f"  codec (encode + decode + checks of both messages, one process, best of 5): {codec_cost():.1f} us")
    print(f"  ratio exchange / bare query (median): {e[0] / b[0]:.2f}   exchange / raw frames: {e[0] / w[0]:.2f}")
    a = auth_cost()
    print(f"  authentication (HMAC-SHA256 tag + check of both messages, one process, best of 5): {a:.1f} us = "
          f"{100 * a / e[0]:.1f} % of the exchange median ({'off: --no-auth' if args.no_auth else 'on'} in the "
          "exchange above)")
    if not args.no_real:
        rows = real_split(args.duration, baseline=not args.no_baseline)
        print(f"coupled real run (suburban-short from 200 m, {args.duration} s simulated, zenoh, two processes); "
              "per macro step (ms), real-time factor of the loop:")
        base = rows[-1][1]["real_time_factor"]
        for name, c, H in rows:
            split = "  ".join(f"{k} {v:.3f}" for k, v in c["macro_step_cost_ms"].items())
            print(f"  {name:28s} H = {H * 1e3:4.2g} ms: {split}   RTF {c['real_time_factor']:7.1f} "
                  f"({c['real_time_factor'] / base:.2f} x the last row)")
        print("  (exchange = waiting for the track minus its reported compute time: transport and codec)")


if __name__ == "__main__":
    main()
