"""`cdpr-workspace demo`: the node on a bundled robot, fed by a bundled pose bag, printing what it publishes."""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from ..runtime import defaults
from ..runtime.resources import bundled_robot, data_dir
from .bag_play import play
from .node import WorkspaceNode


def demo(bag=None, robot_file=None, rate=1.0) -> dict:
    """Start the node on the bundled robot, play the bundled bag into it, print what it publishes."""
    bag = bag or os.fspath(data_dir() / defaults.DEMO_BAG)
    robot_file = robot_file or bundled_robot(defaults.ROBOT_FILE)
    rclpy.init()
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=robot_file)])
    listener = rclpy.create_node("cdpr_workspace_demo_listener")
    received: list = []
    hulls: list = []

    def on_distance(msg):
        received.append(msg)
        if len(received) % 250 == 1:
            print(f"workspace_distance #{len(received):5d}: distance {msg.distance:+.4f} m inside={msg.inside} "
                  f"nearest=({msg.nearest.x:.3f}, {msg.nearest.y:.3f}, {msg.nearest.z:.3f}) "
                  f"stale={msg.stale} generation={msg.model_generation}", flush=True)

    def on_hull(msg):
        hulls.append(msg)
        mesh = [m for m in msg.markers if m.ns == "workspace_hull"]
        print(f"workspace_hull: {len(msg.markers)} markers, mesh of {len(mesh[0].points) // 3 if mesh else 0} "
              "triangles", flush=True)

    listener.create_subscription(WorkspaceDistance, "workspace_distance", on_distance, 10)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    listener.create_subscription(MarkerArray, "workspace_hull", on_hull, latched)
    player = rclpy.create_node("cdpr_workspace_bag_player")
    executor = SingleThreadedExecutor()
    for n in (node, listener):
        executor.add_node(n)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        time.sleep(0.5)
        print(f"playing {bag} into cdpr_workspace_node (robot {robot_file})", flush=True)
        played = play(bag, rate=rate, node=player)
        time.sleep(0.3)
        # read before the node is destroyed: destroying it releases its tracker
        counts = {"rejected_poses": node.tracker.rejects.total, "recomputations": node.tracker.recomputations}
    finally:
        executor.shutdown()
        spinner.join(timeout=2.0)
        for n in (node, listener, player):
            n.destroy_node()
        rclpy.try_shutdown()
    d = np.array([m.distance for m in received]) if received else np.zeros(0)
    summary = {"poses_published": played["published"], "distance_messages": len(received),
               "hull_messages": len(hulls), "distance_min": float(d.min()) if d.size else None,
               "distance_max": float(d.max()) if d.size else None,
               "inside_fraction": float(np.mean([m.inside for m in received])) if received else None, **counts}
    return summary
