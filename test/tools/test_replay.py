"""Offline bag replay (rosbags only): summaries, recomputation instants, round trips, independent closure."""

import math

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.tools.bags.replay import replay
from cdpr_workspace.wire.bagfiles import DISTANCE_TYPE, MARKERS_TYPE, typestore

from references import CONFIG, ROOT, closure_reference, structure_matrix_metres

DATA = ROOT / "test" / "data"
ROBOT = CONFIG / "ipanema1.yaml"
BAGS = ["interior_slow", "leave_reenter", "orientation_steps", "fast_1khz", "bad_messages"]


def _read_distances(path):
    """The WorkspaceDistance messages of a bag, decoded by rosbags (no rclpy)."""
    store = typestore()
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == "/workspace_distance"]
        return [store.deserialize_cdr(bytes(raw), DISTANCE_TYPE) for _, _, raw in reader.messages(connections=conns)]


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
    assert s["rejected_by_reason"] == {"non_finite": 10, "zero_quaternion": 10, "out_of_order": 10, "not_planar": 0,
                                       "wrong_frame": 0}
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
        reach = m.distance_upper if m.inside else -m.distance  # the verified nearest point's distance
        p = np.array([m.nearest.x, m.nearest.y, m.nearest.z]) - reach * np.array(
            [m.direction.x, m.direction.y, m.direction.z])
        assert m.inside == closure_reference(structure_matrix_metres(robot, np.eye(3), p), 5)
