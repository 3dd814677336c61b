"""zenoh transport tuning ([cosim.zenoh] lowlatency, shared_memory): the config each session gets, frames of any
size through the low-latency transport (which does not fragment: ZenohTransport splits and joins them), a peer
without it still exchanging correctly, and a two-process coupled run with each setting bitwise equal to in-process."""

import json
import threading

import pytest

from cosim.errors import CosimTimeout, PeerLostError
from cosim.runner import free_port, run_inprocess, run_two_process
from cosim.schemes import CouplingSettings
from cosim.toy import ToyParams, ToyTrack, ToyVehicle
from cosim.transport_zenoh import FRAME_CHUNK, ZenohTransport
from cosim.zenoh_settings import ZenohSettings, zenoh_config
from railcore.strict import ConfigError, from_mapping

P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)
# around the chunk boundaries, and well above the ~49 kB the low-latency transport silently drops when unsplit
SIZES = [0, 1, FRAME_CHUNK - 1, FRAME_CHUNK, FRAME_CHUNK + 1, 2 * FRAME_CHUNK, 60_000, 200_001, 1_000_000]


def _get(conf, key):
    return json.loads(conf.get_json(key))


def test_config_of_the_exchange_session_has_lowlatency_without_qos_and_no_shared_memory():
    zs = ZenohSettings(port=7447)
    assert (zs.lowlatency, zs.shared_memory) == (True, False)  # the defaults
    for role in ("track", "vehicle"):
        conf = zenoh_config(zs, role, exchange=True)
        assert _get(conf, "transport/unicast/lowlatency") is True
        assert _get(conf, "transport/unicast/qos/enabled") is False  # zenoh refuses lowlatency with QoS
        assert _get(conf, "transport/shared_memory/enabled") is False
    tools = zenoh_config(zs, "track")  # replay publishes whole log messages: keeps the fragmenting transport
    assert _get(tools, "transport/unicast/lowlatency") is False and _get(tools, "transport/unicast/qos/enabled")
    off = zenoh_config(ZenohSettings(port=7447, lowlatency=False, shared_memory=True), "vehicle", exchange=True)
    assert _get(off, "transport/unicast/lowlatency") is False and _get(off, "transport/unicast/qos/enabled")
    assert _get(off, "transport/shared_memory/enabled") is True


def test_settings_are_strict():
    assert from_mapping(ZenohSettings, {"lowlatency": False}, "cosim.zenoh").lowlatency is False
    with pytest.raises(ConfigError, match="cosim.zenoh.lowlatency must be true or false"):
        from_mapping(ZenohSettings, {"lowlatency": "yes"}, "cosim.zenoh")
    with pytest.raises(ConfigError, match="cosim.zenoh.shared_memory must be true or false"):
        from_mapping(ZenohSettings, {"shared_memory": 1}, "cosim.zenoh")
    with pytest.raises(ConfigError, match="unknown key cosim.zenoh.low_latency"):
        from_mapping(ZenohSettings, {"low_latency": True}, "cosim.zenoh")


def _pair(session, track_kw, vehicle_kw):
    port = free_port()
    key = b"lowlatency-test-secret-012345678"
    track = ZenohTransport("track", ZenohSettings(port=port, **track_kw), session, secret=key)
    vehicle = ZenohTransport("vehicle", ZenohSettings(port=port, **vehicle_kw), session, secret=key)
    vehicle.wait_peer(20.0)
    track.wait_peer(20.0)
    return vehicle, track


def _frame(size, salt):
    return bytes((i * 7 + salt) % 251 for i in range(min(size, 251))) * (size // 251) + bytes(size % 251)


def _exchange_all_sizes(vehicle, track):
    for salt, size in enumerate(SIZES):
        frame = _frame(size, salt)
        vehicle.send(frame)
        assert track.recv(10.0) == frame, size
        track.send(frame[::-1])
        assert vehicle.recv(10.0) == frame[::-1], size
    burst = [_frame(s, 3) for s in (100, 150_000, 5, 70_000)]  # several frames in flight stay whole and in order
    for f in burst:
        track.send(f)
    assert [vehicle.recv(10.0) for _ in burst] == burst


@pytest.mark.parametrize("shared_memory", [False, True])
def test_frames_of_any_size_pass_the_lowlatency_transport(shared_memory):
    vehicle, track = _pair(f"ll-sizes-{shared_memory}", {"shared_memory": shared_memory},
                           {"shared_memory": shared_memory})
    try:
        _exchange_all_sizes(vehicle, track)
        if not shared_memory:
            # the setting took effect and the split is needed: the low-latency transport of eclipse-zenoh 1.10.2
            # loses an unsplit 100 kB message and drops the link (the liveliness token goes with it); if a zenoh
            # upgrade fragments, this fails and the split can go. (session.info.transports() would show
            # is_qos False, but it panics from Python with lowlatency.)
            track._pub.put(bytes(100_000))
            with pytest.raises((CosimTimeout, PeerLostError)):
                vehicle.recv(1.0)
    finally:
        vehicle.close(0)
        track.close(0)


@pytest.mark.parametrize("track_ll", [True, False])
def test_a_peer_without_lowlatency_still_exchanges_every_frame(track_ll):
    """zenoh negotiates its default transport when one end lacks lowlatency (the sessions connect, no error);
    the chunks of a split frame are then ordinary messages and are joined all the same."""
    vehicle, track = _pair(f"ll-mismatch-{track_ll}", {"lowlatency": track_ll}, {"lowlatency": not track_ll})
    try:
        _exchange_all_sizes(vehicle, track)
    finally:
        vehicle.close(0)
        track.close(0)


def test_a_split_frame_survives_a_recv_timeout_between_its_chunks():
    vehicle, track = _pair("ll-partial", {}, {})
    try:
        frame = _frame(3 * FRAME_CHUNK + 10, 1)
        for i in range(0, 3 * FRAME_CHUNK, FRAME_CHUNK):  # all chunks but the last, as send() does
            chunk = frame[i:i + FRAME_CHUNK]
            track._pub.put(chunk, attachment=track._auth.tag(chunk, more=True))
        with pytest.raises(CosimTimeout, match="no message from the track within 0.3 s"):
            vehicle.recv(0.3)
        tail = frame[3 * FRAME_CHUNK:]
        threading.Timer(0.1, track._pub.put, args=(tail,), kwargs={"attachment": track._auth.tag(tail)}).start()
        assert vehicle.recv(5.0) == frame
        track.send(b"next")
        assert vehicle.recv(5.0) == b"next"
    finally:
        vehicle.close(0)
        track.close(0)


@pytest.mark.parametrize("lowlatency", [True, False])
def test_two_process_run_with_each_transport_is_bitwise_equal_to_inprocess(lowlatency, tmp_path):
    s = CouplingSettings(scheme="gauss-seidel", macro_step=2e-4, duration=2e-3)
    v1 = ToyVehicle(P)
    r1 = run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", P, s, tmp_path,
                         ZenohSettings(port=free_port(), lowlatency=lowlatency), keep_states=True, vehicle=v1)
    v2, t2 = ToyVehicle(P), ToyTrack(P)
    r2 = run_inprocess(v2, t2, s, keep_states=True)
    assert r1.steps == r2.steps == 10 and (v1.z, v1.v) == (v2.z, v2.v)
    for a, b in zip(r1.rail_states, r2.rail_states):
        assert a.u_W.tobytes() == b.u_W.tobytes() and a.du_W.tobytes() == b.du_W.tobytes()
