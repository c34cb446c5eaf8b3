"""/diagnostics: level, reasons and values of the node's status, over real DDS."""

import math
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.ros.diagnostics import STATUS_NAME
from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG, closure_reference, structure_matrix_metres
from rosutil import Harness

# A point-mass (3T) robot whose four anchors all lie in the plane z = 0: no cable can pull the platform down, so
# no position has wrench closure and the workspace is empty (checked independently below with the LP test).
EMPTY_ROBOT = """name: flat
motion_pattern: 3T
cables:
  - {a: [0.0, 0.0, 0.0], b: [0.0, 0.0, 0.0]}
  - {a: [1.0, 0.0, 0.0], b: [0.0, 0.0, 0.0]}
  - {a: [1.0, 1.0, 0.0], b: [0.0, 0.0, 0.0]}
  - {a: [0.0, 1.0, 0.0], b: [0.0, 0.0, 0.0]}
"""


def _harness(robot_file):
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(robot_file)),
                                              Parameter("control_rate_hz", value=100.0)])
    h = Harness(node)
    h.diag = []
    h.client.create_subscription(DiagnosticArray, "/diagnostics", h.diag.append, 10)
    h.pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: h.pub.get_subscription_count() > 0)
    return h


def _status(h, after: int) -> DiagnosticStatus:
    assert h.wait_for(lambda: len(h.diag) > after, timeout=3.0), "no /diagnostics message"
    (status,) = h.diag[-1].status
    assert status.name == STATUS_NAME
    return status


def _values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def _pose(h, xyz=(1.8, 1.5, 0.8), frame="world", q=(0.0, 0.0, 0.0, 1.0)):
    m = PoseStamped()
    m.header.stamp = h.client.get_clock().now().to_msg()
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = xyz
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = q
    return m


@pytest.fixture()
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_levels_and_values_follow_what_happens(ros):
    h = _harness(CONFIG / "ipanema1.yaml")
    try:
        first = _status(h, 0)
        assert first.level == DiagnosticStatus.WARN and "no pose received yet" in first.message
        v = _values(first)
        assert v["model_valid"] == "True" and float(v["volume_m3"]) > 1.0 and v["stale_answers"] == "0"
        # poses at about 200 Hz until two reports have come in while they flow: the timer answers at 100 Hz
        n = len(h.diag)
        end = time.monotonic() + 5.0
        while len(h.diag) < n + 2 and time.monotonic() < end:
            h.pub.publish(_pose(h))
            time.sleep(0.005)
        ok = _status(h, n + 1)
        v = _values(ok)
        assert ok.level == DiagnosticStatus.OK, ok.message
        assert 50.0 <= float(v["distance_messages_per_s"]) <= 150.0  # 100 Hz control rate, a 1 s window
        assert int(v["distance_messages_total"]) > 100
        assert int(v["control_periods_missed_total"]) >= 0 and int(v["control_answers_late_total"]) >= 0
        # rejected poses, by reason: one in a foreign frame, one with a zero quaternion
        h.pub.publish(_pose(h, frame="map"))
        h.pub.publish(_pose(h, q=(0.0, 0.0, 0.0, 0.0)))
        assert h.wait_for(lambda: h.node.tracker.rejects.total == 2)
        bad = _status(h, len(h.diag))
        v = _values(bad)
        assert bad.level == DiagnosticStatus.WARN and "poses rejected" in bad.message
        assert v["rejected_wrong_frame"] == "1" and v["rejected_zero_quaternion"] == "1"
        assert v["rejected_wrong_frame_total"] == "1"
        # no pose for a while: the timer keeps answering with the last one, flagged stale, and says so
        time.sleep(0.3)
        stale = _status(h, len(h.diag))
        v = _values(stale)
        assert stale.level == DiagnosticStatus.WARN and "stale answers" in stale.message
        assert int(v["stale_answers"]) > 10
        assert math.isfinite(float(v["last_recompute_age_s"]))
        # an orientation change: a recompute, reported with its time
        h.pub.publish(_pose(h, q=(0.0, 0.0, math.sin(0.05), math.cos(0.05))))
        assert h.wait_for(lambda: h.node.tracker.generation >= 2)
        after = _values(_status(h, len(h.diag) + 1))
        assert float(after["last_recompute_ms"]) > 0.0 and float(after["last_recompute_age_s"]) < 2.5
        assert int(after["model_generation"]) >= 2
    finally:
        h.close()


def test_empty_workspace_is_an_error(ros, tmp_path):
    path = tmp_path / "degenerate.yaml"
    path.write_text(EMPTY_ROBOT)
    robot = load_robot(path)
    rng = np.random.default_rng(5)
    for p in rng.uniform([0.05, 0.05, -0.5], [0.95, 0.95, 0.5], (20, 3)):
        assert not closure_reference(structure_matrix_metres(robot, np.eye(3), p), 3)
    h = _harness(path)
    try:
        status = _status(h, 0)
        assert status.level == DiagnosticStatus.ERROR and "workspace empty" in status.message
        assert _values(status)["model_valid"] == "False"
    finally:
        h.close()
