"""Parameters over the real node: checked as a set in on-set, applied in post-set, every accepted one has effect."""

import time

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from visualization_msgs.msg import MarkerArray

from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.ros.node import HULL_QOS, WorkspaceNode

from references import CONFIG, closure_reference, structure_matrix_metres
from rosutil import Harness


@pytest.fixture()
def h():
    rclpy.init()
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                              Parameter("publish_mode", value="on_pose"),
                                              Parameter("hull_republish_s", value=0.0)])
    h = Harness(node)
    h.hulls, h.distances = [], []
    h.client.create_subscription(MarkerArray, "workspace_hull", h.hulls.append, HULL_QOS)
    h.client.create_subscription(WorkspaceDistance, "workspace_distance", h.distances.append, 100)
    h.pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: h.hulls and h.pub.get_subscription_count() > 0)
    yield h
    h.close()
    rclpy.shutdown()


def _mesh(array):
    return next(m for m in array.markers if m.ns == "workspace_hull")


def _answer(h, xyz, frame="world"):
    before = len(h.distances)
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = xyz
    msg.pose.orientation.w = 1.0
    end = time.monotonic() + 5
    while time.monotonic() < end:
        msg.header.stamp = h.client.get_clock().now().to_msg()
        h.pub.publish(msg)
        if h.wait_for(lambda: len(h.distances) > before, 0.05):
            return h.distances[-1]
    return None


def test_rejected_set_leaves_no_side_effect(h):
    node = h.node
    generation, hulls, timers = node.tracker.generation, len(h.hulls), len(list(node.timers))
    result = node.set_parameters_atomically([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml")),
                                             Parameter("control_rate_hz", value=100.0),
                                             Parameter("mesh_rgb", value=[0.5, 1.5, 0.0])])
    assert not result.successful and "mesh_rgb" in result.reason
    time.sleep(0.3)
    assert node.tracker.robot.name == "ipanema1" and node.tracker.generation == generation
    assert node.get_parameter("robot_file").value == str(CONFIG / "ipanema1.yaml")
    assert node.get_parameter("control_rate_hz").value == 500.0 and node.p["control_rate_hz"] == 500.0
    assert len(h.hulls) == hulls and len(list(node.timers)) == timers
    msg = _answer(h, (1.8, 1.5, 0.8))
    assert msg.model_generation == generation


@pytest.mark.parametrize("rgb", [[0.1, 0.2], [0.1, 0.2, -0.1], [0.1, 0.2, 1.01]])
def test_mesh_rgb_range(h, rgb):
    result = h.node.set_parameters([Parameter("mesh_rgb", value=rgb)])[0]
    assert not result.successful and "three values in [0, 1]" in result.reason


def test_colour_change_republishes_the_hull(h):
    hulls = len(h.hulls)
    assert h.node.set_parameters_atomically([Parameter("mesh_rgb", value=[1.0, 0.0, 0.25]),
                                             Parameter("mesh_alpha", value=0.9)]).successful
    assert h.wait_for(lambda: len(h.hulls) > hulls)
    colour = _mesh(h.hulls[-1]).colors[0]
    assert (colour.r, colour.g, colour.b, colour.a) == pytest.approx((1.0, 0.0, 0.25, 0.9))


def test_frame_change_republishes_and_judges_poses_by_the_new_frame(h):
    hulls = len(h.hulls)
    assert h.node.set_parameters([Parameter("frame_id", value="cdpr_base")])[0].successful
    assert h.wait_for(lambda: len(h.hulls) > hulls)
    assert _mesh(h.hulls[-1]).header.frame_id == "cdpr_base"
    msg = _answer(h, (1.8, 1.5, 0.8), frame="cdpr_base")
    assert msg is not None and msg.header.frame_id == "cdpr_base"
    assert _answer(h, (1.8, 1.5, 0.8), frame="world") is None  # now the wrong frame
    assert h.node.tracker.rejects.wrong_frame > 0


def test_center_rebuilds_the_model(h):
    node = h.node
    generation, hulls = node.tracker.generation, len(h.hulls)
    centre = [1.9, 1.4, 0.9]
    robot = load_robot(CONFIG / "ipanema1.yaml")
    assert closure_reference(structure_matrix_metres(robot, np.eye(3), np.array(centre)), 5)  # a valid centre
    assert node.set_parameters([Parameter("center", value=centre)])[0].successful
    assert node.tracker.generation == generation + 1
    assert np.allclose(node.tracker.model.hull.center, centre)
    assert h.wait_for(lambda: len(h.hulls) > hulls)
    assert _answer(h, (1.8, 1.5, 0.8)).model_generation == generation + 1
    # a centre outside the workspace is refused and changes nothing
    result = node.set_parameters([Parameter("center", value=[-5.0, -5.0, -5.0])])[0]
    assert not result.successful and node.tracker.generation == generation + 1


def test_subdivisions_rebuild_the_hull(h):
    hulls = len(h.hulls)
    assert h.node.set_parameters([Parameter("subdivisions", value=2)])[0].successful
    assert h.wait_for(lambda: len(h.hulls) > hulls)
    assert len(_mesh(h.hulls[-1]).points) == 3 * 8 * 4 ** 2


def test_rate_and_mode_changes_replace_the_timers_and_destroy_the_old_ones(h):
    node = h.node
    assert "control" not in node._own_timers  # on_pose: no control tick
    on_pose_timers = len(list(node.timers))
    assert node.set_parameters([Parameter("publish_mode", value="timer")])[0].successful
    assert len(list(node.timers)) == on_pose_timers + 1
    old = node._own_timers["control"]
    for rate in (100.0, 200.0, 300.0):
        assert node.set_parameters([Parameter("control_rate_hz", value=rate)])[0].successful
    assert len(list(node.timers)) == on_pose_timers + 1 and old not in list(node.timers)
    assert node._own_timers["control"].timer_period_ns == int(1e9 / 300.0)
    # timer mode answers at the control rate with no pose coming (flagged stale once old)
    assert _answer(h, (1.8, 1.5, 0.8)) is not None
    count = len(h.distances)
    time.sleep(0.5)
    assert len(h.distances) - count > 50
    assert node.set_parameters([Parameter("publish_mode", value="on_pose")])[0].successful
    assert len(list(node.timers)) == on_pose_timers and "control" not in node._own_timers


def test_robot_swap_in_post_set(h):
    result = h.node.set_parameters([Parameter("robot_file", value=str(CONFIG / "spatial8.yaml"))])[0]
    assert result.successful and h.node.tracker.robot.name == "spatial8"
    p = np.array([2.0, 1.5, 1.25])
    msg = _answer(h, p)
    assert msg.inside == closure_reference(structure_matrix_metres(load_robot(CONFIG / "spatial8.yaml"),
                                                                   np.eye(3), p), 6)
