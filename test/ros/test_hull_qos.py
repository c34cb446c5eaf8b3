"""The hull reaches volatile subscribers (RViz's default) through the periodic republish; replayed bags record
the hull topic's transient-local QoS."""

import time

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from visualization_msgs.msg import MarkerArray

from cdpr_workspace.ros.node import WorkspaceNode
from cdpr_workspace.tools.bags.replay import replay

from references import CONFIG, ROOT
from rosutil import Harness

VOLATILE = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def _node(republish_s):
    return WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "planar4.yaml")),
                                              Parameter("hull_republish_s", value=republish_s)])


@pytest.mark.parametrize("republish_s", [0.3, 0.0])
def test_volatile_subscriber_gets_the_hull_only_with_republish(republish_s):
    rclpy.init()
    try:
        h = Harness(_node(republish_s))
        time.sleep(0.5)  # the hull of the start is published and gone for a volatile late joiner
        got = []
        sub = h.client.create_subscription(MarkerArray, "workspace_hull", got.append, VOLATILE)
        assert h.wait_for(lambda: sub.get_publisher_count() > 0)
        h.wait_for(lambda: len(got) >= 2, timeout=3.0)
        h.close()
    finally:
        rclpy.shutdown()
    if republish_s:
        assert len(got) >= 2 and any(m.ns == "workspace_hull" for m in got[-1].markers)
    else:
        assert got == []  # no republish: a volatile subscriber that came late sees nothing


def test_replayed_bag_records_the_hull_qos(tmp_path):
    out = tmp_path / "replayed"
    replay(ROOT / "test" / "data" / "interior_slow", CONFIG / "ipanema1.yaml", out)
    with Reader(out) as reader:
        hull = [c for c in reader.connections if c.topic == "/workspace_hull"]
        assert len(hull) == 1
        profiles = hull[0].ext.offered_qos_profiles
    assert profiles, "the hull connection has no offered_qos_profiles"
    meta = yaml.safe_load((out / "metadata.yaml").read_text())
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["rosbag2_bagfile_information"]
              ["topics_with_message_count"]}
    (offered,) = topics["/workspace_hull"]["offered_qos_profiles"]  # as `ros2 bag play` reads it back
    assert (offered["durability"], offered["reliability"], offered["depth"]) == ("transient_local", "reliable", 1)
