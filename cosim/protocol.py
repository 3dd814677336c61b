"""Wire protocol of the vehicle-track co-simulation (version :data:`PROTOCOL_VERSION`).

Every message is one binary frame (all integers little endian)::

    offset  size  field
    0       4     magic b"RCSM"
    4       2     protocol version (uint16)
    6       2     message kind (uint16, :class:`Kind`)
    8       4     array descriptor length D (uint32)
    12      4     meta length M (uint32)
    16      4     payload length P (uint32)
    20      4     implicit iteration index (uint32)
    24      8     sequence number (uint64): 0, 1, 2, ... per sender, checked by the receiver
    32      8     simulated time t of the content (float64, s)
    40      8     macro-step index (uint64)
    48      D     UTF-8 JSON array descriptor: [[name, dtype, shape], ...], dtype one of "f8", "i8", "b1"
    48+D    M     UTF-8 JSON object ``meta`` (JSON-able scalars), right-padded with spaces so that 48 + D + M is a
                  multiple of 8 (the arrays then start 8-byte aligned in the receive buffer)
    48+D+M  P     the arrays' raw bytes (float64/int64 little endian, bool one byte 0/1), in descriptor order,
                  C order, no gaps

The descriptor names every array with its dtype and shape, so a message may carry any set of named arrays (a new
optional array is one more descriptor entry; readers look arrays up by name). It is kept apart from ``meta``
because it repeats exactly from step to step while ``meta`` (e.g. the track's compute time) does not: both ends
cache it by value (the sender its JSON text, the receiver the parsed layout), so the steady state runs no JSON on
it.

The receiver rejects (raises :class:`~cosim.errors.ProtocolError`, never uses) a frame whose magic, version, kind,
lengths, sequence number, array descriptor, array sizes or required arrays are wrong. Arrays are raw
float64/int64/bool bytes, so values cross the wire bit for bit (an in-process and a zenoh run give identical
results). Version history: 1 had one JSON header ``{"meta": ..., "arrays": ...}`` at offset 44; 2 splits it into
descriptor and meta and aligns the payload; 3 (the patch-slot layout of :mod:`contact.slots`) adds the required
LOADS array ``patch`` (n,) int, the patch index of every contact point on its wheel, and the real vehicle sends
4 x NSLOT = 24 contact points instead of 16 tread/flange slots. A peer or frame of another version is refused
(HELLO: ``HandshakeError`` naming both versions; any frame: ``ProtocolError``).

Message kinds: HELLO (handshake: role, protocol version, scenario hash, units, coupling setup), LOADS
(:class:`~cosim.signals.ContactLoads` + the stations where the vehicle wants the rail state), RAIL_STATE
(:class:`~cosim.signals.RailStates` + optional observation arrays and timing), STOP (normal end) and ERROR
(the sender failed; ``meta["error"]`` says why).
"""

from __future__ import annotations

import enum
import hashlib
import json
import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import HandshakeError, ProtocolError
from .signals import ContactLoads, RailStates, Stations

__all__ = [
    "PROTOCOL_VERSION", "UNITS", "Kind", "Message", "encode", "decode", "SequenceChecker",
    "hello", "check_hello", "loads_message", "parse_loads", "rail_state_message", "parse_rail_state",
    "scenario_hash",
]

PROTOCOL_VERSION = 3
MAGIC = b"RCSM"
_FIXED = struct.Struct("<4sHHIIIIQdQ")  # 48 bytes, see the module docstring
_ALIGN = 8
#: units of every quantity on the wire; checked at the handshake
UNITS = {"length": "m", "time": "s", "force": "N", "angle": "rad", "mass": "kg"}
_DTYPES = {"f8": np.dtype("<f8"), "i8": np.dtype("<i8"), "b1": np.dtype("|b1")}
_DTYPE_NAMES = {v: k for k, v in _DTYPES.items()}
_KINDS: dict[int, Kind] = {}
_EMPTY_META = {b"{}" + b" " * i for i in range(_ALIGN)}
MAX_FRAME = 256 * 2**20
# The array descriptor repeats exactly from step to step, so both ends cache it by value: the sender maps
# ((name, dtype code, shape), ...) to its JSON text, the receiver maps the JSON text to the parsed layout. Bounded:
# a run uses a handful of layouts; a pathological sender that changes shapes every step only empties the cache.
_JSON = json.JSONEncoder(separators=(",", ":"), allow_nan=False)  # json.dumps with options builds one per call
_DESCR_OUT: dict[tuple, bytes] = {}
_DESCR_IN: dict[bytes, tuple] = {}
_CACHE_MAX = 256


class Kind(enum.IntEnum):
    HELLO = 1
    LOADS = 2
    RAIL_STATE = 3
    STOP = 4
    ERROR = 5


_KINDS.update({int(k): k for k in Kind})


@dataclass(frozen=True)
class Message:
    """One decoded frame. ``t`` simulated time (s) of the content, ``step`` macro-step index, ``iter`` implicit
    iteration index, ``meta`` JSON-able scalars, ``arrays`` named numpy arrays."""

    kind: Kind
    t: float = 0.0
    step: int = 0
    iter: int = 0
    meta: Mapping[str, Any] = field(default_factory=dict)
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)
    seq: int = -1


def _descriptor_json(key: tuple) -> bytes:
    for name, _, _ in key:
        if not isinstance(name, str):
            raise TypeError(f"array names must be str, got {name!r}")
    text = _JSON.encode([[name, code, list(shape)] for name, code, shape in key]).encode()
    if len(_DESCR_OUT) >= _CACHE_MAX:
        _DESCR_OUT.clear()
    _DESCR_OUT[key] = text
    return text


def encode(msg: Message, seq: int) -> bytes:
    """Frame ``msg`` with sequence number ``seq`` (see the module docstring for the layout).

    Arrays go out as float64, int64 or bool (other dtypes are converted: bool kind -> b1, integer kinds -> i8,
    everything else -> f8), C order."""
    key, parts, plen = [], [b"", b"", b""], 0
    names = _DTYPE_NAMES
    for name, arr in msg.arrays.items():
        a = arr if type(arr) is np.ndarray else np.asarray(arr)
        code = names.get(a.dtype)
        if code is None or not a.flags.c_contiguous:
            kind = a.dtype.kind
            code = "b1" if kind == "b" else "i8" if kind in "iu" else "f8"
            a = np.ascontiguousarray(a, dtype=_DTYPES[code])
        key.append((name, code, a.shape))
        parts.append(a)  # bytes.join takes the array's buffer directly: one copy into the frame
        plen += a.nbytes
    key = tuple(key)
    descr = _DESCR_OUT.get(key)
    if descr is None:
        descr = _descriptor_json(key)
    meta = msg.meta
    mbytes = _JSON.encode(meta if type(meta) is dict else dict(meta)).encode() if meta else b"{}"
    pad = -(_FIXED.size + len(descr) + len(mbytes)) % _ALIGN
    if pad:
        mbytes += b" " * pad  # JSON allows trailing white space; aligns the arrays
    parts[0] = _FIXED.pack(MAGIC, PROTOCOL_VERSION, int(msg.kind), len(descr), len(mbytes), plen, int(msg.iter),
                           seq, float(msg.t), int(msg.step))
    parts[1], parts[2] = descr, mbytes
    return b"".join(parts)


def _json_section(text: bytes, what: str, kind: type, kind_name: str):
    """A JSON section of a frame, which must decode to ``kind``; ProtocolError naming ``what`` otherwise."""
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ProtocolError(f"malformed {what} (not JSON): {exc}") from None
    if not isinstance(value, kind):
        raise ProtocolError(f"malformed {what}: expected {kind_name}, got {type(value).__name__}")
    return value


def _parse_descriptor(text: bytes) -> tuple:
    """((name, dtype code, dtype, shape, offset in the payload, nbytes), ...) and the payload size they need."""
    descr = _json_section(text, "array descriptor", list, "a list")
    layout, seen, off = [], set(), 0
    for entry in descr:
        try:
            name, dtn, shape = entry
            dt = _DTYPES[dtn]
            if not isinstance(name, str) or not isinstance(shape, list):
                raise TypeError
            if not all(type(x) is int for x in shape):
                raise TypeError
            shape = tuple(shape)
        except (ValueError, KeyError, TypeError):
            raise ProtocolError(f"malformed array descriptor {entry!r} (expected [name, 'f8'|'i8'|'b1', "
                                "[dims...]])") from None
        if any(x < 0 for x in shape):
            raise ProtocolError(f"array {name!r} has a negative dimension {list(shape)}")
        if name in seen:
            raise ProtocolError(f"array {name!r} appears twice in the message")
        seen.add(name)
        nbytes = math.prod(shape) * dt.itemsize
        layout.append((name, dtn, dt, shape, off, nbytes))
        off += nbytes
    return tuple(layout), off


def decode(frame: bytes | bytearray | memoryview) -> Message:
    """Parse and check one frame; raises ProtocolError naming what is wrong.

    The returned arrays are read-only views of one immutable copy of the frame (none when ``frame`` is bytes)."""
    if type(frame) is not bytes:
        frame = bytes(frame)  # the arrays must not alias a buffer the caller may reuse
    size = len(frame)
    if size < _FIXED.size:
        raise ProtocolError(f"frame of {size} bytes is shorter than the {_FIXED.size}-byte fixed header")
    magic, version, kind_no, dlen, mlen, plen, it, seq, t, step = _FIXED.unpack_from(frame, 0)
    if magic != MAGIC:
        raise ProtocolError(f"bad magic {bytes(magic)!r} (expected {MAGIC!r}): not a railcosim message")
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version {version} received, this program speaks version {PROTOCOL_VERSION}; "
                            "run the same railcosim version on both sides")
    kind = _KINDS.get(kind_no)
    if kind is None:
        raise ProtocolError(f"unknown message kind {kind_no}")
    base = _FIXED.size + dlen + mlen
    if base + plen != size:
        raise ProtocolError(f"frame size {size} bytes does not match its header: {_FIXED.size} + {dlen} + {mlen} + "
                            f"{plen} = {base + plen} bytes (truncated or padded message)")
    if base % _ALIGN:
        raise ProtocolError(f"payload starts at byte {base}, not a multiple of {_ALIGN}: the sender did not pad "
                            "the meta JSON (not a version-2 railcosim frame)")
    dtext = frame[_FIXED.size:_FIXED.size + dlen]
    cached = _DESCR_IN.get(dtext)
    if cached is None:
        cached = _parse_descriptor(dtext)
        if len(_DESCR_IN) >= _CACHE_MAX:
            _DESCR_IN.clear()
        _DESCR_IN[dtext] = cached
    layout, need = cached
    if need != plen:
        left = plen
        for name, dtn, _, shape, _, nbytes in layout:
            if nbytes > left:
                raise ProtocolError(f"array {name!r} {dtn}{list(shape)} needs {nbytes} bytes but only {left} "
                                    "remain in the payload")
            left -= nbytes
        raise ProtocolError(f"payload has {left} bytes more than its arrays describe")
    mtext = frame[_FIXED.size + dlen:base]
    if mtext in _EMPTY_META:
        meta = {}
    else:
        meta = _json_section(mtext, "message meta", dict, "a JSON object")
    ndarray = np.ndarray
    arrays = {name: ndarray(shape, dt, frame, base + off) for name, _, dt, shape, off, _ in layout}
    return Message(kind, t, step, it, meta, arrays, seq)


class SequenceChecker:
    """Receiver side of the sequence numbers: each frame must carry exactly the next number."""

    def __init__(self, peer: str = "peer"):
        self.expected = 0
        self.peer = peer

    def check(self, msg: Message) -> Message:
        if msg.seq != self.expected:
            what = "repeated or old" if msg.seq < self.expected else "a gap (lost messages)"
            raise ProtocolError(f"message from {self.peer} has sequence number {msg.seq}, expected {self.expected}: "
                                f"{what}; refusing to continue")
        self.expected += 1
        return msg


def scenario_hash(scenario: Any) -> str:
    """SHA-256 (hex) of a scenario given as a JSON-able mapping, a dataclass, or bytes/str (canonical JSON)."""
    import dataclasses
    from pathlib import PurePath

    def plain(x):
        if dataclasses.is_dataclass(x) and not isinstance(x, type):
            return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
        if isinstance(x, Mapping):
            return {str(k): plain(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [plain(v) for v in x]
        if isinstance(x, np.ndarray):
            return x.tolist()
        if isinstance(x, PurePath):
            return str(x)
        if isinstance(x, (np.floating, np.integer)):
            return x.item()
        return x

    if isinstance(scenario, bytes):
        data = scenario
    elif isinstance(scenario, str):
        data = scenario.encode()
    else:
        data = json.dumps(plain(scenario), sort_keys=True, separators=(",", ":"), default=repr).encode()
    return hashlib.sha256(data).hexdigest()


def hello(role: str, scen_hash: str, setup: Mapping[str, Any], units: Mapping[str, str] = UNITS) -> Message:
    """Handshake message: ``setup`` holds the coupling setup both sides must agree on (scheme, macro step, ...)."""
    return Message(Kind.HELLO, meta={"role": role, "protocol": PROTOCOL_VERSION, "scenario_hash": scen_hash,
                                     "units": dict(units), "setup": dict(setup)})


def check_hello(mine: Message, theirs: Message) -> None:
    """Raise HandshakeError naming every disagreement between the two HELLO messages."""
    if theirs.kind != Kind.HELLO:
        raise HandshakeError(f"expected a HELLO from the peer, got {theirs.kind.name}")
    a, b = mine.meta, theirs.meta
    problems = []
    if a["role"] == b.get("role"):
        problems.append(f"both sides claim the role {a['role']!r}")
    for key in ("protocol", "scenario_hash", "units"):
        if a[key] != b.get(key):
            problems.append(f"{key}: here {a[key]!r}, peer {b.get(key)!r}")
    sa, sb = a["setup"], b.get("setup", {})
    for key in sorted(set(sa) | set(sb)):
        if sa.get(key) != sb.get(key):
            problems.append(f"setup.{key}: here {sa.get(key)!r}, peer {sb.get(key)!r}")
    if problems:
        raise HandshakeError("handshake failed, the two participants disagree: " + "; ".join(problems)
                             + ". Start both sides from the same scenario file and railcosim version.")


def loads_message(loads: ContactLoads, stations: Stations, step: int, it: int = 0,
                  meta: Mapping[str, Any] | None = None) -> Message:
    arrays = loads.arrays()
    arrays["station_side"] = stations.side
    arrays["station_s"] = stations.s_rail
    return Message(Kind.LOADS, float(loads.t[-1]), step, it, dict(meta or {}), arrays)


def _need(msg: Message, kind: Kind, names: tuple[str, ...]) -> None:
    if msg.kind != kind:
        raise ProtocolError(f"expected a {kind.name} message, got {msg.kind.name} (step {msg.step})")
    missing = [n for n in names if n not in msg.arrays]
    if missing:
        raise ProtocolError(f"{kind.name} message lacks the arrays {missing}")


def parse_loads(msg: Message) -> tuple[ContactLoads, Stations]:
    _need(msg, Kind.LOADS, ("t", "side", "wheel", "patch", "s_rail", "p_contact_W", "f_W", "active",
                            "station_side", "station_s"))
    a = msg.arrays
    # optional contact dampers and interface stiffness (each pair both or neither, checked by ContactLoads)
    damp = {k: a[k] for k in ("c_W", "v_ref_W", "k_W", "u_ref_W") if k in a}
    loads = ContactLoads(a["t"], a["side"], a["wheel"], a["s_rail"], a["p_contact_W"], a["f_W"], a["active"],
                         patch=a["patch"], **damp)
    if loads.t[-1] != msg.t:
        raise ProtocolError(f"LOADS header time {msg.t} differs from its last sample time {loads.t[-1]}")
    return loads, Stations(a["station_side"], a["station_s"])


def rail_state_message(state: RailStates, step: int, it: int = 0, extra: Mapping[str, np.ndarray] | None = None,
                       meta: Mapping[str, Any] | None = None) -> Message:
    arrays = state.arrays()
    for k, v in (extra or {}).items():
        arrays["obs." + k] = v
    return Message(Kind.RAIL_STATE, state.t, step, it, dict(meta or {}), arrays)


def parse_rail_state(msg: Message) -> tuple[RailStates, dict[str, np.ndarray]]:
    _need(msg, Kind.RAIL_STATE, ("side", "s_rail", "u_W", "theta_W", "du_W", "dtheta_W"))
    a = msg.arrays
    st = RailStates(msg.t, a["side"], a["s_rail"], a["u_W"], a["theta_W"], a["du_W"], a["dtheta_W"])
    extra = {k[4:]: v for k, v in a.items() if k.startswith("obs.")}
    return st, extra
