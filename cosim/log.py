"""MCAP logging of runs: protobuf messages (types built from each topic's first message, :mod:`cosim.logcodec`;
``encoding="json"``: JSON with JSON Schema channels, the earlier format), Foxglove opens both; one file per run.

Topics (log time = simulated time in ns, publish time = wall clock):

=====================  ======================================================================================
``/cosim/loads``        every contact-load sample exchanged (or extracted): t, step, iter, side[], wheel[],
                        patch[] (patch index on the wheel, contact.slots), s_rail[] (m), p_contact_W[][3] (m),
                        f_W[][3] (N, on the rail), active[] (an extracted sample: the interval mean); written by
                        ``record_loads`` (a track's input) also c_W, v_ref_W when the loads have contact dampers
                        and k_W, u_ref_W when they have the interface stiffness Jacobians
``/cosim/rail_state``   rail state at the stations every ``log_every`` macro steps: side[], s_rail[], u_W, theta_W,
                        du_W, dtheta_W (m, rad, m/s, rad/s)
``/cosim/dampers``      coupled runs with contact dampers, every ``log_every`` macro steps: t, step, c_W[][3][3]
                        (N s/m), v_ref_W[][3] (m/s) of the last load sample (per point as in ``/cosim/loads``);
                        with the interface Jacobians also k_W[][3][3] (N/m) and u_ref_W[][3] (m)
``/cosim/coupling``     step, t, iterations, residuals[] (relative residual of each implicit iteration)
``/cosim/timing``       per macro step wall-clock seconds: vehicle, track, exchange, logging
``/vehicle/state``      the vehicle's ``observe()`` arrays (body states, wheel loads, per contact slot its side,
                        patch, flange flag and point data; interval means, vehicle_mbs.outputs)
``/track/observation``  the track's ``observe()`` arrays (rail displacements at observation points)
=====================  ======================================================================================

Precision (:class:`CosimRecorder`): the contact loads of a log whose loads are a track's input (the extract log
``loads.mcap``, the simplified and track-only logs) are doubles, so that the track run they drive is reproduced
bit for bit from the log (:func:`cosim.modes.track_from_log`, ``railcosim replay``). Everything else is a record
for figures, the scene and inspection and is logged in float32 (relative resolution 6e-8: 0.004 N at 60 kN, 2e-11
m at 0.3 mm of rail displacement, far below what any figure or the scene shows): the rail states, the
observations, the vehicle states, and the coupled run's loads and contact dampers (a coupled run is reproduced by
running it again, not from its log). Times and positions (:data:`EXACT_KEYS`: ``t``, arc lengths, world
positions) stay doubles everywhere: float32 would resolve positions only to 61 um at 1 km and 1 mm at 16 km.
Doubles are written bit for bit (JSON: Python's ``repr``, the shortest round-tripping form). A metadata record
``scenario`` holds the full scenario (JSON) and ``software`` the versions; the
last record before the summary is ``end``: ``status`` ``finished`` or ``aborted`` (with its ``reason``: the
exception, Ctrl-C, a derailment, the writing process gone) and ``t_last``, the latest simulated time logged (s). A
log without it was not closed (its writer was killed), which :func:`cosim.logread.end_record` reports too. Chunks
are closed and the file flushed every ``flush_sim`` seconds of simulated time and at least every ``flush_wall``
seconds of wall time, so a killed run loses at most that and the file still reads (:mod:`cosim.logread`).
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["LogWriter", "CosimRecorder", "software_versions", "TOPICS", "EXACT_KEYS", "single_precision"]

TOPICS = ("/cosim/loads", "/cosim/rail_state", "/cosim/coupling", "/cosim/timing", "/vehicle/state",
          "/track/observation")


#: fields a record keeps in double precision: times, arc lengths along the line and positions in the world frame (m)
EXACT_KEYS = frozenset({"t", "t_record", "s", "s_obs", "s_rail", "p_W", "p_contact_W"})


def single_precision(data: Mapping[str, Any], keep=EXACT_KEYS) -> dict:
    """``data`` with its float64 arrays as float32 (logged as ``repeated float``, :mod:`cosim.logcodec`) except
    the keys in ``keep``; scalars, integers and other values unchanged."""
    return {k: (v.astype(np.float32) if k not in keep and isinstance(v, np.ndarray) and v.dtype == np.float64
                else v) for k, v in data.items()}


def software_versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for pkg in ("railcosim", "numpy", "scipy", "eclipse-zenoh", "mcap", "exudyn"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _plain(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _schema_of(value: Any) -> dict:
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int):
        return {"type": "integer"}
    if isinstance(value, float):
        return {"type": "number"}
    if isinstance(value, str):
        return {"type": "string"}
    if isinstance(value, list):
        return {"type": "array", "items": _schema_of(value[0]) if value else {}}
    if isinstance(value, dict):
        return {"type": "object", "properties": {k: _schema_of(v) for k, v in value.items()}}
    return {}


class _ClosingLog:
    """``with`` support of the log writers: ``close()`` at a normal end, ``close("aborted", reason)`` when an
    exception (Ctrl-C included) leaves the block."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.close("aborted", exit_reason(exc_type, exc))


class LogWriter(_ClosingLog):
    """Thin MCAP writer: ``write(topic, t, data)`` with a protobuf type (``encoding="json"``: a JSON Schema)
    registered from the first message; ``scene=True`` also writes the Foxglove scene of :mod:`cosim.scene`."""

    def __init__(self, path: str | Path, scenario: Mapping[str, Any] | None = None, *, flush_sim: float = 0.5,
                 flush_wall: float = 1.0, compression: str = "zstd", extra_metadata: Mapping[str, Any] | None = None,
                 scene: bool = False, encoding: str = "protobuf"):
        from mcap.writer import CompressionType, Writer

        from railcore.safe_files import open_new

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open_new(self.path, "wb")  # never through a symbolic link placed at the path
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        try:
            self._w = Writer(self._fh, compression=comp, chunk_size=64 * 2**20)
        except Exception:  # the compressor is an optional dependency of mcap
            self._w = Writer(self._fh, compression=CompressionType.NONE, chunk_size=64 * 2**20)
        self._w.start(profile="", library="railcosim")
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        # "protobuf": each topic's messages as a protobuf type built from its first message (cosim.logcodec),
        # JSON only for what that cannot hold; "json": JSON with JSON Schema channels (the format before)
        if encoding not in ("protobuf", "json"):
            raise ValueError(f"encoding = {encoding!r}: use 'protobuf' or 'json'")
        self.encoding = encoding
        self._ptypes: dict[str, list] = {}
        self.flush_sim, self.flush_wall = flush_sim, flush_wall
        self._t_flushed, self._wall_flushed = None, time.monotonic()
        self.wall = 0.0  # seconds spent in this writer
        self.t_last: float | None = None  # latest simulated time written (s)
        self.n_messages = 0
        self._abort_reason: str | None = None
        self._w.add_metadata("software", software_versions())
        self._w.add_metadata("scenario", {"json": json.dumps(_plain(scenario or {}), sort_keys=True)})
        for name, data in (extra_metadata or {}).items():
            self._w.add_metadata(name, {k: (v if isinstance(v, str) else json.dumps(_plain(v)))
                                        for k, v in data.items()})
        # ``scene``: the Foxglove scene topics of cosim.scene written alongside, from the messages as they come
        self._scene = None
        if scene:
            from .scene import SceneStream

            self._scene = SceneStream.from_scenario(_plain(scenario or {}))
        self.flush()

    def _channel(self, topic: str, sample: dict) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": topic, **_schema_of(sample)}
            sid = self._w.register_schema(topic.strip("/").replace("/", "."), "jsonschema",
                                          json.dumps(schema).encode())
            cid = self._w.register_channel(topic, "json", sid)
            self._channels[topic], self._seq[topic] = cid, 0
        return cid

    def write(self, topic: str, t: float, data: Mapping[str, Any]) -> None:
        """Log ``data`` (arrays allowed) on ``topic`` at simulated time ``t`` (s)."""
        c = time.perf_counter()
        cid, payload = self._binary(topic, data) if self.encoding == "protobuf" else (None, b"")
        if cid is None:
            plain = _plain(data)
            cid = self._channel(topic, plain)
            payload = json.dumps(plain, separators=(",", ":"), allow_nan=True).encode()
        self._w.add_message(cid, log_time=int(round(t * 1e9)), data=payload, publish_time=time.time_ns(),
                            sequence=self._seq[topic])
        self._seq[topic] += 1
        self.n_messages += 1
        if self.t_last is None or t > self.t_last:
            self.t_last = t
        if self._scene is not None and not topic.startswith("/plot/"):
            for tp, tt, msg in self._scene.feed(topic, t, data):
                if isinstance(msg, dict):
                    self.write(tp, tt, msg)
                else:
                    self.write_proto(tp, tt, msg)
        if self._t_flushed is None:
            self._t_flushed = t
        if t - self._t_flushed >= self.flush_sim or time.monotonic() - self._wall_flushed >= self.flush_wall:
            self.flush()
            self._t_flushed = t
        self.wall += time.perf_counter() - c

    def _binary(self, topic: str, data: Mapping[str, Any]) -> tuple[int | None, bytes]:
        """(channel id, protobuf payload) of ``data`` on ``topic`` (a new channel for a new message type);
        (None, b"") if cosim.logcodec cannot express it."""
        from .logcodec import SHAPES_KEY, message_type

        types = self._ptypes.setdefault(topic, [])
        for mt, cid in types:
            if mt.matches(data):
                return cid, mt.encode(data)
        mt = message_type(topic, data, len(types))
        if mt is None:
            return None, b""
        sid = self._w.register_schema(mt.name, "protobuf", mt.fds)
        cid = self._w.register_channel(topic, "protobuf", sid, {SHAPES_KEY: mt.shapes})
        types.append((mt, cid))
        self._seq.setdefault(topic, 0)
        return cid, mt.encode(data)

    def write_proto(self, topic: str, t: float, message: Any) -> None:
        """Log the protobuf ``message`` (e.g. a ``foxglove_schemas_protobuf`` one: its file descriptor set is the
        channel's schema) on ``topic`` at simulated time ``t`` (s)."""
        c = time.perf_counter()
        cid = self._channels.get(topic)
        if cid is None:
            from mcap_protobuf.schema import register_schema

            cid = self._w.register_channel(topic, "protobuf", register_schema(self._w, type(message)))
            self._channels[topic], self._seq[topic] = cid, 0
        self._w.add_message(cid, log_time=int(round(t * 1e9)), data=message.SerializeToString(),
                            publish_time=time.time_ns(), sequence=self._seq[topic])
        self._seq[topic] += 1
        self.wall += time.perf_counter() - c

    @property
    def scene_wall(self) -> float:
        """Seconds spent building the scene (``scene=True``; part of :attr:`wall`)."""
        return self._scene.wall if self._scene is not None else 0.0

    def flush(self) -> None:
        """Close the current chunk and push everything to the OS (survives a SIGKILL of this process)."""
        self._w.flush()
        self._wall_flushed = time.monotonic()

    def mark_aborted(self, reason: str) -> None:
        """The run stopped early (e.g. a derailment) though the writer is closed normally: the end record will
        say ``aborted`` with ``reason``."""
        self._abort_reason = str(reason)

    def close(self, status: str | None = None, reason: str = "") -> None:
        """Write the end record (metadata ``end``: status ``finished`` or ``aborted``, reason, the last simulated
        time ``t_last`` (s) and the message count), then the MCAP summary and footer."""
        if self._fh.closed:
            return
        if status is None:
            status, reason = ("aborted", self._abort_reason) if self._abort_reason else ("finished", "")
        self._w.add_metadata("end", {"status": status, "reason": reason,
                                     "t_last": "" if self.t_last is None else repr(float(self.t_last)),
                                     "messages": str(self.n_messages)})
        self._w.finish()
        self._fh.close()


def is_interrupt(exc: BaseException | None) -> bool:
    """``exc`` is Ctrl-C, possibly wrapped: exudyn turns a KeyboardInterrupt raised inside its Python callbacks
    into its own exception whose text (not its cause) names it."""
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, KeyboardInterrupt) or "KeyboardInterrupt" in str(exc):
            return True
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return False


def exit_reason(exc_type, exc) -> str:
    """One line saying why a run stopped (the end record's reason)."""
    if exc_type is KeyboardInterrupt or is_interrupt(exc):
        return "interrupted (Ctrl-C)"
    return f"{exc_type.__name__}: {exc}".splitlines()[0][:500]


class CosimRecorder:
    """Adapter from the coupling loop (``record_step``) and the single-participant modes to :class:`LogWriter`.

    ``exact_loads``: the contact loads in double precision (a track's input: replayed bit for bit); False (the
    coupled run) logs their forces, dampers and reference velocities in float32. The other topics are records:
    float32 except :data:`EXACT_KEYS` (see the module docstring)."""

    def __init__(self, writer, every: int = 1, exact_loads: bool = True):
        self.w = writer  # LogWriter or cosim.logproc.ProcessLogWriter
        self.exact_loads = bool(exact_loads)
        self._last_wall = 0.0  # logging wall time of the previous step (logged with the next one)
        # the rail states (~10 kB) and vehicle body/contact states are logged every ``every`` macro steps; loads,
        # observations, coupling residuals and timing at every step (``[cosim] log_every``)
        self.every = int(every)

    def _loads_msg(self, loads, i: int, step: int, it: int, dampers: bool = True) -> dict:
        msg = {"t": float(loads.t[i]), "step": step, "iter": it, "side": loads.side, "wheel": loads.wheel,
               "patch": loads.patch, "s_rail": loads.s_rail[i],
               "p_contact_W": loads.p_contact_W[i], "f_W": loads.f_W[i],
               "active": loads.active[i]}
        if dampers and getattr(loads, "c_W", None) is not None:  # the contact dampers of a coupled run
            msg["c_W"], msg["v_ref_W"] = loads.c_W[i], loads.v_ref_W[i]
        if dampers and getattr(loads, "k_W", None) is not None:  # the interface stiffness Jacobians
            msg["k_W"], msg["u_ref_W"] = loads.k_W[i], loads.u_ref_W[i]
        return msg if self.exact_loads else single_precision(msg)

    def record_loads(self, loads, step: int = 0, it: int = 0) -> None:
        items = [("/cosim/loads", float(loads.t[i]), self._loads_msg(loads, i, step, it)) for i in range(loads.m)]
        if hasattr(self.w, "write_many"):  # one queue put for the lot (cosim.logproc)
            self.w.write_many(items)
        else:
            for item in items:
                self.w.write(*item)

    def record_rail(self, rail, step: int = 0) -> None:
        self.w.write("/cosim/rail_state", rail.t, {"t": rail.t, "step": step, **single_precision(rail.arrays())})

    def record_obs(self, topic: str, t: float, obs: Mapping[str, np.ndarray], step: int = 0) -> None:
        if obs:
            self.w.write(topic, t, {"t": t, "step": step, **single_precision(obs)})

    def record_step(self, *, step: int, t: float, loads, stations, rail, track_obs, vehicle_obs, iterations: int,
                    residuals, wall: Mapping[str, float]) -> None:
        w0 = self.w.wall
        # the contact dampers (9 + 3 numbers a point against the force's 3: 2/3 of the loads' bytes) are a record of
        # the coupling's linearization: on their own topic with the rail states, every ``every`` steps
        items = [("/cosim/loads", float(loads.t[i]), self._loads_msg(loads, i, step, iterations - 1, dampers=False))
                 for i in range(loads.m)]
        heavy = step % self.every == 0
        if heavy and getattr(loads, "c_W", None) is not None:
            lin = {"t": float(loads.t[-1]), "step": step, "c_W": loads.c_W[-1], "v_ref_W": loads.v_ref_W[-1]}
            if getattr(loads, "k_W", None) is not None:  # the interface stiffness Jacobians with the dampers
                lin["k_W"], lin["u_ref_W"] = loads.k_W[-1], loads.u_ref_W[-1]
            items.append(("/cosim/dampers", float(loads.t[-1]), single_precision(lin)))
        if heavy:
            items.append(("/cosim/rail_state", rail.t, {"t": rail.t, "step": step,
                                                        **single_precision(rail.arrays())}))
        if vehicle_obs and heavy:
            items.append(("/vehicle/state", t, {"t": t, "step": step, **single_precision(vehicle_obs)}))
        if track_obs:
            items.append(("/track/observation", t, {"t": t, "step": step, **single_precision(track_obs)}))
        items.append(("/cosim/coupling", t, {"t": t, "step": step, "iterations": iterations,
                                             "residuals": [float(r) for r in residuals]}))
        timing = {"t": t, "step": step, **{k: float(v) for k, v in wall.items()}, "logging": self._last_wall}
        items.append(("/cosim/timing", t, timing))
        if hasattr(self.w, "write_many"):
            self.w.write_many(items)
        else:
            for item in items:
                self.w.write(*item)
        self._last_wall = self.w.wall - w0
