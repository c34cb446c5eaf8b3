"""The fields of a `WorkspaceDistance` message for one answer, without rclpy.

The live node fills an rclpy message from them and the offline replay a rosbags
one, so both publish the same values.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.workspaces import KINDS
from ..runtime.tracking import Answer


class DistanceFields(NamedTuple):
    """Values of `cdpr_workspace_msgs/WorkspaceDistance` (header aside), SI units."""

    workspace: int         # WORKSPACE_CLOSURE = 0, WORKSPACE_FEASIBLE = 1 (`core.workspaces.KINDS`)
    distance: float        # never above the true signed distance (certified inside, verified outside)
    distance_upper: float  # never below it
    inside: bool
    nearest: tuple[float, float, float]
    direction: tuple[float, float, float]
    model_valid: bool
    stale: bool
    pose_age: float
    model_generation: int


def _xyz(vector: np.ndarray) -> tuple[float, float, float]:
    out = np.zeros(3)
    out[: vector.size] = vector
    return float(out[0]), float(out[1]), float(out[2])


def distance_fields(answer: Answer, now: float, pose_timeout: float) -> DistanceFields:
    """Message values for one answer; `now` (s, on the clock of the stamps) decides pose_age and stale."""
    r = answer.result
    age = float(now - answer.stamp)
    return DistanceFields(KINDS[answer.workspace], float(r.distance), float(r.distance_upper), bool(r.inside),
                          _xyz(r.nearest), _xyz(r.direction),
                          bool(answer.model_valid), bool(age > pose_timeout), age,
                          int(answer.generation) & 0xFFFFFFFF)
