"""Wire protocol: round trips (hypothesis), and every kind of malformed frame is rejected with a clear error."""

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cosim.errors import HandshakeError, ProtocolError
from cosim.protocol import (
    PROTOCOL_VERSION,
    Kind,
    Message,
    SequenceChecker,
    check_hello,
    decode,
    encode,
    hello,
    loads_message,
    parse_loads,
    parse_rail_state,
    rail_state_message,
    scenario_hash,
)
from cosim.signals import ContactLoads, RailStates, Stations

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _loads(m=2, n=3, seed=0):
    rng = np.random.default_rng(seed)
    return ContactLoads(np.arange(1, m + 1) * 1e-3, rng.integers(0, 2, n), np.arange(n), rng.normal(size=(m, n)),
                        rng.normal(size=(m, n, 3)), rng.normal(size=(m, n, 3)) * 1e4, rng.random((m, n)) > 0.3)


def _rail(k=4, seed=1):
    rng = np.random.default_rng(seed)
    return RailStates(0.5, rng.integers(0, 2, k), rng.normal(size=k), *(rng.normal(size=(k, 3)) for _ in range(4)))


@settings(max_examples=60, deadline=None)
@given(m=st.integers(1, 5), n=st.integers(0, 6), data=st.data())
def test_loads_round_trip_is_bitwise(m, n, data):
    f = data.draw(arrays(np.float64, (m, n, 3), elements=finite))
    p = data.draw(arrays(np.float64, (m, n, 3), elements=finite))
    s = data.draw(arrays(np.float64, (m, n), elements=finite))
    act = data.draw(arrays(np.bool_, (m, n)))
    side = data.draw(arrays(np.int64, (n,), elements=st.integers(0, 1)))
    loads = ContactLoads(np.cumsum(np.full(m, 1e-4)), side, np.arange(n), s, p, f, act)
    stations = Stations(side, s[0] if m else np.zeros(n))
    frame = encode(loads_message(loads, stations, step=7, it=2), seq=11)
    msg = decode(frame)
    assert (msg.kind, msg.seq, msg.step, msg.iter) == (Kind.LOADS, 11, 7, 2)
    back, st_back = parse_loads(msg)
    for name, arr in loads.arrays().items():
        got = getattr(back, name)
        assert got.dtype == arr.dtype and got.tobytes() == arr.tobytes(), name
    assert st_back.s_rail.tobytes() == stations.s_rail.tobytes()


def test_rail_state_round_trip_with_observations():
    r = _rail()
    obs = {"u_obs": np.linspace(0, 1, 6).reshape(2, 3)}
    msg = decode(encode(rail_state_message(r, 3, 1, obs, {"wall_track": 0.25}), 0))
    back, extra = parse_rail_state(msg)
    assert back.t == r.t and msg.meta["wall_track"] == 0.25
    for name, arr in r.arrays().items():
        assert getattr(back, name).tobytes() == arr.tobytes()
    assert extra["u_obs"].tobytes() == obs["u_obs"].tobytes()


def test_stop_and_error_round_trip():
    for kind in (Kind.STOP, Kind.ERROR, Kind.HELLO):
        msg = decode(encode(Message(kind, t=1.5, meta={"reason": "x"}), 4))
        assert msg.kind == kind and msg.t == 1.5 and msg.meta == {"reason": "x"}


def test_wrong_version_is_rejected():
    frame = bytearray(encode(loads_message(_loads(), Stations([0], [0.0]), 1), 0))
    struct.pack_into("<H", frame, 4, PROTOCOL_VERSION + 1)
    with pytest.raises(ProtocolError, match="protocol version"):
        decode(bytes(frame))


def test_version_2_peers_and_frames_are_refused():
    """Version 3 (patch slots) refuses a version-2 peer at the handshake, a version-2 frame, and a LOADS
    message without the ``patch`` array, each naming what is wrong."""
    assert PROTOCOL_VERSION == 3
    h = scenario_hash({"track": {"length": 100.0}})
    v = hello("vehicle", h, {})
    old = Message(Kind.HELLO, meta={**hello("track", h, {}).meta, "protocol": 2})
    with pytest.raises(HandshakeError, match="protocol: here 3, peer 2"):
        check_hello(v, old)
    frame = bytearray(encode(loads_message(_loads(), Stations([0], [0.0]), 1), 0))
    struct.pack_into("<H", frame, 4, 2)
    with pytest.raises(ProtocolError, match="version 2 received"):
        decode(bytes(frame))
    msg = loads_message(_loads(), Stations([0], [0.0]), 1)
    arrays = {k: a for k, a in msg.arrays.items() if k != "patch"}
    with pytest.raises(ProtocolError, match="patch"):
        parse_loads(decode(encode(Message(Kind.LOADS, msg.t, msg.step, msg.iter, {}, arrays), 0)))


def test_patch_index_defaults_to_the_order_on_the_wheel_and_crosses_the_wire():
    L = ContactLoads([1e-3], [0, 0, 1, 1, 1], [3, 3, 4, 4, 4], np.zeros((1, 5)), np.zeros((1, 5, 3)),
                     np.zeros((1, 5, 3)), np.ones((1, 5), bool))
    np.testing.assert_array_equal(L.patch, [0, 1, 0, 1, 2])
    L2 = ContactLoads(L.t, L.side, L.wheel, L.s_rail, L.p_contact_W, L.f_W, L.active, patch=[2, 0, 1, 2, 0])
    back, _ = parse_loads(decode(encode(loads_message(L2, Stations([0], [0.0]), 1), 0)))
    np.testing.assert_array_equal(back.patch, [2, 0, 1, 2, 0])
    with pytest.raises(ProtocolError, match="patch"):
        ContactLoads(L.t, L.side, L.wheel, L.s_rail, L.p_contact_W, L.f_W, L.active, patch=[0, 1])


def test_truncated_padded_and_garbage_frames_are_rejected():
    frame = encode(loads_message(_loads(), Stations([0], [0.0]), 1), 0)
    with pytest.raises(ProtocolError, match="frame size"):
        decode(frame[:-8])
    with pytest.raises(ProtocolError, match="frame size"):
        decode(frame + b"\0")
    with pytest.raises(ProtocolError, match="shorter"):
        decode(frame[:10])
    with pytest.raises(ProtocolError, match="magic"):
        decode(b"XXXX" + frame[4:])


def test_array_size_mismatch_is_rejected():
    msg = loads_message(_loads(), Stations([0], [0.0]), 1)
    frame = bytearray(encode(msg, 0))
    # announce a bigger array than the payload holds, keeping the frame lengths consistent
    dlen = struct.unpack_from("<I", frame, 8)[0]
    head = bytes(frame[48:48 + dlen])
    assert b'["f_W","f8",[2,3,3]]' in head
    head = head.replace(b'"f_W","f8",[2,3,3]', b'"f_W","f8",[2,3,4]')
    assert len(head) == dlen
    frame[48:48 + dlen] = head
    with pytest.raises(ProtocolError, match="f_W"):
        decode(bytes(frame))


def test_wrong_shapes_and_nan_are_rejected():
    msg = loads_message(_loads(), Stations([0], [0.0]), 1)
    arrays = dict(msg.arrays)
    arrays["f_W"] = arrays["f_W"][:, :2]
    with pytest.raises(ProtocolError, match="f_W"):
        parse_loads(decode(encode(Message(Kind.LOADS, msg.t, 1, 0, {}, arrays), 0)))
    arrays = dict(msg.arrays)
    arrays["f_W"] = arrays["f_W"].copy()
    arrays["f_W"][0, 0, 0] = np.nan
    with pytest.raises(ProtocolError, match="NaN"):
        parse_loads(decode(encode(Message(Kind.LOADS, msg.t, 1, 0, {}, arrays), 0)))
    with pytest.raises(ProtocolError, match="expected a LOADS"):
        parse_loads(decode(encode(Message(Kind.STOP), 0)))


def test_sequence_gaps_and_repeats_are_rejected():
    chk = SequenceChecker("track")
    frames = [encode(Message(Kind.STOP), i) for i in range(4)]
    chk.check(decode(frames[0]))
    with pytest.raises(ProtocolError, match="gap"):
        chk.check(decode(frames[2]))
    chk2 = SequenceChecker()
    chk2.check(decode(frames[0]))
    chk2.check(decode(frames[1]))
    with pytest.raises(ProtocolError, match="repeated"):
        chk2.check(decode(frames[1]))


def test_handshake_names_each_disagreement():
    h = scenario_hash({"track": {"length": 100.0}})
    v = hello("vehicle", h, {"scheme": "jacobi", "macro_step": 1e-3})
    check_hello(v, decode(encode(hello("track", h, {"scheme": "jacobi", "macro_step": 1e-3}), 0)))
    bad = hello("track", scenario_hash({"track": {"length": 101.0}}), {"scheme": "implicit", "macro_step": 1e-3},
                units={"length": "mm", "time": "s", "force": "N", "angle": "rad", "mass": "kg"})
    with pytest.raises(HandshakeError) as exc:
        check_hello(v, bad)
    text = str(exc.value)
    assert "scenario_hash" in text and "units" in text and "setup.scheme" in text and "macro_step" not in text
    with pytest.raises(HandshakeError, match="both sides"):
        check_hello(v, hello("vehicle", h, {"scheme": "jacobi", "macro_step": 1e-3}))


def test_scenario_hash_is_canonical():
    assert scenario_hash({"a": 1, "b": [1.0, 2.0]}) == scenario_hash({"b": [1.0, 2.0], "a": 1})
    assert scenario_hash({"a": 1}) != scenario_hash({"a": 2})


def test_version_2_log_messages_still_read():
    """/cosim/loads messages of a version-2 log (16 points: tread, flange of every wheel, no patch field) read
    into ContactLoads with the patch of each point = its order on the wheel (tread 0, flange 1)."""
    from cosim.logread import loads_from_messages

    side = np.tile([0, 0, 1, 1], 4)
    wheel = np.repeat(np.arange(4) * 2, 4) + side
    msgs = [{"t": t, "step": 0, "iter": 0, "side": side.tolist(), "wheel": wheel.tolist(),
             "s_rail": [1.0] * 16, "p_contact_W": [[0.0, 0.0, 0.0]] * 16, "f_W": [[0.0, 0.0, -5e4]] * 16,
             "active": [True, False] * 8} for t in (0.0, 1e-3)]
    L = loads_from_messages(msgs)
    assert L.n == 16 and L.m == 2
    np.testing.assert_array_equal(L.patch, np.tile([0, 1], 8))
    msgs3 = [{**m, "patch": [2, 0] * 8} for m in msgs]
    np.testing.assert_array_equal(loads_from_messages(msgs3).patch, [2, 0] * 8)
