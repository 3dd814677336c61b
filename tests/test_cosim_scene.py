"""The Foxglove scene (cosim.scene, issue 19): a log of a car moving along the case-study line (bodies on known
poses, known contact forces) -> ``railcosim scene`` -> read back with the mcap reader and decoded with each
channel's own schema: message types, frame ids resolvable through /tf, timestamps monotonic, the car's
transforms on the track centreline (oracle: track_fe's geometry evaluated here), Q and Y/Q of known loads; the
shipped Foxglove layout parses and names topics the scene writes."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cosim.log import LogWriter
from cosim.scene import SCENE_TOPICS, SceneSettings
from cosim.scene_file import write_scene
from cosim.scene_geometry import BODY_FRAMES, SceneGeometry
from railcore.strict import ConfigError, load_toml

pytest.importorskip("foxglove_schemas_protobuf")
pytest.importorskip("mcap_protobuf")

REPO = Path(__file__).resolve().parents[1]
SPEED = 16.666666666666668
Q_WHEEL, Y_WHEEL = 55.0e3, 8.0e3  # N per wheel: the loads put on the rails
U_Z = -5.0e-4  # m, rail displacement under each wheel
Q_STATE, Y_STATE = 54.0e3, 7.0e3  # N, what the logged vehicle states say (the plots show the vehicle's values)
OBS_V, OBS_L = [[-4e-4, -3e-4], [-2e-4, -1e-4]], [[1e-5, 2e-5], [3e-5, 4e-5]]  # m, (point, side)


def _scenario() -> dict:
    return {"doc": load_toml(REPO / "scenarios/suburban-short.toml"), "base_dir": str(REPO / "scenarios")}


def _synthetic_log(path: Path, *, duration: float = 0.2, states: bool = True, rail: bool = True,
                   s0: float = 330.0, scene: bool = False) -> dict:
    """A log of the car running at SPEED from car-body arc length s0 (m) in the R = 300 m curve: bodies at the
    centreline + their CG height (track frame as attitude, so every pose is known), each wheel on its rail head
    with the force (0, -+Y_WHEEL, -Q_WHEEL) in the track frame on the rail (Y outwards, Q downwards)."""
    scn = _scenario()
    sg = SceneGeometry.from_scenario(scn)
    geo, z = sg.geometry, sg.sizes
    off = np.array([0.0, z["semi_spacing"], -z["semi_spacing"]])
    off = np.concatenate([off, [z["semi_spacing"] + z["semi_wheelbase"], z["semi_spacing"] - z["semi_wheelbase"],
                                -z["semi_spacing"] + z["semi_wheelbase"], -z["semi_spacing"] - z["semi_wheelbase"]]])
    h = geo.centroid_depth + np.array([z["cg_height"][k] for k in ("car_body", "bogie", "bogie", "wheelset",
                                                                     "wheelset", "wheelset", "wheelset")])
    side = np.tile([0, 0, 1, 1], 4)
    wheel = np.repeat(np.arange(4) * 2, 4) + side
    truth = {"t": [], "s": [], "p_W": []}
    with LogWriter(path, scn, extra_metadata={"mode": {"mode": "synthetic"}}, scene=scene) as w:
        dt_l, dt_v = 1e-3, 2e-3
        for k in range(int(round(duration / dt_l)) + 1):
            t = k * dt_l
            s = s0 + SPEED * t + off
            r, A = geo.centreline(s)
            s_ws = np.repeat(s[3:], 4)
            active = np.tile([True, False, True, False], 4)
            p = np.zeros((16, 3))
            f = np.zeros((16, 3))
            s_rail = np.zeros(16)
            for sd in (0, 1):
                sel = side == sd
                rp = geo.rail(sd, s_ws[sel], irregular=False)
                p[sel], s_rail[sel] = rp.r_head_W, rp.s_rail
                _, At = geo.centreline(s_ws[sel])
                f[sel] = (-Q_WHEEL * At[:, :, 2] + (1 if sd == 0 else -1) * Y_WHEEL * At[:, :, 1])
            f[~active] = 0.0
            w.write("/cosim/loads", t, {"t": t, "step": k, "iter": 0, "side": side, "wheel": wheel, "s_rail": s_rail,
                                        "p_contact_W": p, "f_W": f, "active": active})
            if rail and k % round(dt_v / dt_l) == 0:
                # stations every 0.1 m over +-0.5 m around each wheel's contact point, u_z = U_Z (1 - ds^2)
                ds = np.round(np.arange(-5, 6) * 0.1, 12)
                act_s, act_side = s_rail[active], side[active]
                st_s = (act_s[:, None] + ds[None, :]).ravel()
                st_side = np.repeat(act_side, ds.size)
                u = np.zeros((st_s.size, 3))
                u[:, 2] = np.tile(U_Z * (1 - ds ** 2), act_s.size)
                z3 = np.zeros_like(u)
                w.write("/cosim/rail_state", t, {"t": t, "step": k, "side": st_side, "s_rail": st_s, "u_W": u,
                                                 "theta_W": z3, "du_W": z3, "dtheta_W": z3})
                w.write("/track/observation", t, {"t": t, "step": k, "s_obs": [340.0, 350.0],
                                                  "vertical": OBS_V, "lateral": OBS_L})
            if states and k % round(dt_v / dt_l) == 0:
                pw = r + A[:, :, 2] * h[:, None]
                truth["t"].append(t), truth["s"].append(s), truth["p_W"].append(pw)
                w.write("/vehicle/state", t, {"t": t, "step": k, "t_record": [t], "speed": [SPEED], "p_W": pw,
                                              "A_W": A, "s": s, "Q": np.full(8, Q_STATE), "Y": np.full(8, Y_STATE),
                                              "YQ": np.full(8, Y_STATE / Q_STATE)})
    return {k: np.array(v) for k, v in truth.items()}


def _read_scene(path: Path):
    """All messages of the scene file decoded with their channel's schema: list of (topic, schema, log_time, msg)."""
    from mcap.decoder import DecoderFactory as McapDecoderFactory
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    class JsonDecoder(McapDecoderFactory):  # JSON-Schema channels (the /plot topics): the message is JSON
        def decoder_for(self, message_encoding, schema):
            if message_encoding == "json" and schema is not None and schema.encoding == "jsonschema":
                return json.loads
            return None

    out = []
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory(), JsonDecoder()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            if schema.name.startswith("railcosim."):  # our numeric topics (1-d fields here): as a dict
                vals = {f.name: getattr(decoded, f.name) for f in decoded.DESCRIPTOR.fields}
                decoded = {k: v if isinstance(v, (int, float, bool, str)) else list(v) for k, v in vals.items()}
            out.append((channel.topic, schema.name, channel.message_encoding, message.log_time, decoded))
    return out


def _quat_to_R(q) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("scene")
    truth = _synthetic_log(d / "run.mcap")
    info = write_scene(d / "run.mcap", d / "scene.mcap")
    return truth, info, _read_scene(d / "scene.mcap"), d


def test_every_message_decodes_with_its_declared_schema(scene):
    _, info, msgs, _ = scene
    expect = {"/tf": "foxglove.FrameTransforms", "/scene/track": "foxglove.SceneUpdate",
              "/scene/rails": "foxglove.SceneUpdate",
              "/scene/vehicle": "foxglove.SceneUpdate", "/scene/contact": "foxglove.SceneUpdate",
              "/scene/labels": "foxglove.SceneUpdate"}
    seen = {}
    for topic, schema, enc, _, m in msgs:
        seen.setdefault(topic, 0)
        seen[topic] += 1
        if topic in expect:
            assert enc == "protobuf" and schema == expect[topic] == type(m).DESCRIPTOR.full_name
        else:
            assert topic.startswith("/plot/") and isinstance(m, dict)
    assert set(seen) == set(SCENE_TOPICS)
    # 0.2 s at 50 Hz: frames at t = 0, 0.02, ..., 0.2
    assert info["frames"] == seen["/tf"] == 11
    assert seen["/plot/wheels"] == 101  # every vehicle state (500 Hz)
    assert seen["/scene/track"] == seen["/scene/vehicle"] == 1  # every 2 s (static_every)
    assert seen["/scene/rails"] == seen["/scene/contact"] == seen["/scene/labels"] == 11
    assert seen["/plot/rail"] == seen["/plot/observation"] == 101  # rail states and observations every 2 ms


def test_frame_ids_resolve_through_the_transforms_and_times_increase(scene):
    _, _, msgs, _ = scene
    parents = {}
    for topic, _, _, _, m in msgs:
        if topic == "/tf":
            for ft in m.transforms:
                parents[ft.child_frame_id] = ft.parent_frame_id
    assert parents == {"track": "world", **{b: "track" for b in BODY_FRAMES}}
    frames = {"world", *parents}
    last: dict[str, int] = {}
    for topic, _, _, t, m in msgs:
        assert t >= last.get(topic, -1), topic
        last[topic] = t
        if topic.startswith("/scene/"):
            for e in m.entities:
                assert e.frame_id in frames
                assert e.timestamp.ToNanoseconds() == t
        if topic == "/tf":
            assert all(ft.timestamp.ToNanoseconds() == t for ft in m.transforms)


def test_the_car_follows_the_track_centreline_within_a_millimetre(scene):
    truth, _, msgs, _ = scene
    geo = SceneGeometry.from_scenario(_scenario()).geometry
    tfs = [(t, m) for topic, _, _, t, m in msgs if topic == "/tf"]
    for t_ns, m in tfs:
        i = int(np.argmin(np.abs(truth["t"] - t_ns * 1e-9)))
        assert abs(truth["t"][i] - t_ns * 1e-9) < 1e-9
        T = {ft.child_frame_id: ft for ft in m.transforms}
        r_c, A_T = geo.centreline(truth["s"][i, :1])
        tr = T["track"].translation
        assert np.linalg.norm(np.array([tr.x, tr.y, tr.z]) - r_c[0]) < 1e-3
        assert np.abs(_quat_to_R(T["track"].rotation) - A_T[0]).max() < 1e-6
        # world pose of every body = track transform o body transform = the logged CG position
        R_T = _quat_to_R(T["track"].rotation)
        for b, name in enumerate(BODY_FRAMES):
            tb = T[name].translation
            p = np.array([tr.x, tr.y, tr.z]) + R_T @ np.array([tb.x, tb.y, tb.z])
            assert np.linalg.norm(p - truth["p_W"][i, b]) < 1e-3


def test_contact_arrows_carry_the_applied_forces_and_the_plots_the_vehicle_values(scene):
    _, _, msgs, _ = scene
    contact = [m for topic, _, _, _, m in msgs if topic == "/scene/contact"]
    cfg = SceneSettings()
    for m in contact:
        e = m.entities[0]
        assert len(e.arrows) == 8  # one active point per wheel
        for a in e.arrows:
            L = a.shaft_length + a.head_length
            assert math.isclose(L, math.hypot(Q_WHEEL, Y_WHEEL) * cfg.force_scale, rel_tol=1e-9)
    wheels = [m for topic, _, _, _, m in msgs if topic == "/plot/wheels"]
    for m in wheels:
        assert m["Q"] == [Q_STATE] * 8 and m["Y"] == [Y_STATE] * 8 and m["YQ"] == [Y_STATE / Q_STATE] * 8


def test_rail_displacement_under_the_wheels_and_at_the_observation_points(scene):
    _, _, msgs, _ = scene
    under = [m for topic, _, _, _, m in msgs if topic == "/plot/rail"]
    obs = [m for topic, _, _, _, m in msgs if topic == "/plot/observation"]
    assert under and obs
    for m in under:  # each wheel sits on a station: the logged value itself
        np.testing.assert_allclose(m["u_z_wheel"], U_Z, rtol=1e-12)
    for m in obs:
        assert m["s_obs"] == [340.0, 350.0]
        np.testing.assert_array_equal(m["vertical"], np.ravel(OBS_V))
        np.testing.assert_array_equal(m["lateral"], np.ravel(OBS_L))
    # the displaced rail lines: 4 runs of 11 stations per rail, each point the design rail head + scale * u
    geo = SceneGeometry.from_scenario(_scenario()).geometry
    k = SceneSettings().rail_scale
    for topic, _, _, _t, m in msgs:
        if topic == "/scene/rails":
            assert m.entities[0].id == "rails/displaced"
            e = m.entities[0]
            assert len(e.lines) == 8 and all(len(ln.points) == 11 for ln in e.lines)
            pts = np.array([[p.x, p.y, p.z] for p in e.lines[0].points])
            # the middle point of the first run is a wheel's contact point, on the rail head, moved by k U_Z
            from scipy.spatial import cKDTree

            head = geo.rail(0, np.linspace(300.0, 360.0, 60001), irregular=False).r_head_W
            d, _ = cKDTree(head).query(pts[5] - np.array([0.0, 0.0, k * U_Z]))
            assert d < 2e-3
            assert len(e.spheres) == 4  # 2 observation points x 2 rails


def test_scene_without_vehicle_states_places_the_bodies_from_the_contact_points(tmp_path):
    truth = _synthetic_log(tmp_path / "track.mcap", duration=0.1, states=False, rail=False)
    info = write_scene(tmp_path / "track.mcap", tmp_path / "scene.mcap")
    assert not info["vehicle_states"] and info["frames"] == 6
    geo = SceneGeometry.from_scenario(_scenario()).geometry
    msgs = _read_scene(tmp_path / "scene.mcap")
    # Q and Y from the loads (Y outwards on both rails), at every load sample (1 kHz = plot_rate)
    wheels = [m for topic, _, _, _, m in msgs if topic == "/plot/wheels"]
    assert len(wheels) == 101
    for m in wheels:
        np.testing.assert_allclose(m["Q"], Q_WHEEL, rtol=1e-9)
        np.testing.assert_allclose(m["Y"], Y_WHEEL, rtol=1e-9)
        np.testing.assert_allclose(m["YQ"], Y_WHEEL / Q_WHEEL, rtol=1e-9)
    for topic, _, _, t, m in msgs:
        if topic == "/tf":
            T = {ft.child_frame_id: ft for ft in m.transforms}
            # the car centre is the mean of its wheelsets' contact arc lengths = s0 + V t exactly here
            r_c, _ = geo.centreline([330.0 + SPEED * t * 1e-9])
            tr = T["track"].translation
            assert np.linalg.norm(np.array([tr.x, tr.y, tr.z]) - r_c[0]) < 1e-3
    assert truth["t"].size == 0


def test_a_log_linked_to_the_extract_logs_loads_gives_the_same_scene(tmp_path):
    """realistic.mcap holds no loads of its own (cosim.logread.LOADS_LINK to extract/loads.mcap): its scene is
    that of a log with those loads (the loads are read through the link)."""
    from cosim.logread import LOADS_LINK, loads_link, read_log

    _synthetic_log(tmp_path / "extract" / "loads.mcap", duration=0.1, states=False, rail=False)
    linked = tmp_path / "realistic.mcap"
    with LogWriter(linked, _scenario(), extra_metadata={LOADS_LINK: loads_link(linked, tmp_path / "extract" /
                                                                                "loads.mcap")}) as w:
        w.write("/track/observation", 0.0, {"t": 0.0, "step": 0, "s_obs": [340.0, 350.0], "vertical": OBS_V,
                                            "lateral": OBS_L})
    assert not read_log(linked, topics={"/track/observation"}).messages.get("/cosim/loads")
    a = write_scene(tmp_path / "extract" / "loads.mcap", tmp_path / "a.mcap")
    b = write_scene(linked, tmp_path / "b.mcap")
    assert a["frames"] == b["frames"] == 6

    def contact(path):
        return [m.SerializeToString() for topic, _, _, _, m in _read_scene(path) if topic == "/scene/contact"]

    assert contact(tmp_path / "a.mcap") == contact(tmp_path / "b.mcap") and len(contact(tmp_path / "b.mcap")) == 6


def test_the_scene_written_during_the_run_equals_the_offline_scene(scene, tmp_path):
    """[cosim] scene = true: LogWriter feeds cosim.scene as the messages come; same frames as railcosim scene."""
    _, _, offline, _ = scene
    _synthetic_log(tmp_path / "run.mcap", scene=True)
    live = [x for x in _read_scene(tmp_path / "run.mcap") if x[0] in SCENE_TOPICS]

    def key(x):
        topic, schema, enc, t, m = x
        return topic, schema, t, (m.SerializeToString() if hasattr(m, "SerializeToString") else json.dumps(m))

    # the messages carry the same content (the publish times and the arrival order differ)
    assert sorted(map(key, live)) == sorted(map(key, offline))


def test_scene_refuses_a_log_without_loads_and_leaves_no_file(tmp_path):
    with LogWriter(tmp_path / "empty.mcap", _scenario()) as w:
        w.write("/cosim/coupling", 0.0, {"t": 0.0, "step": 0, "iterations": 1, "residuals": [0.0]})
    with pytest.raises(ConfigError, match="no /cosim/loads"):
        write_scene(tmp_path / "empty.mcap", tmp_path / "scene.mcap")
    assert not (tmp_path / "scene.mcap").exists()


def test_cli_scene_and_settings_errors(scene, tmp_path, capsys):
    from scenarios.cli import main

    _, _, _, d = scene
    assert main(["scene", str(d / "run.mcap"), "--out", str(tmp_path / "s.mcap"), "--rate", "10"]) == 0
    assert "frames" in capsys.readouterr().out and (tmp_path / "s.mcap").is_file()
    assert main(["scene", str(d / "run.mcap"), "--out", str(tmp_path / "t.mcap"), "--rate", "-1"]) == 2
    assert "rate" in capsys.readouterr().err and not (tmp_path / "t.mcap").exists()


def test_layout_parses_and_references_scene_topics(scene):
    layout = json.loads((REPO / "docs/foxglove-layout.json").read_text())
    cfg = layout["configById"]
    three = [v for k, v in cfg.items() if k.startswith("3D!")]
    plots = [v for k, v in cfg.items() if k.startswith("Plot!")]
    assert len(three) == 1 and len(plots) >= 3
    assert set(three[0]["topics"]) <= set(SCENE_TOPICS) and three[0]["followTf"] in ("track", "car_body")
    paths = [p["value"] for pl in plots for p in pl["paths"]]
    assert paths and all(p.split(".")[0] in SCENE_TOPICS for p in paths)
    assert {p.split(".")[0] for p in paths} == {"/plot/wheels", "/plot/rail", "/plot/observation"}
    # every plotted field exists in the scene's messages, with the index in range
    _, _, msgs, _ = scene
    fields: dict[str, dict] = {}
    for topic, _, _, _, m in msgs:
        if topic.startswith("/plot/"):
            for k, v in m.items():
                fields.setdefault(topic, {})[k] = len(v) if isinstance(v, list) else 1
    for p in paths:
        topic, rest = p.split(".", 1)
        name, idx = rest.rstrip("]").split("[")
        assert int(idx) < fields[topic][name], p

    def panels(node):
        if isinstance(node, str):
            return {node}
        return panels(node["first"]) | panels(node["second"])

    assert panels(layout["layout"]) == set(cfg)


@pytest.mark.slow
def test_real_extract_run_with_the_scene_written_during_the_run(tmp_path):
    """A real (short) vehicle run on the rigid track with [cosim] scene = true: the log holds the scene, every
    message decodes, the car's frames follow the centreline and the car body's attitude in the track frame is
    small."""
    from cosim.adapters import RealCase
    from cosim.config import cosim_section_from_mapping
    from cosim.logread import read_log
    from cosim.modes import extract

    doc = load_toml(REPO / "scenarios/suburban-short.toml")
    doc["vehicle"] = {"run": {"s_start": 330.0}, "solver": {"settle_time": 1.0}}  # in the R = 300 m curve
    doc["cosim"] = {"scene": True, "extract_interval": 5e-4}
    case = RealCase(doc, str(REPO / "scenarios"), cosim_section_from_mapping(doc["cosim"]))
    res = extract(case, tmp_path, duration=0.1, progress=False)
    path = res.files["loads_mcap"]
    msgs = _read_scene(path)
    # no rail states or observations on a rigid track
    assert {m[0] for m in msgs} >= set(SCENE_TOPICS) - {"/plot/rail", "/plot/observation"}
    log = read_log(path)
    sg = SceneGeometry.from_scenario(log.scenario)
    # (the loads-derived Q, Y equalled the vehicle's to 1.5e-7 with point samples; since the interval-mean records
    # of 3d8ce9c a record and a load sample average different intervals, so that check is not made here)
    assert len(log.topic("/vehicle/state")) >= 9 and sg.nadal > 0
    states = {round(st["t_record"][0] * 1e9): st for st in log.topic("/vehicle/state")}
    for topic, _, _, t, m in msgs:
        if topic == "/tf":
            T = {ft.child_frame_id: ft for ft in m.transforms}
            st = states[t]
            r_c, _ = sg.frame_at([st["s"][0]])
            tr = T["track"].translation
            assert np.linalg.norm(np.array([tr.x, tr.y, tr.z]) - r_c[0]) < 1e-3
            R = _quat_to_R(T["car_body"].rotation)  # the car body's attitude in the track frame: small angles
            assert np.abs(R - np.eye(3)).max() < 0.05


def test_quaternions_match_scipy_for_any_rotation():
    """cosim.scene_geometry.quaternion_xyzw against scipy's Rotation (the oracle), incl. the half turns a spinning
    wheelset passes."""
    from scipy.spatial.transform import Rotation

    from cosim.scene_geometry import quaternion_xyzw

    rng = np.random.default_rng(3)
    R = Rotation.random(2000, random_state=rng)
    half = Rotation.from_rotvec(np.pi * np.eye(3)) * Rotation.from_rotvec([[0, 0.01, 0], [0.01, 0, 0], [0, 0, 0]])
    for rot in (R, half, Rotation.from_rotvec(np.pi * np.eye(3)), Rotation.identity(3)):
        q = quaternion_xyzw(rot.as_matrix())
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), rot.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
