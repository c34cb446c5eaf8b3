"""ROS-free logic of the node: pose validation, recompute decision, distance answers.

Shared by the live node and the offline bag replay, so both give the same
answers for the same poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.distance import DistanceResult
from ..core.errors import PoseError
from ..core.model import WorkspaceModel
from ..core.robot import Robot
from ..core.rotation import quaternion_to_matrix, rotation_angle_between
from ..core.workspaces import build_workspace_model, check_kind, signed_distance_of
from . import defaults


@dataclass(frozen=True)
class Pose:
    """A validated platform pose: stamp (s), position (m, robot dimension), rotation 3 x 3."""

    stamp: float
    position: np.ndarray
    rotation: np.ndarray


@dataclass
class RejectCounts:
    """Why poses were dropped."""

    non_finite: int = 0
    zero_quaternion: int = 0
    out_of_order: int = 0
    not_planar: int = 0

    @property
    def total(self) -> int:
        return self.non_finite + self.zero_quaternion + self.out_of_order + self.not_planar


@dataclass
class Answer:
    """One distance answer, as published."""

    stamp: float
    result: DistanceResult
    model_valid: bool
    generation: int
    workspace: str = "closure"  # the kind of workspace that answered


@dataclass
class WorkspaceTracker:
    """Holds the current model; validates poses; recomputes on orientation change."""

    robot: Robot
    orientation_tolerance: float = defaults.ORIENTATION_TOLERANCE_RAD
    subdivisions: int = defaults.DEFAULT_SUBDIVISIONS
    center: tuple | None = None
    model: WorkspaceModel | None = None
    generation: int = 0
    last_stamp: float = -math.inf
    rejects: RejectCounts = field(default_factory=RejectCounts)
    recomputations: int = 0
    workspace: str = "closure"  # kind of workspace: "closure" or "feasible" (see core.workspaces)

    def validate(self, stamp: float, position, quaternion) -> Pose:
        """Check a raw pose (stamp s, xyz, quaternion xyzw); raises PoseError and counts why."""
        pos = np.asarray(position, dtype=float)
        if not (math.isfinite(stamp) and np.all(np.isfinite(pos))):
            self.rejects.non_finite += 1
            raise PoseError("pose has a non-finite stamp or position; dropped")
        try:
            rotation = quaternion_to_matrix(*quaternion)
        except PoseError:
            if all(math.isfinite(q) for q in quaternion):
                self.rejects.zero_quaternion += 1
            else:
                self.rejects.non_finite += 1
            raise
        if stamp < self.last_stamp:
            self.rejects.out_of_order += 1
            raise PoseError(f"pose stamp {stamp:.6f} s is older than the last accepted {self.last_stamp:.6f} s; "
                            "dropped")
        if self.robot.pattern.planar:
            if abs(rotation[2, 2] - 1.0) > 1e-6:
                self.rejects.not_planar += 1
                raise PoseError("planar robot: the orientation must be a rotation about z; dropped")
            pos = pos[:2]
        self.last_stamp = stamp
        return Pose(stamp, pos, rotation)

    def needs_recompute(self, rotation: np.ndarray) -> bool:
        """True when no model exists or the orientation moved more than the tolerance."""
        if self.model is None:
            return True
        return rotation_angle_between(self.model.rotation, rotation) > self.orientation_tolerance

    def recompute(self, rotation: np.ndarray) -> WorkspaceModel:
        """Build and swap in the model for `rotation`."""
        self.model = build_workspace_model(self.workspace, self.robot, rotation, center=self.center,
                                           subdivisions=self.subdivisions)
        self.generation += 1
        self.recomputations += 1
        return self.model

    def answer(self, pose: Pose) -> Answer:
        """Distance of a validated pose, recomputing the model first if the orientation moved."""
        if self.needs_recompute(pose.rotation):
            self.recompute(pose.rotation)
        assert self.model is not None
        result = signed_distance_of(self.model, pose.position)
        return Answer(pose.stamp, result, self.model.valid and result.found, self.generation, self.workspace)

    def replace_robot(self, robot: Robot) -> None:
        """Swap in a new robot atomically: the model is rebuilt before anything changes."""
        rotation = self.model.rotation if self.model is not None else np.eye(3)
        model = build_workspace_model(self.workspace, robot, rotation, center=None, subdivisions=self.subdivisions)
        self.robot, self.model, self.center = robot, model, None
        self.generation += 1
        self.recomputations += 1

    def replace_workspace(self, kind: str) -> None:
        """Swap the kind of workspace atomically: the new model is built (or the error raised) first."""
        check_kind(kind)
        rotation = self.model.rotation if self.model is not None else np.eye(3)
        model = build_workspace_model(kind, self.robot, rotation, center=self.center, subdivisions=self.subdivisions)
        self.workspace, self.model = kind, model
        self.generation += 1
        self.recomputations += 1

