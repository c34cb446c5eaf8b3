"""`cdpr-workspace-node --lifecycle`: the same node as a managed (lifecycle) node.

configure loads the robot, builds its model and warms up the kernels; activate creates the publishers, the
subscription, the service and the timers; deactivate destroys them (no answers); cleanup and shutdown release the
robot, the model and the worker thread. Driven through the usual services (`~/change_state`, `~/get_state`, ...).
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from ..core.errors import CdprError
from .logic import NODE_NAME, WorkspaceLogic


class WorkspaceLifecycleNode(WorkspaceLogic, LifecycleNode):
    """WorkspaceLogic driven by lifecycle transitions."""

    def __init__(self, **kwargs):
        LifecycleNode.__init__(self, NODE_NAME, **kwargs)
        self._init_logic()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._configure()
        except CdprError as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._activate()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._deactivate()
        self.get_logger().info("inactive: no answers until activated again")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self):
        self._close()
        return super().destroy_node()
