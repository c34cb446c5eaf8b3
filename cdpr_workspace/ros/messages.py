"""rclpy messages of the node, filled from the shared wire fields."""

from __future__ import annotations

from cdpr_workspace_msgs.msg import WorkspaceDistance

from ..runtime.tracking import Answer
from ..wire.distance import distance_fields


def distance_message(answer: Answer, stamp_msg, frame_id: str, now: float, pose_timeout: float,
                     out: WorkspaceDistance | None = None) -> WorkspaceDistance:
    """WorkspaceDistance for one answer; `now` (s) decides pose_age and stale. An answer from a model built for
    another orientation (a background recompute in flight) is stale too: it is not the truth for this pose.
    Every field is written, so the node refills one message (`out`) per answer: building a new rclpy message
    costs about 60 us, a third of an answer."""
    f = distance_fields(answer, now, pose_timeout)
    out = WorkspaceDistance() if out is None else out
    out.header.stamp = stamp_msg
    out.header.frame_id = frame_id
    out.workspace = f.workspace
    out.distance = f.distance
    out.distance_upper = f.distance_upper
    out.inside = f.inside
    out.nearest.x, out.nearest.y, out.nearest.z = f.nearest
    out.direction.x, out.direction.y, out.direction.z = f.direction
    out.model_valid = f.model_valid
    out.pose_age = f.pose_age
    out.stale = f.stale or answer.model_behind
    out.model_generation = f.model_generation
    out.workspace = f.workspace
    out.distance_upper = f.distance_upper
    return out
