"""The volume service over real DDS: whole-workspace volume, star fraction, workspace kind."""

import time

import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from volume_refs import monte_carlo_volume

from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG, ROOT
from rosutil import Harness

R7 = ROOT / "test/data/robots/r7.yaml"


@pytest.fixture()
def harness():
    rclpy.init()
    h = Harness(WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(R7))]))
    yield h
    h.close()
    rclpy.shutdown()


def _call(h, req):
    cli = h.client.create_client(GetWorkspaceVolume, "get_workspace_volume")
    assert cli.wait_for_service(timeout_sec=5.0)
    fut = cli.call_async(req)
    assert h.wait_for(fut.done)
    return fut.result()


def test_volume_full_and_star_fraction(harness):
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_NODE
    res = _call(harness, req)
    assert res.success and res.workspace == GetWorkspaceVolume.Request.WORKSPACE_CLOSURE
    mc, se = monte_carlo_volume(harness.node.tracker.model)
    assert abs(res.volume_full - mc) < 0.005 * mc + 2 * se, (res.volume_full, mc, se)
    assert abs(res.volume - mc) < 0.005 * mc + 2 * se, (res.volume, mc, se)  # r7 is star-shaped from its centre
    assert res.star_fraction == pytest.approx(res.volume / res.volume_full, rel=1e-12)
    assert "volume converged" in res.message


def test_feasible_workspace_of_a_robot_without_forces_is_refused_with_a_reason(harness):
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE
    res = _call(harness, req)
    assert not res.success and "forces" in res.message, res.message


@pytest.mark.parametrize("executor", ["single_threaded", "events"])
def test_the_node_answers_every_pose_while_a_slow_volume_is_computed(executor):
    """The volume service computes in a thread of its own, whichever executor answers: a feasible-kind request
    (hull and whole-workspace measure on 8 cables, seconds) leaves the poses sent meanwhile answered meanwhile
    (counted, not timed)."""
    rclpy.init()
    try:
        node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "spatial8.yaml")),
                                                  Parameter("publish_mode", value="on_pose"),
                                                  Parameter("executor", value=executor)])
        h = Harness(node, executor)
        got = []
        h.client.create_subscription(WorkspaceDistance, "workspace_distance", got.append, 1000)
        pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
        assert h.wait_for(lambda: pub.get_subscription_count() > 0 and node.distance_pub.get_subscription_count())
        cli = h.client.create_client(GetWorkspaceVolume, "get_workspace_volume")
        assert cli.wait_for_service(timeout_sec=5.0)
        req = GetWorkspaceVolume.Request()
        req.orientation.w = 1.0
        req.workspace = GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 2.0, 1.5, 1.25
        msg.pose.orientation.w = 1.0
        fut = cli.call_async(req)
        sent = answered_meanwhile = 0
        while not fut.done() and sent < 2000:
            msg.header.stamp = h.client.get_clock().now().to_msg()
            pub.publish(msg)
            sent += 1
            time.sleep(0.005)
            if not fut.done():
                answered_meanwhile = len(got)
        assert h.wait_for(fut.done, timeout=60.0)
        res = fut.result()
        h.close()
    finally:
        rclpy.shutdown()
    assert res.success and res.workspace == GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE and res.volume_full > 0.0
    assert sent >= 100, f"the volume came back after {sent} poses: too quick to tell"
    # answered while the volume was computing: all but those in flight (on a blocked executor: none)
    assert answered_meanwhile >= sent - 20, (answered_meanwhile, sent)


def test_the_service_name_resolves_as_the_node_resolves_it():
    """The companion node serving the volume keeps the node's namespace and remappings of the service name, and a
    name of its own (the node's `__node` remapping does not give it the node's name)."""
    rclpy.init()
    try:
        node = WorkspaceNode(namespace="/cable", cli_args=["--ros-args", "-r", "__node:=robot_a",
                                                           "-r", "get_workspace_volume:=volume"])
        h = Harness(node)
        assert h.wait_for(lambda: ("/cable/volume", ["cdpr_workspace_msgs/srv/GetWorkspaceVolume"])
                          in h.client.get_service_names_and_types())
        names = h.client.get_node_names_and_namespaces()
        assert ("robot_a", "/cable") in names and ("robot_a_volume", "/cable") in names, names
        cli = h.client.create_client(GetWorkspaceVolume, "/cable/volume")
        assert cli.wait_for_service(timeout_sec=5.0)
        fut = cli.call_async(GetWorkspaceVolume.Request(use_current_orientation=True))
        assert h.wait_for(fut.done, timeout=30.0) and fut.result().success
        h.close()
    finally:
        rclpy.shutdown()


def test_a_fault_while_computing_is_answered_as_a_refusal_and_the_service_stays_up(harness, monkeypatch):
    """An unexpected exception in the volume computation (a fault of ours, injected here) gets the caller an answer
    that says so, and the next request is served: the service thread neither dies nor leaves the caller waiting."""
    from cdpr_workspace.ros import logic

    real = logic._fill_volume

    def faulty(*args):
        raise ZeroDivisionError("injected fault")

    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_NODE
    monkeypatch.setattr(logic, "_fill_volume", faulty)
    res = _call(harness, req)
    assert not res.success and "internal error" in res.message and "injected fault" in res.message, res.message
    monkeypatch.setattr(logic, "_fill_volume", real)
    res = _call(harness, req)
    assert res.success and res.volume_full > 0.0
