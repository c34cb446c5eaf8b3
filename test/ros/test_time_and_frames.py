"""Stale and pose_age on the node's clock (sim time from a test /clock publisher), jumps back of the clock or the
stamps (bag loop), and poses in a foreign frame."""

import time

import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock

from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG
from rosutil import Harness

RESTART_LINE = "out-of-order guard restarted"


def _harness(*extra):
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                              Parameter("publish_mode", value="on_pose"), *extra])
    h = Harness(node)
    h.got = []
    h.client.create_subscription(WorkspaceDistance, "workspace_distance", h.got.append, 100)
    h.pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: h.pub.get_subscription_count() > 0 and node.distance_pub.get_subscription_count() > 0)
    return h


@pytest.fixture()
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def _pose(stamp: float, frame="world"):
    m = PoseStamped()
    m.header.stamp.sec = int(stamp)
    m.header.stamp.nanosec = int(round((stamp - int(stamp)) * 1e9))
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = 1.8, 1.5, 0.8
    m.pose.orientation.w = 1.0
    return m


def _ask(h, stamp, frame="world", timeout=2.0):
    """Publish one pose (again every 50 ms: best effort) until it is answered; the answer or None."""
    key = (int(stamp), int(round((stamp - int(stamp)) * 1e9)))
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        h.pub.publish(_pose(stamp, frame))
        if h.wait_for(lambda: any((m.header.stamp.sec, m.header.stamp.nanosec) == key for m in h.got), 0.05):
            return next(m for m in h.got if (m.header.stamp.sec, m.header.stamp.nanosec) == key)
    return None


class SimClock:
    """A test /clock publisher: publishes `now` every 10 ms from the harness's client node."""

    def __init__(self, h, start: float):
        self.now = start
        self.pub = h.client.create_publisher(Clock, "/clock", 10)
        self.timer = h.client.create_timer(0.01, self._tick)

    def _tick(self):
        msg = Clock()
        msg.clock.sec = int(self.now)
        msg.clock.nanosec = int(round((self.now - int(self.now)) * 1e9))
        self.pub.publish(msg)

    def set(self, h, now: float):
        self.now = now
        assert h.wait_for(lambda: abs(h.node._now() - now) < 1e-6), "the node did not follow /clock"


def test_sim_time_decides_stale_and_pose_age(ros, capfd):
    h = _harness(Parameter("use_sim_time", value=True), Parameter("pose_timeout_s", value=0.1))
    try:
        clock = SimClock(h, 1000.0)
        clock.set(h, 1000.0)
        fresh = _ask(h, 999.95)
        assert fresh is not None and not fresh.stale and fresh.pose_age == pytest.approx(0.05, abs=1e-6)
        clock.set(h, 1010.0)
        old = _ask(h, 1000.0)
        assert old.stale and old.pose_age == pytest.approx(10.0, abs=1e-6)
        # the simulation restarts (a bag played with --loop and --clock): the clock jumps back
        clock.set(h, 100.0)
        again = _ask(h, 99.99)
        assert again is not None and not again.stale and again.pose_age == pytest.approx(0.01, abs=1e-6)
        assert _ask(h, 100.0) is not None
        assert h.node.tracker.guard_resets == 1 and h.node.tracker.rejects.out_of_order == 0
    finally:
        h.close()
    assert capfd.readouterr().err.count(RESTART_LINE) == 1


def test_stamps_jumping_back_restart_the_guard_once(ros, capfd):
    h = _harness()
    try:
        base = h.client.get_clock().now().nanoseconds * 1e-9 - 0.05
        for k in range(3):
            assert _ask(h, base + 0.01 * k) is not None
        # a single stray old pose is dropped as out of order
        h.pub.publish(_pose(base - 5.0))
        assert h.wait_for(lambda: h.node.tracker.rejects.out_of_order == 1)
        # a bag loop: poses from 5 s back, in order; the first is dropped, the second restarts the guard
        loop = base - 5.0 + 0.001
        h.pub.publish(_pose(loop))
        assert h.wait_for(lambda: h.node.tracker.guard_resets == 1)
        answered = [_ask(h, loop + 0.01 * (k + 1)) for k in range(5)]
        assert all(m is not None for m in answered)
        assert h.node.tracker.guard_resets == 1
    finally:
        h.close()
    assert capfd.readouterr().err.count(RESTART_LINE) == 1


def test_pose_in_a_foreign_frame_is_rejected_counted_and_warned_once(ros, capfd):
    h = _harness()
    try:
        now = h.client.get_clock().now().nanoseconds * 1e-9
        for k in range(5):
            h.pub.publish(_pose(now + 0.001 * k, frame="map"))
            time.sleep(0.02)
        assert h.wait_for(lambda: h.node.tracker.rejects.wrong_frame >= 3)
        time.sleep(0.2)
        assert h.got == []
        rejected = h.node.tracker.rejects
        assert rejected.wrong_frame == rejected.total
        assert _ask(h, now + 0.1, frame="") is not None  # an empty frame means the node's frame
        assert _ask(h, now + 0.2, frame="world") is not None
    finally:
        h.close()
    err = capfd.readouterr().err
    assert err.count("in frame 'map'") == 1 and "wrong_frame" in err
