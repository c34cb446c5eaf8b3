"""Faults and load against the real node: dying publishers, garbage robot files, signals, staleness, flood."""

import math
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG, ROOT
from rosutil import Harness

sys.path.insert(0, str(ROOT / "bench"))


def _pose(node, xyz=(1.8, 1.5, 0.8), age=0.0):
    m = PoseStamped()
    now = node.get_clock().now().nanoseconds * 1e-9 - age
    m.header.stamp.sec = int(now)
    m.header.stamp.nanosec = int((now - int(now)) * 1e9)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = xyz
    m.pose.orientation.w = 1.0
    return m


def _publish_until(h, pub, make, predicate, timeout=5.0):
    """Publish `make()` every 20 ms until `predicate` holds: sensor-data QoS is best effort, so
    on a loaded machine a single message (or one sent before discovery) may be lost."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        pub.publish(make())
        if h.wait_for(predicate, timeout=0.02):
            return True
    return predicate()


@pytest.fixture()
def timer_node():
    rclpy.init()
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                              Parameter("pose_timeout_s", value=0.2)])
    h = Harness(node)
    h.got = []
    h.client.create_subscription(WorkspaceDistance, "workspace_distance", h.got.append, 1000)
    assert h.wait_for(lambda: node.distance_pub.get_subscription_count() > 0)
    yield h
    h.close()
    rclpy.shutdown()


def test_stale_when_pose_old_or_missing(timer_node):
    h = timer_node
    pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: pub.get_subscription_count() > 0)
    assert _publish_until(h, pub, lambda: _pose(h.client, age=1.0), lambda: h.got)  # older than pose_timeout_s
    assert h.got[-1].stale and h.got[-1].pose_age > 0.9
    assert _publish_until(h, pub, lambda: _pose(h.client), lambda: not h.got[-1].stale)
    fresh = len(h.got)
    # no new pose: the same answer keeps coming at control rate, marked stale once too old
    assert h.wait_for(lambda: h.got[-1].stale, timeout=2.0)
    assert len(h.got) > fresh
    assert h.got[-1].distance == h.got[fresh - 1].distance


def test_publisher_dies_and_comes_back(timer_node):
    h = timer_node
    first = rclpy.create_node("pose_source_a")
    h.executor.add_node(first)
    pub = first.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: pub.get_subscription_count() > 0)
    assert _publish_until(h, pub, lambda: _pose(first, (1.8, 1.5, 0.8)), lambda: h.got and not h.got[-1].stale)
    h.executor.remove_node(first)
    first.destroy_node()
    # nothing new: flagged stale after pose_timeout_s, not silently repeated as fresh
    assert h.wait_for(lambda: h.got[-1].stale, timeout=2.0)
    second = rclpy.create_node("pose_source_b")
    h.executor.add_node(second)
    pub2 = second.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: pub2.get_subscription_count() > 0)

    def answers_new_pose():
        m = h.got[-1]
        n = np.array([m.nearest.x, m.nearest.y, m.nearest.z])
        return not m.stale and abs(np.linalg.norm(n - [2.0, 1.4, 0.9]) - abs(m.distance)) < 1e-9

    assert _publish_until(h, pub2, lambda: _pose(second, (2.0, 1.4, 0.9)), answers_new_pose)
    h.executor.remove_node(second)
    second.destroy_node()


def test_robot_file_overwritten_with_garbage(timer_node, tmp_path):
    h = timer_node
    path = tmp_path / "robot.yaml"
    path.write_text((CONFIG / "spatial8.yaml").read_text())
    assert h.node.set_parameters([Parameter("robot_file", value=str(path))])[0].successful
    path.write_bytes(b"\x00\xff garbage {{{")
    result = h.node.set_parameters([Parameter("robot_file", value=str(path))])[0]
    assert not result.successful and "robot.yaml" in result.reason
    assert h.node.tracker.robot.name == "spatial8" and h.node.tracker.model.valid


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signals_shut_down_cleanly(sig):
    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", f"robot_file:={CONFIG / 'planar4.yaml'}"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        start = time.monotonic()
        lines = []
        while time.monotonic() - start < 60:
            line = proc.stdout.readline()
            lines.append(line)
            if "ready" in line:
                break
        assert any("ready" in l for l in lines), lines
        t0 = time.monotonic()
        proc.send_signal(sig)
        rc = proc.wait(timeout=10)
        took = time.monotonic() - t0
        rest = proc.stdout.read()
        assert rc == 0, rest
        assert "shutting down" in rest
        assert took < 3.0  # measured about 0.2 s; generous for loaded CI machines
        assert not pathlib.Path(f"/proc/{proc.pid}").exists()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_bad_robot_file_at_start_is_one_clear_line(tmp_path):
    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ncables: []\n")
    proc = subprocess.run([str(exe), "--ros-args", "-p", f"robot_file:={bad}"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "`cables` is missing" in proc.stderr and "Traceback" not in proc.stderr


def test_flood_keeps_rate_newest_pose_and_flat_memory():
    from load import flood

    res = flood(seconds=3.0, rate_hz=10_000.0)
    assert res["poses_sent"] > 10_000
    assert res["distance_messages"] > 0 and all(math.isfinite(v) for v in res["answer_age_ms_p99_per_tenth"])
    # a growing queue would make answers seconds old by the end; the node answers the newest pose
    assert res["answer_age_ms_p50"] < 100.0
    assert res["rss_growth_kib"] < 10 * 1024


def test_events_executor_serves_too():
    from load import flood

    res = flood(seconds=1.0, rate_hz=1000.0, executor="events")
    assert res["distance_messages"] > 0 and res["poses_sent"] > 500


def test_timer_mode_answers_the_first_pose_of_each_period_once(timer_node):
    """Timer mode: one answer per control period, given as the period's first pose arrives."""
    h = timer_node
    assert h.node.set_parameters([Parameter("control_rate_hz", value=20.0)])[0].successful
    pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: pub.get_subscription_count() > 0)
    assert _publish_until(h, pub, lambda: _pose(h.client), lambda: h.got)
    start = len(h.got)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.5:  # poses at about 200 Hz, ten per control period
        pub.publish(_pose(h.client, (1.8 + 0.1 * (time.monotonic() - t0), 1.5, 0.8)))
        time.sleep(0.005)
    elapsed = time.monotonic() - t0
    time.sleep(0.1)
    answers = h.got[start:]
    assert 5 <= len(answers) <= 20.0 * elapsed + 2  # never more than one per period
    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in answers]
    fresh = [m for m in answers if not m.stale]
    assert len(set(stamps)) >= 0.8 * len(stamps) and len(fresh) >= 0.8 * len(answers)  # new poses, not repeats
