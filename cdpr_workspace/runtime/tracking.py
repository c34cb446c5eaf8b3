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
from ..core.workspaces import build_workspace_model, check_kind, prepared, signed_distance_of
from . import defaults


@dataclass(frozen=True, eq=False)
class Pose:
    """A validated platform pose: stamp (s), position (m, robot dimension), rotation 3 x 3."""

    stamp: float
    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        # built per pose on the control path from arrays `validate` owns: made read-only in place, not copied
        self.position.setflags(write=False)
        self.rotation.setflags(write=False)


@dataclass
class RejectCounts:
    """Why poses were dropped."""

    non_finite: int = 0
    zero_quaternion: int = 0
    out_of_order: int = 0
    not_planar: int = 0
    wrong_frame: int = 0

    @property
    def total(self) -> int:
        return sum(vars(self).values())


@dataclass
class Answer:
    """One distance answer, as published."""

    stamp: float
    result: DistanceResult
    model_valid: bool
    generation: int
    #: the model was built for another orientation (a newer one is being built): not the truth for this pose
    model_behind: bool = False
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
    #: poses must be in this frame; an empty frame_id on a pose means "this frame"
    frame_id: str = defaults.FRAME_ID
    #: a stamp (or clock) going back by more than this (s) restarts the order guard instead of dropping
    jump_back_s: float = defaults.JUMP_BACK_S
    last_stamp: float = -math.inf
    last_now: float = -math.inf
    rejects: RejectCounts = field(default_factory=RejectCounts)
    recomputations: int = 0
    workspace: str = "closure"  # kind of workspace: "closure" or "feasible" (see core.workspaces)
    guard_resets: int = 0
    #: the RejectCounts field of the last rejected pose
    last_reject: str = ""
    _jumped_to: float | None = None

    def validate(self, stamp: float, position, quaternion, frame_id: str = "", now: float | None = None) -> Pose:
        """Check a raw pose (stamp s, xyz, quaternion xyzw, frame, receiver's clock `now` s); raises PoseError
        and counts why. A jump back of `now`, or of the stamps of two poses in a row, by more than jump_back_s
        (a bag played with --loop, a restarted simulation) restarts the order guard (counted in guard_resets)."""
        if frame_id and frame_id != self.frame_id:
            raise self._reject("wrong_frame", f"pose is in frame {frame_id!r}, the node works in {self.frame_id!r}; "
                               "dropped (transform it first, or set frame_id)")
        if now is not None:
            if now < self.last_now - self.jump_back_s:
                self._reset_guard()
            self.last_now = now
        pos = np.array(position, dtype=float)  # our own copy: the Pose makes it read-only
        if not (math.isfinite(stamp) and np.all(np.isfinite(pos))):
            raise self._reject("non_finite", "pose has a non-finite stamp or position; dropped")
        try:
            rotation = quaternion_to_matrix(*quaternion)
        except PoseError as exc:
            raise self._reject("zero_quaternion" if all(map(math.isfinite, quaternion)) else "non_finite",
                               str(exc)) from None
        if stamp < self.last_stamp - self.jump_back_s:
            # a jump back: one stray old pose is dropped; a second pose on the same new time line (not older
            # than the first) confirms the jump and restarts the guard
            if self._jumped_to is not None and stamp >= self._jumped_to:
                self._reset_guard()
            else:
                self._jumped_to = stamp
        if stamp < self.last_stamp:
            raise self._reject("out_of_order", f"pose stamp {stamp:.6f} s is older than the last accepted "
                               f"{self.last_stamp:.6f} s; dropped")
        if self.robot.pattern.planar:
            if abs(rotation[2, 2] - 1.0) > 1e-6:
                raise self._reject("not_planar", "planar robot: the orientation must be a rotation about z; dropped")
            pos = pos[:2].copy()
        self.last_stamp = stamp
        self._jumped_to = None
        return Pose(stamp, pos, rotation)

    def _reject(self, reason: str, text: str) -> PoseError:
        """Count a rejected pose under `reason` (a RejectCounts field); the error to raise."""
        setattr(self.rejects, reason, getattr(self.rejects, reason) + 1)
        self.last_reject = reason
        return PoseError(text)

    def _reset_guard(self) -> None:
        self.last_stamp = -math.inf
        self._jumped_to = None
        self.guard_resets += 1

    def needs_recompute(self, rotation: np.ndarray) -> bool:
        """True when no model exists or the orientation moved more than the tolerance."""
        if self.model is None:
            return True
        return rotation_angle_between(self.model.rotation, rotation) > self.orientation_tolerance

    def build_args(self, rotation: np.ndarray) -> dict:
        """The arguments of build_model for the current robot and settings at `rotation` (picklable: a worker
        process builds from them too)."""
        return {"kind": self.workspace, "robot": self.robot, "rotation": np.array(rotation, dtype=float),
                "center": self.center, "subdivisions": self.subdivisions}

    def build(self, rotation: np.ndarray) -> WorkspaceModel:
        """A model of the current robot and settings at `rotation`, not yet swapped in, with nothing left to build
        at its first answer (`workspaces.prepared`)."""
        return prepared(build_workspace_model(**self.build_args(rotation)))

    def swap(self, model: WorkspaceModel) -> None:
        """Make `model` the current one (a new generation)."""
        self.model = model
        self.generation += 1
        self.recomputations += 1

    def recompute(self, rotation: np.ndarray) -> WorkspaceModel:
        """Build and swap in the model for `rotation`."""
        self.swap(self.build(rotation))
        return self.model

    def answer(self, pose: Pose, recompute: bool = True) -> Answer:
        """Distance of a validated pose. With `recompute` the model is rebuilt first if the orientation moved;
        without, the current model answers and the answer says whether it is behind the pose's orientation
        (the caller builds the new one elsewhere)."""
        if self.model is None or (recompute and self.needs_recompute(pose.rotation)):
            self.recompute(pose.rotation)
        assert self.model is not None
        result = signed_distance_of(self.model, pose.position)
        behind = not recompute and self.needs_recompute(pose.rotation)
        return Answer(pose.stamp, result, self.model.valid and result.found, self.generation, behind, self.workspace)

    def replace(self, robot: Robot, model: WorkspaceModel, center: tuple | None, subdivisions: int,
                workspace: str | None = None) -> None:
        """Swap in a robot and its settings (and kind) with a model already built for them (atomic: no half state)."""
        self.robot, self.center, self.subdivisions = robot, center, subdivisions
        if workspace is not None:
            self.workspace = check_kind(workspace)
        self.swap(model)

    def replace_workspace(self, kind: str) -> None:
        """Swap the kind of workspace atomically: the new model is built (or the error raised) first."""
        check_kind(kind)
        rotation = self.model.rotation if self.model is not None else np.eye(3)
        model = prepared(build_workspace_model(**{**self.build_args(rotation), "kind": kind}))
        self.workspace = kind
        self.swap(model)
