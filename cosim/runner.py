"""Running both participants: in one process (track in a thread, in-process transport) or as two OS processes
over zenoh (the track in a child process started with ``python -m cosim.participant``)."""

from __future__ import annotations

import threading
from typing import Any

from .errors import PeerLostError
from .schemes import CouplingResult, CouplingSettings, drive_vehicle, serve_track
from .transport import Channel, inprocess_pair

__all__ = ["run_inprocess"]


def run_inprocess(vehicle, track, settings: CouplingSettings, scen_hash: str = "inprocess", recorder=None,
                  progress: bool = False, keep_states: bool = False) -> CouplingResult:
    """Couple ``vehicle`` and ``track`` through the in-process transport (the track served from a thread).

    Whatever fails on either side is re-raised here (the track's own exception if it failed first)."""
    a, b = inprocess_pair()
    failure: list[BaseException] = []

    def track_main() -> None:
        try:
            serve_track(track, Channel(b, settings.timeout), settings, scen_hash)
        except BaseException as exc:  # reported to the vehicle through the channel as well
            failure.append(exc)
        finally:
            b.close()

    th = threading.Thread(target=track_main, name="railcosim-track", daemon=True)
    th.start()
    try:
        res = drive_vehicle(vehicle, Channel(a, settings.timeout), settings, scen_hash, recorder, progress,
                            keep_states)
    except PeerLostError:
        th.join(timeout=settings.timeout)
        if failure:  # the track's own exception is the better message
            raise failure[0] from None
        raise
    finally:
        a.close()
    th.join(timeout=settings.timeout)
    if failure:
        raise failure[0]
    return res


def free_port() -> int:
    """A currently free TCP port on 127.0.0.1 (for tests and concurrent runs)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run_two_process(vehicle_factory: str, track_factory: str, scenario: Any, settings: CouplingSettings,
                    out_dir, zsettings=None, session: str | None = None, recorder=None, progress: bool = False,
                    keep_states: bool = False, vehicle=None, pid_file=None) -> CouplingResult:
    """Couple over zenoh with the track in a child process (its log: ``out_dir/track.log``).

    The factories are names from the fixed registry :data:`cosim.participant.FACTORIES`. The child gets its spec
    (the scenario as plain data, :func:`cosim.participant.scenario_to_data`) through its stdin and a fresh per-run
    secret (:mod:`cosim.auth`) through its environment: nothing it reads can be swapped on disk, and every zenoh
    message of the run is authenticated. The vehicle is built here (by ``vehicle_factory`` unless given) while the
    child builds the track, so both set-ups overlap. If the track process exits before or during the run, the
    vehicle stops at once (or within the liveliness latency) with a :class:`PeerLostError` that quotes the child's
    exit code and the end of its log; the child is always reaped."""
    import dataclasses
    import json
    import os
    import subprocess
    import sys
    import uuid
    from pathlib import Path

    from railcore.safe_files import open_new

    from .auth import SECRET_ENV, new_secret
    from .participant import load_factory, spec_data
    from .protocol import scenario_hash
    from .transport_zenoh import ZenohSettings, ZenohTransport

    load_factory(vehicle_factory), load_factory(track_factory)  # registered names only
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    zs = zsettings or ZenohSettings()
    if zs.port == 0 and not zs.router and not (zs.track_listen or zs.vehicle_connect):
        zs = dataclasses.replace(zs, port=free_port())  # we start both sides: any free loopback port will do
    session = session or uuid.uuid4().hex[:12]
    extra = {"pid_file": pid_file} if pid_file else {}
    spec = json.dumps(spec_data("track", track_factory, scenario, settings, zs, session, **extra), allow_nan=False)
    secret = new_secret()
    log_path = out / "track.log"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env[SECRET_ENV] = secret.hex()
    with open_new(log_path) as log:
        child = subprocess.Popen([sys.executable, "-m", "cosim.participant", "-"], stdin=subprocess.PIPE,
                                 stdout=log, stderr=log, env=env)
    try:
        child.stdin.write(spec.encode())
        child.stdin.close()
    except BrokenPipeError:  # the child died at once; reported below with its log
        pass
    transport = None
    watcher = None
    failed = True
    try:
        veh = vehicle if vehicle is not None else load_factory(vehicle_factory)(scenario)
        transport = ZenohTransport("vehicle", zs, session, secret=secret)
        watcher = _ChildWatcher(child, transport)
        try:
            res = drive_vehicle(veh, Channel(transport, settings.timeout), settings, scenario_hash(scenario),
                                recorder, progress, keep_states)
            res.rejected = dict(transport.rejected)
            failed = False
            return res
        except PeerLostError as exc:
            try:
                child.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                pass
            tail = log_path.read_text(errors="replace").strip().splitlines()[-8:]
            raise PeerLostError(f"{exc}; track process exit code {child.poll()}; end of {log_path}:\n  "
                                + "\n  ".join(tail)) from None
    finally:
        if watcher is not None:
            watcher.stop()
        if transport is not None:
            transport.close(0.2 if not failed else 0.0)
        if failed and child.poll() is None:
            child.terminate()  # it has nobody to talk to
        try:
            child.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


class _ChildWatcher:
    """Tells the vehicle's transport at once when the track process exits (during set-up the track has no
    liveliness token yet, so nothing else would end the wait for it before the connect timeout)."""

    def __init__(self, child, transport):
        self._child, self._transport = child, transport
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="railcosim-track-watch", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.05):
            code = self._child.poll()
            if code is not None:
                if code != 0:
                    tr = self._transport
                    # once the track is up its liveliness token normally reports the loss first (with the frames
                    # it sent before); the exit is the fallback (e.g. someone else holds a token of its key)
                    if not (tr.peer_seen() and tr.wait_lost(1.0)):
                        tr.peer_exited(f"the track process exited with code {code}")
                return

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
