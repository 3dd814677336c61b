"""One participant as its own OS process: ``python -m cosim.participant SPEC.json`` (or ``-``: the spec on stdin).

The spec is plain JSON data, checked strictly (unknown keys, wrong types and unknown names are errors, exit 2):

* ``format`` = ``"railcosim-participant"``, ``version`` = :data:`SPEC_VERSION`;
* ``role`` (``"vehicle"`` or ``"track"``) and ``factory``: a name from the fixed registry :data:`FACTORIES`
  (nothing is imported from a name found in the file);
* ``scenario``: the scenario itself as plain data (:func:`scenario_to_data`): the scenario TOML mapping, its base
  folder and the parsed ``[cosim]`` table, or the toy parameters. The participant is built from it by the factory,
  which validates it like any scenario file. No pickle is ever read;
* ``settings`` (``[cosim.coupling]``), ``zenoh`` (``[cosim.zenoh]``), ``session`` (letters, digits, ``-``, ``_``);
* the run's secret (:mod:`cosim.auth`): from the environment variable :data:`cosim.auth.SECRET_ENV` (how
  :func:`cosim.runner.run_two_process` hands it to its child) or from ``secret_file``, a file only its owner may
  read (two hosts: create it with ``python -m cosim.participant --new-secret FILE`` and copy it to the other host
  over a secure channel, e.g. scp);
* optional ``pid_file`` (the process writes its pid there) and ``result`` (vehicle role: an .npz with its final
  observations and the exchanged rail displacements).

The scenario hash of the handshake is computed here from the scenario itself, so a scenario that differs between
the two sides fails at the handshake. Exit codes: 0 done, 1 the run failed, 2 the spec or secret is invalid.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

from railcore.safe_files import open_replacing, write_new_text
from railcore.strict import ConfigError, from_mapping, to_mapping

from .auth import SECRET_ENV, read_secret_file, secret_from_hex, write_secret_file
from .protocol import scenario_hash
from .schemes import CouplingSettings, drive_vehicle, serve_track
from .transport import ROLES, Channel
from .transport_zenoh import ZenohSettings, ZenohTransport

#: the package's name, not __name__ (``python -m cosim.participant`` runs this module as __main__, whose records the
#: console routing would not see)
log = logging.getLogger("cosim.participant")

__all__ = ["FACTORIES", "SPEC_VERSION", "write_spec", "read_spec", "load_factory", "scenario_to_data",
           "scenario_from_data", "main"]

SPEC_VERSION = 1
_SPEC_KEYS = {"format", "version", "role", "factory", "scenario", "settings", "zenoh", "session", "pid_file",
              "result", "secret_file"}
_SESSION = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def _toy_vehicle(scenario):
    from .toy import make_vehicle

    return make_vehicle(scenario)


def _toy_track(scenario):
    from .toy import make_track

    return make_track(scenario)


def _real_vehicle(scenario):
    from .adapters import make_coupled_vehicle

    return make_coupled_vehicle(scenario)


def _real_track(scenario):
    from .adapters import make_track

    return make_track(scenario)


#: the only factories a spec may name: name -> (role, scenario type, builder)
FACTORIES: dict[str, tuple[str, str, Callable[[Any], Any]]] = {
    "cosim.adapters:make_coupled_vehicle": ("vehicle", "real", _real_vehicle),
    "cosim.adapters:make_track": ("track", "real", _real_track),
    "cosim.toy:make_vehicle": ("vehicle", "toy", _toy_vehicle),
    "cosim.toy:make_track": ("track", "toy", _toy_track),
}


def load_factory(name: str) -> Callable[[Any], Any]:
    """The builder registered as ``name`` in :data:`FACTORIES` (ConfigError for any other name)."""
    if not isinstance(name, str) or name not in FACTORIES:
        raise ConfigError(f"factory {name!r} is not one of the registered participant factories "
                          f"({', '.join(sorted(FACTORIES))})")
    return FACTORIES[name][2]


def _plain(x: Any, where: str) -> Any:
    """Check that ``x`` is JSON data (dict with str keys, list, str, int, finite float, bool, None)."""
    if isinstance(x, dict):
        for k, v in x.items():
            if not isinstance(k, str):
                raise ConfigError(f"{where}: key {k!r} is not a string")
            _plain(v, f"{where}.{k}")
    elif isinstance(x, (list, tuple)):
        for i, v in enumerate(x):
            _plain(v, f"{where}[{i}]")
    elif isinstance(x, float):
        if not math.isfinite(x):
            raise ConfigError(f"{where} = {x!r} is not a finite number")
    elif not (x is None or isinstance(x, (str, int, bool))):
        raise ConfigError(f"{where} = {x!r} ({type(x).__name__}) is not plain data (strings, numbers, booleans, "
                          "arrays, tables); dates and other types cannot be handed to a participant process")
    return x


def scenario_to_data(scenario: Any) -> dict:
    """A scenario as JSON data: ``{"type": "real", "doc", "base_dir", "cosim"}`` for a
    :class:`~cosim.adapters.RealCase` (or anything :func:`~cosim.adapters.case_from_scenario` takes),
    ``{"type": "toy", "params"}`` for :class:`~cosim.toy.ToyParams` (None: the default toy)."""
    from .toy import ToyParams

    if scenario is None:
        scenario = ToyParams()
    if isinstance(scenario, ToyParams):
        return {"type": "toy", "params": asdict(scenario)}
    from .adapters import case_from_scenario

    case = case_from_scenario(scenario)
    data = {"type": "real", "doc": case.doc, "base_dir": case.base_dir, "cosim": to_mapping(case.cosim)}
    return _plain(data, "scenario")


def scenario_from_data(data: Any, kind: str | None = None, where: str = "scenario"):
    """Inverse of :func:`scenario_to_data`, strictly checked (ConfigError naming the field); ``kind``: the type
    the factory needs."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a JSON object, got {type(data).__name__}")
    typ = data.get("type")
    if kind is not None and typ != kind:
        raise ConfigError(f"{where}.type = {typ!r}, but the factory needs a {kind!r} scenario")
    if typ == "toy":
        from .toy import ToyParams

        if set(data) != {"type", "params"}:
            raise ConfigError(f"{where}: a toy scenario has exactly the keys type, params; got {sorted(data)}")
        return from_mapping(ToyParams, data["params"], f"{where}.params")
    if typ == "real":
        from .adapters import RealCase
        from .config import CosimConfig

        if set(data) != {"type", "doc", "base_dir", "cosim"}:
            raise ConfigError(f"{where}: a real scenario has exactly the keys type, doc, base_dir, cosim; got "
                              f"{sorted(data)}")
        if not isinstance(data["doc"], dict):
            raise ConfigError(f"{where}.doc must be a JSON object (the scenario TOML)")
        if not isinstance(data["base_dir"], str):
            raise ConfigError(f"{where}.base_dir must be a string (folder of the scenario file)")
        _plain(data["doc"], f"{where}.doc")
        return RealCase(data["doc"], data["base_dir"], from_mapping(CosimConfig, data["cosim"], "cosim"))
    raise ConfigError(f"{where}.type = {typ!r}: expected 'real' or 'toy'")


def spec_data(role: str, factory: str, scenario: Any, settings: CouplingSettings, zsettings: ZenohSettings,
              session: str, **extra) -> dict:
    """The spec of one participant as a dict (see the module docstring); ``extra``: pid_file, result,
    secret_file (paths)."""
    bad = set(extra) - {"pid_file", "result", "secret_file"}
    if bad:
        raise TypeError(f"unknown spec entries {sorted(bad)}")
    return {"format": "railcosim-participant", "version": SPEC_VERSION, "role": role, "factory": factory,
            "scenario": scenario_to_data(scenario), "settings": to_mapping(settings), "zenoh": to_mapping(zsettings),
            "session": session, **{k: str(v) for k, v in extra.items()}}


def write_spec(path: Path, role: str, factory: str, scenario: Any, settings: CouplingSettings,
               zsettings: ZenohSettings, session: str, **extra) -> Path:
    """Write the JSON spec of one participant process (see the module docstring; ``extra``: ``pid_file``,
    ``result``, ``secret_file``). The scenario is written into the spec as plain data."""
    data = spec_data(role, factory, scenario, settings, zsettings, session, **extra)
    path = Path(path)
    write_new_text(path, json.dumps(data, indent=1, allow_nan=False))
    return path


class Spec:
    """A checked participant spec (:func:`read_spec`)."""

    def __init__(self, role, factory, scenario, settings, zsettings, session, pid_file, result, secret_file):
        self.role, self.factory, self.scenario = role, factory, scenario
        self.settings, self.zenoh, self.session = settings, zsettings, session
        self.pid_file, self.result, self.secret_file = pid_file, result, secret_file


def read_spec(data: Any, source: str = "") -> Spec:
    """Check a spec (parsed JSON) strictly and build its scenario; ConfigError naming ``source`` (the file) and
    the field (``spec.<key>``) otherwise."""
    try:
        return _read_spec(data)
    except ConfigError as exc:
        if source:
            raise ConfigError(f"{source}: {exc}") from None
        raise


def _read_spec(data: Any, where: str = "spec") -> Spec:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: a participant spec must be a JSON object")
    unknown = sorted(set(data) - _SPEC_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown keys {unknown}; accepted: {sorted(_SPEC_KEYS)}")
    if data.get("format") != "railcosim-participant" or data.get("version") != SPEC_VERSION:
        raise ConfigError(f"{where}: not a railcosim participant spec of version {SPEC_VERSION} (format "
                          f"{data.get('format')!r}, version {data.get('version')!r})")
    for key in ("role", "factory", "scenario", "settings", "zenoh", "session"):
        if key not in data:
            raise ConfigError(f"{where}: missing key {key!r}")
    role = data["role"]
    if role not in ROLES:
        raise ConfigError(f"{where}.role = {role!r}: expected one of {ROLES}")
    load_factory(data["factory"])
    f_role, f_kind, _ = FACTORIES[data["factory"]]
    if f_role != role:
        raise ConfigError(f"{where}.factory {data['factory']!r} builds a {f_role}, but role = {role!r}")
    session = data["session"]
    if not isinstance(session, str) or not _SESSION.match(session):
        raise ConfigError(f"{where}.session = {session!r}: 1-64 letters, digits, '-' or '_'")
    paths = {}
    for key in ("pid_file", "result", "secret_file"):
        v = data.get(key)
        if v is not None and not isinstance(v, str):
            raise ConfigError(f"{where}.{key} must be a path string, got {v!r}")
        paths[key] = Path(v) if v else None
    settings = from_mapping(CouplingSettings, data["settings"], "cosim.coupling")
    zs = from_mapping(ZenohSettings, data["zenoh"], "cosim.zenoh")
    scenario = scenario_from_data(data["scenario"], f_kind, f"{where}.scenario")
    return Spec(role, data["factory"], scenario, settings, zs, session, **paths)


def spec_secret(spec: Spec, environ=os.environ) -> bytes:
    """The run's secret: the environment variable :data:`~cosim.auth.SECRET_ENV`, else ``spec.secret_file``."""
    text = environ.get(SECRET_ENV)
    if text:
        return secret_from_hex(text, f"environment variable {SECRET_ENV}")
    if spec.secret_file is not None:
        return read_secret_file(spec.secret_file)
    raise ConfigError(f"no co-simulation secret: set {SECRET_ENV} or the spec's secret_file (create one with "
                      "`python -m cosim.participant --new-secret FILE` and copy it to the other host securely)")


def _load_spec_text(arg: str) -> tuple[str, str]:
    if arg == "-":
        return sys.stdin.read(), "spec (stdin)"
    path = Path(arg)
    try:
        return path.read_text(), str(path)
    except FileNotFoundError:
        raise ConfigError(f"{path}: spec file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the spec ({exc})") from None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 2 and argv[0] == "--new-secret":
        try:
            write_secret_file(argv[1])
        except FileExistsError:
            print(f"error: {argv[1]} exists already; not overwritten", file=sys.stderr)
            return 2
        print(f"wrote a new co-simulation secret to {argv[1]} (mode 0600)", file=sys.stderr)
        return 0
    if len(argv) != 1:
        print("usage: python -m cosim.participant SPEC.json|-   |   python -m cosim.participant --new-secret FILE",
              file=sys.stderr)
        return 2
    try:
        text, where = _load_spec_text(argv[0])
        try:
            data = json.loads(text)
        except ValueError as exc:
            raise ConfigError(f"{where}: not valid JSON: {exc}") from None
        spec = read_spec(data, where)
        secret = spec_secret(spec)
        spec.zenoh.endpoints(spec.role)
    except ConfigError as exc:
        print(f"[participant] error: {exc}", file=sys.stderr, flush=True)
        return 2
    role = spec.role
    transport = None
    try:
        t0 = time.perf_counter()
        print(f"[{role}] building participant with {spec.factory}", file=sys.stderr, flush=True)
        participant = load_factory(spec.factory)(spec.scenario)
        print(f"[{role}] built in {time.perf_counter() - t0:.2f} s; opening zenoh session "
              f"{spec.zenoh.endpoints(role)}", file=sys.stderr, flush=True)
        if spec.pid_file is not None:
            write_new_text(spec.pid_file, str(os.getpid()))  # appears whole (never read half-written)
        transport = ZenohTransport(role, spec.zenoh, spec.session, secret=secret)
        channel = Channel(transport, spec.settings.timeout)
        if role == "track":
            steps = serve_track(participant, channel, spec.settings, scenario_hash(spec.scenario))
        else:
            res = drive_vehicle(participant, channel, spec.settings, scenario_hash(spec.scenario), keep_states=True)
            steps = res.steps
            if spec.result is not None:
                import numpy as np

                arrays = {f"obs.{k}": v for k, v in participant.observe().items()}
                arrays["rail_u_W"] = np.stack([r.u_W for r in res.rail_states])
                arrays["iterations"] = np.asarray(res.iterations)
                with open_replacing(spec.result, "wb") as fh:  # exactly that name (no .npz appended)
                    np.savez(fh, **arrays)
        if transport.rejected:
            print(f"[{role}] dropped unauthenticated messages: {transport.rejected}", file=sys.stderr, flush=True)
        print(f"[{role}] done after {steps} macro steps", file=sys.stderr, flush=True)
    except ConfigError as exc:
        print(f"[{role}] error: {exc}", file=sys.stderr, flush=True)
        return 2
    except KeyboardInterrupt:
        print(f"[{role}] interrupted", file=sys.stderr, flush=True)
        return 130
    except Exception as exc:
        print(f"[{role}] FAILED: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        return 1
    finally:
        if transport is not None:
            transport.close()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
