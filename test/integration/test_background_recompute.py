"""A recompute in the background never holds back an answer: counted, not timed."""

import math
import os
import threading
import time

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.core import distance as closure_distance
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import quaternion_to_matrix
from cdpr_workspace.core.workspaces import build_workspace_model, signed_distance_of
from cdpr_workspace.ros.node import WorkspaceNode
from cdpr_workspace.runtime.background import BackgroundRecompute
from cdpr_workspace.runtime.tracking import WorkspaceTracker

from references import CONFIG, closure_reference, structure_matrix_metres
from rosutil import Harness


def _yaw(angle):
    return (0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2))


@pytest.mark.parametrize("kind", ["process", "thread"])
def test_old_model_answers_until_the_swap_and_the_swapped_model_is_the_inline_one(kind):
    robot = load_robot(CONFIG / "spatial8.yaml")
    tracker = WorkspaceTracker(robot, subdivisions=5)
    tracker.recompute(np.eye(3))
    worker = BackgroundRecompute(tracker, kind)
    try:
        p = np.array([2.0, 1.5, 1.25])
        pose = tracker.validate(1.0, p, _yaw(0.1))
        first = tracker.answer(pose, recompute=False)
        assert first.model_behind and first.generation == 1  # answered at once, from the identity model
        assert worker.request(pose.rotation) and not worker.request(pose.rotation)  # one build at a time
        answers, model = [first], None
        while model is None:
            answers.append(tracker.answer(pose, recompute=False))
            model = worker.take()
        assert all(a.model_behind and a.generation == 1 for a in answers)
        # the worker built the distance tables too (its first query did): the answering thread's first answer
        # with the new model does not (13 ms on IPAnema 1: the closure node missed about ten periods a swap)
        assert "query_tables" in vars(model.base)  # spatial8 has bounds: its closure model is clipped
        # and its distance kernel's entry point is resolved in this process, a worker process's model too
        # (`background.adopted`): the first answer does not resolve it under Numba's compiler lock
        assert model.base in closure_distance._PREPARED
        tracker.swap(model)
        after = tracker.answer(pose, recompute=False)
        assert not after.model_behind and after.generation == 2
        # the worker measured the converged volume (the node's diagnostics report it): the answering thread
        # never pays for that refinement (about 10 ms, five control periods at 500 Hz)
        assert "_measured" in vars(model.hull)
        inline = build_workspace_model("closure", robot, pose.rotation, subdivisions=5)  # as the tracker builds
        assert np.array_equal(model.hull.radii, inline.hull.radii)
        assert model.hull.volume == inline.hull.volume
        assert after.result.distance == signed_distance_of(inline, p).distance
        assert after.result.inside == closure_reference(structure_matrix_metres(robot, pose.rotation, p), 6)
        # a build for settings no longer in force is dropped
        worker.request(quaternion_to_matrix(*_yaw(0.2)))
        worker.invalidate()
        end = time.monotonic() + 30
        while worker.busy and time.monotonic() < end:
            assert worker.take() is None
            time.sleep(0.001)
        assert not worker.busy
    finally:
        worker.close()


@pytest.mark.parametrize("parent", ["fifo", "other"])
def test_the_worker_process_runs_below_the_answering_process(parent):
    """A node under SCHED_FIFO spawns its worker with that policy; the worker drops to SCHED_OTHER, so a build
    never holds a CPU at the answering thread's priority."""
    tracker = WorkspaceTracker(load_robot(CONFIG / "planar4.yaml"))
    tracker.recompute(np.eye(3))
    if parent == "fifo":
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))  # this thread only, while it spawns
        except PermissionError:
            pytest.skip("SCHED_FIFO not permitted here")
    try:
        worker = BackgroundRecompute(tracker, "process")
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    try:
        (pid,) = worker._pool._processes
        for tid in os.listdir(f"/proc/{pid}/task"):
            fields = open(f"/proc/{pid}/task/{tid}/stat").read().rsplit(")", 1)[1].split()
            assert int(fields[38]) == os.SCHED_OTHER  # stat field 41: the scheduling policy
    finally:
        worker.close()


def test_the_worker_thread_runs_below_the_answering_thread():
    """A worker thread started by a SCHED_FIFO thread inherits FIFO at its priority (and `realtime_priority`
    raises every thread): each build first puts its thread one priority lower, still FIFO (above other work, as
    it shares the GIL with the answers), so it never holds a CPU the answers need."""
    tracker = WorkspaceTracker(load_robot(CONFIG / "planar4.yaml"))
    tracker.recompute(np.eye(3))
    main = threading.get_native_id()
    before = set(os.listdir("/proc/self/task"))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(3))  # this thread only
    except PermissionError:
        pytest.skip("SCHED_FIFO not permitted here")
    worker = BackgroundRecompute(tracker, "thread")
    try:
        assert worker.request(quaternion_to_matrix(*_yaw(0.1)))  # starts the pool's thread, FIFO 3 by inheritance
        end = time.monotonic() + 60
        while worker.take() is None and time.monotonic() < end:
            time.sleep(0.001)
        assert worker.last_build_s > 0.0
        assert worker.request(quaternion_to_matrix(*_yaw(0.2)))  # a second build: one below, not two
        while worker.take() is None and time.monotonic() < end:
            time.sleep(0.001)
        new = [int(t) for t in set(os.listdir("/proc/self/task")) - before if int(t) != main]
        assert new, "the worker thread was not found"
        for tid in new:
            assert os.sched_getscheduler(tid) == os.SCHED_FIFO and os.sched_getparam(tid).sched_priority == 2
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        worker.close()


@pytest.mark.parametrize("kind", ["process", "thread"])
def test_every_pose_answered_while_the_orientation_changes_every_100_ms(kind):
    rclpy.init()
    try:
        node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "ipanema1.yaml")),
                                                  Parameter("publish_mode", value="on_pose"),
                                                  Parameter("recompute", value=kind),
                                                  Parameter("pose_queue_depth", value=1000)])
        h = Harness(node)
        got = []
        h.client.create_subscription(WorkspaceDistance, "workspace_distance", got.append, 5000)
        pub = h.client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
        assert h.wait_for(lambda: pub.get_subscription_count() > 0 and node.distance_pub.get_subscription_count())
        time.sleep(0.3)
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.8, 1.5, 0.8
        sent = []
        for k in range(500):  # 2 s at 250 Hz; a new orientation every 25 poses (100 ms)
            yaw = 0.02 * (k // 25)
            msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = _yaw(yaw)
            msg.header.stamp = h.client.get_clock().now().to_msg()
            sent.append((msg.header.stamp.sec, msg.header.stamp.nanosec, yaw))
            pub.publish(msg)
            time.sleep(0.004)
        h.wait_for(lambda: len(got) >= len(sent), timeout=5.0)
        recomputes = node.tracker.recomputations
        h.close()
    finally:
        rclpy.shutdown()
    answered = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in got}
    missing = [s for s in sent if s[:2] not in answered]
    assert not missing, f"{len(missing)} of {len(sent)} poses without an answer"
    assert len(got) == len(sent)
    # 19 orientation changes, each built in the background: answers from the previous model are flagged stale,
    # and once the new model is in, answers are fresh and come from it
    assert recomputes == 1 + 19
    generations = [m.model_generation for m in got]
    assert generations == sorted(generations) and generations[-1] == 20
    flagged = [m for m in got if m.stale]
    assert 19 <= len(flagged) < len(got) / 2
    robot = load_robot(CONFIG / "ipanema1.yaml")
    last = build_workspace_model("closure", robot, quaternion_to_matrix(*_yaw(sent[-1][2])))
    assert not got[-1].stale and got[-1].distance == pytest.approx(signed_distance_of(last, (1.8, 1.5, 0.8)).distance,
                                                                   abs=1e-12)
