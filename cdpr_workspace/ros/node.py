"""cdpr_workspace_node: the workspace of a cable robot, live, for a controller.

A thin ROS 2 layer over `tracking.WorkspaceTracker`:
  sub  platform_pose        geometry_msgs/PoseStamped   (sensor-data QoS)
  pub  workspace_distance   cdpr_workspace_msgs/WorkspaceDistance  (at control_rate_hz, or per pose)
  pub  workspace_hull       visualization_msgs/MarkerArray  (transient local: late joiners get it)
  srv  get_workspace_volume cdpr_workspace_msgs/GetWorkspaceVolume
"""

from __future__ import annotations

import gc
import math
import signal
import sys
import time

import numpy as np
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from visualization_msgs.msg import MarkerArray

from ..core.errors import CdprError, PoseError
from ..wire.markers import build_marker_array
from .messages import distance_message
from ..core.workspaces import KINDS, build_workspace_model, check_kind
from ..runtime.resources import bundled_robot
from ..core.robot import load_robot
from ..core.rotation import quaternion_to_matrix
from ..runtime.tracking import WorkspaceTracker
from ..runtime import defaults
from ..runtime.warmup import warm_up
from ..wire.pose import unpack_pose

PUBLISH_MODES = ("timer", "on_pose")


def _descriptor(text: str, kind: int, lo=None, hi=None, step=0) -> ParameterDescriptor:
    d = ParameterDescriptor(description=text, type=kind)
    if lo is not None and kind == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    elif lo is not None and kind == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=step)]
    return d


class WorkspaceNode(Node):
    """Publishes the signed workspace distance and the hull of a cable robot."""

    def __init__(self, **kwargs):
        super().__init__("cdpr_workspace_node", **kwargs)
        P = ParameterType
        self.declare_parameter("robot_file", bundled_robot(defaults.ROBOT_FILE),
                               _descriptor("robot YAML file; changing it at run time swaps the robot", P.PARAMETER_STRING))
        self.declare_parameter("control_rate_hz", 500.0,
                               _descriptor("rate of workspace_distance in timer mode", P.PARAMETER_DOUBLE, 1.0, 5000.0))
        self.declare_parameter("publish_mode", "timer",
                               _descriptor("'timer': at control_rate_hz from the newest pose; 'on_pose': answer "
                                           "every pose as it arrives", P.PARAMETER_STRING))
        self.declare_parameter("orientation_tolerance_rad", defaults.ORIENTATION_TOLERANCE_RAD,
                               _descriptor("recompute the model when the orientation moved more than this",
                                           P.PARAMETER_DOUBLE, 0.0, 0.5))
        self.declare_parameter("subdivisions", defaults.DEFAULT_SUBDIVISIONS,
                               _descriptor("octahedron subdivisions of the hull", P.PARAMETER_INTEGER, 0, 6, 1))
        self.declare_parameter("workspace", "closure",
                               _descriptor("'closure' (wrench closure) or 'feasible' (wrench feasibility: needs "
                                           "`forces` in the robot file); changing it at run time swaps the model",
                                           P.PARAMETER_STRING))
        self.declare_parameter("frame_id", defaults.FRAME_ID, _descriptor("frame of the anchors", P.PARAMETER_STRING))
        self.declare_parameter("center", [0.0],
                               _descriptor("hull centre [x, y(, z)] in metres; [0.0] (one value) = automatic",
                                           P.PARAMETER_DOUBLE_ARRAY))
        self.declare_parameter("mesh_rgb", list(defaults.MESH_RGB),
                               _descriptor("hull mesh colour (per-vertex)", P.PARAMETER_DOUBLE_ARRAY))
        self.declare_parameter("mesh_alpha", defaults.MESH_ALPHA,
                               _descriptor("hull mesh opacity (per-vertex alpha)", P.PARAMETER_DOUBLE, 0.0, 1.0))
        self.declare_parameter("pose_timeout_s", defaults.POSE_TIMEOUT_S,
                               _descriptor("a pose older than this is answered with stale = true",
                                           P.PARAMETER_DOUBLE, 0.0, 3600.0))
        self.declare_parameter("pose_queue_depth", 10,
                               _descriptor("keep-last depth of the platform_pose subscription (best effort); "
                                           "read at start-up", P.PARAMETER_INTEGER, 1, 1000, 1))
        self.declare_parameter("executor", "single_threaded",
                               _descriptor("'single_threaded' (rclpy SingleThreadedExecutor) or 'events' (rclpy's "
                                           "experimental EventsExecutor); read at start-up", P.PARAMETER_STRING))
        self.declare_parameter("hull_max_rate_hz", 5.0,
                               _descriptor("at most this many hull publications per second",
                                           P.PARAMETER_DOUBLE, 0.01, 100.0))

        robot = load_robot(self._param("robot_file"))
        for note in robot.notes:
            self.get_logger().info(f"robot {robot.name}: {note}")
        self.tracker = WorkspaceTracker(robot, self._param("orientation_tolerance_rad"), self._param("subdivisions"),
                                        self._center_param(), workspace=check_kind(self._param("workspace")))
        self.tracker.recompute(np.eye(3))
        seconds = warm_up()
        self.get_logger().info(f"kernels warm ({seconds:.2f} s)")

        self._latest = None          # newest validated pose
        self._answered_stamp = None  # stamp of the pose answered last
        self._answered_this_period = False  # timer mode: a pose was answered since the last tick
        self._hull_dirty = True
        self._hull_topology = None
        self._last_hull_pub = -math.inf
        self._warn_times: dict[str, float] = {}

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.hull_pub = self.create_publisher(MarkerArray, "workspace_hull", latched)
        self.distance_pub = self.create_publisher(WorkspaceDistance, "workspace_distance", 10)
        self.volume_srv = self.create_service(GetWorkspaceVolume, "get_workspace_volume", self._on_volume)
        self.add_on_set_parameters_callback(self._on_parameters)
        self._publish_hull(force=True)
        self.timer = self.create_timer(1.0 / self._param("control_rate_hz"), self._on_timer)
        pose_qos = QoSProfile(depth=self._param("pose_queue_depth"), reliability=qos_profile_sensor_data.reliability,
                              durability=qos_profile_sensor_data.durability, history=qos_profile_sensor_data.history)
        self.pose_sub = self.create_subscription(PoseStamped, "platform_pose", self._on_pose, pose_qos)
        self.get_logger().info(
            f"ready: robot {robot.name} ({robot.pattern.value}, {robot.num_cables} cables), "
            f"volume {self.tracker.model.hull.volume:.4g} at identity; mode {self._param('publish_mode')}")

    # -- parameters -------------------------------------------------------
    def _param(self, name: str):
        return self.get_parameter(name).value

    def _center_param(self):
        c = list(self._param("center"))
        return None if len(c) <= 1 else tuple(c)

    def _on_parameters(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "robot_file":
                try:
                    robot = load_robot(p.value)
                    self.tracker.replace_robot(robot)
                except CdprError as exc:
                    self.get_logger().error(f"robot_file rejected, keeping {self.tracker.robot.name}: {exc}")
                    return SetParametersResult(successful=False, reason=str(exc))
                self.get_logger().info(f"robot_file: now {robot.name} ({robot.pattern.value})")
                self._hull_dirty = True
            elif p.name == "workspace":
                try:
                    self.tracker.replace_workspace(p.value)
                except CdprError as exc:
                    self.get_logger().error(f"workspace rejected, keeping {self.tracker.workspace}: {exc}")
                    return SetParametersResult(successful=False, reason=str(exc))
                self.get_logger().info(f"workspace: now {p.value}")
                self._hull_dirty = True
            elif p.name == "publish_mode" and p.value not in PUBLISH_MODES:
                return SetParametersResult(successful=False, reason=f"publish_mode must be one of {PUBLISH_MODES}")
            elif p.name == "orientation_tolerance_rad":
                self.tracker.orientation_tolerance = float(p.value)
            elif p.name == "subdivisions":
                self.tracker.subdivisions = int(p.value)
                self._hull_dirty = True
            elif p.name == "control_rate_hz":
                self.timer.cancel()
                self.timer = self.create_timer(1.0 / float(p.value), self._on_timer)
            elif p.name in ("mesh_rgb",) and len(p.value) != 3:
                return SetParametersResult(successful=False, reason="mesh_rgb needs three values in [0, 1]")
        return SetParametersResult(successful=True)

    # -- poses and distance -----------------------------------------------
    def _warn(self, key: str, text: str, period: float = 2.0) -> None:
        now = time.monotonic()
        if now - self._warn_times.get(key, -math.inf) >= period:
            self._warn_times[key] = now
            self.get_logger().warning(f"{text} (dropped so far: {self.tracker.rejects.total})")

    def _on_pose(self, msg: PoseStamped) -> None:
        raw = unpack_pose(msg)
        try:
            pose = self.tracker.validate(raw.stamp, raw.position, raw.quaternion)
        except PoseError as exc:
            self._warn(type(exc).__name__ + str(exc)[:20], f"bad pose: {exc}")
            return
        self._latest = (pose, msg.header.stamp)
        if self._param("publish_mode") == "on_pose":
            self._answer()
        elif not self._answered_this_period:
            # timer mode: the first pose of a control period is answered as it arrives (no wait
            # for the tick), and it is the period's only answer
            self._answered_this_period = True
            self._answer()

    def _on_timer(self) -> None:
        """End of a control period in timer mode: a period without a pose gets the newest answer
        now (flagged stale once old), so the rate holds; one that had its answer gets no other."""
        if self._param("publish_mode") != "timer":
            return
        if self._answered_this_period:
            self._answered_this_period = False
        else:
            self._answer()

    def _answer(self) -> None:
        if self._latest is None:
            return  # no pose yet: publish nothing rather than a made-up number
        pose, stamp_msg = self._latest
        before = self.tracker.generation
        try:
            answer = self.tracker.answer(pose)
        except CdprError as exc:
            self._warn("answer", f"cannot answer pose: {exc}")
            return
        if self.tracker.generation != before:
            self._hull_dirty = True
        now = self.get_clock().now().nanoseconds * 1e-9
        out = distance_message(answer, stamp_msg, self._param("frame_id"), now, self._param("pose_timeout_s"))
        self.distance_pub.publish(out)
        self._publish_hull()

    # -- hull and volume --------------------------------------------------
    def _publish_hull(self, force: bool = False) -> None:
        if not (self._hull_dirty or force):
            return
        now = time.monotonic()
        if not force and now - self._last_hull_pub < 1.0 / self._param("hull_max_rate_hz"):
            return
        model = self.tracker.model
        topology = (model.robot.name, model.robot.num_cables, model.hull.triangles.shape, model.hull.center_inside,
                    self.tracker.workspace)
        data = build_marker_array(model, self._param("frame_id"), self._param("mesh_rgb"), self._param("mesh_alpha"),
                                  delete_all=topology != self._hull_topology)
        self.hull_pub.publish(data)  # pre-serialised CDR: 0.6 ms instead of about 100 ms with Point objects
        self._hull_topology = topology
        self._hull_dirty = False
        self._last_hull_pub = now

    def _on_volume(self, request, response):
        try:
            if request.use_current_orientation:
                rotation = self.tracker.model.rotation
            else:
                o = request.orientation
                rotation = quaternion_to_matrix(o.x, o.y, o.z, o.w)
            level = int(request.subdivisions) or int(self._param("subdivisions"))
            if level > 6:
                raise CdprError(f"subdivisions {level} is above the maximum 6")
            if request.workspace == request.WORKSPACE_NODE:
                kind = self.tracker.workspace
            else:
                names = {code: name for name, code in KINDS.items()}
                if request.workspace not in names:
                    raise CdprError(f"workspace {request.workspace} is unknown; use WORKSPACE_NODE (255), "
                                    "WORKSPACE_CLOSURE (0) or WORKSPACE_FEASIBLE (1)")
                kind = names[request.workspace]
            model = build_workspace_model(kind, self.tracker.robot, rotation, center=self.tracker.center,
                                          subdivisions=level)
            response.workspace = KINDS[kind]
        except CdprError as exc:
            response.success = False
            response.message = str(exc)
            return response
        hull = model.hull
        response.success = True
        response.message = hull.message
        response.volume = float(hull.volume)
        response.volume_polyhedron = float(hull.volume_polyhedron)
        response.surface = float(hull.surface)
        c = np.zeros(3)
        c[: hull.center.size] = hull.center
        response.center.x, response.center.y, response.center.z = (float(v) for v in c)
        response.center_inside = bool(hull.center_inside)
        response.triangle_count = int(hull.triangles.shape[0]) if not hull.planar else int(hull.vertices.shape[0])
        return response


def main(argv=None) -> int:
    """Console script `cdpr-workspace-node` (ROS arguments such as --ros-args -p robot_file:=... work)."""
    from rclpy.signals import SignalHandlerOptions

    # our own SIGINT/SIGTERM handling, installed before anything else: a signal at any moment
    # (even during start-up) stops the node cleanly with exit status 0
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(args=argv if argv is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = WorkspaceNode()
    except CdprError as exc:
        print(f"cdpr-workspace-node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    # everything built so far lives for the whole run: keep it out of the garbage collector's
    # scans, so collections during the control loop stay short
    gc.collect()
    gc.freeze()
    kind = node.get_parameter("executor").value
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor()
    elif kind == "single_threaded":
        executor = rclpy.executors.SingleThreadedExecutor()
    else:
        print(f"cdpr-workspace-node: error: parameter executor must be 'single_threaded' or 'events', got {kind!r}",
              file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    executor.add_node(node)
    try:
        # spin in short slices so a signal (handled between slices) stops the node within 0.1 s
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.get_logger().info("shutting down")
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
