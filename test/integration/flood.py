"""Flood client for the integration tests: numbered poses into a node process, answers counted.

The pose number travels in the stamp (1e-4 s apart), so every answer says which pose it
answers; the tests assert on counts and order, never on time (bench/load.py measures times).
"""

from __future__ import annotations

import pathlib
import subprocess
import sys
import time

import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.ros.parameters import BY_NAME

from references import CONFIG

BASE_SEC = 1_000_000
STEP_NS = 100_000


def _number(stamp) -> int:
    return ((stamp.sec - BASE_SEC) * 1_000_000_000 + stamp.nanosec) // STEP_NS


def _stamp(msg: PoseStamped, number: int) -> None:
    ns = number * STEP_NS
    msg.header.stamp.sec = BASE_SEC + ns // 1_000_000_000
    msg.header.stamp.nanosec = ns % 1_000_000_000


def rss_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for process {pid}")


def flood(poses: int, rate_hz: float, executor: str = BY_NAME["executor"].default, settle_s: float = 10.0) -> dict:
    """Send `poses` numbered poses at about `rate_hz` to a fresh node process (timer mode, 500 Hz).

    Returns the numbers of the answered poses in arrival order (after the node's first answer),
    the number sent, and the node's resident memory before and after the flood.
    """
    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", f"robot_file:={CONFIG / 'ipanema1.yaml'}",
                             "-p", f"executor:={executor}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node("cdpr_workspace_test_flood")
    answered: list[int] = []
    node.create_subscription(WorkspaceDistance, "workspace_distance",
                             lambda m: answered.append(_number(m.header.stamp)), 1000)
    pub = node.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    executor_ = SingleThreadedExecutor()
    executor_.add_node(node)
    msg = PoseStamped()
    msg.pose.orientation.w = 1.0
    try:
        # pose 0, repeated until the node answers it: discovery done, model built
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.8, 1.5, 0.8
        _stamp(msg, 0)
        deadline = time.monotonic() + 60.0
        while not answered and time.monotonic() < deadline:
            pub.publish(msg)
            executor_.spin_once(timeout_sec=0.01)
        if not answered:
            raise RuntimeError("the node never answered")
        rss_start = rss_kib(proc.pid)
        answered.clear()
        period = 1.0 / rate_hz
        start = time.perf_counter()
        for k in range(1, poses + 1):
            wait = start + k * period - time.perf_counter()
            if wait > 0.0:
                executor_.spin_once(timeout_sec=wait)
            _stamp(msg, k)
            msg.pose.position.x = 1.8 + 0.2 * ((k % 2000) / 2000.0)
            pub.publish(msg)
        deadline = time.monotonic() + settle_s  # a guard against a hang, not a measurement
        while (not answered or answered[-1] < poses) and time.monotonic() < deadline:
            executor_.spin_once(timeout_sec=0.01)
        rss_end = rss_kib(proc.pid)
        proc.send_signal(2)
        returncode = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor_.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    return {"sent": poses, "answered": answered, "rss_start_kib": rss_start, "rss_end_kib": rss_end,
            "returncode": returncode}
