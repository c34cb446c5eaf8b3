"""A slow service served beside the node: on a companion node, spun by a thread of its own.

A service callback that computes for long (the volume service: a hull and the whole-workspace measure, up to
seconds for the wrench-feasible kind) must never run on the executor that answers the poses, nor make it wait:
rclpy's EventsExecutor (7.1) supports no guard conditions and busy-loops on a task that awaits, so an `async`
callback handing the work to a worker is no way out under it. `ServiceThread` serves the service on a small
companion node spun by its own SingleThreadedExecutor in its own thread, where the callback computes
synchronously; whichever executor spins the node, the answers go on beside it (the core's kernels release the
GIL). Under `realtime_priority` the thread computes one priority below the answering thread
(`background.background_thread`), as the recompute worker does.

The service keeps the node's name for it: the companion ignores the process's arguments (a `__node` remapping
would give it the node's own name) and serves the name the node resolves, remappings and namespace included.

Retiring (the node deactivated) never cuts a caller off: the request in hand is answered, the requests that
arrived meanwhile get `refuse`'s answer (why none is computed), and only then is the companion destroyed. A
node activated again before that takes the same companion back (`resume`), so no two companions of one name
are ever in the graph.
"""

from __future__ import annotations

import threading
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ..runtime.background import answering_policy, background_thread


class ServiceThread:
    """Service `name` of `node`, type `srv_type`, answered by callback(request, response) in a thread of its own;
    refuse(request, response) answers the requests left when it retires."""

    def __init__(self, node, srv_type, name: str, callback: Callable, refuse: Callable, suffix: str = "service"):
        self._callback = callback
        self._refuse = refuse
        self._srv_type = srv_type
        self._answering_tid = threading.get_native_id()  # the thread that activates the node spins it
        self._node = rclpy.create_node(f"{node.get_name()}_{suffix}", namespace=node.get_namespace(),
                                       context=node.context, use_global_arguments=False,
                                       start_parameter_services=False, enable_rosout=False)
        self._service = self._node.create_service(srv_type, node.resolve_service_name(name), self._serve)
        self._lock = threading.Lock()  # guards _stop and _closing: a resume never races the end of the thread
        self._stop = False  # retired: end once the request in hand is answered (unless resumed first)
        self._closing = False  # the thread has begun to end: no resume any more
        self._wake = self._node.create_guard_condition(lambda: None)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self._node)
        self.in_flight = 0
        self._thread = threading.Thread(target=self._spin, name=f"cdpr_{suffix}", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _serve(self, request, response):
        self.in_flight += 1
        try:
            try:
                background_thread(answering_policy(self._answering_tid))
            except (ProcessLookupError, PermissionError):
                pass  # the answering thread has ended, or its policy may not be taken: the work is done regardless
            return self._callback(request, response)
        finally:
            self.in_flight -= 1

    def _should_end(self) -> bool:
        with self._lock:
            self._closing = self._stop
            return self._closing

    def _spin(self) -> None:
        try:
            while not self._should_end():
                try:
                    self._executor.spin_once()  # a request is answered before the next check of the stop flag
                except (ExternalShutdownException, KeyboardInterrupt):
                    raise
                except Exception as exc:  # (e.g. a response that could not be sent) the service stays up
                    self._node.get_logger().error(f"{self._node.get_name()}: {exc!r}")
            self._refuse_waiting()
        except ExternalShutdownException:
            pass
        finally:
            with self._lock:
                self._closing = True
                self._executor.shutdown(timeout_sec=0.0)
                self._node.destroy_node()

    def _refuse_waiting(self) -> None:
        """Answer every request taken in since the last one served with `refuse`: a caller gets a reason, not
        silence, when the service goes."""
        while True:
            try:
                with self._service.handle:
                    taken = self._service.handle.service_take_request(self._srv_type.Request)
                if taken is None or taken[1] is None:
                    return
                request, header = taken
                self._service.send_response(self._refuse(request, self._srv_type.Response()), header)
            except Exception as exc:  # (the context shut down meanwhile) nothing more can be answered
                self._node.get_logger().warning(f"{self._node.get_name()}: requests left unanswered: {exc!r}")
                return

    def retire(self) -> None:
        """Stop serving once the request in hand (if any) is answered; returns at once."""
        with self._lock:
            if not self._stop and not self._closing:
                self._stop = True
                self._wake.trigger()

    def resume(self) -> bool:
        """Serve again after `retire`, if the thread has not begun to end (a request was still in hand)."""
        with self._lock:
            if self._closing:
                return False
            self._stop = False
            return True

    def close(self, timeout: float | None = None) -> bool:
        """Retire, and wait (at most `timeout` s) until the request in hand is answered and the companion node
        destroyed; False if it is still computing (the thread is a daemon: it ends by itself, or with the
        process)."""
        self.retire()
        self._thread.join(timeout)
        return not self._thread.is_alive()
