"""rclpy messages of the node, filled from the shared wire fields."""

from __future__ import annotations

from cdpr_workspace_msgs.msg import WorkspaceDistance

from ..runtime.tracking import Answer
from ..wire.distance import distance_fields


def distance_message(answer: Answer, stamp_msg, frame_id: str, now: float, pose_timeout: float) -> WorkspaceDistance:
    """WorkspaceDistance for one answer; `now` (s) decides pose_age and stale."""
    f = distance_fields(answer, now, pose_timeout)
    out = WorkspaceDistance()
    out.header.stamp = stamp_msg
    out.header.frame_id = frame_id
    out.distance = f.distance
    out.inside = f.inside
    out.nearest.x, out.nearest.y, out.nearest.z = f.nearest
    out.direction.x, out.direction.y, out.direction.z = f.direction
    out.model_valid = f.model_valid
    out.pose_age = f.pose_age
    out.stale = f.stale
    out.model_generation = f.model_generation
    out.workspace = f.workspace
    out.distance_upper = f.distance_upper
    return out
