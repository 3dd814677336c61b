"""Modes with the real participants on a short window of the case-study line: extracted loads -> FE track bit for
bit (from the MCAP file and through a zenoh replay), a coupled run on a very stiff track equals the rigid-track run,
simplified loading statics, inspect/plot/CLI."""

import dataclasses

import numpy as np
import pytest

from contact.slots import NSLOT, SLOT_PATCH
from cosim.adapters import RealCase, make_vehicle
from cosim.config import cosim_section_from_mapping
from cosim.logread import loads_from_messages, read_log
from cosim.modes import extract, run_coupled, run_track, simplified_loads, track_from_log
from cosim.runner import free_port
from cosim.tools import ReplayCollector, inspect, plot, replay
from cosim.transport_zenoh import ZenohSettings
from railcore.strict import load_toml

DURATION = 0.02


def _case(stiff: float = 1.0, **cosim) -> RealCase:
    doc = load_toml("scenarios/suburban-short.toml")
    # settled long enough that the rigid-track settling converges: the coupled start settles again on the (here
    # barely deflected) FE track and must arrive at the same equilibrium
    doc["vehicle"] = {"run": {"s_start": 200.0}, "solver": {"settle_time": 1.5}}
    if stiff != 1.0:
        # supports and beams: between rigid sleepers the rail would still bend by ~F L^3 / (48 E I) = 40 um
        for comp in ("pad", "ballast_below", "ballast_between"):
            for k in list(doc["track"][comp]):
                if k.startswith("k"):
                    doc["track"][comp][k] *= stiff
        for comp in ("rail", "sleeper"):
            for k in ("E", "G"):
                doc["track"][comp][k] *= stiff
    doc["cosim"] = {"observation_points": [210.0, 212.0], **cosim}
    return RealCase(doc, "scenarios", cosim_section_from_mapping(doc["cosim"]))


@pytest.fixture(scope="module")
def extracted(tmp_path_factory):
    out = tmp_path_factory.mktemp("extract")
    return extract(_case(), out, duration=DURATION, progress=False), out


def test_extracted_loads_are_physical(extracted):
    res, _ = extracted
    L = res.loads
    from vehicle_mbs.config import load_vehicle_config

    dt = load_vehicle_config("manchester_passenger_iberian").solver.dt
    assert L.m == round(DURATION / dt) and L.n == 4 * NSLOT  # every step of the vehicle
    np.testing.assert_array_equal(L.patch, np.tile(SLOT_PATCH, 4))
    fz = np.where(L.active[..., None], L.f_W, 0.0).sum(axis=1)[:, 2]
    # the rails carry the weight of the car (44.5 t) within the dynamic wobble of a freshly started run
    assert np.all(np.abs(-fz / (44482.0 * 9.81) - 1.0) < 0.05)


def test_extract_interval_keeps_the_interval_means_of_the_same_run(extracted, tmp_path):
    """A decimated sample is the mean over the steps of its interval (anti-aliasing, issue 14), not one step."""
    from vehicle_mbs.config import load_vehicle_config

    res, _ = extracted
    interval = 2 * load_vehicle_config("manchester_passenger_iberian").solver.dt   # two vehicle steps per sample
    dec = extract(_case(extract_interval=interval), tmp_path, duration=DURATION, progress=False)
    L, D = res.loads, dec.loads
    assert D.m == round(DURATION / interval)
    idx = np.searchsorted(L.t, D.t - 1e-12)
    np.testing.assert_allclose(L.t[idx], D.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.diff(D.t), interval, rtol=1e-9)
    # the same deterministic run: every kept sample is the mean of the every-step samples from its label on
    k = int(round(interval / float(np.median(np.diff(L.t)))))
    assert k >= 2
    assert idx[-1] + k <= L.m
    f = np.where(L.active[..., None], L.f_W, 0.0)
    ref = np.stack([f[i:i + k].mean(axis=0) for i in idx])
    np.testing.assert_allclose(D.f_W, ref, rtol=1e-12, atol=1e-8)
    np.testing.assert_array_equal(D.active, np.stack([L.active[i:i + k].any(axis=0) for i in idx]))
    # and it differs from the plain sample of the step it is labelled with (what aliased)
    assert np.abs(D.f_W - L.f_W[idx]).max() > 1.0


def test_extract_interval_must_be_a_multiple_of_the_vehicle_step(tmp_path):
    from railcore.strict import ConfigError

    with pytest.raises(ConfigError, match="extract_interval"):
        extract(_case(extract_interval=1.5e-4), tmp_path, duration=DURATION, progress=False)


def test_extract_stops_at_a_derailment_and_keeps_the_loads(tmp_path):
    # a Y/Q limit far below the running wheels' Y/Q trips the flange-climb detector after 2 ms
    case = _case()
    case.doc["vehicle"]["solver"]["derailment"] = {"yq_limit": 1e-4, "yq_time": 0.002}
    res = extract(case, tmp_path, duration=DURATION, progress=False)
    assert "flange climb" in res.info["derailment"] or "Y/Q" in res.info["derailment"]
    assert 0 < res.loads.m < round(DURATION / 1e-4)  # what was computed up to the stop is kept
    log = read_log(res.files["loads_mcap"], strict=True)
    assert len(log.topic("/vehicle/derailment")) == 1
    assert len(log.topic("/cosim/loads")) > 0


def test_loads_from_the_log_reproduce_the_offline_track_run_bit_for_bit(extracted, tmp_path):
    res, out = extracted
    offline = run_track(_case(), res.loads, tmp_path / "offline", progress=False)
    logged = track_from_log(_case(), res.files["loads_mcap"], tmp_path / "fromlog", progress=False)
    L, t_obs = res.loads, offline.observations["t"]
    dt = np.diff(t_obs)
    # every track step observed, up to the last load sample (not beyond: no extrapolated loads)
    assert np.allclose(dt, dt[0], rtol=1e-9) and L.t[-1] - dt[0] < t_obs[-1] <= L.t[-1] + 1e-12
    for key, arr in offline.observations.items():
        assert logged.observations[key].tobytes() == arr.tobytes(), key
    assert np.abs(offline.observations["u_W_left"][..., 2]).max() > 1e-5  # the track did deflect


def test_loads_replayed_over_zenoh_reproduce_the_offline_run_bit_for_bit(extracted, tmp_path):
    import threading

    res, _ = extracted
    zs = ZenohSettings(port=free_port())
    coll = ReplayCollector(["/cosim/loads"], zs, "t1")
    try:
        th = threading.Thread(target=replay, args=(res.files["loads_mcap"],),
                              kwargs={"rate": 0.0, "topics": ["/cosim/loads"], "settings": zs, "session": "t1"})
        th.start()
        msgs = coll.wait(60)["/cosim/loads"]
        th.join()
    finally:
        coll.close()
    assert coll.count == len(msgs) == res.loads.m
    replayed = loads_from_messages(msgs)
    for name, arr in res.loads.arrays().items():
        assert getattr(replayed, name).tobytes() == arr.tobytes(), name
    a = run_track(_case(), res.loads, tmp_path / "a", t_end=0.005, progress=False)
    b = run_track(_case(), replayed, tmp_path / "b", t_end=0.005, progress=False)
    assert a.observations["u_W_right"].tobytes() == b.observations["u_W_right"].tobytes()


def test_coupled_run_on_a_very_stiff_track_matches_the_rigid_track(extracted, tmp_path):
    rigid, _ = extracted
    res = run_coupled(_case(stiff=1e4), tmp_path, transport="inprocess", scheme="gauss-seidel",
                      duration=DURATION, macro_step=5e-4, progress=False)
    log = read_log(res.files["cosim_mcap"], strict=True)
    coupled = loads_from_messages(log.topic("/cosim/loads"))
    assert coupled.m == rigid.loads.m
    scale = np.abs(rigid.loads.f_W).max()
    # the stiff track still vibrates a little (|u| ~ 5e-8 m at ~1 kHz, rail velocities ~3e-4 m/s): creepages of
    # ~2e-5, i.e. ~100-200 N of creep force at f22 ~ 1e7 N (measured 140 N, with the loads sampled at the step
    # start or at mid-step alike); a coupling that broke anything would differ by kN
    assert np.abs(coupled.f_W - rigid.loads.f_W).max() < 3e-3 * scale
    assert np.array_equal(coupled.active, rigid.loads.active)
    u = np.array([m["u_W"] for m in log.topic("/cosim/rail_state")])
    assert 0 < np.abs(u).max() < 1e-6  # the stiff track barely moves


def test_simplified_loading_carries_the_car_weight():
    import track_fe.config as tc

    case = _case()
    tcfg = tc.track_config_from_mapping(case.doc["track"], "track")
    geo = tcfg.build_geometry()
    L = simplified_loads(case, geo, (150.0, 600.0), t_end=0.01, dt=1e-3)
    assert L.m == 11 and L.n == 8
    np.testing.assert_allclose(L.f_W[..., 2].sum(axis=1), -44482.0 * 9.81, rtol=1e-12)
    # on the straight the centrifugal term vanishes; the point sits on the rail centroid (eq 21: n_e = 0)
    assert np.abs(L.f_W[..., :2]).max() < 1e-6 * 44482.0 * 9.81
    for i, sd in enumerate(L.side):
        s_c = geo.s_from_rail(int(sd), L.s_rail[:, i])
        r_c = np.asarray(geo.rail(int(sd), s_c, irregular=False).r_centroid_W)
        assert np.abs(r_c - L.p_contact_W[:, i]).max() < 1e-6


def test_inspect_plot_and_cli(extracted, tmp_path, capsys):
    res, _ = extracted
    summary = inspect(res.files["loads_mcap"])
    assert summary["complete"] and summary["topics"]["/cosim/loads"]["messages"] == res.loads.m
    assert summary["mode"]["mode"] == "extract"
    files = plot(res.files["loads_mcap"], tmp_path)
    assert [f.name for f in files] == ["wheel_forces.png"] and files[0].stat().st_size > 10_000
    from scenarios.cli import main

    assert main(["inspect", str(res.files["loads_mcap"])]) == 0
    assert '"/cosim/loads"' in capsys.readouterr().out
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(res.files["loads_mcap"].read_bytes()[:500])
    assert main(["inspect", str(bad)]) == 0  # lenient: reports the truncation
    assert '"truncated_at"' in capsys.readouterr().out


def test_real_coupled_run_through_zenoh_equals_inprocess_bit_for_bit(tmp_path):
    kw = dict(scheme="implicit", duration=2e-3, macro_step=2e-4, progress=False, tol=1e-8)
    case = _case(track_dt=1e-4)
    case.doc["vehicle"]["solver"]["dt"] = 1e-4
    case = dataclasses.replace(case, cosim=cosim_section_from_mapping({**case.doc["cosim"],
                                                                      "zenoh": {"port": free_port()}}))
    z = run_coupled(case, tmp_path / "z", transport="zenoh", **kw)
    i = run_coupled(case, tmp_path / "i", transport="inprocess", **kw)
    lz, li = (read_log(r.files["cosim_mcap"], strict=True) for r in (z, i))
    for topic in ("/cosim/loads", "/cosim/rail_state", "/cosim/coupling", "/track/observation"):
        assert lz.topic(topic) == li.topic(topic), topic
    assert z.info["result"].iterations == i.info["result"].iterations
    assert max(z.info["result"].residuals) < 1e-8
    assert "done after 10 macro steps" in (tmp_path / "z" / "track.log").read_text()


@pytest.mark.slow
def test_real_explicit_coupling_converges_to_the_implicit_result():
    """Real car + FE track, vehicle/track steps 0.1 ms: Gauss-Seidel minus implicit at the same macro step H
    shrinks about quadratically from H = 0.2 ms to 0.1 ms (measured: wheel load 9.4 kN -> 2.3 kN)."""
    from cosim.adapters import make_track
    from cosim.runner import run_inprocess
    from cosim.schemes import CouplingSettings

    case = _case(track_dt=1e-4)
    case.doc["vehicle"]["solver"]["dt"] = 1e-4
    veh = make_vehicle(case)
    cp = veh.checkpoint()
    Q = {}
    for scheme in ("implicit", "gauss-seidel"):
        for H in (1e-4, 2e-4):
            veh.restore(cp)
            run_inprocess(veh, make_track(case), CouplingSettings(scheme=scheme, macro_step=H, duration=0.0128,
                                                                  tol=1e-7, max_iter=40))
            Q[scheme, H] = veh.sim.last.wheels["Q"].copy()
    d1 = np.abs(Q["gauss-seidel", 1e-4] - Q["implicit", 1e-4]).max()
    d2 = np.abs(Q["gauss-seidel", 2e-4] - Q["implicit", 2e-4]).max()
    assert d1 < 0.1 * np.abs(Q["implicit", 1e-4]).max()
    assert d2 / d1 > 2.5  # order > 1.3
