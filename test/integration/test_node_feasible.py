"""The real node over real DDS in the wrench-feasible kind: parameter swap, message fields, service, markers."""

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from feasible_references import lp_feasible
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG
from rosutil import Harness


@pytest.fixture()
def harness():
    rclpy.init()
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                              Parameter("publish_mode", value="on_pose")])
    h = Harness(node)
    h.distances = []
    h.client.create_subscription(WorkspaceDistance, "workspace_distance", h.distances.append, 100)
    h.pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: h.pub.get_subscription_count() > 0 and node.distance_pub.get_subscription_count() > 0)
    yield h
    h.close()
    rclpy.shutdown()


def _send(h, xyz):
    m = PoseStamped()
    m.header.stamp = h.client.get_clock().now().to_msg()
    m.header.frame_id = "world"
    m.pose.position.x, m.pose.position.y, m.pose.position.z = map(float, xyz)
    m.pose.orientation.w = 1.0
    before = len(h.distances)
    h.pub.publish(m)
    assert h.wait_for(lambda: len(h.distances) > before), "no distance message arrived"
    return h.distances[-1]


def _volume(h, workspace):
    cli = h.client.create_client(GetWorkspaceVolume, "get_workspace_volume")
    assert cli.wait_for_service(timeout_sec=5.0)
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.subdivisions = 2
    req.workspace = workspace
    fut = cli.call_async(req)
    assert h.wait_for(fut.done, timeout=20.0)
    return fut.result()


def test_workspace_parameter_swaps_kind_atomically(harness):
    node = harness.node
    assert _send(harness, (1.8, 1.5, 0.8)).workspace == WorkspaceDistance.WORKSPACE_CLOSURE
    # ipanema1 has no forces: refused, the closure model stays
    result = node.set_parameters([Parameter("workspace", value="feasible")])[0]
    assert not result.successful and "forces" in result.reason
    assert node.tracker.workspace == "closure"
    assert not _volume(harness, GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE).success
    assert node.set_parameters([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml"))])[0].successful
    result = node.set_parameters([Parameter("workspace", value="feasible")])[0]
    assert result.successful and node.tracker.workspace == "feasible"
    robot = node.tracker.robot
    for p in ([2.0, 1.5, 1.25], [0.3, 0.2, 2.3], [3.5, 2.5, 0.4]):
        msg = _send(harness, p)
        assert msg.workspace == WorkspaceDistance.WORKSPACE_FEASIBLE
        assert msg.inside == lp_feasible(robot, np.eye(3), np.array([p]))[0]
        assert msg.distance <= msg.distance_upper and (msg.distance > 0) == msg.inside
    assert node.set_parameters([Parameter("workspace", value="nonsense")])[0].successful is False


def test_volume_service_takes_the_kind(harness):
    node = harness.node
    assert node.set_parameters([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml"))])[0].successful
    closure = _volume(harness, GetWorkspaceVolume.Request.WORKSPACE_NODE)
    assert closure.success and closure.workspace == GetWorkspaceVolume.Request.WORKSPACE_CLOSURE
    feasible = _volume(harness, GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE)
    assert feasible.success and feasible.workspace == GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE
    assert feasible.volume != pytest.approx(closure.volume) and feasible.volume > 1.0
    # the whole wrench-feasible set of spatial8 (20.3975 m^3 by Monte Carlo, test_feasible_volume_full)
    assert feasible.volume_full == pytest.approx(20.3975, rel=0.005)
    assert feasible.star_fraction == pytest.approx(feasible.volume / feasible.volume_full, rel=1e-12)
    assert not _volume(harness, 7).success
