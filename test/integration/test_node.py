"""The real node over real DDS: distances, hull, recomputation, service, bad input, robot swap."""

import math
import time

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from visualization_msgs.msg import Marker, MarkerArray

from cdpr_workspace.core.distance import signed_distance
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import quaternion_to_matrix
from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG, closure_reference, structure_matrix_metres
from rosutil import Harness

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture()
def harness():
    rclpy.init()
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                              Parameter("publish_mode", value="on_pose"),
                                              # these tests check the answer right after an orientation change
                                              Parameter("recompute", value="inline")])
    h = Harness(node)
    h.distances = []
    h.client.create_subscription(WorkspaceDistance, "workspace_distance", h.distances.append, 100)
    h.pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    # both directions discovered before any test publishes (a fixed sleep is not enough on a loaded machine)
    assert h.wait_for(lambda: h.pub.get_subscription_count() > 0 and node.distance_pub.get_subscription_count() > 0)
    yield h
    h.close()
    rclpy.shutdown()


def _pose(h, xyz, quat=(0.0, 0.0, 0.0, 1.0), stamp=None):
    m = PoseStamped()
    m.header.stamp = stamp or h.client.get_clock().now().to_msg()
    m.header.frame_id = "world"
    m.pose.position.x, m.pose.position.y, m.pose.position.z = map(float, xyz)
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = map(float, quat)
    return m


def _send(h, xyz, quat=(0.0, 0.0, 0.0, 1.0), wait=True):
    before = len(h.distances)
    h.pub.publish(_pose(h, xyz, quat))
    if wait:
        assert h.wait_for(lambda: len(h.distances) > before), "no distance message arrived"
        return h.distances[-1]
    time.sleep(0.1)
    return None


def test_no_pose_no_message(harness):
    time.sleep(0.3)
    assert harness.distances == []


def test_distances_match_core_and_independent_closure(harness):
    robot = load_robot(CONFIG / "ipanema1.yaml")
    model = build_model(robot)
    rng = np.random.default_rng(2)
    for _ in range(12):
        p = rng.uniform([0.3, 0.3, 0.2], [3.7, 2.7, 1.8])
        msg = _send(harness, p)
        core = signed_distance(model, p)
        assert msg.distance == pytest.approx(core.distance, abs=1e-9)
        assert msg.inside == closure_reference(structure_matrix_metres(robot, np.eye(3), p), 5)
        assert msg.model_valid and not msg.stale and msg.header.frame_id == "world"
        n = np.array([msg.nearest.x, msg.nearest.y, msg.nearest.z])
        assert msg.distance_upper == pytest.approx(core.distance_upper, abs=1e-9)
        reach = msg.distance_upper if msg.inside else -msg.distance  # the verified nearest point's distance
        assert np.linalg.norm(n - p) == pytest.approx(reach, rel=1e-9, abs=1e-12)


def test_hull_reaches_late_subscriber_and_is_viewer_ready(harness):
    got = []
    harness.client.create_subscription(MarkerArray, "workspace_hull", got.append, LATCHED)
    assert harness.wait_for(lambda: got)
    markers = got[-1].markers
    keys = [(m.ns, m.id) for m in markers if m.action != Marker.DELETEALL]
    assert len(keys) == len(set(keys))
    mesh = [m for m in markers if m.ns == "workspace_hull"][0]
    assert mesh.type == Marker.TRIANGLE_LIST and len(mesh.points) == 3 * 2048
    assert mesh.color.a == 1.0 and (mesh.scale.x, mesh.scale.y, mesh.scale.z) == (1.0, 1.0, 1.0)
    assert mesh.header.stamp.sec == 0 and mesh.header.stamp.nanosec == 0
    assert len(mesh.colors) == len(mesh.points)
    pts = np.array([[p.x, p.y, p.z] for p in mesh.points])
    assert np.all(np.isfinite(pts))
    # outward winding: every triangle's normal points away from the hull centre
    tri = pts.reshape(-1, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = build_model(load_robot(CONFIG / "ipanema1.yaml")).hull.center
    assert np.all(np.einsum("ij,ij->i", normal, tri.mean(axis=1) - centre) >= -1e-12)


def test_recompute_only_on_orientation_change(harness):
    p = (1.8, 1.5, 0.8)
    g0 = _send(harness, p).model_generation
    assert _send(harness, p, (0, 0, math.sin(0.0002), math.cos(0.0002))).model_generation == g0  # below tolerance
    yaw = 0.05
    msg = _send(harness, p, (0, 0, math.sin(yaw / 2), math.cos(yaw / 2)))
    assert msg.model_generation == g0 + 1
    model = build_model(load_robot(CONFIG / "ipanema1.yaml"), quaternion_to_matrix(0, 0, math.sin(yaw / 2),
                                                                                    math.cos(yaw / 2)))
    assert msg.distance == pytest.approx(signed_distance(model, p).distance, abs=1e-9)
    assert _send(harness, (1.9, 1.4, 0.8), (0, 0, math.sin(yaw / 2), math.cos(yaw / 2))).model_generation == g0 + 1


def test_volume_service(harness):
    cli = harness.client.create_client(GetWorkspaceVolume, "get_workspace_volume")
    assert cli.wait_for_service(timeout_sec=5.0)
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    fut = cli.call_async(req)
    assert harness.wait_for(fut.done)
    res = fut.result()
    hull = build_model(load_robot(CONFIG / "ipanema1.yaml")).hull
    assert res.success and res.volume == pytest.approx(hull.volume) and res.center_inside
    assert res.triangle_count == 2048 and res.volume_polyhedron < res.volume
    req.orientation.w = 0.0  # zero quaternion: refused with a reason
    fut = cli.call_async(req)
    assert harness.wait_for(fut.done)
    assert not fut.result().success and "zero length" in fut.result().message


def test_bad_poses_dropped_and_counted(harness):
    node = harness.node
    _send(harness, (math.nan, 1.0, 1.0), wait=False)
    _send(harness, (1.8, 1.5, 0.8), (0.0, 0.0, 0.0, 0.0), wait=False)
    assert harness.distances == []
    assert node.tracker.rejects.non_finite == 1 and node.tracker.rejects.zero_quaternion == 1
    msg = _send(harness, (1.8, 1.5, 0.8), (0.0, 0.0, 0.0, 3.0))  # non-unit: normalised
    assert msg.model_valid and msg.inside
    old = harness.client.get_clock().now().to_msg()
    old.sec -= 10
    harness.pub.publish(_pose(harness, (1.8, 1.5, 0.8), stamp=old))
    assert harness.wait_for(lambda: node.tracker.rejects.out_of_order == 1)


def test_runtime_robot_file_change(harness, tmp_path):
    node = harness.node
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: broken\ncables: [{a: [0, 0, 0]}]\n")
    result = node.set_parameters([Parameter("robot_file", value=str(bad))])[0]
    assert not result.successful and "cables[0]" in result.reason
    assert node.tracker.robot.name == "ipanema1"
    assert _send(harness, (1.8, 1.5, 0.8)).model_valid
    result = node.set_parameters([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml"))])[0]
    assert result.successful and node.tracker.robot.name == "spatial8"
    msg = _send(harness, (2.0, 1.5, 1.25))
    core = signed_distance(build_model(load_robot(CONFIG / "spatial8.yaml")), (2.0, 1.5, 1.25))
    assert msg.distance == pytest.approx(core.distance, abs=1e-9)


def test_out_of_range_parameter_rejected(harness):
    result = harness.node.set_parameters([Parameter("control_rate_hz", value=1e6)])[0]
    assert not result.successful
    assert harness.node.get_parameter("control_rate_hz").value == 500.0
