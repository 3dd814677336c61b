"""zenoh transport between two OS processes: bitwise equality with the in-process run, loss of the peer noticed
within a second, the handshake failing on a different scenario, and a two-host run in two network namespaces."""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.errors import HandshakeError, PeerLostError
from cosim.runner import free_port, run_inprocess, run_two_process
from cosim.schemes import CouplingSettings
from cosim.toy import ToyParams, ToyTrack, ToyVehicle
from cosim.transport_zenoh import ZenohSettings, ZenohTransport, zenoh_config

P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi", "implicit"])
def test_zenoh_two_process_run_is_bitwise_equal_to_inprocess(scheme, tmp_path):
    s = CouplingSettings(scheme=scheme, macro_step=2e-4, duration=4e-3, tol=1e-9)
    v1 = ToyVehicle(P)
    r1 = run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", P, s, tmp_path,
                         ZenohSettings(port=free_port()), keep_states=True, vehicle=v1)
    v2, t2 = ToyVehicle(P), ToyTrack(P)
    r2 = run_inprocess(v2, t2, s, keep_states=True)
    assert r1.steps == r2.steps == 20 and r1.iterations == r2.iterations
    assert (v1.z, v1.v) == (v2.z, v2.v)
    for a, b in zip(r1.rail_states, r2.rail_states):
        assert a.u_W.tobytes() == b.u_W.tobytes() and a.du_W.tobytes() == b.du_W.tobytes()
    assert "done after 20 macro steps" in (tmp_path / "track.log").read_text()


def test_killed_track_process_stops_the_vehicle_within_a_second(tmp_path):
    p = replace(P, track_delay=0.01)
    s = CouplingSettings(macro_step=1e-4, duration=10.0, timeout=30.0)
    pid_file = tmp_path / "track.pid"
    killed_at = []

    from cosim.log import CosimRecorder, LogWriter
    from cosim.logread import read_log

    going = threading.Event()

    class Recorder(CosimRecorder):
        def record_step(self, **kw):
            super().record_step(**kw)
            if kw["step"] >= 20:
                going.set()

    def killer():
        going.wait(120)  # let the run get going (its start-up takes seconds on a loaded machine)
        killed_at.append(time.monotonic())
        os.kill(int(pid_file.read_text()), signal.SIGKILL)

    th = threading.Thread(target=killer)
    th.start()

    with pytest.raises(PeerLostError) as exc:
        with LogWriter(tmp_path / "run.mcap", {"toy": True}) as w:
            run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", p, s, tmp_path,
                            ZenohSettings(port=free_port()), pid_file=pid_file, recorder=Recorder(w))
    noticed = time.monotonic()
    th.join()
    log = read_log(tmp_path / "run.mcap", strict=True)  # the vehicle's log of the run up to the loss is complete
    assert len(log.topic("/cosim/rail_state")) > 10
    assert noticed - killed_at[0] < 1.0
    text = str(exc.value)
    assert "liveliness" in text and "exit code -9" in text and "track.log" in text


def test_two_process_handshake_fails_on_different_scenarios(tmp_path):
    from cosim.auth import SECRET_ENV, new_secret
    from cosim.participant import write_spec
    from cosim.protocol import scenario_hash
    from cosim.schemes import drive_vehicle
    from cosim.transport import Channel

    s = CouplingSettings(macro_step=1e-4, duration=1e-3, connect_timeout=20.0)
    zs = ZenohSettings(port=free_port())
    key = new_secret()
    # the track side reads a different scenario
    spec = write_spec(tmp_path / "track.json", "track", "cosim.toy:make_track", replace(P, m1=501.0), s, zs, "hs")
    child = subprocess.Popen([sys.executable, "-m", "cosim.participant", str(spec)], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=dict(os.environ, **{SECRET_ENV: key.hex()}))
    transport = ZenohTransport("vehicle", zs, "hs", secret=key)
    try:
        with pytest.raises(HandshakeError, match="scenario_hash"):
            drive_vehicle(ToyVehicle(P), Channel(transport, 20.0), s, scenario_hash(P))
    finally:
        transport.close()
    out = child.communicate(timeout=30)[0]
    assert child.returncode == 1 and "HandshakeError" in out and "scenario_hash" in out


def test_default_endpoints_are_loopback_only():
    from railcore.strict import ConfigError

    with pytest.raises(ConfigError, match="port"):
        ZenohSettings().endpoints("track")  # automatic port: only for runs that start both sides
    zs = ZenohSettings(port=7447)
    for role in ("vehicle", "track"):
        listen, connect, mode = zs.endpoints(role)
        assert mode == "peer" and all("127.0.0.1" in e for e in listen + connect)
    assert zs.endpoints("vehicle")[0] == []  # the vehicle listens on nothing
    conf = zenoh_config(zs, "track").get_json("scouting/multicast/enabled")
    assert conf == "false"
    assert ZenohSettings(router="tcp/127.0.0.1:7447").endpoints("track") == ([], ["tcp/127.0.0.1:7447"], "client")


def test_peer_that_never_comes_times_out_clearly():
    from cosim.errors import CosimTimeout

    t = ZenohTransport("vehicle", ZenohSettings(port=free_port()), "lonely", secret=b"k" * 32)
    try:
        with pytest.raises(CosimTimeout, match="did not appear"):
            t.wait_peer(0.5)
    finally:
        t.close()


NS = ("rcsimA", "rcsimB")
ADDR = ("192.168.213.1", "192.168.213.2")


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], check=check, capture_output=True, text=True)


@pytest.fixture
def netns_pair():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 to create network namespaces")
    for ns in NS:
        _ip("netns", "del", ns, check=False)
    try:
        for ns in NS:
            _ip("netns", "add", ns)
        _ip("link", "add", "rcvethA", "type", "veth", "peer", "name", "rcvethB")
        for ns, dev, addr in zip(NS, ("rcvethA", "rcvethB"), ADDR):
            _ip("link", "set", dev, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
    except subprocess.CalledProcessError as exc:
        for ns in NS:
            _ip("netns", "del", ns, check=False)
        pytest.skip(f"cannot create network namespaces here: {exc.stderr.strip()}")
    yield
    for ns in NS:
        _ip("netns", "del", ns, check=False)


def test_two_hosts_in_network_namespaces(netns_pair, tmp_path):
    from cosim.auth import write_secret_file
    from cosim.participant import write_spec

    s = CouplingSettings(scheme="gauss-seidel", macro_step=2e-4, duration=4e-3, connect_timeout=30.0)
    port = 17000 + os.getpid() % 1000
    from cosim_testcerts import make_certificates, make_peer_certificate

    # zenoh's TLS transport with client certificates (mTLS) between the two hosts (cosim/README.md, "Two hosts"),
    # and zenoh's access control: only the certificate common name "railcosim" may exchange messages
    certs = make_certificates(tmp_path, ip=ADDR[0])
    bad = make_peer_certificate(tmp_path, "intruder", "intruder", ip=ADDR[1])
    ep = (f"tls/{ADDR[0]}:{port}",)
    zs = ZenohSettings(track_listen=ep, vehicle_connect=ep, tls_allowed_common_names=("railcosim",), **certs)
    # a third process on the vehicle's host with a valid certificate of the same CA under another name: it
    # connects to the track, listens to everything and publishes garbage on the key the track receives frames on
    intruder_py = (
        "import json, os, time, zenoh\n"
        "from dataclasses import replace\n"
        "from cosim.transport_zenoh import ZenohSettings, zenoh_config\n"
        f"zs = replace(ZenohSettings(track_listen={ep!r}, vehicle_connect={ep!r}, **{certs!r}), **{bad!r})\n"
        "z = zenoh.open(zenoh_config(zs, 'vehicle'))\n"
        "seen = []\n"
        "sub = z.declare_subscriber('railcosim/**', lambda smp: seen.append(bytes(smp.payload.to_bytes())))\n"
        "t_end = time.monotonic() + 60.0\n"
        "while time.monotonic() < t_end and not list(z.info.peers_zid()):\n"
        "    time.sleep(0.05)\n"
        "connected = bool(list(z.info.peers_zid()))\n"
        "print('connected' if connected else 'not connected', flush=True)\n"
        "sent, t_end = 0, time.monotonic() + 60.0\n"
        f"result = {str(tmp_path / 'vehicle.npz')!r}\n"
        "before = not os.path.exists(result)\n"
        "while connected and time.monotonic() < t_end and not os.path.exists(result):\n"
        "    z.put('railcosim/netns/vehicle/msg', b'garbage' * 40)\n"
        "    sent += 1\n"
        "    time.sleep(0.01)\n"
        "during_run = before and os.path.exists(result)\n"
        "theirs = [b for b in seen if b'garbage' not in b]\n"
        "print(json.dumps({'connected': connected, 'sent': sent, 'seen': len(theirs), 'during_run': during_run}))\n"
        "sub.undeclare(); z.close()\n")
    write_secret_file(tmp_path / "secret")  # one per run, copied to the other host (here: the same file)
    specs = [write_spec(tmp_path / "track.json", "track", "cosim.toy:make_track", P, s, zs, "netns",
                        secret_file=tmp_path / "secret"),
             write_spec(tmp_path / "vehicle.json", "vehicle", "cosim.toy:make_vehicle", P, s, zs, "netns",
                        result=tmp_path / "vehicle.npz", secret_file=tmp_path / "secret")]
    env = {k: v for k, v in os.environ.items() if k != "RAILCOSIM_COSIM_SECRET"}

    def start(ns, spec):
        return subprocess.Popen(["ip", "netns", "exec", ns, sys.executable, "-m", "cosim.participant", str(spec)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=Path.cwd(), env=env)

    # the track first, then the intruder (connected before the run starts: it sees the whole run), then the car
    procs = [start(NS[0], specs[0])]
    intruder = subprocess.Popen(["ip", "netns", "exec", NS[1], sys.executable, "-c", intruder_py],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=Path.cwd())
    first = intruder.stdout.readline().strip()
    procs.append(start(NS[1], specs[1]))
    outs = [p.communicate(timeout=120)[0] for p in procs]
    iout = first + "\n" + intruder.communicate(timeout=90)[0]
    assert first == "connected", iout
    assert [p.returncode for p in procs] == [0, 0], outs
    got = np.load(tmp_path / "vehicle.npz")
    v, t = ToyVehicle(P), ToyTrack(P)
    ref = run_inprocess(v, t, s, keep_states=True)
    assert got["obs.z1"].tobytes() == np.array([v.z]).tobytes()
    assert got["rail_u_W"].tobytes() == np.stack([r.u_W for r in ref.rail_states]).tobytes()
    # the intruder connected (its certificate is valid) and published all along, but the access control dropped
    # everything both ways: it saw no message of the run, and the track never had a frame to reject (without
    # the access control it drops them by their MAC and says so: "dropped unauthenticated messages", as
    # tests/test_cosim_trust.py shows on loopback)
    rep = json.loads(iout.strip().splitlines()[-1])
    # it published from before the car started until the car had written its result: every frame of the run
    # was exchanged while garbage arrived (how many puts that is depends on the machine's speed: 79 on the CI's)
    assert intruder.returncode == 0 and rep["connected"] and rep["sent"] >= 5 and rep["during_run"], iout
    assert rep["seen"] == 0, rep  # not one message of the run (its own puts aside)
    assert "dropped unauthenticated" not in outs[0], outs[0]


def test_run_through_an_optional_zenoh_router(tmp_path):
    import json

    import zenoh

    port = free_port()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    router = zenoh.open(conf)  # stands in for zenohd
    try:
        s = CouplingSettings(scheme="gauss-seidel", macro_step=2e-4, duration=2e-3)
        v = ToyVehicle(P)
        r = run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", P, s, tmp_path,
                            ZenohSettings(router=f"tcp/127.0.0.1:{port}"), keep_states=True, vehicle=v)
    finally:
        router.close()
    v2, t2 = ToyVehicle(P), ToyTrack(P)
    run_inprocess(v2, t2, s, keep_states=True)
    assert r.steps == 10 and (v.z, v.v) == (v2.z, v2.v)


def test_replay_paces_messages_by_simulated_time(tmp_path):
    from cosim.log import CosimRecorder, LogWriter
    from cosim.tools import ReplayCollector, replay

    with LogWriter(tmp_path / "toy.mcap", {"toy": 1}) as w:
        run_inprocess(ToyVehicle(P), ToyTrack(P), CouplingSettings(macro_step=2e-4, duration=4e-3),
                      recorder=CosimRecorder(w))
    zs = ZenohSettings(port=free_port())
    coll = ReplayCollector(["/cosim/rail_state"], zs, "pace")
    try:
        t0 = time.monotonic()
        n = replay(tmp_path / "toy.mcap", rate=0.01, topics=["/cosim/rail_state"], settings=zs, session="pace")
        wall = time.monotonic() - t0
        msgs = coll.wait(10)["/cosim/rail_state"]
    finally:
        coll.close()
    assert n == len(msgs) == 20
    span = msgs[-1]["t"] - msgs[0]["t"]  # 3.8 ms simulated at 1/100 of real time = 0.38 s of wall time
    # lower bound: paced, never faster than the rate; upper: no stall (the zenoh session's open/close is in the
    # wall time and took up to ~3 s on the shared 2-core machine under load, so the slack is generous)
    assert span / 0.01 * 0.95 < wall < span / 0.01 + 6.0
    assert [m["step"] for m in msgs] == list(range(1, 21))


def _pair(session):
    zs = ZenohSettings(port=free_port())
    key = b"pair-secret-0123456789abcdef0123"
    track = ZenohTransport("track", zs, session, secret=key)
    vehicle = ZenohTransport("vehicle", zs, session, secret=key)
    vehicle.wait_peer(20.0)
    track.wait_peer(20.0)
    return vehicle, track


def test_recv_times_out_and_a_late_frame_still_arrives():
    """zenoh's channel recv has no timeout: the watchdog's tick must end the wait, and a stale tick must not end
    the next wait early nor swallow a frame."""
    from cosim.errors import CosimTimeout
    from cosim.transport_zenoh import TIMEOUT_RESOLUTION

    vehicle, track = _pair("timeouts")
    try:
        t0 = time.monotonic()
        with pytest.raises(CosimTimeout, match="no message from the track within 0.3 s"):
            vehicle.recv(0.3)
        waited = time.monotonic() - t0
        assert 0.3 <= waited < 0.3 + TIMEOUT_RESOLUTION + 0.5
        time.sleep(3 * TIMEOUT_RESOLUTION)  # let stale ticks pile up, if the watchdog sent any after the timeout
        track.send(b"frame-1")
        assert vehicle.recv(5.0) == b"frame-1"
        threading.Timer(0.2, track.send, args=(b"frame-2",)).start()
        assert vehicle.recv(5.0) == b"frame-2"  # a blocking wait woken by the frame itself
    finally:
        vehicle.close(0)
        track.close(0)


def test_frames_sent_before_the_peer_left_arrive_before_the_loss():
    vehicle, track = _pair("loss-order")
    try:
        for i in range(3):
            track.send(b"frame-%d" % i)
        track.close()  # drops its liveliness token after the linger
        assert [vehicle.recv(5.0) for _ in range(3)] == [b"frame-0", b"frame-1", b"frame-2"]
        t0 = time.monotonic()
        with pytest.raises(PeerLostError, match="liveliness"):
            vehicle.recv(10.0)
        assert time.monotonic() - t0 < 1.0
        with pytest.raises(PeerLostError):  # and so does every later call, at once
            vehicle.recv(10.0)
        with pytest.raises(PeerLostError):
            vehicle.send(b"x")
    finally:
        vehicle.close(0)
        track.close(0)
