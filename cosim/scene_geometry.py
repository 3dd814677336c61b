"""What a Foxglove scene (:mod:`cosim.scene`) takes from the scenario and the loads: the track geometry and sleepers,
the bodies' display sizes, each wheel's Q, Y and Y/Q with its colour against Nadal's limit, and the rotations the
scene's poses need (quaternions of rotation matrices, arrows along a direction). Plain numpy, no protobuf."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "BODY_FRAMES",
    "SceneGeometry",
    "body_sizes",
    "nadal_colour",
    "quaternion_xyzw",
    "wheel_forces",
    "x_axis_to",
]

#: child frames of ``track`` in /tf, in the order of the vehicle's bodies (vehicle_mbs.model.BODY_NAMES)
BODY_FRAMES = ("car_body", "bogie_front", "bogie_rear", "wheelset_1", "wheelset_2", "wheelset_3", "wheelset_4")

#: display-only dimensions that a vehicle file does not hold (m): wheel width (S1002 wheels are 135 mm wide),
#: axle diameter, bogie frame height, sleeper width
WHEEL_WIDTH, AXLE_DIAMETER, BOGIE_HEIGHT, SLEEPER_WIDTH = 0.135, 0.18, 0.30, 0.25


def body_sizes(vehicle) -> dict[str, Any]:
    """Display sizes (m) of the bodies from a ``vehicle_mbs.config.VehicleParams`` (each box centred on the body's
    CG, the body frame's origin):

    * car body box: length 2 (bogie_semi_spacing + semi_wheelbase + wheel_radius), width
      2 secondary_lateral_semi_spacing + 0.8, from secondary_height above the rail up to 2 cg_height -
      secondary_height (symmetric about the CG);
    * bogie frame box: length 2 (semi_wheelbase + wheel_radius), width 2 primary_lateral_semi_spacing, height
      BOGIE_HEIGHT;
    * wheelset: two wheels (cylinders of radius wheel_radius, WHEEL_WIDTH wide, inner faces at +-
      flange_back_spacing / 2) and the axle (AXLE_DIAMETER, flange_back_spacing long).
    """
    lay, ws = vehicle.layout, vehicle.wheelset
    cb = vehicle.car_body
    h_car = max(2.0 * (cb.cg_height - lay.secondary_height), 0.5)
    return {"car_body": (2 * (lay.bogie_semi_spacing + lay.semi_wheelbase + ws.wheel_radius),
                         2 * lay.secondary_lateral_semi_spacing + 0.8, h_car),
            "bogie": (2 * (lay.semi_wheelbase + ws.wheel_radius), 2 * lay.primary_lateral_semi_spacing,
                      BOGIE_HEIGHT),
            "wheel_radius": ws.wheel_radius, "wheel_y": 0.5 * ws.flange_back_spacing + 0.5 * WHEEL_WIDTH,
            "axle_length": ws.flange_back_spacing,
            "cg_height": {"car_body": cb.cg_height, "bogie": vehicle.bogie.cg_height, "wheelset": ws.wheel_radius},
            "semi_spacing": lay.bogie_semi_spacing, "semi_wheelbase": lay.semi_wheelbase}


def nadal_colour(yq: float, limit: float) -> tuple[float, float, float, float]:
    """RGBA for a wheel's Y/Q: green at 0, yellow at half Nadal's ``limit``, red at the limit, magenta above."""
    x = yq / limit if limit > 0 else 0.0
    if not math.isfinite(x):
        x = 0.0
    if x > 1.0:
        return (1.0, 0.0, 1.0, 1.0)
    x = max(x, 0.0)
    return (min(1.0, 2 * x), min(1.0, 2 * (1 - x)), 0.0, 1.0)


def quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions x, y, z, w of rotation matrices R (..., 3, 3) (Shepperd's method: the largest of
    w, x, y, z from the trace or a diagonal element, the others from the off-diagonal sums and differences;
    numpy in one pass, ~100x cheaper than scipy's Rotation for the few matrices of a frame)."""
    shp = R.shape[:-2]
    R = R.reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    d21, d02, d10 = R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]
    s01, s02, s12 = R[:, 0, 1] + R[:, 1, 0], R[:, 0, 2] + R[:, 2, 0], R[:, 1, 2] + R[:, 2, 1]
    k = np.argmax(np.stack([m00 + m11 + m22, m00, m11, m22], axis=1), axis=1)
    r = 2.0 * np.sqrt(np.maximum(1.0 + np.choose(k, [m00 + m11 + m22, m00 - m11 - m22, m11 - m00 - m22,
                                                     m22 - m00 - m11]), 1e-300))
    q = np.empty((R.shape[0], 4))
    q[:, 0] = np.choose(k, [d21 / r, r / 4, s01 / r, s02 / r])
    q[:, 1] = np.choose(k, [d02 / r, s01 / r, r / 4, s12 / r])
    q[:, 2] = np.choose(k, [d10 / r, s02 / r, s12 / r, r / 4])
    q[:, 3] = np.choose(k, [r / 4, d21 / r, d02 / r, d10 / r])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(*shp, 4)


def x_axis_to(d: np.ndarray) -> np.ndarray:
    """Rotation matrices (n,3,3) turning +x onto the directions ``d`` (n,3) (an arrow points along its pose's
    +x); the second column is horizontal-ish (z x d, or y x d for near-vertical d)."""
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    a = np.where((np.abs(d[:, 2]) < 0.9)[:, None], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
    y = np.cross(a, d)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    return np.stack([d, y, np.cross(d, y)], axis=-1)


@dataclass(frozen=True)
class SceneGeometry:
    """What the scene needs from the scenario: the ``TrackGeometry``, the sleeper stations (m) and sizes, the
    vehicle's display sizes (:func:`body_sizes`) and Nadal's limit (-)."""

    geometry: Any
    sleeper_s: np.ndarray
    sleeper_size: tuple[float, float, float]
    sleeper_depth: float
    sizes: dict
    nadal: float

    @classmethod
    def from_scenario(cls, meta: Mapping[str, Any]) -> SceneGeometry:
        """From a log's ``scenario`` metadata (``doc``, ``base_dir``; see the module docstring)."""
        from railcore.strict import ConfigError
        from track_fe.config import track_config_from_mapping
        from track_fe.mesh.track_mesh import sleeper_stations
        from vehicle_mbs.config import load_vehicle_config

        doc = meta.get("doc") or {}
        if "track" not in doc:
            raise ConfigError("the log's scenario metadata has no [track] table: the scene needs the scenario the "
                              "log was written from (logs of railcosim extract/track/cosim/run record it).")
        base = Path(meta.get("base_dir") or ".")
        tcfg = track_config_from_mapping(doc["track"], "track", base_dir=base)
        geo = tcfg.build_geometry()
        st = tcfg.structure
        sl = sleeper_stations(st, float(geo.s_begin), float(geo.s_begin + geo.length))
        sg = st.sleeper_geometry
        vfile = Path((doc.get("vehicle") or {}).get("file", "manchester_passenger_iberian"))
        if not vfile.is_absolute() and (base / vfile).is_file():
            vfile = base / vfile
        veh = load_vehicle_config(vfile).vehicle
        return cls(geo, sl, (SLEEPER_WIDTH, sg.L, sg.height_at_rail_seat), sg.l_eff, body_sizes(veh),
                   float(veh.nadal_limit))

    def frame_at(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(r_c_W (n,3) m, A_track_W (n,3,3)) at centreline arc lengths ``s`` (n,) m."""
        return self.geometry.centreline(np.atleast_1d(np.asarray(s, dtype=float)))

    def s_of_rail(self, side: np.ndarray, s_rail: np.ndarray) -> np.ndarray:
        """Centreline arc lengths (n,) m of rail arc lengths ``s_rail`` (n,) on rails ``side`` (n,), linear between
        the geometry's table nodes (the rail/centreline length ratio varies by ~(D/2) dkappa/ds h^2 / 8 < 1e-4 m
        within a node interval h: far below what a scene shows; clipped to the track)."""
        geo = self.geometry
        side = np.asarray(side)
        return np.where(side == 0, np.interp(s_rail, geo.srail[0], geo.node_s),
                        np.interp(s_rail, geo.srail[1], geo.node_s))


def wheel_forces(sg: SceneGeometry, side, wheel, s_rail, f_W, active, n_wheels: int = 8):
    """Q, Y, Y/Q (n_wheels,) (N, N, -) of one load sample (the definitions of :mod:`cosim.scene`) in the track frame at
    each wheelset's arc length, taken as the mean centreline arc length of its active contact points (the vehicle
    uses its wheelset body's): ``side``, ``wheel`` (n,) int (wheelset = wheel // 2), ``s_rail`` (n,) m, ``f_W``
    (n,3) N on the rail, ``active`` (n,) bool."""
    side, wheel = np.asarray(side, int), np.asarray(wheel, int)
    act = np.asarray(active, bool)
    f = np.asarray(f_W, float).reshape(-1, 3)
    Q, Y = np.zeros(n_wheels), np.zeros(n_wheels)
    if act.any():
        ws = wheel[act] // 2
        s_c = sg.s_of_rail(side[act], np.asarray(s_rail, float)[act])
        n_ws = n_wheels // 2
        cnt = np.bincount(ws, minlength=n_ws)
        s_ws = np.bincount(ws, weights=s_c, minlength=n_ws) / np.maximum(cnt, 1)
        used = np.flatnonzero(cnt)
        _, A_u = sg.frame_at(s_ws[used])
        A = np.empty((n_ws, 3, 3))
        A[used] = A_u
        fa, Aa = f[act], A[ws]
        fz = np.einsum("ij,ij->i", fa, Aa[:, :, 2])
        fy = np.einsum("ij,ij->i", fa, Aa[:, :, 1]) * np.where(side[act] == 0, 1.0, -1.0)
        np.add.at(Q, wheel[act], -fz)
        np.add.at(Y, wheel[act], fy)
    YQ = np.divide(Y, Q, out=np.zeros(n_wheels), where=Q > 0)
    return Q, Y, YQ
