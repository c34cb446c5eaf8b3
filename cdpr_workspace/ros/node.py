"""cdpr_workspace_node: the workspace of a cable robot, live, for a controller.

A thin ROS 2 layer over `tracking.WorkspaceTracker`:
  sub  platform_pose        geometry_msgs/PoseStamped   (sensor-data QoS)
  pub  workspace_distance   cdpr_workspace_msgs/WorkspaceDistance  (at control_rate_hz, or per pose)
  pub  workspace_hull       visualization_msgs/MarkerArray  (transient local, and republished every
                            hull_republish_s for volatile subscribers)
  pub  /diagnostics         diagnostic_msgs/DiagnosticArray (1 Hz)
  srv  get_workspace_volume cdpr_workspace_msgs/GetWorkspaceVolume

The behaviour is `logic.WorkspaceLogic`; `WorkspaceNode` runs its configure and activate steps at construction,
and `main` starts it (or, with --lifecycle, `lifecycle.WorkspaceLifecycleNode`).
"""

from __future__ import annotations

import gc
import signal
import sys

import rclpy
from rclpy.node import Node

from ..core.errors import CdprError
from .logic import HULL_QOS, NODE_NAME, WorkspaceLogic
from .scheduling import set_realtime

__all__ = ["HULL_QOS", "NODE_NAME", "WorkspaceNode", "main"]


class WorkspaceNode(WorkspaceLogic, Node):
    """Publishes the signed workspace distance and the hull of a cable robot (configured and active at once)."""

    def __init__(self, **kwargs):
        Node.__init__(self, NODE_NAME, **kwargs)
        try:
            self._init_logic()
            self._configure()
            self._activate()
        except BaseException:
            self.destroy_node()
            raise

    def destroy_node(self):
        if hasattr(self, "_settings_lock"):  # the logic's state exists (a failed start may end before)
            self._close()
        return super().destroy_node()


def make_executor(kind: str):
    """The rclpy executor named by the `executor` parameter."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def main(argv=None) -> int:
    """Console script `cdpr-workspace-node [--lifecycle]` (ROS arguments such as --ros-args -p robot_file:=...)."""
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import remove_ros_args

    args = list(argv if argv is not None else sys.argv)
    extra = remove_ros_args(args)[1:]
    unknown = [a for a in extra if a != "--lifecycle"]
    if unknown:
        print(f"cdpr-workspace-node: error: unknown argument(s) {unknown}; usage: cdpr-workspace-node [--lifecycle] "
              "[--ros-args ...]", file=sys.stderr)
        return 2
    # our own SIGINT/SIGTERM handling, installed before anything else: a signal at any moment
    # (even during start-up) stops the node cleanly with exit status 0
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    # a thread running Python (recompute: thread, or rclpy's own) holds the GIL in slices of this length at most
    # (default 5 ms, more than a control period): short slices let the answering thread in between
    sys.setswitchinterval(2e-4)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        if "--lifecycle" in extra:
            from .lifecycle import WorkspaceLifecycleNode

            node = WorkspaceLifecycleNode()
        else:
            node = WorkspaceNode()
    except CdprError as exc:
        print(f"cdpr-workspace-node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    priority = node.get_parameter("realtime_priority").value
    if priority:
        try:
            threads = set_realtime(priority)
        except CdprError as exc:
            print(f"cdpr-workspace-node: error: {exc}", file=sys.stderr)
            node.destroy_node()
            rclpy.try_shutdown()
            return 2
        node.get_logger().info(f"SCHED_FIFO priority {priority} on {threads} threads")
    # everything built so far lives for the whole run: keep it out of the garbage collector's
    # scans, so collections during the control loop stay short
    gc.collect()
    gc.freeze()
    executor = make_executor(node.get_parameter("executor").value)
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
