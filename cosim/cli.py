"""``railcosim`` subcommands of the cosim package: extract, track, cosim, replay, scene, inspect, plot."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path


def _clear_errors(func):
    """Turn cosim's own errors (bad log file, peer lost, handshake, timeout) into a one-line message, exit 2."""

    @functools.wraps(func)
    def run(args) -> int:
        from .errors import CosimError

        try:
            return func(args)
        except CosimError as exc:
            print(f"railcosim {args.command}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 2
        except (FileExistsError, NotADirectoryError) as exc:  # an output folder path names a file
            print(f"railcosim {args.command}: error: {exc.filename}: exists and is not a folder; choose another "
                  "output folder", file=sys.stderr)
            return 2

    return run


def _extract(args) -> int:
    from .modes import extract

    res = extract(args.scenario, args.out, duration=args.duration, progress=not args.quiet)
    print(f"contact-load history: {res.files['loads_mcap']} ({res.loads.m} samples)")
    return 0


def _track(args) -> int:
    from railcore.strict import ConfigError

    from .modes import track_from_log, track_simplified

    kw = {"t_end": args.t_end, "output_interval": args.output_interval, "progress": not args.quiet}
    if args.loads:
        res = track_from_log(args.scenario, args.loads, args.out, **kw)
    elif args.simplified:
        res = track_simplified(args.scenario, args.out, **kw)
    else:
        raise ConfigError("railcosim track: give --loads LOG.mcap (realistic loading) or --simplified (EN 1991-2).")
    print(f"track log: {res.files['track_mcap']}")
    return 0


def _cosim(args) -> int:
    from .modes import run_coupled

    res = run_coupled(args.scenario, args.out, transport=args.transport, scheme=args.scheme,
                      duration=args.duration, progress=not args.quiet)
    r = res.info["result"]
    print(f"coupled run: {r.steps} macro steps to t = {r.t_end:.4f} s, log {res.files['cosim_mcap']}")
    print("wall-clock split (s): " + ", ".join(f"{k} {v:.2f}" for k, v in res.wall.items()))
    return 0


def _replay(args) -> int:
    from .tools import replay
    from .zenoh_settings import ZenohSettings

    zs = ZenohSettings(port=args.port)
    n = replay(args.log, rate=args.rate, topics=args.topic or None, settings=zs, session=args.session,
               wait_subscriber=args.wait)
    print(f"replayed {n} messages")
    return 0


def _inspect(args) -> int:
    from .tools import inspect

    print(json.dumps(inspect(args.log), indent=2))
    return 0


def _plot(args) -> int:
    from .tools import plot

    for p in plot(args.log, args.out or Path(args.log).with_suffix("")):
        print(p)
    return 0


def _scene(args) -> int:
    from .scene import SceneSettings
    from .scene_file import write_scene

    cfg = SceneSettings(rate=args.rate, rail_scale=args.rail_scale, force_scale=args.force_scale)
    info = write_scene(args.log, args.out, cfg)
    print(f"scene: {args.out} ({info['frames']} frames, {info['messages']} messages, {info['bytes']} bytes; bodies "
          f"from {'/vehicle/state' if info['vehicle_states'] else 'the contact loads'})")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("extract", help="vehicle alone on the rigid track -> contact-load history (MCAP)")
    p.add_argument("scenario", help="scenario TOML")
    p.add_argument("--out", default="runs/extract", help="output folder")
    p.add_argument("--duration", type=float, default=None, help="s (default: cosim.duration / vehicle.run)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_clear_errors(_extract))

    p = subparsers.add_parser("track", help="FE track alone under recorded (MCAP) or EN 1991-2 simplified loads")
    p.add_argument("scenario")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--loads", help="MCAP file with /cosim/loads (e.g. from railcosim extract)")
    g.add_argument("--simplified", action="store_true", help="EN 1991-2 loading (the [simplified] table)")
    p.add_argument("--out", default="runs/track")
    p.add_argument("--t-end", type=float, default=None, help="s (default: end of the load history)")
    p.add_argument("--output-interval", type=float, default=1e-3, help="s between logged observations")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_clear_errors(_track))

    p = subparsers.add_parser("cosim", help="coupled vehicle-track co-simulation (two processes over zenoh)")
    p.add_argument("scenario")
    p.add_argument("--out", default="runs/cosim")
    p.add_argument("--transport", choices=("zenoh", "inprocess"), default=None)
    p.add_argument("--scheme", choices=("gauss-seidel", "jacobi", "implicit", "pipelined"), default=None)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_clear_errors(_cosim))

    p = subparsers.add_parser("replay", help="re-publish an MCAP log over zenoh (bag player)")
    p.add_argument("log")
    p.add_argument("--rate", type=float, default=1.0, help="1 = real time, 10 = 10x faster, 0 = as fast as possible")
    p.add_argument("--topic", action="append", help="topic to replay (repeatable; default all)")
    p.add_argument("--port", type=int, default=17447, help="loopback port the replayer listens on")
    p.add_argument("--session", default="replay")
    p.add_argument("--wait", type=float, default=30.0, help="s to wait for a subscriber")
    p.set_defaults(func=_clear_errors(_replay))

    p = subparsers.add_parser("scene", help="the run as a Foxglove 3D scene (MCAP with foxglove schemas); open it "
                              "with docs/foxglove-layout.json")
    p.add_argument("log", help="a railcosim MCAP log (extract loads.mcap, cosim.mcap, a track run's log)")
    p.add_argument("--out", required=True, help="scene MCAP file to write")
    p.add_argument("--rate", type=float, default=50.0, help="frames per simulated second (Hz)")
    p.add_argument("--rail-scale", type=float, default=100.0, help="magnification of the rail displacement (-)")
    p.add_argument("--force-scale", type=float, default=1e-5, help="force arrow length (m/N; 1e-5: 1 m = 100 kN)")
    p.set_defaults(func=_clear_errors(_scene))

    p = subparsers.add_parser("inspect", help="summarize an MCAP log")
    p.add_argument("log")
    p.set_defaults(func=_clear_errors(_inspect))

    p = subparsers.add_parser("plot", help="standard figures from an MCAP log")
    p.add_argument("log")
    p.add_argument("--out", default=None, help="folder (default: next to the log)")
    p.set_defaults(func=_clear_errors(_plot))
