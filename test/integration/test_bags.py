"""Live replay: the bags played through the real node over DDS give the offline replay's answers."""

import json
import pathlib
import subprocess
import sys
import time

import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader

from cdpr_workspace.ros.bag_play import play
from cdpr_workspace.ros.node import WorkspaceNode
from cdpr_workspace.runtime import defaults
from cdpr_workspace.runtime.resources import data_dir
from cdpr_workspace.tools.bags.replay import replay

from references import CONFIG, ROOT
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
        sent = play(DATA / name, rate=1.0, restamp=False, node=player)["published"]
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


def test_demo_command_plays_the_bundled_bag_and_summarises():
    """`cdpr-workspace demo` (the README's first command runs it): the node answers the bundled bag's poses
    and the summary, read after the run, counts them (the summary once read a destroyed node's state)."""
    run = subprocess.run([str(pathlib.Path(sys.executable).parent / "cdpr-workspace"), "demo", "--rate", "4",
                          "--json"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    summary = json.loads(run.stdout.strip().splitlines()[-1])
    with Reader(data_dir() / defaults.DEMO_BAG) as reader:
        assert summary["poses_published"] == reader.message_count  # every pose of the bag played
    assert summary["distance_messages"] > 0.5 * summary["poses_published"]
    assert summary["rejected_poses"] == 0
    assert summary["recomputations"] >= 0
    assert summary["hull_messages"] >= 1
