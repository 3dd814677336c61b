"""Binary (protobuf) encoding of the railcosim log topics, schema'd so that Foxglove and any MCAP reader decode them.

A topic's first message fixes its protobuf message type (built at run time with ``google.protobuf``'s descriptor
API, no generated code): one field per key, in the message's key order, numbered from 1:

=====================================  =================================================================
value                                  field
=====================================  =================================================================
float                                  ``double``
numpy float32 scalar                   ``float`` (single precision: the value exactly as the float32 it was)
int                                    ``sint64``
bool                                   ``bool``
str                                    ``string``
array / nested list of floats           ``repeated double`` (packed, row-major), trailing shape in the channel
float32 array                           ``repeated float`` (packed; what the writer chose to log in single precision)
array / nested list of ints / bools     ``repeated sint64`` / ``repeated bool`` (packed)
=====================================  =================================================================

The channel's schema is the type's ``FileDescriptorSet`` (MCAP schema encoding ``protobuf``); the channel metadata
``railcosim.shapes`` (JSON) holds every array's trailing dimensions (``f_W`` of the loads: ``[3]``, ``c_W``:
``[3, 3]``), so :func:`decoder` returns exactly the nested lists the JSON encoding gave (floats are doubles, bit for
bit; float32 values come back as the doubles equal to them, also exactly). A message whose keys, types or trailing
shapes differ from its topic's type gets a second channel on the same topic; a value this table cannot express (a
nested mapping, a ragged list, an empty inner dimension) makes :func:`message_type` return None and the writer falls
back to JSON for it. In Foxglove the fields plot as ``/topic.f_W[5]`` (flat index).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

__all__ = ["SHAPES_KEY", "decoder", "message_type"]

SHAPES_KEY = "railcosim.shapes"

# kind -> (name, FieldDescriptor type); "F" is float32 (numpy's kind "f" with itemsize 4)
_KIND = {"f": ("double", 1), "F": ("float", 2), "i": ("sint64", 18), "b": ("bool", 8)}
_DTYPE = {"f": np.float64, "F": np.float32, "i": np.int64, "b": np.bool_}


def _field_of(value: Any):
    """(scalar?, kind 'f'/'i'/'b'/'s', trailing shape) of one value, or None if protobuf cannot hold it here."""
    if isinstance(value, (bool, np.bool_)):
        return True, "b", ()
    if isinstance(value, (int, np.integer)):
        return True, "i", ()
    if isinstance(value, np.float32):
        return True, "F", ()
    if isinstance(value, (float, np.floating)):
        return True, "f", ()
    if isinstance(value, str):
        return True, "s", ()
    if isinstance(value, (list, tuple, np.ndarray)):
        try:
            arr = np.asarray(value)
        except ValueError:  # ragged
            return None
        if arr.dtype == object or arr.ndim == 0:
            return None
        kind = arr.dtype.kind
        if kind == "u":
            kind = "i"
        elif arr.dtype == np.float32:
            kind = "F"
        if arr.size == 0:
            kind = "f"
        if kind not in _KIND or 0 in arr.shape[1:]:  # an empty inner dimension hides the outer ones: JSON
            return None
        return False, kind, tuple(int(d) for d in arr.shape[1:])
    return None


class MessageType:
    """A topic's protobuf type: ``cls`` (the message class), ``fields`` [(key, scalar, kind, trailing)],
    ``fds`` (serialized FileDescriptorSet), ``name`` (full type name), ``shapes`` (channel metadata JSON)."""

    def __init__(self, name: str, fields: list, cls, fds: bytes):
        self.name, self.fields, self.cls, self.fds = name, fields, cls, fds
        self.shapes = json.dumps({k: list(tr) for k, sc, kind, tr in fields if not sc})
        self.signature = tuple((k, sc, kind, tr) for k, sc, kind, tr in fields)

    def matches(self, data: Mapping[str, Any]) -> bool:
        if len(data) != len(self.fields):
            return False
        for (k, sc, kind, tr), (k2, v) in zip(self.fields, data.items()):
            if k != k2 or _field_of(v) != (sc, kind, tr):
                return False
        return True

    def encode(self, data: Mapping[str, Any]) -> bytes:
        """The message ``data`` (the keys and kinds of this type) as protobuf bytes."""
        msg = self.cls()
        for k, sc, kind, _ in self.fields:
            v = data[k]
            if sc:
                setattr(msg, k, v.item() if isinstance(v, np.generic) else v)
            else:
                getattr(msg, k).extend(np.asarray(v, dtype=_DTYPE[kind]).ravel().tolist())
        return msg.SerializeToString()


def message_type(topic: str, data: Mapping[str, Any], suffix: int = 0) -> MessageType | None:
    """The protobuf type of ``data`` on ``topic`` (see the module docstring), None if it cannot be expressed."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fields = []
    for k, v in data.items():
        f = _field_of(v)
        if f is None or not str(k).isidentifier():
            return None
        fields.append((str(k), *f))
    base = "".join(c if c.isalnum() else "_" for c in topic.strip("/")) + (f"_{suffix}" if suffix else "")
    fdp = descriptor_pb2.FileDescriptorProto(name=f"railcosim/{base}.proto", package="railcosim", syntax="proto3")
    mt = fdp.message_type.add(name=base)
    for i, (k, sc, kind, _) in enumerate(fields, start=1):
        ftype = 9 if kind == "s" else _KIND[kind][1]  # 9: TYPE_STRING
        label = 1 if sc else 3  # optional / repeated (proto3 packs repeated scalars by default)
        mt.field.add(name=k, number=i, type=ftype, label=label, json_name=k)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(f"railcosim.{base}"))
    fds = descriptor_pb2.FileDescriptorSet(file=[fdp]).SerializeToString()
    return MessageType(f"railcosim.{base}", fields, cls, fds)


def _nest(flat: list, trailing: tuple) -> list:
    """The row-major ``flat`` list as nested lists with the ``trailing`` dimensions (numpy's reshape(-1, *trailing)
    .tolist() without the array: converting the repeated field through numpy costs ~10x more)."""
    for d in reversed(trailing):
        flat = [flat[i:i + d] for i in range(0, len(flat), d)]
    return flat


def decoder(schema_data: bytes, schema_name: str, channel_metadata: Mapping[str, str]) -> Callable[[bytes], dict]:
    """bytes -> dict of a protobuf channel: railcosim types (``railcosim.shapes`` in the channel metadata) give
    the nested lists they were written from; any other type (e.g. Foxglove's) its ``MessageToDict`` form."""
    from google.protobuf import (
        descriptor_pb2,
        descriptor_pool,
        json_format,
        message_factory,
    )

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    by_name = {f.name: f for f in fds.file}

    def add(fd):
        for dep in fd.dependency:
            if dep in by_name:
                add(by_name.pop(dep))
        pool.Add(fd)

    while by_name:
        add(by_name.popitem()[1])
    desc = pool.FindMessageTypeByName(schema_name)
    cls = message_factory.GetMessageClass(desc)
    shapes = channel_metadata.get(SHAPES_KEY)
    if shapes is None:
        return lambda b: json_format.MessageToDict(cls.FromString(b), preserving_proto_field_name=True)
    trailing = {k: tuple(v) for k, v in json.loads(shapes).items()}
    names = [f.name for f in desc.fields]

    def decode(b: bytes) -> dict:
        msg = cls.FromString(b)
        out = {}
        for k in names:
            v = getattr(msg, k)
            if k in trailing:
                out[k] = _nest(list(v), trailing[k])
            else:
                out[k] = v
        return out

    return decode
