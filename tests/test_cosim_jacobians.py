"""Interface Jacobians on the two-mass toy (cosim.toy) against its monolithic solution (scipy DOP853, rtol 1e-12):
the track integrates the contact stiffness and damping it receives with the loads, the vehicle (Gauss-Seidel)
corrects the exchanged rail by the track's condensed compliance. Stable where the explicit exchange diverges,
second order in the macro step, and more accurate than the explicit exchange at the same step."""

import numpy as np
import pytest

from cosim.runner import run_inprocess
from cosim.schemes import CouplingSettings
from cosim.signals import ContactLoads
from cosim.toy import ToyParams, ToyTrack, ToyVehicle, monolithic

#: the toy of tests/test_cosim_schemes.py (coupled modes near 66 and 109 Hz)
P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)
#: the real interface's proportions: half a wheelset on a Hertz contact (1.5e9 N/m) over 40 kg of rail on its pad
#: (the ~1 kHz rail-on-contact mode that limits the explicit exchange to 0.1 ms), excited near the wheel-rail
#: mode (82 Hz) by the irregularity
STIFF = ToyParams(m1=900.0, m2=40.0, k_c=1.5e9, c_c=1e3, k2=2.5e8, c2=3e4, w=600.0, dt_vehicle=1e-5, dt_track=1e-5)


def _err(scheme, H, dur, p=P, jac=True):
    """Max |z2 - z2_ref| over the macro-step ends relative to max |z2_ref| (rail displacement)."""
    v, t = ToyVehicle(p, jacobians=jac), ToyTrack(p)
    res = run_inprocess(v, t, CouplingSettings(scheme=scheme, macro_step=H, duration=dur, interface_jacobians=jac),
                        keep_states=True)
    tt = np.array([r.t for r in res.rail_states])
    z2 = np.array([r.u_W[0, 2] for r in res.rail_states])
    ref = monolithic(p, tt)[:, 2]
    return float(np.max(np.abs(z2 - ref)) / np.max(np.abs(ref)))


def test_jacobians_are_stable_where_explicit_exchange_diverges():
    """STIFF toy, H = 0.5 ms (half the rail-on-contact period): explicit Gauss-Seidel and Jacobi blow up, with
    the Jacobians Gauss-Seidel stays within 3 % of the monolithic rail displacement and Jacobi (track-side
    stiffness only) stays bounded."""
    assert _err("gauss-seidel", 5e-4, 0.02, STIFF, jac=False) > 1e3
    assert _err("jacobi", 5e-4, 0.02, STIFF, jac=False) > 1e3
    assert _err("gauss-seidel", 5e-4, 0.02, STIFF) < 3e-2
    assert _err("jacobi", 5e-4, 0.02, STIFF) < 1.0


def test_jacobians_extend_the_stable_macro_step_of_the_gentle_toy():
    """Explicit Jacobi fails at 1.6 ms and Gauss-Seidel at 3.2 ms (cosim/README.md); with the Jacobians both hold."""
    assert _err("jacobi", 1.6e-3, 0.051, jac=False) > 1.0
    assert _err("jacobi", 1.6e-3, 0.051) < 0.08
    assert _err("gauss-seidel", 3.2e-3, 0.051, jac=False) > 0.5
    assert _err("gauss-seidel", 3.2e-3, 0.051) < 0.03


@pytest.mark.parametrize("scheme, bound", [("gauss-seidel", 4e-4), ("jacobi", 4e-3)])
def test_jacobian_schemes_are_second_order_against_the_monolithic_solution(scheme, bound):
    Hs = [8e-4, 4e-4, 2e-4]
    errs = np.array([_err(scheme, H, 0.0256) for H in Hs])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(orders > 1.7), (errs, orders)
    assert errs[1] < bound, errs


def test_gauss_seidel_with_jacobians_beats_the_explicit_exchange():
    """Same macro step: the compliance correction removes most of the extrapolation error (10x on the toy)."""
    assert _err("gauss-seidel", 4e-4, 0.0256) < 0.2 * _err("gauss-seidel", 4e-4, 0.0256, jac=False)


def _stiff_loads(m=3, n=4, seed=3):
    from cosim.signals import ContactLoads

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(1e-4, 2e-4, m))
    nrm = rng.normal(size=(m, n, 3))
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    K = 1.5e9 * nrm[..., :, None] * nrm[..., None, :]
    return ContactLoads(t, [0, 0, 1, 1][:n], [0, 0, 1, 1][:n], rng.normal(size=(m, n)), rng.normal(size=(m, n, 3)),
                        rng.normal(size=(m, n, 3)), np.ones((m, n), bool), k_W=K,
                        u_ref_W=rng.normal(size=(m, n, 3)) * 1e-4)


def test_stiffness_jacobians_round_trip_through_the_protocol_and_the_log(tmp_path):
    from cosim.log import CosimRecorder, LogWriter
    from cosim.logread import loads_history, read_log
    from cosim.protocol import decode, encode, loads_message, parse_loads
    from cosim.signals import Stations

    L = _stiff_loads()
    back, _ = parse_loads(decode(encode(loads_message(L, Stations(np.array([0]), np.array([1.0])), 3), 0)))
    assert back.k_W.tobytes() == L.k_W.tobytes() and back.u_ref_W.tobytes() == L.u_ref_W.tobytes()
    assert back.c_W is None
    path = tmp_path / "k.mcap"
    with LogWriter(path, {"name": "jacobians"}) as w:
        CosimRecorder(w).record_loads(L)
    back = loads_history(read_log(path))
    assert back.k_W.tobytes() == L.k_W.tobytes() and back.u_ref_W.tobytes() == L.u_ref_W.tobytes()


def test_malformed_stiffness_jacobians_are_refused():
    from cosim.errors import ProtocolError
    from cosim.signals import ContactLoads

    L = _stiff_loads()
    base = (L.t, L.side, L.wheel, L.s_rail, L.p_contact_W, L.f_W, L.active)
    with pytest.raises(ProtocolError, match="together"):
        ContactLoads(*base, k_W=L.k_W)
    bad = L.u_ref_W.copy()
    bad[0, 1, 2] = np.nan
    with pytest.raises(ProtocolError, match="NaN"):
        ContactLoads(*base, k_W=L.k_W, u_ref_W=bad)


def test_load_field_blends_the_stiffness_like_the_force():
    from cosim.fields import LoadField

    L = _stiff_loads()
    fld = LoadField(L, "linear")
    k, u = fld.stiffness_at(float(L.t[1]))
    assert k.tobytes() == L.k_W[1].tobytes() and u.tobytes() == L.u_ref_W[1].tobytes()
    tq = 0.25 * L.t[1] + 0.75 * L.t[2]
    w = (tq - L.t[1]) / (L.t[2] - L.t[1])
    k, u = fld.stiffness_at(tq)
    np.testing.assert_allclose(k, (1 - w) * L.k_W[1] + w * L.k_W[2], rtol=1e-12)
    np.testing.assert_allclose(u, (1 - w) * L.u_ref_W[1] + w * L.u_ref_W[2], rtol=1e-12)
    assert fld.at(tq).k_W.shape == (1, 4, 3, 3)


def test_pipelined_vehicle_runs_a_macro_step_ahead_of_the_track():
    """scheme = "pipelined": the vehicle advances step k+1 on the track's state of t_{k-1} (held, one macro step
    old) while the track integrates the loads of step k; the track itself gets every step's own loads, as with
    Gauss-Seidel, and the run ends with the track's state at the last step."""
    from cosim.toy import Events

    ev = Events()
    v, t = ToyVehicle(STIFF, ev, jacobians=True), ToyTrack(STIFF, ev)
    H = 1e-4
    res = run_inprocess(v, t, CouplingSettings(scheme="pipelined", macro_step=H, duration=4 * H,
                                               interface_jacobians=True, extrapolation="constant"),
                        keep_states=True)
    adv = [e for e in ev.items if e[1] == "advance"]
    veh = [e for e in adv if e[0] == "vehicle"]
    trk = [e for e in adv if e[0] == "track"]
    assert len(veh) == len(trk) == 4
    for k in range(4):
        assert veh[k][2] == pytest.approx((k + 1) * H) and trk[k][2] == pytest.approx((k + 1) * H)
        assert veh[k][3] == pytest.approx(max(k - 1, 0) * H)  # the rail state the vehicle holds
        assert trk[k][3] == pytest.approx((k + 1) * H)  # the track has the step's own loads
    assert res.rail_states[-1].t == pytest.approx(4 * H)


@pytest.mark.parametrize("kw, words", [
    ({"interface_model": True}, "interface_jacobians = true"),
    ({"interface_model": True, "interface_jacobians": True, "scheme": "jacobi"}, "pipelined"),
    ({"scheme": "pipelined"}, "interface_jacobians = true"),
    ({"load_timing": "end", "substep_loads": False}, "substep_loads"),
])
def test_new_coupling_keys_are_checked(kw, words):
    from railcore.strict import ConfigError, from_mapping

    with pytest.raises(ConfigError, match=words):
        CouplingSettings(**kw)
    with pytest.raises(ConfigError):
        from_mapping(CouplingSettings, {"interface_taps": 0}, "cosim.coupling")
    with pytest.raises(ConfigError):
        from_mapping(CouplingSettings, {"load_timing": "middle"}, "cosim.coupling")


def test_load_field_offset_applies_a_sample_at_the_end_of_its_vehicle_step():
    """load_timing = "end": the sample labelled t (its vehicle step's start) is what the track applies at t + dt."""
    from cosim.fields import LoadField

    dt = 1e-4
    f = np.zeros((3, 1, 3))
    f[:, 0, 2] = [1.0, 2.0, 3.0]
    L = ContactLoads(np.array([0.0, dt, 2 * dt]) + 0.3, [0], [0], np.zeros((3, 1)), np.zeros((3, 1, 3)), f,
                     np.ones((3, 1), bool))
    plain, end = LoadField(L, "constant"), LoadField(L, "constant", offset=dt)
    for j in range(3):
        t = 0.3 + (j + 1) * dt
        assert end.arrays_at(t)[2][0, 2] == f[j, 0, 2]  # bitwise the sample, no blend from round-off
    assert plain.arrays_at(0.3 + dt)[2][0, 2] == 2.0
    assert end.arrays_at(0.3 + 9 * dt)[2][0, 2] == 3.0  # held after the last
