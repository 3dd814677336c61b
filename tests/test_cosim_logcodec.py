"""The protobuf log encoding (cosim.logcodec): any message of scalars and numeric arrays round-trips bit for bit
through LogWriter -> read_log, exactly as the JSON encoding gives it back (oracle: the JSON encoding of the same
message); a new message layout on a topic gets its own channel (a new leading size does not); what protobuf cannot
hold falls back to JSON."""

import json
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cosim.log import LogWriter, _plain
from cosim.logread import read_log

_floats = hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=4),
                     elements=st.floats(allow_nan=True, allow_infinity=True, width=64))
_floats32 = hnp.arrays(np.float32, hnp.array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=4),
                       elements=st.floats(allow_nan=True, allow_infinity=True, width=32))
_ints = hnp.arrays(np.int64, hnp.array_shapes(min_dims=1, max_dims=2, min_side=1, max_side=4),
                   elements=st.integers(-2**62, 2**62))
_bools = hnp.arrays(np.bool_, hnp.array_shapes(min_dims=1, max_dims=2, min_side=1, max_side=4))
_values = st.one_of(_floats, _floats32, _ints, _bools, st.floats(width=64), st.floats(width=32).map(np.float32),
                    st.integers(-2**62, 2**62), st.booleans(), st.text(max_size=8))
_messages = st.dictionaries(st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True), _values, min_size=1, max_size=5)


def _same(a, b) -> bool:
    """Equal as logged values: floats bit for bit (NaN payload aside, -0.0 kept), nested lists alike."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
    return type(a) is type(b) and a == b


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(msgs=st.lists(_messages, min_size=1, max_size=4))
def test_round_trip_equals_the_json_encoding(tmp_path, msgs):
    paths = {enc: tmp_path / f"{enc}.mcap" for enc in ("protobuf", "json")}
    for enc, path in paths.items():
        with LogWriter(path, {}, encoding=enc) as w:
            for i, m in enumerate(msgs):
                w.write("/x/y", 1e-3 * i, m)
    pb, js = (read_log(paths[e], strict=True).topic("/x/y") for e in ("protobuf", "json"))
    assert len(pb) == len(js) == len(msgs)
    for a, b, m in zip(pb, js, msgs):
        assert list(a) == list(b) == list(m)
        for k in m:
            # the JSON reading is the reference (what earlier logs gave); empty inner dimensions are empty lists
            assert _same(a[k], b[k]), (k, a[k], b[k])


def test_float32_values_are_single_precision_fields_and_come_back_exactly(tmp_path):
    """A float32 array is a packed ``repeated float`` (4 bytes a value in the payload, not 8) and reads back as the
    doubles equal to its float32 values; the same values in float64 would be ``repeated double``."""
    from mcap.reader import make_reader

    x = np.linspace(-1.0, 1.0, 300).reshape(100, 3) * 6.1e4
    path = tmp_path / "x.mcap"
    with LogWriter(path, {}) as w:
        w.write("/a", 0.0, {"f_W": x.astype(np.float32), "g": np.float32(0.1)})
        w.write("/b", 0.0, {"f_W": x})
    got = read_log(path, strict=True)
    assert got.topic("/a")[0]["f_W"] == x.astype(np.float32).astype(float).tolist()
    assert got.topic("/a")[0]["g"] == float(np.float32(0.1)) != 0.1
    assert got.topic("/b")[0]["f_W"] == x.tolist()
    with open(path, "rb") as fh:
        sizes = {ch.topic: len(m.data) for _, ch, m in make_reader(fh).iter_messages()}
    # packed payload: tag + length varint + 4 or 8 bytes a value (+ the scalar's 5 bytes on /a)
    assert sizes["/a"] == 3 + 4 * 300 + 5 and sizes["/b"] == 3 + 8 * 300


def test_a_new_layout_on_a_topic_gets_its_own_channel_and_reads_in_order(tmp_path):
    from mcap.reader import make_reader

    path = tmp_path / "x.mcap"
    msgs = [{"t": 0.0, "f_W": np.zeros((16, 3))}, {"t": 1e-3, "f_W": np.ones((24, 3))},  # 4 -> 6 points
            {"t": 2e-3, "f_W": np.ones((16, 3)), "c_W": np.eye(3)[None].repeat(16, 0)}]
    with LogWriter(path, {}) as w:
        for m in msgs:
            w.write("/cosim/loads", m["t"], m)
    got = read_log(path, strict=True).topic("/cosim/loads")
    assert [np.shape(g["f_W"]) for g in got] == [(16, 3), (24, 3), (16, 3)]
    assert np.shape(got[2]["c_W"]) == (16, 3, 3) and got[2]["c_W"][5] == np.eye(3).tolist()
    with open(path, "rb") as fh:
        chans = make_reader(fh).get_summary().channels.values()
    # the leading dimension is free (16 or 24 contact points: one type); a new key makes a second type
    assert sorted(json.loads(c.metadata["railcosim.shapes"])["f_W"] for c in chans) == [[3], [3]]
    assert {c.message_encoding for c in chans} == {"protobuf"} and len(chans) == 2


def test_what_protobuf_cannot_hold_is_logged_as_json(tmp_path):
    path = tmp_path / "x.mcap"
    msgs = [{"t": 0.0, "info": {"nested": [1, 2]}}, {"t": 1e-3, "ragged": [[1.0], [1.0, 2.0]]},
            {"t": 2e-3, "none": None}]
    with LogWriter(path, {}) as w:
        for m in msgs:
            w.write("/misc", m["t"], m)
    assert read_log(path, strict=True).topic("/misc") == [_plain(m) for m in msgs]
