"""Hull, anchors and cables as a visualization_msgs/MarkerArray (RViz and Foxglove ready).

Rules followed: color.a = 1 with the transparency in per-vertex colours (RViz
multiplies color.a into them; Foxglove ignores per-face colours), scale
(1, 1, 1) for meshes, stamp 0 so a latched mesh never hits TF extrapolation,
unique (ns, id), DELETEALL only when the topology changes, no NaN.

A hull has thousands of points; building one geometry_msgs/Point object per
vertex costs tens of milliseconds in Python.  The markers are therefore kept
as numpy arrays (`MarkerSpec`) and written straight to CDR bytes
(`serialize_marker_array`), which rclpy publishers and rosbag2 writers accept
as they are.  `to_message` builds the same message as objects (for tests and
for users who want objects).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from ..core.hull import triangle_corners

# visualization_msgs/Marker constants (the message's own values)
SPHERE_LIST, LINE_LIST, TRIANGLE_LIST, CUBE = 7, 5, 11, 1
ADD, DELETE, DELETEALL = 0, 2, 3


@dataclass(frozen=True)
class MarkerSpec:
    """One marker as arrays: points (N, 3) float64, per-point colours (N, 4) float32 or empty."""

    ns: str
    id: int
    type: int
    action: int
    scale: tuple
    color: tuple
    points: np.ndarray
    colors: np.ndarray


def _xyz(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    return np.ascontiguousarray(points)


def marker_specs(model, rgb, alpha: float, delete_all: bool) -> list[MarkerSpec]:
    """The markers of `workspace_hull`: optional DELETEALL, hull mesh, anchors, cables at the centre pose."""
    none = np.zeros((0, 3))
    no_colors = np.zeros((0, 4), dtype=np.float32)
    out = []
    if delete_all:
        out.append(MarkerSpec("", 0, CUBE, DELETEALL, (1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 1.0), none, no_colors))
    hull, robot = model.hull, model.robot
    kind = getattr(model, "kind", "closure")
    hull_ns = "workspace_hull" if kind == "closure" else f"workspace_hull_{kind}"  # says which kind
    if hull.center_inside:
        pts = _xyz(triangle_corners(hull).reshape(-1, 3))
        colors = np.tile(np.array([rgb[0], rgb[1], rgb[2], alpha], dtype=np.float32), (len(pts), 1))
        out.append(MarkerSpec(hull_ns, 0, TRIANGLE_LIST, ADD, (1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 1.0), pts,
                              colors))
    else:
        out.append(MarkerSpec(hull_ns, 0, TRIANGLE_LIST, DELETE, (1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 1.0), none,
                              no_colors))
    size = 0.02 * robot.frame_scale
    out.append(MarkerSpec("anchors", 0, SPHERE_LIST, ADD, (size, size, size), (0.9, 0.3, 0.1, 1.0),
                          _xyz(robot.anchors), no_colors))
    rot = model.rotation[: robot.dim, : robot.dim]
    attach = hull.center + robot.platform @ rot.T
    seg = np.empty((2 * robot.num_cables, robot.dim))
    seg[0::2] = robot.anchors
    seg[1::2] = attach
    out.append(MarkerSpec("cables", 0, LINE_LIST, ADD, (0.25 * size, 0.0, 0.0), (0.2, 0.2, 0.2, 1.0), _xyz(seg),
                          no_colors))
    return out


class _Cdr:
    """Little-endian CDR writer; alignment counted from the start of the payload."""

    def __init__(self):
        self.buf = bytearray(b"\x00\x01\x00\x00")  # encapsulation: CDR_LE

    def align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        self.buf += b"\x00" * pad

    def pack(self, fmt: str, *values, align: int) -> None:
        self.align(align)
        self.buf += struct.pack("<" + fmt, *values)

    def string(self, text: str) -> None:
        data = text.encode("utf-8") + b"\x00"
        self.pack("I", len(data), align=4)
        self.buf += data

    def array(self, arr: np.ndarray, count: int, align: int) -> None:
        self.pack("I", count, align=4)
        if count:
            self.align(align)
            self.buf += arr.tobytes()


def serialize_marker_array(specs: list[MarkerSpec], frame_id: str) -> bytes:
    """CDR bytes of a visualization_msgs/MarkerArray (Jazzy layout), stamp 0."""
    w = _Cdr()
    w.pack("I", len(specs), align=4)
    for m in specs:
        w.pack("iI", 0, 0, align=4)              # header.stamp
        w.string(frame_id)                        # header.frame_id
        w.string(m.ns)
        w.pack("iii", m.id, m.type, m.action, align=4)
        w.pack("7d", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, align=8)  # pose: identity
        w.pack("3d", *map(float, m.scale), align=8)
        w.pack("4f", *map(float, m.color), align=4)
        w.pack("iI", 0, 0, align=4)              # lifetime: forever
        w.pack("?", False, align=1)              # frame_locked
        w.array(np.ascontiguousarray(m.points, dtype="<f8"), len(m.points), 8)
        w.array(np.ascontiguousarray(m.colors, dtype="<f4"), len(m.colors), 4)
        w.string("")                              # texture_resource
        w.pack("iI", 0, 0, align=4)              # texture.header.stamp
        w.string("")                              # texture.header.frame_id
        w.string("")                              # texture.format
        w.pack("I", 0, align=4)                  # texture.data
        w.pack("I", 0, align=4)                  # uv_coordinates
        w.string("")                              # text
        w.string("")                              # mesh_resource
        w.string("")                              # mesh_file.filename
        w.pack("I", 0, align=4)                  # mesh_file.data
        w.pack("?", False, align=1)              # mesh_use_embedded_materials
    return bytes(w.buf)


def to_message(specs: list[MarkerSpec], frame_id: str):
    """The same MarkerArray as rclpy message objects (slow for big meshes)."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    out = MarkerArray()
    for s in specs:
        m = Marker()
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = s.ns, s.id, s.type, s.action
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = map(float, s.scale)
        m.color = ColorRGBA(r=float(s.color[0]), g=float(s.color[1]), b=float(s.color[2]), a=float(s.color[3]))
        m.points = [Point(x=x, y=y, z=z) for x, y, z in s.points.tolist()]
        m.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in s.colors.astype(float).tolist()]
        out.markers.append(m)
    return out


def build_marker_array(model, frame_id: str, rgb, alpha: float, delete_all: bool) -> bytes:
    """Serialised MarkerArray for `workspace_hull`."""
    return serialize_marker_array(marker_specs(model, rgb, alpha, delete_all), frame_id)
