"""The ``railcosim`` command line. Each package contributes its own subcommands through ``register``.

Subcommand modules are imported lazily so that ``railcosim --help`` stays fast and one package's optional
dependency never breaks another package's commands.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from railcore import console
from railcore.strict import ConfigError

#: modules that define ``register(subparsers) -> None``; each added parser sets ``func(args) -> int``.
COMMAND_MODULES = ("track_fe.cli", "contact.cli", "vehicle_mbs.cli", "cosim.cli", "scenarios.commands")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="railcosim",
        description="Railway vehicle-track dynamics: FE track generation, wheel-rail contact, exudyn vehicle, "
        "co-simulation over zenoh with MCAP logs.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # the package has no commands yet
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    console.configure()  # library INFO records (e.g. the run summary table) as plain lines on stdout
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"railcosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"railcosim {args.command}: interrupted (Ctrl-C); the logs written so far are closed and marked "
              "aborted", file=sys.stderr)
        return 130
    except (FileExistsError, NotADirectoryError) as exc:  # an output folder's path names a file (--out FILE)
        what = "exists and is not a folder" if isinstance(exc, FileExistsError) else "a part of it is not a folder"
        print(f"railcosim {args.command}: error: {exc.filename}: {what}; choose another output folder",
              file=sys.stderr)
        return 2
    except Exception as exc:
        if _is_interrupt(exc):  # Ctrl-C inside exudyn's callbacks arrives wrapped in its own exception
            print(f"railcosim {args.command}: interrupted (Ctrl-C); the logs written so far are closed and marked "
                  "aborted", file=sys.stderr)
            return 130
        raise


def _is_interrupt(exc: BaseException) -> bool:
    try:
        from cosim.log import is_interrupt
    except ImportError:  # pragma: no cover - cosim is part of the package
        return False
    return is_interrupt(exc)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
