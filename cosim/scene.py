"""The run as a Foxglove 3D scene: car body, bogies, wheelsets, rails, contact patches and forces (issue 19).

Written with Foxglove's well-known schemas (``foxglove_schemas_protobuf``, protobuf encoding) into MCAP by
``railcosim scene LOG.mcap --out scene.mcap`` (:func:`cosim.scene_file.write_scene`, from any railcosim log) or
during a run (``[cosim] scene = true``: :class:`SceneStream` is fed by the log writer, the scene topics land in the
run's own log). Open either file in Foxglove with ``docs/foxglove-layout.json``.

Topics (log time = simulated time, ns; every frame ``rate`` Hz, default 50):

======================  ====================================================================================
``/tf``                 ``foxglove.FrameTransforms``: ``world`` -> ``track`` (the track frame A_T at the car
                        body's centreline arc length, origin on the centreline r_c) -> ``car_body``,
                        ``bogie_front``, ``bogie_rear``, ``wheelset_1`` .. ``wheelset_4`` (body CG, body axes)
``/scene/track``        ``foxglove.SceneUpdate``: design rail heads over the meshed window and the sleepers (every
                        ``static_every`` s, lifetime 0: a topic of its own, so Foxglove's seek shows it at once)
``/scene/rails``        ``foxglove.SceneUpdate``: the displaced rails (every frame, displacement x ``rail_scale``)
                        at the logged rail-state stations; markers at the observation points
``/scene/vehicle``      ``foxglove.SceneUpdate``: boxes and cylinders in the body frames (:func:`body_sizes`,
                        frame-locked, every ``static_every`` s)
``/scene/contact``      ``foxglove.SceneUpdate``: per active contact point the force on the rail as an arrow
                        (``force_scale`` m/N) ending at the contact point and the contact ellipse (semi-axes a,
                        b, when the log has them), coloured by the wheel's Y/Q against Nadal's limit; a Y/Q text
                        per wheel
``/scene/labels``       ``foxglove.SceneUpdate``: time, position, speed and the scales as text in ``track``
``/plot/wheels``        Q, Y, Y/Q (N, N, -) per wheel ``w = 2 * wheelset + side``: the vehicle's own values of each
                        ``/vehicle/state``; for logs without vehicle states from the contact loads, at most
                        ``plot_rate`` Hz (for the plot panels)
``/plot/rail``          ``u_z_wheel`` (8,) m: vertical rail displacement under each wheel from the rail-state
                        stations (coupled runs)
``/plot/observation``   ``s_obs`` (p,) m, ``vertical``/``lateral`` (p*2,) m (index 2 point + side): the rail
                        displacements at the observation points
======================  ====================================================================================

Where the pieces come from: the track geometry is rebuilt from the scenario the log records in its ``scenario``
metadata (``doc`` = the scenario TOML mapping, ``base_dir`` for its relative paths: ``[track]`` and
``[vehicle] file``), not from the log's messages. Body poses come from ``/vehicle/state`` (``p_W``, ``s``, and
``A_W`` when logged; without ``A_W`` a body takes the track frame at its own arc length); a log without
``/vehicle/state`` (the FE-track-only runs) places the wheelsets at the centreline arc length of their contact
points and the bogies and car body between them. Contact points and forces: ``/cosim/loads``. Rail displacement:
``/cosim/rail_state`` (coupled runs), else only the observation points of ``/track/observation``.

Without vehicle states Q, Y and Y/Q come from the loads as :mod:`vehicle_mbs.outputs` defines them (with point
samples they equalled the vehicle's values to 1.5e-7; since the records and extracted loads are interval means they
average different intervals): Q = -sum f_W . zeta_c over the wheel's active points (f_W the force
on the rail), Y = +/- sum f_W . eta_c (left wheel +, right wheel -: positive towards the outside of the rail), with
the track frame at the wheelset's arc length (the mean of its active contact points').
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .scene_geometry import (
    AXLE_DIAMETER,
    BODY_FRAMES,
    WHEEL_WIDTH,
    SceneGeometry,
    nadal_colour,
    quaternion_xyzw,
    wheel_forces,
    x_axis_to,
)
from .scene_messages import FoxgloveMessages

__all__ = ["SCENE_TOPICS", "SceneSettings", "SceneStream"]

SCENE_TOPICS = ("/tf", "/scene/track", "/scene/rails", "/scene/vehicle", "/scene/contact", "/scene/labels",
                "/plot/wheels",
                "/plot/rail", "/plot/observation")


@dataclass(frozen=True)
class SceneSettings:
    """Scene rates and scales: ``rate`` Hz frames, ``plot_rate`` Hz plot samples at most, ``rail_scale`` (-)
    magnification of the rail displacement, ``force_scale`` m/N arrow length (1e-5: 1 m = 100 kN),
    ``static_every`` s between re-sends of the static track (Foxglove shows it after a seek), ``ds_rail`` m
    spacing of the design rail polylines."""

    rate: float = 50.0
    plot_rate: float = 1000.0
    rail_scale: float = 100.0
    force_scale: float = 1.0e-5
    static_every: float = 2.0
    ds_rail: float = 0.5

    def __post_init__(self) -> None:
        from railcore.strict import ConfigError

        for name in ("rate", "plot_rate", "rail_scale", "force_scale", "static_every", "ds_rail"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"scene {name} = {v!r} must be a finite number > 0.")


class SceneStream:
    """Turns a run's log messages, fed in log-time order by :meth:`feed`, into scene messages.

    A frame is emitted at the first ``/vehicle/state`` (or, for logs without vehicle states, ``/cosim/loads``)
    message at or after each multiple of 1 / ``rate``; it shows that state with the latest load sample and rail
    state (zero-order hold, what the contact model does over a step). :meth:`feed` returns a list of
    ``(topic, t, message)``: foxglove protobuf messages for the scene topics, dicts for ``/plot/*``."""

    def __init__(self, sg: SceneGeometry, settings: SceneSettings | None = None, *, vehicle_states: bool = True):
        self.sg, self.cfg = sg, settings or SceneSettings()
        self.vehicle_states = vehicle_states
        self.m = FoxgloveMessages()
        # recent load samples and rail states (t s, data): a frame shows the ones at its vehicle state's time
        self._loads_buf: deque = deque(maxlen=1024)
        self._rail_buf: deque = deque(maxlen=16)
        self._loads: dict | None = None
        self._rail: dict | None = None
        self._obs: dict | None = None
        self._k_frame = -1
        self._k_plot = {"wheels": -1, "rail": -1, "rail_wheels": -1}
        self._t_static = -math.inf
        self._wheel = (np.zeros(8), np.zeros(8), np.zeros(8))
        self.frames = 0
        self.wall = 0.0

    @classmethod
    def from_scenario(cls, meta: Mapping[str, Any], settings: SceneSettings | None = None, **kw) -> SceneStream:
        return cls(SceneGeometry.from_scenario(meta), settings, **kw)

    # ------------------------------------------------------------------ input
    def feed(self, topic: str, t: float, data: Mapping[str, Any]) -> list[tuple[str, float, Any]]:
        """The scene messages due after the log message ``data`` on ``topic`` at ``t`` (s); ``self.wall`` (s)
        accumulates the time spent here."""
        c = time.perf_counter()
        try:
            return self._feed(topic, t, data)
        finally:
            self.wall += time.perf_counter() - c

    def _feed(self, topic: str, t: float, data: Mapping[str, Any]) -> list[tuple[str, float, Any]]:
        out: list[tuple[str, float, Any]] = []
        if topic == "/cosim/loads":
            self._loads = data
            self._loads_buf.append((t, data))
            if not self.vehicle_states:  # a track-only log: Q, Y from the loads
                kp = math.floor(t * self.cfg.plot_rate + 1e-6)
                if kp > self._k_plot["wheels"]:
                    self._k_plot["wheels"] = kp
                    Q, Y, YQ = wheel_forces(self.sg, data["side"], data["wheel"], data["s_rail"], data["f_W"],
                                            data["active"])
                    out.append(("/plot/wheels", t, {"t": t, "Q": Q, "Y": Y, "YQ": YQ}))
                out += self._maybe_frame(t, None)
        elif topic == "/cosim/rail_state":
            self._rail = data
            self._rail_buf.append((t, data))
            kp = math.floor(t * self.cfg.plot_rate + 1e-6)
            if kp > self._k_plot["rail_wheels"] and self._loads is not None:
                self._k_plot["rail_wheels"] = kp
                out.append(("/plot/rail", t, {"t": t, "u_z_wheel": self._rail_under_wheels()}))
        elif topic == "/track/observation":
            self._obs = data
            kp = math.floor(t * self.cfg.plot_rate + 1e-6)
            if kp > self._k_plot["rail"] and "vertical" in data:
                self._k_plot["rail"] = kp
                out.append(("/plot/observation", t, {"t": t, "s_obs": np.asarray(data.get("s_obs", data.get("s", [])),
                                                                                    float),
                                              "vertical": np.asarray(data["vertical"], float).ravel(),
                                              "lateral": np.asarray(data["lateral"], float).ravel()}))
        elif topic == "/vehicle/state" and self.vehicle_states:
            # the state is that of the vehicle's last recorded output (t_record <= the message's time)
            tr = data.get("t_record")
            t_s = float(np.ravel(tr)[0]) if tr is not None else t
            kp = math.floor(t_s * self.cfg.plot_rate + 1e-6)
            if "Q" in data and kp > self._k_plot["wheels"]:  # the vehicle's own Q, Y, Y/Q
                self._k_plot["wheels"] = kp
                out.append(("/plot/wheels", t_s, {"t": t_s, **{k: np.asarray(data[k], float).ravel()
                                                               for k in ("Q", "Y", "YQ")}}))
            out += self._maybe_frame(t_s, data)
        return out

    @staticmethod
    def _at(buf: deque, t: float):
        """The latest buffered (time, data) item at or before ``t`` (the earliest if none is)."""
        pick = buf[0][1] if buf else None
        for ti, d in reversed(buf):
            if ti <= t + 1e-9:
                return d
        return pick

    def _maybe_frame(self, t: float, state) -> list:
        k = math.floor(t * self.cfg.rate + 1e-6)
        if k <= self._k_frame:
            return []
        self._k_frame = k
        latest = (self._loads, self._rail)
        self._loads, self._rail = self._at(self._loads_buf, t), self._at(self._rail_buf, t)
        L = self._loads
        if state is not None and "Q" in state:
            self._wheel = tuple(np.asarray(state[k], float).ravel() for k in ("Q", "Y", "YQ"))
        elif L is not None:
            self._wheel = wheel_forces(self.sg, L["side"], L["wheel"], L["s_rail"], L["f_W"], L["active"])
        try:
            return self.frame(t, state)
        finally:
            self._loads, self._rail = latest

    # ------------------------------------------------------------------ pieces
    def _rail_under_wheels(self) -> np.ndarray:
        """Vertical rail displacement (m, world z) at each wheel's most loaded contact point (8,), linear in the
        rail-state stations (NaN without contact or outside the stations)."""
        r, L = self._rail, self._loads
        side, s = np.asarray(r["side"], int), np.asarray(r["s_rail"], float)
        uz = np.asarray(r["u_W"], float).reshape(-1, 3)[:, 2]
        out = np.full(8, np.nan)
        act = np.asarray(L["active"], bool)
        f = np.linalg.norm(np.asarray(L["f_W"], float).reshape(-1, 3), axis=1)
        wheel, lside, ls = np.asarray(L["wheel"], int), np.asarray(L["side"], int), np.asarray(L["s_rail"], float)
        for w in range(8):
            idx = np.flatnonzero((wheel == w) & act)
            if idx.size == 0:
                continue
            j = idx[np.argmax(f[idx])]
            sel = side == lside[j]
            ss, order = s[sel], np.argsort(s[sel])
            if ss.size and ss[order[0]] <= ls[j] <= ss[order[-1]]:
                out[w] = np.interp(ls[j], ss[order], uz[sel][order])
        return out

    def _body_poses(self, state) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """(s_car m, s (7,) m, p_W (7,3) m, A_W (7,3,3)) from a vehicle state, else from the load sample."""
        sg = self.sg
        if state is not None:
            s = np.asarray(state["s"], float).reshape(7)
            p = np.asarray(state["p_W"], float).reshape(7, 3)
            if "A_W" in state:
                A = np.asarray(state["A_W"], float).reshape(7, 3, 3)
            else:
                A = sg.frame_at(s)[1]
            return float(s[0]), s, p, A
        L = self._loads
        side, wheel = np.asarray(L["side"], int), np.asarray(L["wheel"], int)
        act = np.asarray(L["active"], bool)
        s_c = sg.s_of_rail(side, np.asarray(L["s_rail"], float))
        s_ws = np.array([s_c[(wheel // 2 == i) & act].mean() if ((wheel // 2 == i) & act).any()
                         else s_c[wheel // 2 == i].mean() for i in range(4)])
        s = np.concatenate([[s_ws.mean()], [s_ws[:2].mean(), s_ws[2:].mean()], s_ws])
        r, A = sg.frame_at(s)
        z = sg.geometry.centroid_depth + np.array([sg.sizes["cg_height"][k] for k in
                                                   ("car_body", "bogie", "bogie", "wheelset", "wheelset",
                                                    "wheelset", "wheelset")])
        return float(s[0]), s, r + A[:, :, 2] * z[:, None], A

    def frame(self, t: float, state) -> list[tuple[str, float, Any]]:
        """The scene messages of one frame at time ``t`` (s) for the vehicle ``state`` (None: from the loads)."""
        if state is None and self._loads is None:
            return []
        pb, m, cfg, sg = self.m.pb, self.m, self.cfg, self.sg
        t_ns = int(round(t * 1e9))
        s_car, _, p, A = self._body_poses(state)
        r_T, A_T = sg.frame_at(s_car)
        r_T, A_T = r_T[0], A_T[0]
        out: list[tuple[str, float, Any]] = []
        # /tf: world -> track (at the car) -> bodies
        tfs = pb["FTs"]()
        q_T = quaternion_xyzw(A_T)
        rel_p = (p - r_T) @ A_T  # A_T^T (p - r_T), row-wise
        q_b = quaternion_xyzw(np.einsum("ji,njk->nik", A_T, A))
        for parent, child, tr, q in [("world", "track", r_T, q_T)] + [
                ("track", BODY_FRAMES[i], rel_p[i], q_b[i]) for i in range(7)]:
            ft = tfs.transforms.add(parent_frame_id=parent, child_frame_id=child)
            ft.timestamp.FromNanoseconds(t_ns)
            ft.translation.x, ft.translation.y, ft.translation.z = (float(v) for v in tr)
            ft.rotation.x, ft.rotation.y, ft.rotation.z, ft.rotation.w = (float(v) for v in q)
        out.append(("/tf", t, tfs))
        if t - self._t_static >= cfg.static_every - 1e-9:
            self._t_static = t
            out.append(("/scene/track", t, self._static_track(t_ns)))
            out.append(("/scene/vehicle", t, self._vehicle_entities(t_ns)))
        out.append(("/scene/rails", t, self._rail_entities(t_ns)))
        out.append(("/scene/contact", t, self._contact_entities(t_ns, state)))
        speed = float(np.asarray(state["speed"]).ravel()[0]) if state is not None and "speed" in state else None
        lab = pb["Update"]()
        e = lab.entities.add()
        e.CopyFrom(m.entity(t_ns, "track", "labels"))
        txt = f"t = {t:.3f} s   s = {s_car:.2f} m" + (f"   v = {3.6 * speed:.1f} km/h" if speed else "")
        txt += (f"\nrail displacement x {cfg.rail_scale:g}   force arrows 1 m = {1e-3 / cfg.force_scale:g} kN"
                f"\nY/Q colour: green 0, red at Nadal's limit {sg.nadal:.2f}, magenta above")
        e.texts.append(m.text((0.0, 0.0, 4.5), txt, 13.0))
        out.append(("/scene/labels", t, lab))
        self.frames += 1
        return out

    def _static_track(self, t_ns: int):
        """Design rail heads (line strips every ds_rail over the meshed window) and the sleepers (boxes)."""
        pb, m, sg = self.m.pb, self.m, self.sg
        geo = sg.geometry
        s0, s1 = float(sg.sleeper_s[0]), float(sg.sleeper_s[-1])
        s = np.linspace(s0, s1, max(2, int(math.ceil((s1 - s0) / self.cfg.ds_rail)) + 1))
        up = pb["Update"]()
        e = up.entities.add()
        e.CopyFrom(m.entity(t_ns, "world", "rails/design"))
        for sd in (0, 1):
            e.lines.append(m.line(geo.rail(sd, s, irregular=False).r_head_W, (0.75, 0.75, 0.8, 1.0), 0.07))
        e2 = up.entities.add()
        e2.CopyFrom(m.entity(t_ns, "world", "sleepers"))
        r, A = sg.frame_at(sg.sleeper_s)
        c = r - A[:, :, 2] * sg.sleeper_depth
        q = quaternion_xyzw(A)
        size = pb["V3"](x=sg.sleeper_size[0], y=sg.sleeper_size[1], z=sg.sleeper_size[2])
        col = m.color((0.55, 0.55, 0.5, 1.0))
        for ci, qi in zip(c.tolist(), q.tolist()):
            e2.cubes.append(pb["Cube"](pose=m.pose(ci, qi), size=size, color=col))
        return up

    def _rail_entities(self, t_ns: int):
        """Displaced rail heads (x rail_scale) along the contiguous runs of rail-state stations; spheres at the
        observation points with their displacement."""
        pb, m, sg, k = self.m.pb, self.m, self.sg, self.cfg.rail_scale
        geo = sg.geometry
        up = pb["Update"]()
        e = up.entities.add()
        e.CopyFrom(m.entity(t_ns, "world", "rails/displaced"))
        r = self._rail
        if r is not None:
            side, s_r = np.asarray(r["side"], int), np.asarray(r["s_rail"], float)
            u = np.asarray(r["u_W"], float).reshape(-1, 3)
            for sd in (0, 1):
                sel = np.flatnonzero(side == sd)
                if sel.size < 2:
                    continue
                sel = sel[np.argsort(s_r[sel])]
                ss = s_r[sel]
                gap = np.diff(ss)
                step = np.median(gap[gap > 0]) if (gap > 0).any() else 0.0
                cuts = np.flatnonzero(gap > 1.5 * step) + 1
                head = geo.rail(sd, sg.s_of_rail(np.full(ss.size, sd), ss), irregular=False).r_head_W
                pts = head + k * u[sel]
                for grp in np.split(np.arange(ss.size), cuts):
                    if grp.size >= 2:
                        e.lines.append(m.line(pts[grp], (1.0, 0.55, 0.0, 1.0), 0.04))
        ob = self._obs
        if ob is not None and "vertical" in ob:
            s_obs = np.asarray(ob.get("s_obs", ob.get("s", [])), float)
            vert = np.asarray(ob["vertical"], float).reshape(-1, 2)
            lat = np.asarray(ob["lateral"], float).reshape(-1, 2)
            for sd in (0, 1):
                if not s_obs.size:
                    break
                rp = geo.rail(sd, s_obs, irregular=False)
                lat_dir = np.cross(np.array([0.0, 0.0, 1.0]), rp.A_rail_W[:, :, 0])
                pts = rp.r_head_W + k * (vert[:, sd, None] * np.array([0.0, 0.0, 1.0]) + lat[:, sd, None] * lat_dir)
                for j, pt in enumerate(pts):
                    e.spheres.append(pb["Sphere"](pose=m.pose(pt), size=pb["V3"](x=0.08, y=0.08, z=0.08),
                                                  color=m.color((0.2, 0.6, 1.0, 1.0))))
                    e.texts.append(m.text(pt + np.array([0.0, 0.0, 0.3]),
                                          f"{'LR'[sd]} s={s_obs[j]:g} m: u_z {1e3 * vert[j, sd]:.2f} mm", 11.0,
                                          (0.6, 0.8, 1.0, 1.0)))
        return up

    def _vehicle_entities(self, t_ns: int):
        """Boxes and cylinders in the body frames (frame-locked: they move with /tf)."""
        pb, m, z = self.m.pb, self.m, self.sizes
        up = pb["Update"]()
        V3 = pb["V3"]
        for i, name in enumerate(BODY_FRAMES):
            e = up.entities.add()
            e.CopyFrom(m.entity(t_ns, name, name, frame_locked=True))
            if i == 0:
                e.cubes.append(pb["Cube"](pose=m.pose(), size=V3(x=z["car_body"][0], y=z["car_body"][1],
                                                                  z=z["car_body"][2]),
                                          color=m.color((0.3, 0.45, 0.7, 0.35))))
            elif i < 3:
                e.cubes.append(pb["Cube"](pose=m.pose(), size=V3(x=z["bogie"][0], y=z["bogie"][1], z=z["bogie"][2]),
                                          color=m.color((0.35, 0.35, 0.35, 0.8))))
            else:
                qy = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))  # cylinder axis z -> body y
                d = 2 * z["wheel_radius"]
                for y in (z["wheel_y"], -z["wheel_y"]):
                    e.cylinders.append(pb["Cylinder"](pose=m.pose((0.0, y, 0.0), qy), size=V3(x=d, y=d, z=WHEEL_WIDTH),
                                                      bottom_scale=1.0, top_scale=1.0,
                                                      color=m.color((0.6, 0.6, 0.62, 1.0))))
                e.cylinders.append(pb["Cylinder"](pose=m.pose((0.0, 0.0, 0.0), qy),
                                                  size=V3(x=AXLE_DIAMETER, y=AXLE_DIAMETER, z=z["axle_length"]),
                                                  bottom_scale=1.0, top_scale=1.0, color=m.color((0.4, 0.4, 0.4, 1.0))))
                # a spoke, so that the wheel's rotation shows
                e.cubes.append(pb["Cube"](pose=m.pose((0.0, z["wheel_y"] + 0.5 * WHEEL_WIDTH + 0.005, 0.0)),
                                          size=V3(x=d * 0.9, y=0.01, z=0.05), color=m.color((0.9, 0.2, 0.2, 1.0))))
        return up

    @property
    def sizes(self) -> dict:
        return self.sg.sizes

    def _contact_entities(self, t_ns: int, state):
        """Per active contact point: force on the rail (arrow ending at the point), contact ellipse; Y/Q text."""
        pb, m, cfg, sg = self.m.pb, self.m, self.cfg, self.sg
        up = pb["Update"]()
        e = up.entities.add()
        e.CopyFrom(m.entity(t_ns, "world", "contact"))
        L = self._loads
        if L is None:
            return up
        Q, _, YQ = self._wheel
        wheel = np.asarray(L["wheel"], int)
        act = np.asarray(L["active"], bool)
        p = np.asarray(L["p_contact_W"], float).reshape(-1, 3)
        f = np.asarray(L["f_W"], float).reshape(-1, 3)
        ab = nrm = None
        if state is not None and "point_a" in state and np.size(state["point_a"]) == wheel.size:
            ab = np.column_stack([np.ravel(state["point_a"]), np.ravel(state["point_b"])])
            nrm = np.asarray(state.get("point_f_normal_W", np.zeros((wheel.size, 3))), float).reshape(-1, 3)
        V3 = pb["V3"]
        fn = np.linalg.norm(f, axis=1)
        js = np.flatnonzero(act & (fn > 0))
        if js.size:
            d = f[js] / fn[js, None]
            Lh = fn[js] * cfg.force_scale
            q_arrow = quaternion_xyzw(x_axis_to(d))
            patch = np.zeros(js.size, bool)
            if ab is not None:
                nn = np.linalg.norm(nrm[js], axis=1)
                patch = (ab[js].min(axis=1) > 0) & (nn > 0)
                # patch z: normal
                q_patch = quaternion_xyzw(x_axis_to(np.where(patch[:, None], nrm[js], d))[:, :, [1, 2, 0]])
            for i, j in enumerate(js.tolist()):
                col = m.color(nadal_colour(YQ[wheel[j]], sg.nadal))
                e.arrows.append(pb["Arrow"](pose=m.pose(p[j] - Lh[i] * d[i], q_arrow[i]), shaft_length=0.8 * Lh[i],
                                            head_length=0.2 * Lh[i], shaft_diameter=0.02, head_diameter=0.05,
                                            color=col))
                if patch[i]:
                    e.cylinders.append(pb["Cylinder"](pose=m.pose(p[j], q_patch[i]),
                                                      size=V3(x=2 * ab[j, 0], y=2 * ab[j, 1], z=0.002),
                                                      bottom_scale=1.0, top_scale=1.0, color=col))
                else:
                    e.spheres.append(pb["Sphere"](pose=m.pose(p[j]), size=V3(x=0.02, y=0.02, z=0.02), color=col))
        for w in range(8):
            idx = np.flatnonzero((wheel == w) & act)
            if idx.size:
                top = p[idx].mean(axis=0) + np.array([0.0, 0.0, 1.1])
                e.texts.append(m.text(top, f"{w // 2 + 1}{'LR'[w % 2]} Y/Q {YQ[w]:.2f}  Q {Q[w] * 1e-3:.0f} kN", 11.0,
                                      nadal_colour(YQ[w], sg.nadal)))
        return up
