"""Hull, anchors and cables as a visualization_msgs/MarkerArray (RViz and Foxglove ready).

Rules followed: color.a = 1 with the transparency in per-vertex colours (RViz
multiplies color.a into them; Foxglove ignores per-face colours), scale
(1, 1, 1) for meshes, stamp 0 so a latched mesh never hits TF extrapolation,
unique (ns, id), DELETEALL only when the topology changes, no NaN.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray


def _points(xyz: np.ndarray) -> list[Point]:
    xyz = np.asarray(xyz, dtype=float)
    if xyz.shape[1] == 2:
        xyz = np.column_stack([xyz, np.zeros(len(xyz))])
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in xyz.tolist()]


def _marker(frame_id: str, ns: str, mid: int, mtype: int) -> Marker:
    m = Marker()
    m.header.frame_id = frame_id
    m.header.stamp = Time(sec=0, nanosec=0)
    m.ns = ns
    m.id = mid
    m.type = mtype
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 1.0
    m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    return m


def hull_triangles(model) -> np.ndarray:
    """(T, 3, 3) triangle corners in metres, outward winding; planar boundaries as a fan at z = 0."""
    hull = model.hull
    if hull.planar:
        c = np.append(hull.center, 0.0)
        v = np.column_stack([hull.vertices, np.zeros(len(hull.vertices))])
        nxt = np.roll(np.arange(len(v)), -1)
        return np.stack([np.broadcast_to(c, v.shape), v, v[nxt]], axis=1)
    return hull.vertices[hull.triangles]


def build_marker_array(model, frame_id: str, rgb, alpha: float, delete_all: bool) -> MarkerArray:
    """The MarkerArray published on `workspace_hull`."""
    out = MarkerArray()
    if delete_all:
        d = _marker(frame_id, "", 0, Marker.CUBE)
        d.action = Marker.DELETEALL
        out.markers.append(d)
    hull = model.hull
    mesh = _marker(frame_id, "workspace_hull", 0, Marker.TRIANGLE_LIST)
    if hull.center_inside:
        tris = hull_triangles(model).reshape(-1, 3)
        mesh.points = _points(tris)
        color = ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(alpha))
        mesh.colors = [color] * len(mesh.points)
    else:
        mesh.action = Marker.DELETE
    out.markers.append(mesh)
    robot = model.robot
    anchors = _marker(frame_id, "anchors", 0, Marker.SPHERE_LIST)
    size = 0.02 * robot.frame_scale
    anchors.scale.x = anchors.scale.y = anchors.scale.z = size
    anchors.color = ColorRGBA(r=0.9, g=0.3, b=0.1, a=1.0)
    anchors.points = _points(robot.anchors)
    out.markers.append(anchors)
    cables = _marker(frame_id, "cables", 0, Marker.LINE_LIST)
    cables.scale.x = 0.25 * size
    cables.scale.y = cables.scale.z = 0.0
    cables.color = ColorRGBA(r=0.2, g=0.2, b=0.2, a=1.0)
    rot = model.rotation[: robot.dim, : robot.dim]
    attach = hull.center + robot.platform @ rot.T
    seg = np.empty((2 * robot.num_cables, robot.dim))
    seg[0::2] = robot.anchors
    seg[1::2] = attach
    cables.points = _points(seg)
    out.markers.append(cables)
    return out
