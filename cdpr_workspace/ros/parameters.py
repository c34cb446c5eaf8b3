"""The node's parameters: one table of names, defaults, ranges and descriptions; checks; what a change does.

Declared from `PARAMETERS` (config/node_params.yaml lists the same names and defaults; a test keeps them equal).
A set of changes is checked as a whole in the on-set callback (`check`, no side effect) and applied in the
post-set callback by the node, according to the `Effect` of each changed name. A new parameter is one row here
(and, if it changes what the node does, its handling in the node). A parameter that shapes the model, such as a
workspace kind (closure or feasible), is a row with Effect.MODEL and `choices`: the node's on-set callback
builds the candidate model with it (`WorkspaceLogic._check_parameters`) and the post-set callback swaps it in.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import ParameterException

from ..core.errors import CdprError
from ..core.workspaces import KINDS
from ..runtime import defaults

PUBLISH_MODES = ("timer", "on_pose")
EXECUTORS = ("single_threaded", "events")
RECOMPUTE_MODES = ("thread", "process", "inline")
WORKSPACE_KINDS = tuple(KINDS)


class Effect(enum.Enum):
    """What the node does when a parameter changes."""

    NONE = "read when used"
    MODEL = "rebuild the model (robot, centre, subdivisions or workspace kind), republish the hull"
    HULL = "republish the hull (colours, frame)"
    TIMERS = "recreate the timers"
    TRACKER = "update the tracker's settings"
    START_UP = "read at start-up only (read-only)"


@dataclass(frozen=True)
class Spec:
    """One parameter: default, description, range or choices, and what a change does."""

    name: str
    default: object
    description: str
    effect: Effect = Effect.NONE
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()

    @property
    def kind(self) -> int:
        d = self.default
        if isinstance(d, bool):
            return ParameterType.PARAMETER_BOOL
        if isinstance(d, int):
            return ParameterType.PARAMETER_INTEGER
        if isinstance(d, float):
            return ParameterType.PARAMETER_DOUBLE
        if isinstance(d, str):
            return ParameterType.PARAMETER_STRING
        return ParameterType.PARAMETER_DOUBLE_ARRAY

    def descriptor(self) -> ParameterDescriptor:
        text = self.description + (f" (one of {', '.join(self.choices)})" if self.choices else "")
        d = ParameterDescriptor(description=text, type=self.kind, read_only=self.effect is Effect.START_UP)
        if self.lo is not None and self.kind == ParameterType.PARAMETER_DOUBLE:
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi))]
        elif self.lo is not None and self.kind == ParameterType.PARAMETER_INTEGER:
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        return d


PARAMETERS: tuple[Spec, ...] = (
    Spec("robot_file", "", "robot YAML file; empty = the bundled " + defaults.ROBOT_FILE + "; changing it at run "
         "time swaps the robot", Effect.MODEL),
    Spec("center", [0.0], "hull centre [x, y(, z)] in metres; [0.0] (one value) = automatic", Effect.MODEL),
    Spec("subdivisions", defaults.DEFAULT_SUBDIVISIONS, "octahedron subdivisions of the hull", Effect.MODEL, 0, 6),
    Spec("workspace", "closure", "kind of workspace: 'closure' (wrench closure) or 'feasible' (wrench feasibility: "
         "cable force limits, weight and wrench set; needs `forces` in the robot file)", Effect.MODEL,
         choices=WORKSPACE_KINDS),
    Spec("frame_id", defaults.FRAME_ID, "frame of the anchors and of every output; poses in another frame are "
         "dropped", Effect.HULL),
    Spec("mesh_rgb", list(defaults.MESH_RGB), "hull mesh colour, three values in [0, 1]", Effect.HULL),
    Spec("mesh_alpha", defaults.MESH_ALPHA, "hull mesh opacity", Effect.HULL, 0.0, 1.0),
    Spec("control_rate_hz", 500.0, "rate of workspace_distance in timer mode", Effect.TIMERS, 1.0, 5000.0),
    Spec("hull_republish_s", 1.0, "republish the hull this often (s) for volatile subscribers such as RViz's "
         "default; 0 = only on change", Effect.TIMERS, 0.0, 3600.0),
    Spec("publish_mode", "timer", "'timer': at control_rate_hz from the newest pose; 'on_pose': answer every pose "
         "as it arrives (no control timer)", Effect.TIMERS, choices=PUBLISH_MODES),
    Spec("recompute", "thread", "how a new orientation's model is built: 'thread' or 'process': by a worker "
         "thread or process while the old model answers (flagged stale) until the swap; 'inline': before answering",
         Effect.START_UP, choices=RECOMPUTE_MODES),
    Spec("orientation_tolerance_rad", defaults.ORIENTATION_TOLERANCE_RAD, "recompute the model when the "
         "orientation moved more than this", Effect.TRACKER, 0.0, 0.5),
    Spec("jump_back_s", defaults.JUMP_BACK_S, "the node clock, or the stamps of two poses in a row, going back by "
         "more than this (s) restart the out-of-order guard (bag loop, simulation reset)", Effect.TRACKER, 0.0, 1e6),
    Spec("pose_timeout_s", defaults.POSE_TIMEOUT_S, "an answer to a pose older than this (node clock) is stale",
         lo=0.0, hi=3600.0),
    Spec("hull_max_rate_hz", 5.0, "at most this many hull publications per second on change", lo=0.01, hi=100.0),
    Spec("pose_queue_depth", 0, "keep-last depth of the platform_pose subscription (best effort); 0 = by the "
         "start-up publish_mode: 100 for on_pose (every pose answered through scheduling stalls), 10 for timer "
         "(the newest pose, not a backlog)", Effect.START_UP, 0, 1000),
    Spec("executor", "events", "which rclpy executor spins the node: 'events' (rclpy's experimental "
         "EventsExecutor: about half the CPU per message of the other) or 'single_threaded' (rclpy's "
         "SingleThreadedExecutor, which rebuilds its wait set in Python at every spin)", Effect.START_UP,
         choices=EXECUTORS),
    Spec("realtime_priority", 0, "0: normal scheduling; 1 to 99: every thread of the node SCHED_FIFO at this "
         "priority, so other work on the machine cannot delay the answers", Effect.START_UP, 0, 99),
)

BY_NAME = {spec.name: spec for spec in PARAMETERS}


def declare(node) -> None:
    """Declare every parameter on `node` (a Node or a LifecycleNode); a start-up value (-p, params file) of the
    wrong type or out of range is a CdprError naming the parameter."""
    for spec in PARAMETERS:
        try:
            node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except ParameterException as exc:
            raise CdprError(f"parameter {spec.name}: {exc}") from None


def values(node) -> dict:
    """The current value of every parameter, by name."""
    return {spec.name: node.get_parameter(spec.name).value for spec in PARAMETERS}


def pose_queue_depth(values: dict) -> int:
    """The depth of the pose subscription: `pose_queue_depth`, or by publish_mode when it is 0."""
    depth = int(values["pose_queue_depth"])
    return depth if depth > 0 else (100 if values["publish_mode"] == "on_pose" else 10)


def center_value(value) -> tuple | None:
    """The `center` parameter as a position, or None for the automatic centre."""
    c = [float(v) for v in value]
    return None if len(c) <= 1 else tuple(c)


def check(changes: dict) -> str | None:
    """Why this set of changes (name -> new value) is refused, or None. Ranges and read-only flags are checked
    by rclpy from the descriptors before this; this checks what descriptors cannot say."""
    for name, value in changes.items():
        spec = BY_NAME.get(name)
        if spec is None:
            continue  # use_sim_time and other rclpy parameters
        if spec.choices and value not in spec.choices:
            return f"{name} must be one of {', '.join(spec.choices)}; got {value!r}"
        if name == "mesh_rgb" and (len(value) != 3 or not all(0.0 <= v <= 1.0 for v in value)):
            return f"mesh_rgb needs three values in [0, 1]; got {list(value)}"
        if name == "center" and (len(value) not in (1, 2, 3) or not all(math.isfinite(v) for v in value)):
            return f"center needs [0.0] (automatic) or 2 or 3 finite values in metres; got {list(value)}"
        if name == "frame_id" and not value:
            return "frame_id must not be empty"
    return None


def effects(names) -> set[Effect]:
    """What the node must do after these parameters changed."""
    return {BY_NAME[n].effect for n in names if n in BY_NAME}
