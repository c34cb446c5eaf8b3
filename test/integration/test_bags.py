"""Bag replay: offline replay, live replay through the real node, round trips."""

import math
import time

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

from cdpr_workspace.wire.bagfiles import DISTANCE_TYPE, MARKERS_TYPE, typestore
from cdpr_workspace.ros.bag_play import play
from cdpr_workspace.tools.bags.replay import replay
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.ros.node import WorkspaceNode

from references import CONFIG, ROOT, closure_reference, structure_matrix_metres
from rosutil import Harness

DATA = ROOT / "test" / "data"
ROBOT = CONFIG / "ipanema1.yaml"
BAGS = ["interior_slow", "leave_reenter", "orientation_steps", "fast_1khz", "bad_messages"]


def _read_distances(path):
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == "/workspace_distance"]
        return [deserialize_message(bytes(raw), WorkspaceDistance) for _, _, raw in reader.messages(connections=conns)]


@pytest.fixture(scope="module")
def offline(tmp_path_factory):
    out = {}
    for name in BAGS:
        path = tmp_path_factory.mktemp("replay") / name
        out[name] = (replay(DATA / name, ROBOT, path), path)
    return out


def test_replay_summaries(offline):
    s = offline["interior_slow"][0]
    assert s["poses_read"] == 1000 and s["poses_rejected"] == 0 and s["time_outside_s"] == 0
    s = offline["leave_reenter"][0]
    assert s["time_inside_s"] > 0 and s["time_outside_s"] > 0 and s["distance_min"] < 0 < s["distance_max"]
    s = offline["orientation_steps"][0]
    assert s["recomputations"] == 4  # first pose, then the steps at 1, 2 and 3 s
    s = offline["bad_messages"][0]
    assert s["rejected_by_reason"] == {"non_finite": 10, "zero_quaternion": 10, "out_of_order": 10, "not_planar": 0}
    assert s["answered"] == 170


def test_recomputation_exactly_at_orientation_steps(offline):
    msgs = _read_distances(offline["orientation_steps"][1])
    gens = np.array([m.model_generation for m in msgs])
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs]) - 1_700_000_000
    changes = t[1:][np.diff(gens) != 0]
    assert np.allclose(changes, [1.0, 2.0, 3.0], atol=1e-6)


def test_round_trip_types_and_counts(offline):
    summary, path = offline["interior_slow"]
    with Reader(path) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
    assert topics["/workspace_distance"] == (DISTANCE_TYPE, 1000)
    assert topics["/workspace_hull"][0] == MARKERS_TYPE and topics["/workspace_hull"][1] == 1
    store = typestore()  # rosbags itself decodes what we wrote
    with Reader(path) as reader:
        conn = [c for c in reader.connections if c.topic == "/workspace_distance"][0]
        _, _, raw = next(reader.messages(connections=[conn]))
        msg = store.deserialize_cdr(raw, DISTANCE_TYPE)
    assert msg.header.frame_id == "world" and math.isfinite(msg.distance)


def test_sqlite_and_mcap_give_the_same_answers(offline, tmp_path):
    s = replay(DATA / "interior_slow_sqlite", ROBOT, tmp_path / "from_sqlite")
    a = [m.distance for m in _read_distances(tmp_path / "from_sqlite")]
    b = [m.distance for m in _read_distances(offline["interior_slow"][1])]
    assert s["poses_read"] == 1000 and a == b


def test_replay_against_independent_closure(offline):
    robot = load_robot(ROBOT)
    msgs = _read_distances(offline["leave_reenter"][1])
    for m in msgs[::37]:
        p = np.array([m.nearest.x, m.nearest.y, m.nearest.z]) - abs(m.distance) * np.array(
            [m.direction.x, m.direction.y, m.direction.z])
        assert m.inside == closure_reference(structure_matrix_metres(robot, np.eye(3), p), 5)


@pytest.mark.parametrize("name", BAGS)
def test_live_replay_matches_offline(offline, name):
    rclpy.init()
    try:
        # a deep pose queue absorbs scheduling stalls of this shared-core test process, so that
        # every pose of the bag is answered (the node's default depth favours the newest pose)
        node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(ROBOT)),
                                                  Parameter("publish_mode", value="on_pose"),
                                                  Parameter("pose_queue_depth", value=1000),
                                                  Parameter("recompute", value="inline")])  # as offline
        h = Harness(node)
        got = []
        h.client.create_subscription(WorkspaceDistance, "workspace_distance", got.append, 5000)
        player = rclpy.create_node("test_player")
        time.sleep(0.5)
        rate = 1.0 if name != "fast_1khz" else 1.0
        sent = play(DATA / name, rate=rate, restamp=False, node=player)["published"]
        expected = offline[name][0]["answered"]
        h.wait_for(lambda: len(got) >= expected, timeout=10.0)
        player.destroy_node()
        h.close()
    finally:
        rclpy.shutdown()
    ref = _read_distances(offline[name][1])
    live_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in got}
    missing = [i for i, m in enumerate(ref) if (m.header.stamp.sec, m.header.stamp.nanosec) not in live_stamps]
    assert not missing, f"lost {len(missing)} of {len(ref)}: indices {missing[:10]}"
    assert sent == offline[name][0]["poses_read"]
    assert len(got) == len(ref), f"lost {len(ref) - len(got)} of {len(ref)} messages"
    for live, off in zip(got, ref):
        assert (live.header.stamp.sec, live.header.stamp.nanosec) == (off.header.stamp.sec, off.header.stamp.nanosec)
        assert live.distance == pytest.approx(off.distance, abs=1e-9)
        assert live.inside == off.inside
