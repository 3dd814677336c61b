"""Builders of Foxglove's protobuf messages for the scene (:mod:`cosim.scene`): poses, colours, entities, lines
and texts of ``foxglove_schemas_protobuf``, imported on first use (the package is needed only for scenes)."""

from __future__ import annotations

import numpy as np

__all__ = ["FoxgloveMessages"]


def _pb():
    """The foxglove protobuf classes (imported on first use: the package is needed only for scenes)."""
    from foxglove_schemas_protobuf import (
        ArrowPrimitive_pb2,
        Color_pb2,
        CubePrimitive_pb2,
        CylinderPrimitive_pb2,
        FrameTransform_pb2,
        FrameTransforms_pb2,
        LinePrimitive_pb2,
        Point3_pb2,
        Pose_pb2,
        Quaternion_pb2,
        SceneEntity_pb2,
        SceneUpdate_pb2,
        SpherePrimitive_pb2,
        TextPrimitive_pb2,
        Vector3_pb2,
    )

    return {"Arrow": ArrowPrimitive_pb2.ArrowPrimitive, "Color": Color_pb2.Color,
            "Cube": CubePrimitive_pb2.CubePrimitive,
            "Cylinder": CylinderPrimitive_pb2.CylinderPrimitive, "FT": FrameTransform_pb2.FrameTransform,
            "FTs": FrameTransforms_pb2.FrameTransforms, "Line": LinePrimitive_pb2.LinePrimitive,
            "P3": Point3_pb2.Point3, "Pose": Pose_pb2.Pose, "Q": Quaternion_pb2.Quaternion,
            "Entity": SceneEntity_pb2.SceneEntity, "Update": SceneUpdate_pb2.SceneUpdate,
            "Sphere": SpherePrimitive_pb2.SpherePrimitive, "Text": TextPrimitive_pb2.TextPrimitive,
            "V3": Vector3_pb2.Vector3}


class FoxgloveMessages:
    """Small helpers building foxglove messages (poses, colours, entities)."""

    def __init__(self):
        self.pb = _pb()

    def pose(self, p=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0)):
        pb = self.pb
        return pb["Pose"](position=pb["V3"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
                          orientation=pb["Q"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))

    def color(self, rgba):
        return self.pb["Color"](r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])

    def entity(self, t_ns: int, frame: str, eid: str, lifetime_ns: int = 0, frame_locked: bool = False):
        e = self.pb["Entity"](frame_id=frame, id=eid, frame_locked=frame_locked)
        e.timestamp.FromNanoseconds(t_ns)
        if lifetime_ns:
            e.lifetime.FromNanoseconds(lifetime_ns)
        return e

    def line(self, points: np.ndarray, rgba, thickness: float, kind: int = 0):
        P3 = self.pb["P3"]
        ln = self.pb["Line"](type=kind, thickness=thickness, scale_invariant=False, color=self.color(rgba),
                             pose=self.pose())
        ln.points.extend([P3(x=a, y=b, z=c) for a, b, c in np.asarray(points, float).tolist()])
        return ln

    def text(self, p, text: str, size: float = 14.0, rgba=(1.0, 1.0, 1.0, 1.0)):
        return self.pb["Text"](pose=self.pose(p), billboard=True, font_size=size, scale_invariant=True,
                               color=self.color(rgba), text=text)
