"""Unpack a geometry_msgs/PoseStamped, from rclpy or from a rosbags typestore (same fields)."""

from __future__ import annotations

from typing import NamedTuple


class RawPose(NamedTuple):
    """A pose message's numbers as sent, not yet validated."""

    stamp: float                                   # s
    position: tuple[float, float, float]           # m
    quaternion: tuple[float, float, float, float]  # x, y, z, w
    frame_id: str


def unpack_pose(msg) -> RawPose:
    """The stamp (s), position, quaternion and frame of a PoseStamped."""
    h, p, q = msg.header, msg.pose.position, msg.pose.orientation
    return RawPose(h.stamp.sec + 1e-9 * h.stamp.nanosec, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), h.frame_id)
