"""Coupling schemes on the two-mass toy (cosim.toy) whose monolithic solution (scipy DOP853, rtol 1e-12) is the
oracle: exact step order, convergence orders against the macro step, accelerators, failures crossing the channel."""

import threading

import numpy as np
import pytest

from cosim.errors import HandshakeError, PeerLostError
from cosim.runner import run_inprocess
from cosim.schemes import CouplingSettings, drive_vehicle, serve_track
from cosim.toy import Events, ToyParams, ToyTrack, ToyVehicle, monolithic
from cosim.transport import Channel, inprocess_pair
from railcore.strict import ConfigError

P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)


def _run(scheme, H, dur, p=P, events=None, **kw):
    v, t = ToyVehicle(p, events), ToyTrack(p, events)
    res = run_inprocess(v, t, CouplingSettings(scheme=scheme, macro_step=H, duration=dur, **kw), keep_states=True)
    return np.array([v.z, v.v, t.z, t.v]), res


def test_gauss_seidel_order_vehicle_then_track():
    ev = Events()
    _run("gauss-seidel", 1e-4, 3e-4, events=ev)
    adv = [e for e in ev.items if e[1] == "advance"]
    # vehicle k+1 extrapolates from the track's state at t_k; the track then interpolates up to t_{k+1}
    expect = []
    for k in range(3):
        t1 = (k + 1) * 1e-4
        expect += [("vehicle", "advance", t1, k * 1e-4), ("track", "advance", t1, t1)]
    assert len(adv) == len(expect)
    for got, exp in zip(adv, expect):
        assert got[:2] == exp[:2] and got[2] == pytest.approx(exp[2]) and got[3] == pytest.approx(exp[3])


def test_jacobi_both_sides_use_only_old_data():
    ev = Events()
    _run("jacobi", 1e-4, 4e-4, events=ev)
    adv = [e for e in ev.items if e[1] == "advance"]
    v = [e for e in adv if e[0] == "vehicle"]
    t = [e for e in adv if e[0] == "track"]
    assert len(v) == len(t) == 4  # the track does not run past the end
    for k in range(4):
        assert v[k][2] == pytest.approx((k + 1) * 1e-4) and t[k][2] == pytest.approx((k + 1) * 1e-4)
        # both extrapolate from the peer's data at the start of the step
        assert v[k][3] == pytest.approx(k * 1e-4) and t[k][3] == pytest.approx(k * 1e-4)


def test_implicit_checkpoints_and_restores_on_both_sides():
    ev = Events()
    _, res = _run("implicit", 1e-4, 2e-4, events=ev, tol=1e-9)
    seq = [(e[0], e[1]) for e in ev.items]
    n1 = res.iterations[0]
    assert n1 >= 2
    step1 = seq[: 2 + 2 * n1 + 2 * (n1 - 1)]
    assert step1[0] == ("vehicle", "checkpoint")
    # each iteration: vehicle advance, then track (restore if not first) advance; vehicle restores before retrying
    body = step1[1:]
    assert body[0] == ("vehicle", "advance") and body[1] == ("track", "checkpoint") and body[2] == ("track", "advance")
    assert body[3] == ("vehicle", "restore") and body[4] == ("vehicle", "advance")
    assert body[5] == ("track", "restore") and body[6] == ("track", "advance")
    assert seq.count(("vehicle", "checkpoint")) == 2 and seq.count(("track", "checkpoint")) == 2
    assert seq.count(("vehicle", "advance")) == sum(res.iterations)
    assert seq.count(("track", "restore")) == sum(res.iterations) - 2


def _orders(errs):
    errs = np.asarray(errs)
    return np.log2(errs[:-1] / errs[1:])


def test_convergence_orders_against_monolithic_and_implicit():
    dur = 0.01
    Hs = [4e-4, 2e-4, 1e-4]
    ref = monolithic(P, np.array([0.0, dur]))[-1]
    scale = np.abs(ref)
    err = {}
    finals = {}
    for scheme, ex in (("implicit", "linear"), ("gauss-seidel", "linear"), ("gauss-seidel", "constant"),
                       ("jacobi", "linear")):
        finals[scheme, ex] = [_run(scheme, H, dur, extrapolation=ex, tol=1e-11)[0] for H in Hs]
        err[scheme, ex] = [np.max(np.abs(x - ref) / scale) for x in finals[scheme, ex]]
    # implicit: only the linear-in-time interpolation inside the step remains -> second order to the oracle
    assert np.all(_orders(err["implicit", "linear"]) > 1.8)
    assert err["implicit", "linear"][-1] < 2e-4
    assert np.all(_orders(err["gauss-seidel", "linear"]) > 1.6)
    assert np.all(_orders(err["jacobi", "linear"]) > 1.6)
    assert np.all(np.abs(_orders(err["gauss-seidel", "constant"]) - 1.0) < 0.35)
    # explicit -> implicit as H shrinks, with the same orders
    for key, order in ((("gauss-seidel", "linear"), 1.6), (("jacobi", "linear"), 1.6)):
        diff = [np.max(np.abs(a - b) / scale) for a, b in zip(finals[key], finals["implicit", "linear"])]
        assert np.all(_orders(diff) > order), (key, diff)


def test_accelerators_agree_and_quasi_newton_needs_fewest_iterations():
    out = {}
    for acc in ("constant", "aitken", "iqn-ils"):
        x, res = _run("implicit", 4e-4, 4e-3, acceleration=acc, omega0=0.5, tol=1e-10, max_iter=200)
        out[acc] = (x, np.mean(res.iterations), max(res.residuals))
        assert max(res.residuals) < 1e-10
    ref = out["iqn-ils"][0]
    for acc, (x, _, _) in out.items():
        assert np.allclose(x, ref, rtol=1e-7, atol=1e-12), acc
    assert out["iqn-ils"][1] < out["aitken"][1] < out["constant"][1]


def test_macro_step_must_be_multiple_of_vehicle_step():
    with pytest.raises(ConfigError, match="integer multiple"):
        _run("gauss-seidel", 2.5e-5, 1e-4)


def test_handshake_mismatch_fails_on_both_sides():
    a, b = inprocess_pair()
    errors = []

    def track():
        try:
            serve_track(ToyTrack(P), Channel(b, 5), CouplingSettings(macro_step=2e-4, duration=1e-3), "hash-B")
        except Exception as exc:
            errors.append(exc)

    th = threading.Thread(target=track)
    th.start()
    with pytest.raises(HandshakeError, match="scenario_hash.*setup.macro_step"):
        drive_vehicle(ToyVehicle(P), Channel(a, 5), CouplingSettings(macro_step=1e-4, duration=1e-3), "hash-A")
    th.join(5)
    assert errors and isinstance(errors[0], HandshakeError)


class _FailingTrack(ToyTrack):
    def advance(self, t_end, loads):
        if t_end > 2.5e-4:
            raise FloatingPointError("track diverged")
        super().advance(t_end, loads)


def test_track_failure_stops_the_vehicle_with_the_reason():
    a, b = inprocess_pair()
    th = threading.Thread(target=lambda: pytest.raises(FloatingPointError, serve_track, _FailingTrack(P),
                                                       Channel(b, 5), CouplingSettings(macro_step=1e-4,
                                                                                       duration=1e-3), "h"))
    th.start()
    with pytest.raises(PeerLostError, match="track diverged"):
        drive_vehicle(ToyVehicle(P), Channel(a, 5), CouplingSettings(macro_step=1e-4, duration=1e-3), "h")
    th.join(5)
