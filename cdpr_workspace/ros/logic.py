"""The node's behaviour, shared by the plain and the managed (lifecycle) node.

`WorkspaceLogic` runs in four steps (configure, activate, deactivate, cleanup) on top of
`tracking.WorkspaceTracker`; `node.WorkspaceNode` runs configure and activate at construction,
`lifecycle.WorkspaceLifecycleNode` runs them from the managed-node transitions.

Times: stamps, `pose_age` and `stale` are judged on the node's clock (ROS time, so `use_sim_time` works); the
timers (control rate, hull republish, diagnostics) run on the steady clock, as a control loop runs in real time.
"""


from __future__ import annotations

import math
import threading
import time
import traceback

import numpy as np
from cdpr_workspace_msgs.msg import WorkspaceDistance
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from visualization_msgs.msg import MarkerArray

from ..core.errors import CdprError, PoseError, RobotFileError
from ..core.robot import load_robot
from ..core.rotation import quaternion_to_matrix
from ..core.volume_full import star_fraction
from ..core.workspaces import KINDS, build_workspace_model, check_kind, full_volume_of, prepared
from ..runtime import defaults
from ..runtime.background import BackgroundRecompute
from ..runtime.periods import ControlPeriods
from ..runtime.resources import bundled_robot
from ..runtime.tracking import WorkspaceTracker
from ..runtime.warmup import warm_up
from ..wire.markers import build_marker_array
from ..wire.pose import unpack_pose
from . import diagnostics, parameters
from .messages import distance_message
from .parameters import Effect
from .service_thread import ServiceThread

NODE_NAME = "cdpr_workspace_node"
DIAGNOSTICS_PERIOD_S = 1.0
#: Destroying the node waits this long (s) for a volume in hand before it leaves the computation to end alone.
VOLUME_CLOSE_WAIT_S = 2.0
HULL_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def robot_path(value: str) -> str:
    """The robot file a `robot_file` value names: empty = the bundled default robot."""
    if value:
        return value
    try:
        return bundled_robot(defaults.ROBOT_FILE)
    except FileNotFoundError as exc:
        raise RobotFileError(f"robot_file is empty and the bundled {defaults.ROBOT_FILE} is not installed ({exc}); "
                             "set robot_file to a robot YAML file") from None


class WorkspaceLogic:
    """The node's behaviour; mixed into an rclpy Node or LifecycleNode (`self` is that node)."""

    def _init_logic(self) -> None:
        """Declare parameters and callbacks; nothing is loaded yet."""
        parameters.declare(self)
        self.p = parameters.values(self)  # current values, read on the hot path without rclpy's lock
        reason = parameters.check(self.p)  # start-up values (overrides, params file) skip the on-set callback
        if reason is not None:
            raise CdprError(f"parameter: {reason}")
        self.tracker: WorkspaceTracker | None = None
        self.background: BackgroundRecompute | None = None
        self.counters = diagnostics.Counters()
        self.distance_pub = self.hull_pub = self.diagnostics_pub = self.pose_sub = None
        self.volume_service: ServiceThread | None = None  # while active
        self._volume_services: list[ServiceThread] = []  # every one not yet closed (retired ones finish a request)
        self._settings_lock = threading.Lock()  # the volume service reads the model's settings from its thread
        self._own_timers: dict[str, object] = {}
        self._pending = None  # (robot, model, center, subdivisions, kind) checked by the on-set callback
        self._warn_times: dict[str, float] = {}
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

    # -- lifecycle steps ------------------------------------------------------
    def _configure(self) -> None:
        """Load the robot, build its model at identity, compile or load the kernels."""
        path = robot_path(self.p["robot_file"])
        robot = load_robot(path)
        self.get_logger().info(f"robot file {path}")
        for note in robot.notes:
            self.get_logger().info(f"robot {robot.name}: {note}")
        tracker = WorkspaceTracker(robot, self.p["orientation_tolerance_rad"], self.p["subdivisions"],
                                   parameters.center_value(self.p["center"]), frame_id=self.p["frame_id"],
                                   jump_back_s=self.p["jump_back_s"], workspace=check_kind(self.p["workspace"]))
        tracker.recompute(np.eye(3))
        seconds = warm_up()
        self.get_logger().info(f"kernels warm ({seconds:.2f} s)")
        self.tracker = tracker
        mode = self.p["recompute"]
        self.background = BackgroundRecompute(tracker, mode) if mode != "inline" else None
        self.counters = diagnostics.Counters(last_recompute_s=self._now())
        self._latest = None          # newest validated pose and its stamp message
        self._periods = None  # timer mode: ControlPeriods of the control timer
        self._missed_before = self._late_before = 0  # periods missed, answers late, under earlier control timers
        self._hull_dirty = True
        self._hull_data = None       # serialised MarkerArray of the current model
        self._hull_topology = None
        self._last_hull_pub = -math.inf
        self._resets_logged = 0
        self._distance_msg = WorkspaceDistance()  # refilled for every answer (publish serialises at once)

    def _activate(self) -> None:
        """Publish, subscribe, serve, start the timers."""
        self.hull_pub = self.create_publisher(MarkerArray, "workspace_hull", HULL_QOS)
        self.distance_pub = self.create_publisher(WorkspaceDistance, "workspace_distance", 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # computed beside the answers, never on (or holding up) the executor that answers; a companion still
        # finishing a volume from before the last deactivation serves again (one companion of its name)
        self._volume_services = [s for s in self._volume_services if s.running]
        self.volume_service = next((s for s in self._volume_services if s.resume()), None)
        if self.volume_service is None:
            for service in self._volume_services:  # ending (no volume in hand): refusing what waits, then gone
                service.close()
            self.volume_service = ServiceThread(self, GetWorkspaceVolume, "get_workspace_volume", self._on_volume,
                                                _refused_inactive, "volume")
            self._volume_services = [self.volume_service]
        self._publish_hull(force=True)
        self._make_timers()
        self._own_timers["diagnostics"] = self.create_timer(DIAGNOSTICS_PERIOD_S, self._on_diagnostics,
                                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        depth = parameters.pose_queue_depth(self.p)
        pose_qos = QoSProfile(depth=depth, reliability=qos_profile_sensor_data.reliability,
                              durability=qos_profile_sensor_data.durability, history=qos_profile_sensor_data.history)
        self.pose_sub = self.create_subscription(PoseStamped, "platform_pose", self._on_pose, pose_qos)
        robot = self.tracker.robot
        self.get_logger().info(
            f"ready: robot {robot.name} ({robot.pattern.value}, {robot.num_cables} cables), "
            f"volume {self.tracker.model.hull.volume:.4g} at identity; mode {self.p['publish_mode']}, "
            f"recompute {self.p['recompute']}")

    def _deactivate(self) -> None:
        """Stop answering: every publisher, subscription, service and timer is destroyed (a volume in hand is
        answered first, by its thread, and requests waiting behind it are refused; the executor does not wait)."""
        for name in list(self._own_timers):
            self.destroy_timer(self._own_timers.pop(name))
        if self.volume_service is not None:
            self.volume_service.retire()
            self.volume_service = None
        for attr, destroy in (("pose_sub", self.destroy_subscription),
                              ("distance_pub", self.destroy_publisher), ("hull_pub", self.destroy_publisher),
                              ("diagnostics_pub", self.destroy_publisher)):
            entity = getattr(self, attr)
            if entity is not None:
                destroy(entity)
                setattr(self, attr, None)

    def _cleanup(self) -> None:
        """Release the robot, its model and the worker thread."""
        self._deactivate()
        if self.background is not None:
            self.background.close()
        with self._settings_lock:
            self.tracker = self.background = None

    def _close(self) -> None:
        """Before the node is destroyed: clean up, and wait a little (VOLUME_CLOSE_WAIT_S) for a volume in hand."""
        self._cleanup()
        for service in self._volume_services:
            if not service.close(VOLUME_CLOSE_WAIT_S):
                self.get_logger().warning(f"a volume request still computing after {VOLUME_CLOSE_WAIT_S} s is left "
                                          "unanswered: the node is shutting down")
        self._volume_services = []

    @property
    def active(self) -> bool:
        return self.distance_pub is not None

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _make_timers(self) -> None:
        """(Re)create the control and hull timers; old ones are destroyed, not only cancelled."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        for name in ("control", "hull"):
            if name in self._own_timers:
                self.destroy_timer(self._own_timers.pop(name))
        if self._periods is not None:
            self._missed_before += self._periods.missed
            self._late_before += self._periods.late
        self._periods = None
        if self.p["publish_mode"] == "timer":  # on_pose: every answer is a pose's, no tick needed
            period = 1.0 / self.p["control_rate_hz"]
            self._own_timers["control"] = self.create_timer(period, self._on_timer, clock=steady)
            # the timer ticks at its creation + n periods of its own (whole ns) length
            self._periods = ControlPeriods(self._own_timers["control"].timer_period_ns * 1e-9, time.monotonic())
        if self.p["hull_republish_s"] > 0:
            self._own_timers["hull"] = self.create_timer(self.p["hull_republish_s"], self._republish_hull, clock=steady)

    # -- parameters -----------------------------------------------------------
    def _check_parameters(self, params) -> SetParametersResult:
        """On-set: check the whole set; build the model a MODEL change needs. No side effect but `_pending`."""
        self._pending = None
        changes = {p.name: p.value for p in params}
        reason = parameters.check(changes)
        if reason is None and self.tracker is not None and Effect.MODEL in parameters.effects(changes):
            try:
                robot = load_robot(robot_path(changes["robot_file"])) if "robot_file" in changes else self.tracker.robot
                center = parameters.center_value(changes.get("center", self.p["center"]))
                level = int(changes.get("subdivisions", self.p["subdivisions"]))
                kind = check_kind(changes.get("workspace", self.p["workspace"]))
                model = prepared(build_workspace_model(kind, robot, self.tracker.model.rotation, center=center,
                                                       subdivisions=level))  # nothing left for the control loop
                if "center" in changes and center is not None and not model.hull.center_inside:
                    raise CdprError(f"center {list(center)} refused: {model.hull.message}")
                self._pending = (robot, model, center, level, kind)
            except CdprError as exc:
                reason = str(exc)
        if reason is not None:
            self.get_logger().error(f"parameters rejected: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        """Post-set: make every accepted change take effect."""
        names = [p.name for p in params if p.name in parameters.BY_NAME]
        self.p.update({n: self.get_parameter(n).value for n in names})
        tracker = self.tracker
        if tracker is None:
            return  # not configured: configure reads the values
        effects = parameters.effects(names)
        if self._pending is not None:
            robot, model, center, level, kind = self._pending
            self._pending = None
            with self._settings_lock:
                tracker.replace(robot, model, center, level, kind)
            if self.background is not None:
                self.background.invalidate()
            self._on_new_model(float("nan"))
            self.get_logger().info(f"model rebuilt: robot {robot.name} ({robot.pattern.value}), centre "
                                   f"{'automatic' if center is None else center}, subdivisions {level}")
        if Effect.TRACKER in effects:
            tracker.orientation_tolerance = float(self.p["orientation_tolerance_rad"])
            tracker.jump_back_s = float(self.p["jump_back_s"])
        if Effect.HULL in effects:
            tracker.frame_id = self.p["frame_id"]
            self._hull_dirty = True
        if self.active:
            if Effect.TIMERS in effects:
                self._make_timers()
            if Effect.HULL in effects or Effect.MODEL in effects:
                self._publish_hull(force=True)

    # -- poses and distance ---------------------------------------------------
    def _warn(self, key: str, text: str, period: float = 2.0) -> None:
        now = time.monotonic()
        if now - self._warn_times.get(key, -math.inf) >= period:
            self._warn_times[key] = now
            self.get_logger().warning(f"{text} (dropped so far: {self.tracker.rejects.total})")

    def _on_pose(self, msg: PoseStamped) -> None:
        arrived = time.monotonic()  # the pose's period is the one it arrived in, not the one its checks end in
        raw = unpack_pose(msg)
        tracker = self.tracker
        self.counters.poses += 1
        try:
            pose = tracker.validate(raw.stamp, raw.position, raw.quaternion, raw.frame_id, self._now())
        except PoseError as exc:
            self._warn(tracker.last_reject, f"bad pose ({tracker.last_reject}): {exc}")
            return
        finally:
            if tracker.guard_resets != self._resets_logged:
                self._resets_logged = tracker.guard_resets
                self.get_logger().info(f"pose stamps or clock jumped back more than {tracker.jump_back_s} s "
                                       "(bag loop or simulation reset): out-of-order guard restarted")
        self._latest = (pose, msg.header.stamp)
        if self.p["publish_mode"] == "on_pose":
            self._answer()
        elif self._periods is not None and self._periods.claim_pose(arrived):
            # timer mode: the first pose of a control period is answered as it arrives (no wait
            # for the tick), and it is the period's only answer
            self._answer()
            self._defer_tick()

    def _defer_tick(self) -> None:
        """Timer mode, a period answered by a pose: its tick would do nothing (a wake-up of the executor, about
        0.16 ms of CPU under events, 0.5 ms single-threaded), so the control timer is re-armed to tick at the end of
        the next period, `ControlPeriods.next_tick`; a pose answering that period defers it again. rcl's reset
        arms the timer one period from now: the period is changed for the reset and restored after it (a change
        of period leaves the next tick where it is), and the ticks after go on at the control rate."""
        timer = self._own_timers["control"]
        now = time.monotonic()
        timer.timer_period_ns = max(1, round((self._periods.next_tick(now) - now) * 1e9))
        timer.reset()
        timer.timer_period_ns = round(self._periods.period * 1e9)  # the control period, exact in whole ns

    def _on_timer(self) -> None:
        """End of a control period in timer mode: a period without a pose gets the newest answer
        now (flagged stale once old), so the rate holds; one that had its answer gets no other."""
        self.counters.ticks += 1
        if self._periods.claim_tick(time.monotonic()):
            self._answer()
        else:
            # a tick the executor found due before a pose answered the new period and re-armed the timer (the
            # EventsExecutor fires due timers in a later step): rcl's call has moved the next tick one period past
            # the deferred one, so it is re-armed, or the period after would end without an answer
            self._defer_tick()

    def _take_background_model(self) -> None:
        model = self.background.take()
        if model is not None:
            self.tracker.swap(model)
            self._on_new_model(self.background.last_build_s)

    def _on_new_model(self, build_s: float) -> None:
        self._hull_dirty = True
        self.counters.last_recompute_s = self._now()
        self.counters.last_build_ms = build_s * 1e3

    def _answer(self) -> None:
        if self._latest is None:
            return  # no pose yet: publish nothing rather than a made-up number
        pose, stamp_msg = self._latest
        tracker = self.tracker
        background = self.background is not None
        if background:
            self._take_background_model()
        before = tracker.generation
        start = time.perf_counter()
        try:
            answer = tracker.answer(pose, recompute=not background)
        except CdprError as exc:
            self._warn("answer", f"cannot answer pose: {exc}")
            return
        if answer.model_behind:
            self.background.request(pose.rotation)
        elif tracker.generation != before:
            self._on_new_model(time.perf_counter() - start)
        out = distance_message(answer, stamp_msg, self.p["frame_id"], self._now(), self.p["pose_timeout_s"],
                               self._distance_msg)
        self.distance_pub.publish(out)
        if self._periods is not None:
            self._periods.published(time.monotonic())
        self.counters.count(out.stale, answer.model_behind)
        self._publish_hull()

    # -- hull, diagnostics, volume ----------------------------------------------
    def _publish_hull(self, force: bool = False) -> None:
        """Publish the hull of a new model (at most hull_max_rate_hz), or now with `force`."""
        if not (self._hull_dirty or force):
            return
        now = time.monotonic()
        if not force and now - self._last_hull_pub < 1.0 / self.p["hull_max_rate_hz"]:
            return
        if self._hull_dirty or self._hull_data is None:
            model = self.tracker.model
            topology = (model.robot.name, model.robot.num_cables, getattr(model, "kind", "closure"),
                        model.hull.triangles.shape,
                        model.hull.center_inside)
            self._hull_data = build_marker_array(model, self.p["frame_id"], self.p["mesh_rgb"], self.p["mesh_alpha"],
                                                 delete_all=topology != self._hull_topology)
            self._hull_topology = topology
            self._hull_dirty = False
        self.hull_pub.publish(self._hull_data)  # pre-serialised CDR: 0.6 ms instead of about 100 ms with Points
        self._last_hull_pub = now

    def _republish_hull(self) -> None:
        """Periodic: the current hull again, so a volatile subscriber (RViz's default) gets it too."""
        self._publish_hull(force=True)

    def _on_diagnostics(self) -> None:
        periods = self._periods
        missed = self._missed_before + (periods.missed if periods is not None else 0)
        late = self._late_before + (periods.late if periods is not None else 0)
        status = diagnostics.report(self.counters, self.tracker, self._now(), DIAGNOSTICS_PERIOD_S,
                                    self.tracker.robot.name, missed, late)
        self.diagnostics_pub.publish(diagnostics.array(status, self.get_clock().now().to_msg()))

    def _on_volume(self, request, response):
        """The volume service, computed in its own thread (`ServiceThread`) while the node keeps answering."""
        try:
            args = self._volume_arguments(request)
        except CdprError as exc:
            return _refused(response, request.workspace, exc)
        try:
            return _fill_volume(response, *args)
        except Exception as exc:  # a fault of ours, not of the request: the caller gets an answer, the log the trace
            self.get_logger().error(f"volume service failed: {exc!r}\n{traceback.format_exc()}")
            return _refused(response, request.workspace, CdprError(f"internal error computing the volume: {exc!r}"))

    def _volume_arguments(self, request) -> tuple:
        """(kind, robot, rotation, centre, level) of a volume request: the node's settings now, read together."""
        kinds = GetWorkspaceVolume.Request
        names = {code: name for name, code in KINDS.items()}
        if request.workspace not in names and request.workspace != kinds.WORKSPACE_NODE:
            raise CdprError(f"workspace {request.workspace} is unknown; use WORKSPACE_NODE "
                            f"({kinds.WORKSPACE_NODE}), WORKSPACE_CLOSURE ({kinds.WORKSPACE_CLOSURE}) or "
                            f"WORKSPACE_FEASIBLE ({kinds.WORKSPACE_FEASIBLE})")
        if request.subdivisions > 6:
            raise CdprError(f"subdivisions {request.subdivisions} is above the maximum 6")
        if request.use_current_orientation:
            rotation = None
        else:
            o = request.orientation
            rotation = quaternion_to_matrix(o.x, o.y, o.z, o.w)
        with self._settings_lock:
            tracker = self.tracker
            if tracker is None or not self.active:
                raise CdprError("the node is not active")
            kind = tracker.workspace if request.workspace == kinds.WORKSPACE_NODE else names[request.workspace]
            model = tracker.model
            level = int(request.subdivisions) or tracker.subdivisions
            return kind, model.robot, model.rotation if rotation is None else rotation, tracker.center, level


def _refused(response, workspace: int, exc: CdprError):
    """A volume response that says why the request cannot be served."""
    response.success = False
    response.workspace = workspace
    response.message = str(exc)
    return response


def _refused_inactive(request, response):
    """The answer to a volume request that was waiting when the node was deactivated."""
    return _refused(response, request.workspace, CdprError("the node was deactivated before this request was served; "
                                                           "call again once it is active"))


def _fill_volume(response, kind: str, robot, rotation, center, level: int):
    """The volume service's response: hull, volumes, surface and centre of `kind` at `rotation`."""
    try:
        model = build_workspace_model(kind, robot, rotation, center=center, subdivisions=level)
    except CdprError as exc:
        return _refused(response, KINDS[kind], exc)
    hull = model.hull
    response.success = True
    response.workspace = KINDS[kind]
    full = full_volume_of(model)
    response.message = hull.message if full.converged else f"{hull.message}; {full.message}"
    response.volume_full = float(full.volume)
    response.star_fraction = star_fraction(hull.volume, full)
    response.volume = float(hull.volume)
    response.volume_polyhedron = float(hull.volume_polyhedron)
    response.surface = float(hull.surface)
    c = np.zeros(3)
    c[: hull.center.size] = hull.center
    response.center.x, response.center.y, response.center.z = (float(v) for v in c)
    response.center_inside = bool(hull.center_inside)
    response.triangle_count = int(hull.triangles.shape[0]) if not hull.planar else int(hull.vertices.shape[0])
    return response
