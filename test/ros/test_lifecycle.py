"""`--lifecycle`: the managed node driven through its transition services, in-process and as the console script."""

import pathlib
import subprocess
import sys
import time

import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.ros.lifecycle import WorkspaceLifecycleNode

from references import CONFIG
from rosutil import Harness

NODE = "/cdpr_workspace_node"
GOAL = {Transition.TRANSITION_CONFIGURE: State.PRIMARY_STATE_INACTIVE,
        Transition.TRANSITION_ACTIVATE: State.PRIMARY_STATE_ACTIVE,
        Transition.TRANSITION_DEACTIVATE: State.PRIMARY_STATE_INACTIVE,
        Transition.TRANSITION_CLEANUP: State.PRIMARY_STATE_UNCONFIGURED,
        Transition.TRANSITION_INACTIVE_SHUTDOWN: State.PRIMARY_STATE_FINALIZED}


class Manager:
    """A client of the node's lifecycle services, plus a pose publisher and a distance subscriber."""

    def __init__(self, node, spin):
        self.node, self.spin = node, spin  # spin(predicate, timeout) waits for predicate
        self.change = node.create_client(ChangeState, f"{NODE}/change_state")
        self.get = node.create_client(GetState, f"{NODE}/get_state")
        self.got = []
        node.create_subscription(WorkspaceDistance, "workspace_distance", self.got.append, 100)
        self.pub = node.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
        assert self.change.wait_for_service(timeout_sec=30.0) and self.get.wait_for_service(timeout_sec=5.0)

    def _call(self, client, request, timeout=3.0):
        """The reply, or None: a request sent just after discovery can lose its reply (the server may not have
        matched our reply reader yet), so callers retry."""
        future = client.call_async(request)
        return future.result() if self.spin(future.done, timeout) else None

    def state(self) -> int:
        for _ in range(10):
            reply = self._call(self.get, GetState.Request())
            if reply is not None:
                return reply.current_state.id
        raise AssertionError("no reply from get_state")

    def transition(self, transition_id: int) -> bool:
        for _ in range(5):
            reply = self._call(self.change, ChangeState.Request(transition=Transition(id=transition_id)), 10.0)
            if reply is not None:
                return reply.success
            if self.state() == GOAL[transition_id]:  # done, only the reply was lost
                return True
        raise AssertionError("no reply from change_state")

    def answers(self, seconds: float = 1.0) -> int:
        """Publish poses for `seconds`; how many answers came back."""
        start = len(self.got)
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.8, 1.5, 0.8
        msg.pose.orientation.w = 1.0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self.pub.publish(msg)
            self.spin(lambda: False, 0.02)
        return len(self.got) - start


@pytest.fixture()
def managed():
    rclpy.init()
    node = WorkspaceLifecycleNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                                       Parameter("publish_mode", value="on_pose")])
    h = Harness(node)
    yield h, Manager(h.client, lambda pred, timeout: h.wait_for(pred, timeout))
    h.close()
    rclpy.shutdown()


def test_transitions_through_the_services(managed):
    h, m = managed
    node = h.node
    assert m.state() == State.PRIMARY_STATE_UNCONFIGURED and node.tracker is None and not node.active
    assert m.answers(0.3) == 0
    assert m.transition(Transition.TRANSITION_CONFIGURE)
    assert m.state() == State.PRIMARY_STATE_INACTIVE
    assert node.tracker.robot.name == "ipanema1" and node.tracker.model.valid and not node.active
    assert m.answers(0.3) == 0  # configured, not active: nothing subscribed, nothing answered
    assert m.transition(Transition.TRANSITION_ACTIVATE) and m.state() == State.PRIMARY_STATE_ACTIVE
    assert h.wait_for(lambda: m.pub.get_subscription_count() > 0)
    assert m.answers(1.0) > 0
    assert m.transition(Transition.TRANSITION_DEACTIVATE) and m.state() == State.PRIMARY_STATE_INACTIVE
    assert not node.active and list(node.timers) == [] and h.wait_for(lambda: m.pub.get_subscription_count() == 0)
    assert m.answers(0.5) == 0
    assert m.transition(Transition.TRANSITION_CLEANUP) and m.state() == State.PRIMARY_STATE_UNCONFIGURED
    assert node.tracker is None and node.background is None
    # configure again with another robot: cleanup released the old one
    assert node.set_parameters([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml"))])[0].successful
    assert m.transition(Transition.TRANSITION_CONFIGURE) and node.tracker.robot.name == "spatial8"
    assert m.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert m.state() == State.PRIMARY_STATE_FINALIZED and node.tracker is None and not node.active


def test_configure_with_a_bad_robot_fails_and_stays_unconfigured(managed, tmp_path):
    h, m = managed
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ncables: []\n")
    assert h.node.set_parameters([Parameter("robot_file", value=str(bad))])[0].successful  # checked at configure
    assert not m.transition(Transition.TRANSITION_CONFIGURE)
    assert m.state() == State.PRIMARY_STATE_UNCONFIGURED and h.node.tracker is None


def test_console_script_with_lifecycle_flag():
    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    proc = subprocess.Popen([str(exe), "--lifecycle", "--ros-args", "-p", f"robot_file:={CONFIG / 'planar4.yaml'}",
                             "-p", "publish_mode:=on_pose"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    rclpy.init()
    client = rclpy.create_node("lifecycle_test_manager")
    executor = SingleThreadedExecutor()
    executor.add_node(client)

    def spin(predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            executor.spin_once(timeout_sec=0.01)
        return predicate()

    try:
        m = Manager(client, spin)
        assert m.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert m.transition(Transition.TRANSITION_CONFIGURE) and m.transition(Transition.TRANSITION_ACTIVATE)
        assert spin(lambda: m.pub.get_subscription_count() > 0, 10.0)
        assert m.answers(1.0) > 0
    finally:
        proc.send_signal(2)
        out = proc.communicate(timeout=20)[0]
        executor.shutdown()
        client.destroy_node()
        rclpy.shutdown()
    assert proc.returncode == 0, out
    assert "ready: robot planar4" in out


def _slow_volume(h, m):
    """The node configured with spatial8 and active, a feasible volume request (seconds) in its hands: (client,
    request, its future, the companion serving it)."""
    node = h.node
    assert node.set_parameters([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml"))])[0].successful
    assert m.transition(Transition.TRANSITION_CONFIGURE) and m.transition(Transition.TRANSITION_ACTIVATE)
    volume = h.client.create_client(GetWorkspaceVolume, "get_workspace_volume")
    assert volume.wait_for_service(timeout_sec=5.0)
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE
    pending = volume.call_async(req)
    service = node.volume_service
    assert h.wait_for(lambda: service.in_flight == 1)
    return volume, req, pending, service


def _companions(h) -> int:
    return sum(name == "cdpr_workspace_node_volume" for name, _ in h.client.get_node_names_and_namespaces())


def test_deactivate_while_a_volume_is_computed_answers_it_and_keeps_spinning(managed):
    """A volume request in flight when the node is deactivated is still answered (its service and worker stay
    until then, and go after); the executor keeps spinning, and the node can be activated and asked again."""
    h, m = managed
    node = h.node
    volume, req, pending, service = _slow_volume(h, m)
    assert m.transition(Transition.TRANSITION_DEACTIVATE) and not node.active
    assert not pending.done()  # deactivated while it computes
    assert h.wait_for(pending.done, timeout=60.0)
    assert pending.result().success and pending.result().volume_full > 0.0
    assert h.wait_for(lambda: not service.running) and node.volume_service is None  # gone once it answered
    assert h.thread.is_alive()
    assert m.transition(Transition.TRANSITION_ACTIVATE) and node.active
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_CLOSURE
    again = volume.call_async(req)
    assert h.wait_for(again.done, timeout=30.0) and again.result().success


def test_activated_again_while_a_volume_is_computed_the_same_companion_serves(managed):
    """Deactivate and activate at once while a volume computes: the companion still finishing it serves again,
    so the graph never holds two `<node>_volume` nodes, and both the old and a new request are answered."""
    h, m = managed
    volume, req, pending, service = _slow_volume(h, m)
    assert m.transition(Transition.TRANSITION_DEACTIVATE) and m.transition(Transition.TRANSITION_ACTIVATE)
    assert not pending.done()  # still the same computation
    assert h.node.volume_service is service
    assert not h.wait_for(lambda: _companions(h) > 1, timeout=1.0)  # the old code started a second one here
    assert h.wait_for(pending.done, timeout=60.0) and pending.result().success
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_CLOSURE
    again = volume.call_async(req)
    assert h.wait_for(again.done, timeout=30.0) and again.result().success
    assert service.running and _companions(h) == 1


def test_requests_waiting_at_deactivation_are_refused_not_dropped(managed):
    """A request queued behind the volume in hand when the node is deactivated gets a refusal that says why, once
    the one in hand is answered; the companion then goes."""
    h, m = managed
    volume, req, pending, service = _slow_volume(h, m)
    waiting = volume.call_async(GetWorkspaceVolume.Request(workspace=GetWorkspaceVolume.Request.WORKSPACE_CLOSURE,
                                                           use_current_orientation=True))
    assert m.transition(Transition.TRANSITION_DEACTIVATE)
    assert service.in_flight == 1 and not service.close(timeout=0.0)  # a bounded wait gives up while it computes
    assert h.wait_for(lambda: pending.done() and waiting.done(), timeout=60.0)
    assert pending.result().success
    assert not waiting.result().success and "deactivated" in waiting.result().message
    assert h.wait_for(lambda: not service.running) and h.wait_for(lambda: _companions(h) == 0)
