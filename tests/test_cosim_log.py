"""MCAP logs: bit-exact round trip of every logged signal of a coupled toy run (records in float32: their exact
roundings), schemas, metadata, a SIGKILLed writer leaves a readable file missing at most the last flush interval,
malformed files fail naming the offset."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cosim.errors import LogFormatError
from cosim.log import EXACT_KEYS, TOPICS, CosimRecorder, LogWriter
from cosim.logread import loads_history, rail_history, read_log, topic_arrays
from cosim.runner import run_inprocess
from cosim.schemes import CouplingSettings
from cosim.signals import ContactLoads
from cosim.toy import ToyParams, ToyTrack, ToyVehicle

P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)


class _Tap(CosimRecorder):
    """Keeps what the coupling loop hands to the recorder, to compare with the file."""

    def __init__(self, w):
        super().__init__(w)
        self.loads, self.rails = [], []

    def record_step(self, **kw):
        self.loads.append(kw["loads"])
        self.rails.append(kw["rail"])
        super().record_step(**kw)


@pytest.fixture(scope="module", params=["protobuf", "json"])
def coupled_log(tmp_path_factory, request):
    """The toy run logged in the default protobuf encoding and in the JSON encoding of earlier logs."""
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    scen = {"toy": {"m1": P.m1, "k_c": P.k_c}, "name": "two-mass"}
    with LogWriter(path, scen, encoding=request.param) as w:
        tap = _Tap(w)
        res = run_inprocess(ToyVehicle(P), ToyTrack(P), CouplingSettings(scheme="implicit", macro_step=2e-4,
                                                                         duration=4e-3, tol=1e-8), recorder=tap)
    return path, tap, res, scen


def test_every_topic_round_trips_bit_for_bit(coupled_log):
    path, tap, res, scen = coupled_log
    log = read_log(path, strict=True)
    assert log.complete and log.truncated_at is None
    assert set(TOPICS) <= set(log.messages)
    sent = ContactLoads.concat(tap.loads)
    got = loads_history(log)
    for name, arr in sent.arrays().items():
        assert getattr(got, name).tobytes() == arr.tobytes(), name
    for a, b in zip(rail_history(log), tap.rails, strict=True):
        assert a.t == b.t
        for name, arr in b.arrays().items():
            # rail states are a record: float32 (the stations' arc lengths and the sides exactly)
            want = arr.astype(np.float32).astype(float) if name not in EXACT_KEYS and arr.dtype == float else arr
            assert getattr(a, name).tobytes() == want.tobytes(), name
        assert a.u_W.tobytes() != b.u_W.tobytes()  # single precision indeed (the toy's states are not float32)
    assert topic_arrays(log, "/cosim/coupling", "iterations").tolist() == res.iterations
    assert [m["residuals"][-1] for m in log.topic("/cosim/coupling")] == res.residuals
    assert set(log.topic("/cosim/timing")[0]) >= {"vehicle", "track", "exchange", "logging"}
    assert "z1" in log.topic("/vehicle/state")[0] and "z2" in log.topic("/track/observation")[0]
    assert log.scenario == scen
    assert "numpy" in log.metadata["software"] and "mcap" in log.metadata["software"]


def test_coupled_loads_are_logged_in_float32_except_positions(tmp_path):
    """``CosimRecorder(exact_loads=False)`` (the coupled run): forces, dampers and reference velocities are their
    float32 roundings, times, arc lengths and contact points exact; the default keeps every load value exact."""
    n = 4
    rng = np.random.default_rng(3)
    loads = ContactLoads(np.array([0.1, 0.2]), np.array([0, 1, 0, 1]), np.arange(n), 100 + rng.random((2, n)),
                         rng.random((2, n, 3)) * 300, rng.normal(size=(2, n, 3)) * 6e4, np.ones((2, n), bool),
                         c_W=rng.random((2, n, 3, 3)) * 5e5, v_ref_W=rng.normal(size=(2, n, 3)) * 1e-2)
    for exact in (True, False):
        path = tmp_path / f"{exact}.mcap"
        with LogWriter(path, {}) as w:
            CosimRecorder(w, exact_loads=exact).record_loads(loads)
        got = loads_history(read_log(path, strict=True))
        for name, arr in loads.arrays().items():
            want = arr
            if not exact and name in ("f_W", "c_W", "v_ref_W"):
                want = arr.astype(np.float32).astype(float)
                assert np.abs(want - arr).max() <= 6e-8 * np.abs(arr).max() and want.tobytes() != arr.tobytes()
            assert getattr(got, name).tobytes() == want.tobytes(), (exact, name)


def test_schemas_describe_the_messages(coupled_log):
    log = read_log(coupled_log[0])
    from mcap.reader import make_reader

    with open(coupled_log[0], "rb") as fh:
        summary = make_reader(fh).get_summary()
    encodings = {ch.message_encoding for ch in summary.channels.values()}
    if encodings == {"protobuf"}:
        from google.protobuf import descriptor_pb2

        for ch in summary.channels.values():
            sch = summary.schemas[ch.schema_id]
            assert sch.encoding == "protobuf" and log.schemas[ch.topic] == {"protobuf": sch.name}
            fds = descriptor_pb2.FileDescriptorSet.FromString(sch.data)
            fields = {f.name: f for f in fds.file[0].message_type[0].field}
            assert list(fields) == list(log.topic(ch.topic)[0])  # one field per key, in order
            if ch.topic == "/cosim/loads":
                f = fields["f_W"]
                assert f.label == f.LABEL_REPEATED and f.type == f.TYPE_DOUBLE
                assert json.loads(ch.metadata["railcosim.shapes"])["f_W"] == [3]
                assert fields["side"].type == f.TYPE_SINT64 and fields["active"].type == f.TYPE_BOOL
        return
    assert encodings == {"json"}
    for topic in TOPICS:
        sch = log.schemas[topic]
        assert sch["type"] == "object" and sch["title"] == topic
        assert set(sch["properties"]) == set(log.topic(topic)[0])
    assert log.schemas["/cosim/loads"]["properties"]["f_W"] == {
        "type": "array", "items": {"type": "array", "items": {"type": "number"}}}


def test_the_mcap_library_reads_our_files(coupled_log):
    from mcap.reader import make_reader

    with open(coupled_log[0], "rb") as fh:
        reader = make_reader(fh)
        topics = {ch.topic for _, ch, _ in reader.iter_messages()}
    assert set(TOPICS) <= topics


def test_truncated_file_is_reported_with_the_offset(coupled_log, tmp_path):
    raw = coupled_log[0].read_bytes()
    for cut in (len(raw) // 3, len(raw) - 40):
        bad = tmp_path / f"cut{cut}.mcap"
        bad.write_bytes(raw[:cut])
        with pytest.raises(LogFormatError, match=r"byte offset \d+"):
            read_log(bad, strict=True)
        part = read_log(bad)
        assert part.truncated_at is not None or not part.complete
    with pytest.raises(LogFormatError, match="offset 0"):
        (tmp_path / "x.mcap").write_bytes(b"not an mcap file at all")
        read_log(tmp_path / "x.mcap")


def test_corrupted_chunk_fails_the_crc_naming_the_chunk_offset(coupled_log, tmp_path):
    raw = bytearray(coupled_log[0].read_bytes())
    # find the first chunk record (opcode 0x06) after the header and flip a byte inside its compressed data
    off = 8
    while raw[off] != 0x06:
        off += 9 + int.from_bytes(raw[off + 1:off + 9], "little")
    raw[off + 9 + 60] ^= 0xFF
    bad = tmp_path / "crc.mcap"
    bad.write_bytes(bytes(raw))
    with pytest.raises(LogFormatError, match=f"offset {off}"):
        read_log(bad, strict=True)


WRITER = r"""
import sys, time
from cosim.log import LogWriter
w = LogWriter(sys.argv[1], {"kind": "kill-test"}, flush_sim=0.2, flush_wall=10.0)
t = 0.0
while True:
    t += 1e-3
    w.write("/cosim/timing", t, {"t": t, "vehicle": 0.0})
    if round(t * 1000) % 50 == 0:
        print(f"{t:.6f}", flush=True)
    time.sleep(2e-4)
"""


def _kill_writer_after(script: str, path, t_kill: float) -> float:
    """Run ``script`` (a writer printing its simulated time) on ``path``, SIGKILL it once it printed ``t_kill`` (s)
    or after 60 s, and return the last time it printed (s)."""
    proc = subprocess.Popen([sys.executable, "-c", script, str(path)], stdout=subprocess.PIPE, text=True)
    last = 0.0
    deadline = time.monotonic() + 60
    while last < t_kill and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line:
            last = float(line)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return last


def test_sigkilled_writer_leaves_a_readable_file(tmp_path):
    path = tmp_path / "killed.mcap"
    last = _kill_writer_after(WRITER, path, 0.8)
    log = read_log(path)
    assert not log.complete
    ts = [m["t"] for m in log.topic("/cosim/timing")]
    assert ts and ts == sorted(ts)
    # everything up to the last flush (every 0.2 s simulated) is there
    assert ts[-1] >= last - 0.2 - 1e-9
    assert json.loads(log.metadata["scenario"]["json"]) == {"kind": "kill-test"}


PROC_WRITER = r"""
import sys, time
from cosim.logproc import ProcessLogWriter
w = ProcessLogWriter(sys.argv[1], {"kind": "proc"}, flush_sim=0.2)
t = 0.0
while True:
    t += 1e-3
    w.write_many([("/cosim/timing", t, {"t": t, "vehicle": 0.0}), ("/cosim/coupling", t, {"t": t, "iterations": 1})])
    if round(t * 1000) % 50 == 0:
        print(f"{t:.6f}", flush=True)
    time.sleep(2e-4)
"""


def test_process_writer_finishes_the_file_when_its_parent_is_killed(tmp_path):
    path = tmp_path / "proc.mcap"
    last = _kill_writer_after(PROC_WRITER, path, 0.3)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:  # the logger child closes the file within ~0.5 s
        if path.exists() and path.read_bytes()[-8:] == bytes([137, 77, 67, 65, 80, 48, 13, 10]) and \
                path.stat().st_size > 1000:
            break
        time.sleep(0.1)
    log = read_log(path, strict=True)
    ts = [m["t"] for m in log.topic("/cosim/timing")]
    # what the parent had put on the logger's queue up to the line it printed is in the file, except what the
    # queue's feeder thread had not yet handed to the pipe when SIGKILL came (a few ms of messages under load;
    # the requirement is at most ~1 s of simulated time lost)
    assert log.complete and ts[-1] >= last - 0.02 and len(ts) == len(log.topic("/cosim/coupling"))


def test_process_writer_round_trip(tmp_path):
    from cosim.logproc import ProcessLogWriter

    data = {"t": 0.1, "x": np.array([0.1, 1 / 3, np.pi]), "k": np.arange(3)}
    with ProcessLogWriter(tmp_path / "p.mcap", {"a": 1}) as w:
        w.write("/cosim/timing", 0.1, data)
    log = read_log(tmp_path / "p.mcap", strict=True)
    m = log.topic("/cosim/timing")[0]
    assert np.array(m["x"]).tobytes() == data["x"].tobytes() and m["k"] == [0, 1, 2]
    assert log.scenario == {"a": 1}


def test_a_log_linked_to_another_logs_loads_reads_them_and_checks_the_link(tmp_path):
    """``cosim.logread.LOADS_LINK``: a track log that names the extract log holding its loads reads them from there
    bit for bit; the link is refused when that file is missing, changed, or outside the log's folder."""
    from cosim.errors import LogFormatError
    from cosim.logread import LOADS_LINK, loads_link

    n = 4
    rng = np.random.default_rng(5)
    loads = ContactLoads(np.array([0.1, 0.2, 0.3]), np.array([0, 1, 0, 1]), np.arange(n),
                         100 + rng.random((3, n)), rng.random((3, n, 3)), rng.normal(size=(3, n, 3)) * 6e4,
                         np.ones((3, n), bool))
    src = tmp_path / "extract" / "loads.mcap"
    with LogWriter(src, {}) as w:
        CosimRecorder(w).record_loads(loads)
    track = tmp_path / "realistic.mcap"
    with LogWriter(track, {}, extra_metadata={LOADS_LINK: loads_link(track, src)}) as w:
        CosimRecorder(w).record_obs("/track/observation", 0.1, {"s": np.array([5.0]), "vertical": np.ones((1, 2))})
    log = read_log(track, strict=True)
    assert log.metadata[LOADS_LINK]["log"] == "extract/loads.mcap" and log.linked_loads == src
    got = loads_history(log)
    for name, arr in loads.arrays().items():
        assert getattr(got, name).tobytes() == arr.tobytes(), name
    assert read_log(track, topics={"/track/observation"}).linked_loads is None  # loads not asked for: not read
    data = bytearray(src.read_bytes())
    src.write_bytes(bytes(data[:-1]) + bytes([data[-1] ^ 1]))
    with pytest.raises(LogFormatError, match="changed since"):
        read_log(track)
    src.unlink()
    with pytest.raises(LogFormatError, match="cannot be read"):
        read_log(track)
    bad = tmp_path / "bad.mcap"
    with LogWriter(bad, {}, extra_metadata={LOADS_LINK: {"log": "../elsewhere.mcap", "sha256": "0"}}):
        pass
    with pytest.raises(LogFormatError, match="not a path below its folder"):
        read_log(bad)
