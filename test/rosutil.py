"""Helpers to run the real node in-process with a test node over real DDS."""

from __future__ import annotations

import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor


class Harness:
    """The node under test and a client node spun by one executor in a background thread."""

    def __init__(self, node):
        self.node = node
        self.client = rclpy.create_node("cdpr_workspace_test_client")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)
        self.executor.add_node(self.client)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def wait_for(self, predicate, timeout=5.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.01)
        return predicate()

    def close(self):
        self.executor.shutdown()
        self.thread.join(timeout=5.0)
        self.client.destroy_node()
        self.node.destroy_node()
