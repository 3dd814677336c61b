"""The contact dampers on the wire, in the load field and in the log: optional arrays of ContactLoads (c_W, v_ref_W)
round-trip bit for bit through the protocol and the MCAP log, the LoadField blends them by the rule of the forces,
malformed ones are refused, and the track adapter hands them to the FE track."""

import numpy as np
import pytest

from cosim.errors import ProtocolError
from cosim.fields import LoadField
from cosim.log import CosimRecorder, LogWriter
from cosim.logread import loads_history, read_log
from cosim.protocol import decode, encode, loads_message, parse_loads
from cosim.signals import ContactLoads, Stations


def _loads(m=3, n=4, seed=0, active=None):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(1e-4, 2e-4, m))
    act = np.ones((m, n), bool) if active is None else active
    B = rng.normal(size=(m, n, 3, 3))
    return ContactLoads(t, [0, 0, 1, 1][:n], [0, 0, 1, 1][:n], rng.normal(size=(m, n)), rng.normal(size=(m, n, 3)),
                        rng.normal(size=(m, n, 3)), act, c_W=B @ B.transpose(0, 1, 3, 2) * 1e5,
                        v_ref_W=rng.normal(size=(m, n, 3)) * 1e-3)


def test_dampers_round_trip_through_the_protocol_bitwise():
    L = _loads()
    st = Stations(np.array([0, 1]), np.array([1.0, 2.0]))
    back, _ = parse_loads(decode(encode(loads_message(L, st, 7), 0)))
    for name in ("c_W", "v_ref_W", "f_W"):
        assert getattr(back, name).tobytes() == getattr(L, name).tobytes()
    plain = ContactLoads(L.t, L.side, L.wheel, L.s_rail, L.p_contact_W, L.f_W, L.active)
    back, _ = parse_loads(decode(encode(loads_message(plain, st, 7), 0)))
    assert back.c_W is None and back.v_ref_W is None


def test_malformed_dampers_are_refused():
    L = _loads()
    base = (L.t, L.side, L.wheel, L.s_rail, L.p_contact_W, L.f_W, L.active)
    with pytest.raises(ProtocolError, match="together"):
        ContactLoads(*base, c_W=L.c_W)
    with pytest.raises(ProtocolError, match="shape"):
        ContactLoads(*base, c_W=L.c_W[:, :, :2], v_ref_W=L.v_ref_W)
    bad = L.c_W.copy()
    bad[1, 2, 0, 0] = np.nan
    with pytest.raises(ProtocolError, match="NaN"):
        ContactLoads(*base, c_W=bad, v_ref_W=L.v_ref_W)
    # a LOADS message carrying only one of the two arrays is rejected, never half used
    st = Stations(np.array([0]), np.array([1.0]))
    msg = loads_message(L, st, 1)
    arrays = dict(msg.arrays)
    del arrays["v_ref_W"]
    from dataclasses import replace

    with pytest.raises(ProtocolError, match="together"):
        parse_loads(decode(encode(replace(msg, arrays=arrays), 0)))


def test_load_field_blends_dampers_like_forces():
    L = _loads(m=3)
    fld = LoadField(L, "linear")
    for i in range(L.m):  # exact at the samples
        c, v = fld.dampers_at(float(L.t[i]))
        assert c.tobytes() == L.c_W[i].tobytes() and v.tobytes() == L.v_ref_W[i].tobytes()
    tq = 0.3 * L.t[0] + 0.7 * L.t[1]
    w = (tq - L.t[0]) / (L.t[1] - L.t[0])
    c, v = fld.dampers_at(tq)
    np.testing.assert_allclose(c, (1 - w) * L.c_W[0] + w * L.c_W[1], rtol=1e-12)
    np.testing.assert_allclose(v, (1 - w) * L.v_ref_W[0] + w * L.v_ref_W[1], rtol=1e-12)
    # a point active in the first sample only: its damper ramps to zero like its force, v_ref is held
    act = np.ones((3, 4), bool)
    act[1, 2] = False
    L2 = _loads(active=act)
    c, v = LoadField(L2).dampers_at(tq)
    np.testing.assert_allclose(c[2], (1 - w) * L2.c_W[0, 2], rtol=1e-12)
    assert v[2].tobytes() == L2.v_ref_W[0, 2].tobytes()
    one = LoadField(L).at(tq)
    assert one.c_W.shape == (1, 4, 3, 3) and one.c_W[0].tobytes() == fld.dampers_at(tq)[0].tobytes()
    plain = ContactLoads(L.t, L.side, L.wheel, L.s_rail, L.p_contact_W, L.f_W, L.active)
    assert LoadField(plain).dampers_at(tq) is None and LoadField(plain).at(tq).c_W is None


def test_dampers_round_trip_through_the_log(tmp_path):
    L = _loads(m=4)
    path = tmp_path / "d.mcap"
    with LogWriter(path, {"name": "dampers"}) as w:
        CosimRecorder(w).record_loads(L)
    back = loads_history(read_log(path))
    assert back.c_W.tobytes() == L.c_W.tobytes() and back.v_ref_W.tobytes() == L.v_ref_W.tobytes()


def test_track_adapter_applies_the_dampers():
    """Through the adapter, loads with zero dampers give the bits of plain loads; a creep-sized damper with
    v_ref = 0 holds the rail point back (its velocity under a lateral force pulse is smaller)."""


    from cosim.adapters import TrackAdapter
    from track_fe.config import track_config_from_mapping
    from track_fe.dynamics.integration import IntegrationConfig
    from track_fe.loads.simulation import TrackSimulation

    track = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 300.0, "s_end": 360.0}})
    sim = TrackSimulation(track, IntegrationConfig(method="active", dt=1e-4, ahead=5.0, behind=5.0))
    ta = TrackAdapter(sim)
    side = np.array([0, 1])
    s = np.array([330.0, 330.0])
    p = sim.centroid(side, s) + [0.0, 0.0, 0.08]
    t = np.array([0.0, 1e-3])
    f = np.array([[[0.0, 0.0, -6e4], [0.0, 0.0, -6e4]], [[0.0, 2e4, -6e4], [0.0, -2e4, -6e4]]])
    act = np.ones((2, 2), bool)
    base = (t, side, side, np.tile(s, (2, 1)), np.tile(p, (2, 1, 1)), f, act)
    out = {}
    for name, damp in (("plain", {}), ("zero", {"c_W": np.zeros((2, 2, 3, 3)), "v_ref_W": np.zeros((2, 2, 3))}),
                       ("damped", {"c_W": np.tile(np.diag([0.0, 5e5, 0.0]), (2, 2, 1, 1)),
                                   "v_ref_W": np.zeros((2, 2, 3))})):
        L = ContactLoads(*base, **damp)
        ta.start(L.sample(0))
        ta.advance(1e-3, LoadField(L))
        out[name] = ta.rail_state(Stations(side, s))
    assert out["zero"].u_W.tobytes() == out["plain"].u_W.tobytes()
    assert np.all(np.abs(out["damped"].du_W[:, 1]) < 0.5 * np.abs(out["plain"].du_W[:, 1]))

