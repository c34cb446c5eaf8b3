"""ROS message building shared by the live node and the offline replay."""

from __future__ import annotations

import numpy as np
from cdpr_workspace_msgs.msg import WorkspaceDistance

from .tracking import Answer


def distance_message(answer: Answer, stamp_msg, frame_id: str, now: float, pose_timeout: float) -> WorkspaceDistance:
    """WorkspaceDistance for one answer; `now` (s) decides pose_age and stale."""
    out = WorkspaceDistance()
    out.header.stamp = stamp_msg
    out.header.frame_id = frame_id
    r = answer.result
    out.distance = float(r.distance)
    out.inside = bool(r.inside)
    nearest = np.zeros(3)
    nearest[: r.nearest.size] = r.nearest
    direction = np.zeros(3)
    direction[: r.direction.size] = r.direction
    out.nearest.x, out.nearest.y, out.nearest.z = (float(v) for v in nearest)
    out.direction.x, out.direction.y, out.direction.z = (float(v) for v in direction)
    out.model_valid = bool(answer.model_valid)
    out.pose_age = float(now - answer.stamp)
    out.stale = bool(out.pose_age > pose_timeout)
    out.model_generation = int(answer.generation) & 0xFFFFFFFF
    return out
