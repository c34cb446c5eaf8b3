"""Helpers to run the real node in-process with a test node over real DDS."""

from __future__ import annotations

import threading
import time

import rclpy

from cdpr_workspace.ros.node import make_executor


class Harness:
    """The node under test and a client node spun by one executor (the node's `executor` kind) in a thread."""

    def __init__(self, node, executor: str | None = None):
        self.node = node
        self.client = rclpy.create_node("cdpr_workspace_test_client")
        self.executor = make_executor(executor or node.get_parameter("executor").value)
        self.executor.add_node(node)
        self.executor.add_node(self.client)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        # spin_once in a loop, not spin(): close() stops the loop and joins it before the executor is shut down,
        # so the spin thread never waits on a guard condition that shutdown destroyed (an AttributeError in it)
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for(self, predicate, timeout=5.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.01)
        return predicate()

    def close(self):
        self._stop.set()
        self.thread.join(timeout=5.0)
        self.executor.shutdown()
        self.client.destroy_node()
        self.node.destroy_node()
