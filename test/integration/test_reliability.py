"""Faults and load against the real node: dying publishers, garbage robot files, signals, staleness, flood."""

import pathlib
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.ros import logic
from cdpr_workspace.ros.node import WorkspaceNode

from flood import flood
from references import CONFIG
from rosutil import Harness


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
        assert any("ready" in line for line in lines), lines
        proc.send_signal(sig)
        rc = proc.wait(timeout=30)  # a hang guard; bench/load.py measures the shutdown time
        rest = proc.stdout.read()
        assert rc == 0, rest
        assert "shutting down" in rest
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


def _check_flood(res, poses):
    answered = res["answered"]
    assert res["returncode"] == 0 and len(answered) > 0
    assert all(0 <= k <= poses for k in answered)  # answers to poses sent (0: the set-up pose, until the flood's)
    assert answered.count(0) < len(answered)
    assert all(a <= b for a, b in zip(answered, answered[1:]))  # never an older pose after a newer one
    assert answered[-1] >= poses - 20  # the newest pose is answered in the end (a few may be lost: best effort)


def test_flood_answers_in_order_the_newest_pose_with_flat_memory():
    """30000 poses at up to 10 kHz into the node (timer mode, 500 Hz): answers come in pose order, far
    fewer than poses (the node takes the newest, never a backlog), the last pose is answered, memory
    stays flat.  Answer ages and rates are figures of bench/load.py, not assertions here."""
    poses = 30_000
    res = flood(poses, rate_hz=10_000.0)
    _check_flood(res, poses)
    fresh = set(res["answered"])
    assert len(fresh) < poses / 2  # one answer per control period, not one per pose
    assert res["rss_end_kib"] - res["rss_start_kib"] < 10 * 1024


def test_single_threaded_executor_serves_too():
    poses = 1000
    res = flood(poses, rate_hz=1000.0, executor="single_threaded")
    _check_flood(res, poses)


def test_timer_mode_answers_the_first_pose_of_each_period_once(timer_node):
    """Timer mode: one answer per control period, given as the period's first pose arrives.

    Poses come in bursts of ten sent back to back, several bursts per 50 ms period.  Counts and
    order only: the distinct poses answered are at most two per burst (a burst may straddle a
    period boundary) where an answer per pose would give ten, mostly the first pose of a burst,
    and in the order sent."""
    h = timer_node
    assert h.node.set_parameters([Parameter("control_rate_hz", value=20.0)])[0].successful
    pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    assert h.wait_for(lambda: pub.get_subscription_count() > 0)
    assert _publish_until(h, pub, lambda: _pose(h.client), lambda: h.got)
    start = len(h.got)
    sent: dict[tuple[int, int], tuple[int, int]] = {}  # stamp -> (burst, place in the burst)
    bursts, size = 120, 10
    for burst in range(bursts):
        base = h.client.get_clock().now().nanoseconds
        for place in range(size):
            m = _pose(h.client, (1.8 + 0.001 * burst, 1.5, 0.8))
            ns = base + burst * size + place  # distinct, increasing stamps
            m.header.stamp.sec, m.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
            sent[(m.header.stamp.sec, m.header.stamp.nanosec)] = (burst, place)
            pub.publish(m)
        time.sleep(0.01)  # pacing of the source, not a measurement
    last = max(sent)
    # wait for the last pose's answer; it may be lost (best effort), the counts below hold either way
    h.wait_for(lambda: any((m.header.stamp.sec, m.header.stamp.nanosec) == last for m in h.got[start:]), timeout=5.0)
    ours = [s for s in ((m.header.stamp.sec, m.header.stamp.nanosec) for m in h.got[start:]) if s in sent]
    assert all(a <= b for a, b in zip(ours, ours[1:]))  # in the order sent
    distinct = sorted(set(ours))
    assert 5 <= len(distinct) <= 2 * bursts  # never an answer per pose (that would be ten per burst)
    first = sum(1 for s in distinct if sent[s][1] == 0)
    assert first >= 0.5 * len(distinct), (first, len(distinct))  # the period's first pose, as it arrives


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_timer_mode_ticks_only_in_periods_without_a_pose(executor):
    """A period answered by a pose needs no tick: while poses come every 10 ms into 50 ms periods the control timer
    hardly ticks, every period still has one answer, and once the poses stop the ticks answer every period again.
    Counts: ticks and answers against the periods the node counted (`ControlPeriods`), never time."""
    rclpy.init()
    try:
        node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                                  Parameter("control_rate_hz", value=20.0),
                                                  Parameter("executor", value=executor)])
        h = Harness(node)
        pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
        assert h.wait_for(lambda: pub.get_subscription_count() > 0)
        assert _publish_until(h, pub, lambda: _pose(h.client), lambda: node.counters.answers > 0)
        periods = node._periods

        def state():
            return periods.index(time.monotonic()), node.counters.ticks, node.counters.answers, periods.missed

        k0, ticks0, answers0, missed0 = state()
        while periods.index(time.monotonic()) < k0 + 40:
            pub.publish(_pose(h.client))
            time.sleep(0.01)  # pacing of the source, not a measurement
        k1, ticks1, answers1, missed1 = state()
        h.wait_for(lambda: periods.index(time.monotonic()) >= k1 + 20, timeout=10.0)
        k2, ticks2, answers2, missed2 = state()
        h.close()
    finally:
        rclpy.shutdown()
    streamed, quiet = k1 - k0, k2 - k1
    # a held-up process may miss a period; the others have one answer each
    assert abs((answers1 - answers0) + (missed1 - missed0) - streamed) <= 1, (answers1 - answers0, streamed)
    assert ticks1 - ticks0 <= 0.2 * streamed, (ticks1 - ticks0, streamed)  # a tick per period without deferral
    assert abs((answers2 - answers1) + (missed2 - missed1) - quiet) <= 1, (answers2 - answers1, quiet)
    assert abs((ticks2 - ticks1) - quiet) <= 1, (ticks2 - ticks1, quiet)  # no pose: a tick ends every period


def test_a_tick_that_claims_nothing_re_arms_the_timer_past_the_next_period(timer_node):
    """The node's own re-arm (`_on_timer`): a tick that finds its period answered (the EventsExecutor fired it after a
    pose claimed the new period) puts the control timer at `next_tick`, the end of the period after the answered one,
    not where rcl's call left it (at most a period away). Checked on the real rcl timer, at 1 Hz so that nothing
    else ticks meanwhile."""
    node = timer_node.node
    assert node.set_parameters([Parameter("control_rate_hz", value=1.0)])[0].successful  # new timer and periods
    periods, timer = node._periods, node._own_timers["control"]
    now = time.monotonic()
    assert periods.claim_pose(now)  # a pose answered the current period
    node._on_timer()  # the stale tick: it claims nothing
    assert node.counters.ticks >= 1
    expected_ns = (periods.next_tick(time.monotonic()) - time.monotonic()) * 1e9
    assert timer.time_until_next_call() > 1.0e9  # beyond the current period's end (rcl alone: at most 1 s away)
    assert abs(timer.time_until_next_call() - expected_ns) < 0.05e9


def test_a_pose_belongs_to_the_period_it_arrived_in_not_the_one_its_checks_end_in(timer_node, monkeypatch):
    """The node takes a pose's arrival time at the start of `_on_pose`: a pose that arrives just before the end of a
    period whose checks end past it (here 0.6 periods past, beyond the late-answer grace) answers its own period, not
    the next one, which would leave its own without an answer. On a steady clock of the test's (the node's logic
    reads it). The new control timer gets a tick that does nothing: a real tick would claim a period on the test's
    clock (on a loaded machine the test may take longer than the 1 s period)."""
    node = timer_node.node
    monkeypatch.setattr(node, "_on_timer", lambda: None)
    assert node.set_parameters([Parameter("control_rate_hz", value=1.0)])[0].successful  # new timer and periods
    periods = node._periods
    now = [time.monotonic()]
    monkeypatch.setattr(logic, "time", SimpleNamespace(monotonic=lambda: now[0], perf_counter=time.perf_counter))
    k = periods.index(now[0])
    assert periods.claim_pose(now[0])  # period k answered
    end = periods.start + (k + 2) * periods.period  # the end of period k + 1
    validate = node.tracker.validate

    def slow_validate(*args):
        now[0] = end + 0.6 * periods.period  # the checks end in period k + 2
        return validate(*args)

    monkeypatch.setattr(node.tracker, "validate", slow_validate)
    answers = node.counters.answers
    now[0] = end - 0.001  # the pose arrives 1 ms before the end of period k + 1
    node._on_pose(_pose(timer_node.client))
    assert node.counters.answers == answers + 1
    assert (periods.answered, periods.missed) == (k + 1, 0)
