"""Wire format version 3 (PROTOCOL_VERSION) against hand-built frames (an oracle independent of ``encode``),
every truncation and malformation rejected by name, the caches keep no state between messages, and the finiteness
check used by the signals agrees with ``np.isfinite`` everywhere."""

import json
import math
import struct

import numpy as np
import pytest

from cosim.errors import ProtocolError
from cosim.protocol import (
    PROTOCOL_VERSION,
    Kind,
    Message,
    decode,
    encode,
    loads_message,
    parse_loads,
    parse_rail_state,
    rail_state_message,
)
from cosim.signals import ContactLoads, RailStates, Stations, all_finite

FIXED = "<4sHHIIIIQdQ"  # the documented 48-byte fixed header, written out here rather than imported


def hand_frame(kind, seq, t, step, it, arrays, meta=b"{}", pad=True, version=PROTOCOL_VERSION, plen=None):
    """A frame built from the module docstring's table alone: arrays = [(name, code, shape, raw bytes), ...]."""
    descr = json.dumps([[n, c, list(s)] for n, c, s, _ in arrays], separators=(",", ":")).encode()
    if pad:
        meta = meta + b" " * (-(48 + len(descr) + len(meta)) % 8)
    payload = b"".join(raw for *_, raw in arrays)
    head = struct.pack(FIXED, b"RCSM", version, int(kind), len(descr), len(meta),
                       len(payload) if plen is None else plen, it, seq, t, step)
    return head + descr + meta + payload


def _sample_arrays():
    t = np.array([1e-3, 1.5e-3])
    side = np.array([0, 1, 1], dtype=np.int64)
    f = np.arange(18, dtype=np.float64).reshape(2, 3, 3) * 1e3 - 0.5
    act = np.array([[True, False, True], [False, True, True]])
    return [("t", "f8", (2,), t.astype("<f8").tobytes()), ("side", "i8", (3,), side.astype("<i8").tobytes()),
            ("f_W", "f8", (2, 3, 3), f.astype("<f8").tobytes()), ("active", "b1", (2, 3), act.tobytes())], \
        {"t": t, "side": side, "f_W": f, "active": act}


def test_hand_built_frame_decodes_bitwise_and_encode_produces_the_same_bytes():
    arrays, values = _sample_arrays()
    frame = hand_frame(Kind.LOADS, 5, 1.5e-3, 9, 2, arrays, meta=b'{"x":1.25}')
    msg = decode(frame)
    assert (msg.kind, msg.seq, msg.t, msg.step, msg.iter, msg.meta) == (Kind.LOADS, 5, 1.5e-3, 9, 2, {"x": 1.25})
    assert list(msg.arrays) == ["t", "side", "f_W", "active"]
    for name, ref in values.items():
        got = msg.arrays[name]
        assert got.dtype == ref.dtype and got.shape == ref.shape and got.tobytes() == ref.tobytes(), name
    assert encode(Message(Kind.LOADS, 1.5e-3, 9, 2, {"x": 1.25}, values), 5) == frame
    # the arrays start 8-byte aligned, as the format promises
    assert struct.unpack_from("<I", frame, 8)[0] + struct.unpack_from("<I", frame, 12)[0] + 48 == \
        len(frame) - sum(len(raw) for *_, raw in arrays)
    assert (len(frame) - sum(len(raw) for *_, raw in arrays)) % 8 == 0


def test_hand_built_frame_with_wrong_lengths_is_rejected():
    arrays, _ = _sample_arrays()
    payload = sum(len(raw) for *_, raw in arrays)
    with pytest.raises(ProtocolError, match="frame size"):
        decode(hand_frame(Kind.LOADS, 0, 0.0, 0, 0, arrays, plen=payload + 8))
    # consistent frame lengths but the descriptor needs more than the payload holds: names the array
    short = arrays[:-1] + [("active", "b1", (2, 3), b"\x01" * 4)]
    with pytest.raises(ProtocolError, match="'active' b1\\[2, 3\\] needs 6 bytes but only 4 remain"):
        decode(hand_frame(Kind.LOADS, 0, 0.0, 0, 0, short))
    extra = arrays + [("pad", "f8", (0,), b"\0" * 8)]
    with pytest.raises(ProtocolError, match="8 bytes more than its arrays describe"):
        decode(hand_frame(Kind.LOADS, 0, 0.0, 0, 0, extra))
    dlen = len(json.dumps([[n, c, list(s)] for n, c, s, _ in arrays], separators=(",", ":")))
    misaligned = b"{}" + b" " * ((-(48 + dlen + 2) % 8 + 1) % 8)  # one space more than the padding
    with pytest.raises(ProtocolError, match="multiple of 8"):
        decode(hand_frame(Kind.LOADS, 0, 0.0, 0, 0, arrays, meta=misaligned, pad=False))


def test_every_truncation_names_the_problem():
    frame = encode(loads_message(_loads(), Stations([0, 1], [1.0, 2.0]), 3), 0)
    for cut in range(len(frame)):
        with pytest.raises(ProtocolError, match="shorter than the 48-byte|frame size .*truncated"):
            decode(frame[:cut])


@pytest.mark.parametrize("descr, what", [
    (b'[["a","f4",[1]]]', "malformed array descriptor"),
    (b'[["a","f8",[-1]]]', "negative dimension"),
    (b'[["a","f8",[true]]]', "malformed array descriptor"),
    (b'[["a","f8",[1.0]]]', "malformed array descriptor"),
    (b'[["a","f8"]]', "malformed array descriptor"),
    (b'[[1,"f8",[1]]]', "malformed array descriptor"),
    (b'[["a","f8",[1]],["a","f8",[1]]]', "appears twice"),
    (b'{"a":1}', "expected a list"),
    (b'[["a","f8",[1]', "not JSON"),
])
def test_malformed_descriptors_are_rejected(descr, what):
    meta = b"{}" + b" " * (-(48 + len(descr) + 2) % 8)
    payload = bytes(16)
    frame = struct.pack(FIXED, b"RCSM", PROTOCOL_VERSION, int(Kind.LOADS), len(descr), len(meta), len(payload), 0,
                        0, 0.0, 0) + descr + meta + payload
    with pytest.raises(ProtocolError, match=what):
        decode(frame)


@pytest.mark.parametrize("meta, what", [(b'{"a":', "not JSON"), (b"[1,2]", "expected a JSON object")])
def test_malformed_meta_is_rejected(meta, what):
    with pytest.raises(ProtocolError, match=what):
        decode(hand_frame(Kind.STOP, 0, 0.0, 0, 0, [], meta=meta))


def test_unknown_kind_and_version_are_rejected():
    with pytest.raises(ProtocolError, match="unknown message kind 99"):
        decode(hand_frame(99, 0, 0.0, 0, 0, []))
    with pytest.raises(ProtocolError, match="protocol version 1 received"):
        decode(hand_frame(Kind.STOP, 0, 0.0, 0, 0, [], version=1))


def test_caches_keep_no_state_between_messages():
    r = RailStates(0.5, [0, 1], [1.0, 2.0], *(np.full((2, 3), float(i)) for i in range(4)))
    a = decode(encode(rail_state_message(r, 1, 0, meta={"wall_track": 0.1}), 0))
    a.meta["wall_track"] = -1.0  # the receiver owns its meta dict
    b = decode(encode(rail_state_message(r, 2, 0, meta={"wall_track": 0.2}), 1))
    c = decode(encode(rail_state_message(r, 3, 0), 2))
    assert (a.meta, b.meta, c.meta) == ({"wall_track": -1.0}, {"wall_track": 0.2}, {})
    # same descriptor, different shapes of the next message: a new layout, not the cached one
    r3 = RailStates(0.5, [0, 1, 1], [1.0, 2.0, 3.0], *(np.ones((3, 3)) for _ in range(4)))
    assert parse_rail_state(decode(encode(rail_state_message(r3, 4, 0), 3)))[0].k == 3


def test_decoded_arrays_are_read_only_and_do_not_alias_the_input_buffer():
    loads = _loads()
    buf = bytearray(encode(loads_message(loads, Stations([0], [0.0]), 1), 0))
    msg = decode(buf)
    buf[-200:] = bytes(200)  # the caller reuses its buffer
    back, _ = parse_loads(msg)
    assert back.f_W.tobytes() == loads.f_W.tobytes() and back.active.tobytes() == loads.active.tobytes()
    with pytest.raises(ValueError):
        back.f_W[0, 0, 0] = 1.0


def test_optional_arrays_cross_by_name():
    """Messages stay self-describing: an array the parser does not know (e.g. a per-contact 3x3 matrix added
    later) crosses bit for bit and is found by its name."""
    msg = loads_message(_loads(), Stations([0], [0.0]), 1)
    extra = np.random.default_rng(3).normal(size=(2, 3, 3, 3))
    arrays = dict(msg.arrays, **{"damping_W": extra, "flags": np.array([True, False]), "ids": np.arange(4)})
    back = decode(encode(Message(Kind.LOADS, msg.t, 1, 0, {}, arrays), 0))
    assert back.arrays["damping_W"].tobytes() == extra.tobytes() and back.arrays["damping_W"].shape == (2, 3, 3, 3)
    assert back.arrays["flags"].dtype == np.bool_ and back.arrays["ids"].dtype == np.int64
    parse_loads(back)  # the known arrays still parse


def test_other_dtypes_are_widened_on_the_wire():
    msg = decode(encode(Message(Kind.STOP, arrays={"a": np.arange(3, dtype=np.int16),
                                                    "b": np.ones(2, np.float32), "c": np.eye(2)[:, 0]}), 0))
    assert msg.arrays["a"].dtype == np.int64 and msg.arrays["b"].dtype == np.float64
    assert msg.arrays["c"].tolist() == [1.0, 0.0]  # a non-contiguous view goes out in C order


def _loads(m=2, n=3):
    rng = np.random.default_rng(0)
    return ContactLoads(np.arange(1, m + 1) * 1e-3, rng.integers(0, 2, n), np.arange(n), rng.normal(size=(m, n)),
                        rng.normal(size=(m, n, 3)), rng.normal(size=(m, n, 3)) * 1e4, rng.random((m, n)) > 0.3)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 33, 64, 65, 96, 264, 1000])
def test_all_finite_agrees_with_isfinite_at_every_position(n):
    rng = np.random.default_rng(n)
    a = rng.normal(size=n) * 1e300  # huge values: a plain sum would overflow, the check must not
    a[: n // 2] = np.where(rng.random(n // 2) > 0.5, 1.7976931348623157e308, -1.7976931348623157e308)
    assert all_finite(a) and np.isfinite(a).all()
    for bad in (np.nan, np.inf, -np.inf):
        for i in range(n):
            b = a.copy()
            b[i] = bad
            assert not all_finite(b), (n, i, bad)
            assert not all_finite(b.reshape(1, n))


def test_infinity_is_a_protocol_error_under_strict_float_and_warning_settings():
    import warnings

    z = np.zeros((2, 3))
    bad = z.copy()
    bad[0, 1] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ProtocolError, match="RailStates.u_W contains NaN or infinity"):
            RailStates(0.0, [0, 1], [0.0, 1.0], bad, z, z, z)
    with np.errstate(all="raise"):
        with pytest.raises(ProtocolError, match="RailStates.u_W contains NaN or infinity"):
            RailStates(0.0, [0, 1], [0.0, 1.0], bad, z, z, z)


def test_all_finite_with_denormals_and_zeros():
    assert all_finite(np.array([5e-324, -0.0, 0.0, -5e-324]))


def test_signals_reject_non_finite_times_and_stations():
    loads = _loads()
    with pytest.raises(ProtocolError, match="ContactLoads.t contains NaN"):
        ContactLoads(np.array([1e-3, np.nan]), loads.side, loads.wheel, loads.s_rail, loads.p_contact_W, loads.f_W,
                     loads.active)
    with pytest.raises(ProtocolError, match="ContactLoads.t must increase strictly"):
        ContactLoads(np.array([2e-3, 1e-3]), loads.side, loads.wheel, loads.s_rail, loads.p_contact_W, loads.f_W,
                     loads.active)
    with pytest.raises(ProtocolError, match="ContactLoads.t must increase strictly"):
        ContactLoads(np.linspace(0, 1, 40)[::-1], loads.side, loads.wheel, np.zeros((40, 3)),
                     np.zeros((40, 3, 3)), np.zeros((40, 3, 3)), np.zeros((40, 3), bool))
    with pytest.raises(ProtocolError, match="ContactLoads.active has shape"):
        ContactLoads(loads.t, loads.side, loads.wheel, loads.s_rail, loads.p_contact_W, loads.f_W, loads.active[:1])
    with pytest.raises(ProtocolError, match="stations: s_rail contains NaN"):
        Stations([0, 1], [0.0, np.inf])
    z = np.zeros((2, 3))
    with pytest.raises(ProtocolError, match="RailStates.t"):
        RailStates(math.nan, [0, 1], [0.0, 1.0], z, z, z, z)
    with pytest.raises(ProtocolError, match="RailStates.s_rail contains NaN"):
        RailStates(0.0, [0, 1], [0.0, np.nan], z, z, z, z)
    bad = z.copy()
    bad[1, 2] = -np.inf
    with pytest.raises(ProtocolError, match="RailStates.dtheta_W contains NaN"):
        RailStates(0.0, [0, 1], [0.0, 1.0], z, z, z, bad)
