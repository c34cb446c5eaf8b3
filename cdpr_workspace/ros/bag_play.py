"""Publish the poses of a bag to a running node over DDS, with the recorded timing."""

from __future__ import annotations

import math
import os
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message

from ..core.errors import CdprError
from ..runtime import defaults
from ..wire.bagfiles import read_raw


def play(bag, rate=1.0, topic=defaults.POSE_TOPIC, restamp=True, node=None, stop: threading.Event | None = None) -> dict:
    """Publish the poses of `bag` on `topic` with their recorded timing scaled by 1/rate (0: no waiting)."""
    if not (rate >= 0 and math.isfinite(rate)):
        raise CdprError("--rate must be >= 0 (0 = as fast as possible)")
    own = node is None
    if own:
        rclpy.init()
        node = rclpy.create_node("cdpr_workspace_bag_player")
    pub = node.create_publisher(PoseStamped, topic.lstrip("/") if topic.startswith("/") else topic,
                                qos_profile_sensor_data)
    sent = 0
    try:
        # wait for the subscriber (the node) to be discovered, so the first poses are not lost
        deadline = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)  # matched on our side; give the other side time to match us too
        start_wall = time.monotonic()
        first_log = None
        for log_ns, raw in read_raw(bag, topic):
            if stop is not None and stop.is_set():
                break
            if first_log is None:
                first_log = log_ns
            if rate > 0:
                due = start_wall + (log_ns - first_log) * 1e-9 / rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if restamp:
                msg = deserialize_message(raw, PoseStamped)
                msg.header.stamp = node.get_clock().now().to_msg()
                pub.publish(msg)
            else:
                pub.publish(raw)  # the recorded CDR bytes, untouched
            sent += 1
    finally:
        if own:
            node.destroy_node()
            rclpy.try_shutdown()
    return {"bag": os.fspath(bag), "published": sent}
