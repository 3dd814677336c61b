"""Reading railcosim MCAP logs, with clear errors for malformed or truncated files.

:func:`read_log` walks the records itself (magic, then opcode + length + body, chunks decompressed and their CRC
checked), so every problem is reported with the byte offset where it starts. A file whose writer was killed has no
summary and may end inside a record: with ``strict=False`` (default) everything before the damaged record is
returned and :attr:`LogData.truncated_at` holds its offset; with ``strict=True`` a :class:`LogFormatError` is raised.
A log with a :data:`LOADS_LINK` record gets the ``/cosim/loads`` of the log it names (checked by its sha256).
"""

from __future__ import annotations

import io
import json
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import LogFormatError
from .signals import ContactLoads, RailStates

__all__ = ["LOADS_LINK", "loads_link", "end_record",
           "completeness_warning", "LogData", "read_log", "loads_history", "loads_from_messages",
           "rail_history", "topic_arrays"]

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])

#: metadata record of a log whose contact loads are another log's (the realistic run's track log and its extract
#: log ``extract/loads.mcap``: the same loads are not written twice): ``log`` (path relative to this log's folder)
#: and ``sha256`` of that file. :func:`read_log` reads its ``/cosim/loads`` in their place.
LOADS_LINK = "loads_link"


@dataclass
class LogData:
    """Decoded log: ``metadata`` name -> dict, ``messages`` topic -> list of (log_time_ns, decoded JSON dict),
    ``schemas`` topic -> JSON Schema dict, ``truncated_at`` byte offset of a damaged tail (None if complete)."""

    path: Path
    metadata: dict[str, dict] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, dict]]] = field(default_factory=dict)
    schemas: dict[str, dict] = field(default_factory=dict)
    truncated_at: int | None = None
    complete: bool = False
    linked_loads: Path | None = None  # the log the ``/cosim/loads`` messages were read from (LOADS_LINK), if not this

    @property
    def scenario(self) -> dict:
        return json.loads(self.metadata.get("scenario", {}).get("json", "{}"))

    def topic(self, name: str) -> list[dict]:
        return [m for _, m in self.messages.get(name, [])]


def _records(buf: bytes, base: int, where: str):
    """Yield (offset, opcode, body) of the records in ``buf`` (offsets relative to the file via ``base``)."""
    off, n = 0, len(buf)
    while off < n:
        if n - off < 9:
            raise LogFormatError(f"{where}: truncated record header ({n - off} of 9 bytes)", base + off)
        opcode = buf[off]
        length = int.from_bytes(buf[off + 1:off + 9], "little")
        if off + 9 + length > n:
            raise LogFormatError(f"{where}: record (opcode 0x{opcode:02x}) announces {length} bytes but only "
                                 f"{n - off - 9} remain: the file is truncated", base + off)
        yield base + off, opcode, buf[off + 9:off + 9 + length]
        off += 9 + length


def _parse(opcode: int, body: bytes, offset: int):
    from mcap.data_stream import ReadDataStream
    from mcap.opcode import Opcode
    from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema

    cls = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.MESSAGE: Message, Opcode.CHUNK: Chunk,
           Opcode.METADATA: Metadata, Opcode.FOOTER: Footer}.get(opcode)
    if cls is None:
        return None
    try:
        stream = ReadDataStream(io.BytesIO(body))
        return cls.read(stream, len(body)) if cls is Message else cls.read(stream)
    except Exception as exc:
        raise LogFormatError(f"malformed {cls.__name__} record: {type(exc).__name__}: {exc}", offset) from None


def _decompress(chunk, offset: int) -> bytes:
    try:
        if chunk.compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "lz4":
            import lz4.frame

            data = lz4.frame.decompress(chunk.data)
        elif chunk.compression == "":
            data = chunk.data
        else:
            raise LogFormatError(f"unsupported chunk compression {chunk.compression!r}", offset)
    except LogFormatError:
        raise
    except Exception as exc:
        raise LogFormatError(f"chunk does not decompress: {exc}", offset) from None
    if len(data) != chunk.uncompressed_size or (chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc):
        raise LogFormatError("chunk CRC or size mismatch: the chunk is corrupted", offset)
    return data


def read_log(path: str | Path, strict: bool = False, topics: set[str] | None = None) -> LogData:
    """Read a railcosim MCAP file (see the module docstring). ``topics``: decode only these (default all)."""
    from mcap.opcode import Opcode
    from mcap.records import Channel as ChannelRec
    from mcap.records import Chunk, Message, Metadata, Schema

    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LogFormatError(f"cannot read {path}: {exc}") from None
    out = LogData(path)
    if raw[:8] != MAGIC:
        raise LogFormatError(f"{path} is not an MCAP file (bad magic {raw[:8]!r})", 0)
    schemas: dict[int, dict] = {}
    channels: dict[int, tuple[str, int]] = {}
    raw_schemas: dict[int, Schema] = {}
    decoders: dict = {}  # channel id -> bytes -> dict, protobuf channels (cosim.logcodec)

    def handle(rec, offset: int) -> None:
        if isinstance(rec, Schema):
            raw_schemas[rec.id] = rec
            try:
                schemas[rec.id] = json.loads(rec.data) if rec.encoding == "jsonschema" else {}
            except ValueError:
                raise LogFormatError(f"schema {rec.name!r} is not valid JSON", offset) from None
        elif isinstance(rec, ChannelRec):
            channels[rec.id] = (rec.topic, rec.schema_id)
            out.schemas[rec.topic] = schemas.get(rec.schema_id, {})
            if rec.message_encoding == "protobuf" and (topics is None or rec.topic in topics):
                from .logcodec import decoder

                sch = raw_schemas.get(rec.schema_id)
                try:
                    decoders[rec.id] = decoder(sch.data, sch.name, rec.metadata)
                except Exception as exc:
                    raise LogFormatError(f"channel {rec.topic!r}: unusable protobuf schema: {exc}", offset) from None
                out.schemas[rec.topic] = {"protobuf": sch.name}
        elif isinstance(rec, Metadata):
            out.metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Message):
            if rec.channel_id not in channels:
                raise LogFormatError(f"message on unknown channel {rec.channel_id}", offset)
            topic = channels[rec.channel_id][0]
            if topics is None or topic in topics:
                dec = decoders.get(rec.channel_id)
                try:
                    data = dec(rec.data) if dec is not None else json.loads(rec.data)
                except Exception:
                    raise LogFormatError(f"message on {topic} does not decode "
                                         f"({'protobuf' if dec is not None else 'JSON'})", offset) from None
                out.messages.setdefault(topic, []).append((rec.log_time, data))

    try:
        for offset, opcode, body in _records(raw[8:], 8, str(path)):
            if opcode == Opcode.FOOTER:
                out.complete = raw[-8:] == MAGIC
                break
            rec = _parse(opcode, body, offset)
            if isinstance(rec, Chunk):
                data = _decompress(rec, offset)
                for _off2, op2, body2 in _records(data, offset, f"{path} chunk at {offset}"):
                    handle(_parse(op2, body2, offset), offset)
            elif rec is not None:
                handle(rec, offset)
    except LogFormatError as exc:
        if strict:
            raise
        out.truncated_at = exc.offset
    if strict and not out.complete:
        raise LogFormatError(f"{path} has no footer: the writer did not finish (killed run?)", len(raw))
    link = out.metadata.get(LOADS_LINK)
    if link is not None and (topics is None or "/cosim/loads" in topics) and not out.messages.get("/cosim/loads"):
        _read_linked_loads(out, link, strict)
    return out


def loads_link(log_path: str | Path, loads_log: str | Path) -> dict[str, str]:
    """The :data:`LOADS_LINK` metadata of a log at ``log_path`` whose contact loads are those of ``loads_log``
    (a finished log in the same folder or below it): its relative path and its sha256."""
    import hashlib

    rel = Path(loads_log).resolve().relative_to(Path(log_path).resolve().parent)
    return {"log": rel.as_posix(), "sha256": hashlib.sha256(Path(loads_log).read_bytes()).hexdigest()}


def _read_linked_loads(out: LogData, link: dict, strict: bool) -> None:
    """The ``/cosim/loads`` messages of the log ``link`` names, into ``out`` (its sha256 checked)."""
    import hashlib

    rel = Path(str(link.get("log", "")))
    if not rel.parts or rel.is_absolute() or ".." in rel.parts:
        raise LogFormatError(f"{out.path}: its {LOADS_LINK!r} record names {str(rel)!r}, not a path below its folder")
    target = out.path.parent / rel
    try:
        digest = hashlib.sha256(target.read_bytes()).hexdigest()
    except OSError:
        raise LogFormatError(f"{out.path}: its contact loads are in {target}, which cannot be read (copy that log "
                             "along with this one, same relative path)") from None
    if digest != link.get("sha256"):
        raise LogFormatError(f"{out.path}: its contact loads are in {target}, which changed since this log was "
                             "written (sha256 differs)")
    sub = read_log(target, strict=strict, topics={"/cosim/loads"})
    out.messages["/cosim/loads"] = sub.messages.get("/cosim/loads", [])
    out.schemas["/cosim/loads"] = sub.schemas.get("/cosim/loads", {})
    out.linked_loads = target


def end_record(log: LogData) -> dict:
    """How the log ended: ``{"status": "finished" | "aborted" | "not closed" | "truncated", "reason": str,
    "t_last_s": float | None}``. ``t_last_s`` is the latest simulated time of any message read (s): the data go
    up to there. "not closed": no end record (the writer was killed); "truncated": the file is damaged at
    ``log.truncated_at`` and was read up to there."""
    rec = log.metadata.get("end")
    times = [max(t for t, _ in lst) for lst in log.messages.values() if lst]
    t_last = max(times) * 1e-9 if times else None
    if log.truncated_at is not None:
        return {"status": "truncated", "reason": f"the file is damaged or cut at byte {log.truncated_at}",
                "t_last_s": t_last}
    if rec is None:
        return {"status": "not closed", "reason": "no end record: the writer did not close the log (killed run?)",
                "t_last_s": t_last}
    status = rec.get("status", "?")
    return {"status": status if status in ("finished", "aborted") else f"unknown ({status})",
            "reason": rec.get("reason", ""), "t_last_s": t_last}


def completeness_warning(log: LogData) -> str | None:
    """None for a finished, undamaged log; else one line for the user saying what happened and up to which
    simulated time the data go."""
    end = end_record(log)
    if end["status"] == "finished":
        return None
    upto = "no data" if end["t_last_s"] is None else f"its data go up to t = {end['t_last_s']:.6g} s"
    reason = f" ({end['reason']})" if end["reason"] else ""
    return f"warning: {log.path} is {end['status']}{reason}; {upto}"


def topic_arrays(log: LogData, topic: str, name: str) -> np.ndarray:
    """``np.array`` of field ``name`` over all messages of ``topic``."""
    return np.array([m[name] for m in log.topic(topic)])


def loads_from_messages(msgs: list[dict]) -> ContactLoads:
    """ContactLoads from decoded ``/cosim/loads`` messages (one per sample time, in time order).

    Logs written before the patch-slot layout (protocol version 2: 16 points, tread and flange slot of every
    wheel, no ``patch`` field) are read too: their points get the patch index of their order on the wheel
    (tread 0, flange 1), which is what the Hertz model's patch layout assigns."""
    first = msgs[0]
    m, n = len(msgs), len(first["side"])
    damp = {}
    if all("c_W" in x and "v_ref_W" in x for x in msgs):  # the coupled run's contact dampers
        damp = {"c_W": np.array([x["c_W"] for x in msgs], dtype=float).reshape(m, n, 3, 3),
                "v_ref_W": np.array([x["v_ref_W"] for x in msgs], dtype=float).reshape(m, n, 3)}
    if all("k_W" in x and "u_ref_W" in x for x in msgs):  # the interface stiffness Jacobians
        damp["k_W"] = np.array([x["k_W"] for x in msgs], dtype=float).reshape(m, n, 3, 3)
        damp["u_ref_W"] = np.array([x["u_ref_W"] for x in msgs], dtype=float).reshape(m, n, 3)
    patch = first.get("patch")  # absent in version-2 logs: ContactLoads numbers the points of each wheel
    return ContactLoads(np.array([x["t"] for x in msgs]), first["side"], first["wheel"],
                        np.array([x["s_rail"] for x in msgs], dtype=float).reshape(m, n),
                        np.array([x["p_contact_W"] for x in msgs], dtype=float).reshape(m, n, 3),
                        np.array([x["f_W"] for x in msgs], dtype=float).reshape(m, n, 3),
                        np.array([x["active"] for x in msgs], dtype=bool).reshape(m, n), patch=patch, **damp)


def loads_history(log: LogData) -> ContactLoads:
    """The logged contact loads as one ContactLoads (m = number of samples), values bit-identical to the run
    (with implicit coupling only the accepted iteration is logged)."""
    msgs = log.topic("/cosim/loads")
    if not msgs:
        raise LogFormatError(f"{log.path} has no /cosim/loads messages")
    return loads_from_messages(msgs)


def rail_history(log: LogData) -> list[RailStates]:
    return [RailStates(m["t"], m["side"], m["s_rail"], m["u_W"], m["theta_W"], m["du_W"], m["dtheta_W"])
            for m in log.topic("/cosim/rail_state")]
