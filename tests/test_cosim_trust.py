"""Issue 15: no code from data files, an authenticated exchange, outputs that never follow links.

The attacks are real: a participant spec naming an arbitrary function, a hand-made pickle that would run code when
loaded, and a third zenoh session that joins a live two-process run and injects a forged LOADS frame with the next
sequence number, replays genuine messages, fakes the peer-lost attachment and the peer's liveliness token, and
sends garbage. The oracle of "nothing was acted on" is the in-process run of the same toy problem: the attacked run
must give bit-identical rail states.
"""

import json
import os
import pickle
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from cosim_testcerts import make_certificates, make_peer_certificate

from cosim.auth import SECRET_ENV, MessageAuth, new_secret, read_secret_file, write_secret_file
from cosim.participant import read_spec, scenario_from_data, scenario_to_data, spec_data, write_spec
from cosim.protocol import Kind, Message, encode, loads_message, scenario_hash
from cosim.runner import free_port, run_inprocess, run_two_process
from cosim.schemes import CouplingSettings
from cosim.signals import ContactLoads, Stations
from cosim.toy import ToyParams, ToyTrack, ToyVehicle
from cosim.transport_zenoh import ZenohSettings
from railcore.strict import ConfigError

ROOT = Path(__file__).resolve().parents[1]
P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)


def _run_participant(spec_path, env_extra=None, stdin=None):
    env = {k: v for k, v in os.environ.items() if k != SECRET_ENV}
    env.update(env_extra or {})
    env["PYTHONPATH"] = str(ROOT)
    return subprocess.run([sys.executable, "-m", "cosim.participant", str(spec_path)], capture_output=True,
                          text=True, env=env, timeout=120, input=stdin, cwd=ROOT)


class _Boom:
    """Unpickling this writes a marker file: proof that loading a pickle ran code."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "pwned"))


def test_spec_naming_an_arbitrary_function_is_refused_and_runs_nothing(tmp_path):
    marker = tmp_path / "marker"
    spec = spec_data("track", "cosim.toy:make_track", P, CouplingSettings(), ZenohSettings(port=7447), "s1")
    for factory in ("os:system", "pathlib:Path.write_text", "cosim.toy:ToyTrack"):
        bad = dict(spec, factory=factory)
        (tmp_path / "spec.json").write_text(json.dumps(bad))
        r = _run_participant(tmp_path / "spec.json", {SECRET_ENV: new_secret().hex()})
        assert r.returncode == 2, r.stderr
        assert f"factory {factory!r} is not one of the registered participant factories" in r.stderr
        assert "Traceback" not in r.stderr
    assert not marker.exists() and sorted(os.listdir(tmp_path)) == ["spec.json"]  # nothing written
    with pytest.raises(ConfigError, match="builds a track, but role = 'vehicle'"):
        read_spec(dict(spec, role="vehicle"))


def test_a_hand_made_pickle_named_by_the_spec_is_never_loaded(tmp_path):
    marker = tmp_path / "marker"
    evil = tmp_path / "scenario.pickle"
    evil.write_bytes(pickle.dumps(_Boom(marker)))
    pickle.loads(evil.read_bytes())  # the payload works: unpickling it writes the marker
    assert marker.read_text() == "pwned"
    marker.unlink()
    spec = spec_data("track", "cosim.toy:make_track", P, CouplingSettings(), ZenohSettings(port=7447), "s2")
    spec["scenario"] = str(evil)  # the old format: a path to a pickle
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    r = _run_participant(tmp_path / "spec.json", {SECRET_ENV: new_secret().hex()})
    assert r.returncode == 2
    assert "spec.scenario must be a JSON object" in r.stderr and "Traceback" not in r.stderr
    assert not marker.exists()
    # ... and the runner itself writes neither a pickle nor a spec that could be swapped
    s = CouplingSettings(macro_step=2e-4, duration=2e-3)
    run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", P, s, tmp_path / "run",
                    ZenohSettings(port=free_port()))
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["track.log"]


def test_swapped_spec_fields_are_errors_naming_the_field(tmp_path):
    spec = spec_data("track", "cosim.toy:make_track", P, CouplingSettings(), ZenohSettings(port=7447), "s3")
    cases = [
        (dict(spec, extra=1), "unknown keys ['extra']"),
        (dict(spec, scenario={"type": "toy", "params": {"m1": "__import__('os')"}}),
         "spec.scenario.params.m1 must be a number"),
        (dict(spec, factory="cosim.adapters:make_track",
              scenario={"type": "real", "doc": {}, "base_dir": "/", "cosim": {}, "hook": "x"}),
         "a real scenario has exactly the keys"),
        (dict(spec, scenario={"type": "real", "doc": {}, "base_dir": "/", "cosim": {}}),
         "spec.scenario.type = 'real', but the factory needs a 'toy' scenario"),
        (dict(spec, settings={"scheme": "exec"}), "cosim.coupling.scheme = 'exec' is not one of"),
        (dict(spec, session="../../x"), "spec.session = '../../x'"),
        (dict(spec, version=0), "not a railcosim participant spec of version 1"),
    ]
    for bad, message in cases:
        with pytest.raises(ConfigError) as exc:
            read_spec(bad)
        assert message in str(exc.value)
    (tmp_path / "spec.json").write_text("{not json")
    r = _run_participant(tmp_path / "spec.json", {SECRET_ENV: new_secret().hex()})
    assert r.returncode == 2 and "not valid JSON" in r.stderr and "Traceback" not in r.stderr
    # a spec naming output files (pid, result) that is refused writes none of them
    bad = dict(spec, factory="os:system", pid_file=str(tmp_path / "pid"), result=str(tmp_path / "result.npz"))
    (tmp_path / "spec.json").write_text(json.dumps(bad))
    r = _run_participant(tmp_path / "spec.json", {SECRET_ENV: new_secret().hex()})
    assert r.returncode == 2 and "is not one of the registered participant factories" in r.stderr
    assert sorted(os.listdir(tmp_path)) == ["spec.json"]


def test_real_scenario_crosses_as_plain_data_with_the_same_hash():
    from cosim.adapters import case_from_scenario

    case = case_from_scenario(ROOT / "scenarios" / "suburban-short.toml")
    case = replace(case, cosim=replace(case.cosim, duration=0.25,
                                       coupling=replace(case.cosim.coupling, duration=0.25)))
    data = json.loads(json.dumps(scenario_to_data(case), allow_nan=False))
    back = scenario_from_data(data, "real")
    assert back == case and scenario_hash(back) == scenario_hash(case)
    assert scenario_from_data(json.loads(json.dumps(scenario_to_data(P))), "toy") == P


def test_participant_without_a_secret_or_with_an_exposed_secret_file_refuses(tmp_path):
    spec = write_spec(tmp_path / "spec.json", "track", "cosim.toy:make_track", P, CouplingSettings(),
                      ZenohSettings(port=7447), "s4")
    r = _run_participant(spec)
    assert r.returncode == 2 and "no co-simulation secret" in r.stderr
    key_file = tmp_path / "secret"
    key = write_secret_file(key_file)
    assert (key_file.stat().st_mode & 0o777) == 0o600 and read_secret_file(key_file) == key
    os.chmod(key_file, 0o644)
    with pytest.raises(ConfigError, match="mode 0644; other users could read it"):
        read_secret_file(key_file)
    link = tmp_path / "link"
    os.chmod(key_file, 0o600)
    link.symlink_to(key_file)
    with pytest.raises(ConfigError, match="symbolic links are refused"):
        read_secret_file(link)


def test_message_auth_rejects_forgery_reflection_and_replay():
    key = new_secret()
    veh, trk = MessageAuth(key, "s", "vehicle", "track"), MessageAuth(key, "s", "track", "vehicle")
    frame = b"RCSM" + bytes(100)
    tag = veh.tag(frame)
    assert trk.check(frame, tag) == (True, False, "")
    assert trk.check(frame, tag)[2] == "replayed"
    tag2 = veh.tag(frame[:-1] + b"\x01")
    assert trk.check(frame, tag2)[2] == "bad-mac"  # the bytes changed
    assert veh.check(frame, trk.tag(frame))[0] is True
    assert veh.check(frame, veh.tag(frame))[2] == "bad-mac"  # our own message reflected back
    other = MessageAuth(new_secret(), "s", "vehicle", "track")
    assert trk.check(frame, other.tag(frame))[2] == "bad-mac"  # another secret
    assert trk.check(frame, None)[2] == "unauthenticated"
    assert trk.check(frame, b"railcosim:peer-lost")[2] == "unauthenticated"


class _Attacker:
    """A third zenoh session that joins a live run (it learns the port and session the way a local process can:
    from the port list and by subscribing to everything) and attacks both participants until stopped."""

    def __init__(self, ports: tuple[int, ...], session: str):
        import zenoh

        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in ports]))
        self.z = zenoh.open(conf)
        self.prefix = f"railcosim/{session}"
        self.captured: list[tuple[str, bytes, bytes | None]] = []
        self.sent = {"forged": 0, "garbage": 0, "lost": 0, "replay": 0, "liveliness": 0}
        self.live = threading.Event()
        self.stop = threading.Event()

        def capture(sample):
            att = sample.attachment
            self.captured.append((str(sample.key_expr), sample.payload.to_bytes(),
                                  None if att is None else att.to_bytes()))
            self.live.set()

        self.sub = self.z.declare_subscriber(f"{self.prefix}/*/msg", capture)
        self.thread = threading.Thread(target=self.attack, daemon=True)
        self.thread.start()

    def forged_loads(self, seq: int) -> bytes:
        ld = ContactLoads(np.array([1e-4]), np.array([0]), np.array([0]), np.array([[0.0]]),
                          np.zeros((1, 1, 3)), np.array([[[0.0, 0.0, -1e7]]]), np.ones((1, 1), bool))
        return encode(loads_message(ld, Stations(np.array([0]), np.array([0.0])), step=1 + seq // 2), seq)

    def attack(self) -> None:
        if not self.live.wait(120):
            return
        to_track, to_vehicle = f"{self.prefix}/vehicle/msg", f"{self.prefix}/track/msg"
        k = 0
        while not self.stop.is_set():
            k += 1
            for seq in range(k, k + 4):  # a forged, well-formed LOADS with the next few sequence numbers
                self.z.put(to_track, self.forged_loads(seq))
                self.z.put(to_track, self.forged_loads(seq), attachment=bytes(41))  # a tag of the right size
                self.sent["forged"] += 2
            self.z.put(to_track, os.urandom(300))
            self.z.put(to_vehicle, os.urandom(300), attachment=os.urandom(41))
            self.z.put(to_vehicle, encode(Message(Kind.STOP, meta={"reason": "forged"}), k))
            self.z.put(to_vehicle, encode(Message(Kind.ERROR, meta={"error": "forged"}), k))
            self.sent["garbage"] += 4
            for key in (to_track, to_vehicle):
                self.z.put(key, b"", attachment=b"railcosim:peer-lost")
                self.z.put(key, b"", attachment=b"railcosim:timeout-tick")
                self.z.put(key, b"x", attachment=b"railcosim:more")
                self.sent["lost"] += 3
            for key, payload, att in list(self.captured[-4:]):  # genuine messages, replayed
                self.z.put(key, payload, attachment=att)
                self.sent["replay"] += 1
            if k % 5 == 1:  # a fake liveliness token of each role, declared and dropped
                toks = [self.z.liveliness().declare_token(f"{self.prefix}/alive/{r}") for r in ("track", "vehicle")]
                time.sleep(0.02)
                for t in toks:
                    t.undeclare()
                self.sent["liveliness"] += 2
            time.sleep(0.01)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(10)
        self.sub.undeclare()
        self.z.close()


def test_third_session_cannot_forge_spoof_or_stop_a_live_run(tmp_path):
    p = replace(P, track_delay=0.01)
    s = CouplingSettings(scheme="implicit", macro_step=2e-4, duration=0.008, tol=1e-9, timeout=60.0)
    port, port_v, session = free_port(), free_port(), "attacked"
    # the vehicle listens too (by default it only connects to the track), so that the attacker reaches both sides
    zs = ZenohSettings(port=port, vehicle_listen=(f"tcp/127.0.0.1:{port_v}",))
    attacker = _Attacker((port, port_v), session)
    try:
        v1 = ToyVehicle(p)
        r1 = run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", p, s, tmp_path, zs, session=session,
                             keep_states=True, vehicle=v1)
    finally:
        attacker.close()
    v2, t2 = ToyVehicle(p), ToyTrack(p)
    r2 = run_inprocess(v2, t2, s, keep_states=True)
    assert r1.steps == r2.steps == 40 and r1.iterations == r2.iterations
    for a, b in zip(r1.rail_states, r2.rail_states):  # the forged loads were never integrated
        assert a.u_W.tobytes() == b.u_W.tobytes() and a.du_W.tobytes() == b.du_W.tobytes()
    assert (v1.z, v1.v) == (v2.z, v2.v)
    assert attacker.sent["forged"] > 20 and attacker.sent["lost"] > 20 and attacker.sent["replay"] > 4
    assert attacker.sent["liveliness"] >= 2
    # both sides dropped and counted what they received from the attacker
    assert min(r1.rejected.get(k, 0) for k in ("unauthenticated", "bad-mac", "replayed")) > 4, r1.rejected
    log = (tmp_path / "track.log").read_text()
    assert "done after 40 macro steps" in log
    assert "dropped unauthenticated messages" in log and "'replayed'" in log and "'bad-mac'" in log, log


def test_track_dying_during_setup_is_reported_at_once_with_its_exit_code_and_log(tmp_path):
    from cosim.adapters import RealCase
    from cosim.errors import PeerLostError

    s = CouplingSettings(macro_step=2e-4, duration=2e-3, connect_timeout=60.0)
    broken = RealCase({"vehicle": {}}, str(tmp_path))  # no [track] table: the track process cannot be built
    t0 = time.monotonic()
    with pytest.raises(PeerLostError) as exc:
        run_two_process("cosim.toy:make_vehicle", "cosim.adapters:make_track", broken, s, tmp_path,
                        ZenohSettings(port=free_port()), vehicle=ToyVehicle(P))
    waited = time.monotonic() - t0
    text = str(exc.value)
    assert waited < 20.0  # not the 60 s connect timeout
    assert "the track process exited with code" in text and "track process exit code" in text
    assert "track.log" in text and "[track] FAILED" in text  # the end of the child's log


def test_tls_with_client_certificates_keeps_a_session_without_one_out(tmp_path):
    import zenoh

    certs = make_certificates(tmp_path)
    port = free_port()
    ep = (f"tls/127.0.0.1:{port}",)
    zs = ZenohSettings(track_listen=ep, vehicle_connect=ep, **certs)
    p = replace(P, track_delay=0.01)
    s = CouplingSettings(scheme="gauss-seidel", macro_step=2e-4, duration=4e-3)
    seen = []
    intruders = []
    for tls_conf in ({"root_ca_certificate": certs["tls_root_ca_certificate"]}, None):  # TLS without cert; TCP
        conf = zenoh.Config()
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", "[]")
        scheme = "tls" if tls_conf else "tcp"
        conf.insert_json5("connect/endpoints", json.dumps([f"{scheme}/127.0.0.1:{port}"]))
        for k, v in (tls_conf or {}).items():
            conf.insert_json5(f"transport/link/tls/{k}", json.dumps(v))
        z = zenoh.open(conf)
        intruders.append((z, z.declare_subscriber("railcosim/**", lambda smp: seen.append(str(smp.key_expr)))))
    try:
        v1 = ToyVehicle(p)
        r1 = run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", p, s, tmp_path / "run", zs,
                             keep_states=True, vehicle=v1)
    finally:
        for z, sub in intruders:
            sub.undeclare()
            z.close()
    r2 = run_inprocess(ToyVehicle(p), ToyTrack(p), s, keep_states=True)
    assert r1.steps == r2.steps == 20
    assert [a.u_W.tobytes() for a in r1.rail_states] == [b.u_W.tobytes() for b in r2.rail_states]
    assert seen == []  # neither intruder got a single message of the run
    with pytest.raises(ConfigError, match="cosim.zenoh.tls_root_ca_certificate"):
        ZenohSettings(track_listen=ep, vehicle_connect=ep).check_tls()
    with pytest.raises(ConfigError, match="tls_private_key = '/nonexistent.key': file not found"):
        replace(zs, tls_private_key="/nonexistent.key").check_tls()


@pytest.mark.parametrize("acl", [True, False])
def test_access_control_keeps_a_peer_with_a_valid_certificate_but_another_name_out(tmp_path, acl):
    """``cosim.zenoh.tls_allowed_common_names`` (zenoh access_control, default deny): over mTLS on loopback a peer
    whose certificate is signed by the same CA but has another common name ("intruder") connects, yet what it
    publishes never reaches the listening participant and it receives nothing of it; the allowed peer's messages
    arrive. Without the list (acl=False, the control) the same intruder's messages do arrive: the access control,
    not TLS, keeps it out."""
    import zenoh

    from cosim.transport_zenoh import zenoh_config


    certs = make_certificates(tmp_path)
    bad = make_peer_certificate(tmp_path, "intruder", "intruder")
    ep = (f"tls/127.0.0.1:{free_port()}",)
    names = ("railcosim",) if acl else ()
    zs = ZenohSettings(track_listen=ep, vehicle_connect=ep, tls_allowed_common_names=names, **certs)
    got, leaked = [], []
    track = zenoh.open(zenoh_config(zs, "track", exchange=True))
    sessions = [track]
    try:
        sub = track.declare_subscriber("railcosim/**", lambda smp: got.append(bytes(smp.payload.to_bytes())))
        time.sleep(0.5)
        good = zenoh.open(zenoh_config(zs, "vehicle", exchange=True))
        intruder = zenoh.open(zenoh_config(replace(zs, **bad), "vehicle", exchange=True))
        sessions += [good, intruder]
        isub = intruder.declare_subscriber("railcosim/**", lambda smp: leaked.append(bytes(smp.payload.to_bytes())))
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not list(intruder.info.peers_zid()):
            time.sleep(0.1)
        assert list(intruder.info.peers_zid()), "the intruder's valid certificate should let it connect"
        time.sleep(1.0)
        for _ in range(5):
            good.put("railcosim/run/vehicle/msg", b"good")
            intruder.put("railcosim/run/vehicle/msg", b"forged")
            track.put("railcosim/run/track/msg", b"reply")
            time.sleep(0.1)
        time.sleep(1.0)
        sub.undeclare()
        isub.undeclare()
    finally:
        for z in sessions:
            z.close()
    assert got.count(b"good") == 5
    assert leaked.count(b"forged") == 5  # its own puts, delivered within its own session
    if acl:
        assert b"forged" not in got and set(leaked) == {b"forged"}
    else:  # the control: a valid certificate alone lets it in
        assert got.count(b"forged") == 5 and leaked.count(b"reply") == 5


def test_access_control_needs_mtls_and_names(tmp_path):
    certs = make_certificates(tmp_path)
    ep = (f"tls/127.0.0.1:{free_port()}",)
    with pytest.raises(ConfigError, match="tls_allowed_common_names needs tls/ endpoints with tls_mtls"):
        ZenohSettings(port=free_port(), tls_allowed_common_names=("railcosim",)).check_tls()
    with pytest.raises(ConfigError, match="tls_allowed_common_names needs"):
        ZenohSettings(track_listen=ep, vehicle_connect=ep, tls_mtls=False, tls_allowed_common_names=("railcosim",),
                      **certs).check_tls()
    with pytest.raises(ConfigError, match="not certificate common names"):
        ZenohSettings(track_listen=ep, vehicle_connect=ep, tls_allowed_common_names=(" ",), **certs).check_tls()
    acl = ZenohSettings(track_listen=ep, vehicle_connect=ep, tls_allowed_common_names=("a", "b"),
                        **certs).access_control()
    assert acl["default_permission"] == "deny" and acl["subjects"][0]["cert_common_names"] == ["a", "b"]
