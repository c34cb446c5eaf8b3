"""Slow service work off the executor's thread: a worker thread computes while the node keeps answering.

A service callback that computes for long (the volume service: a hull and the whole-workspace measure, up to
seconds for the wrench-feasible kind) would hold the executor, and with it every control period. `Offload.run`
hands the work to a worker thread and awaits it from the service's coroutine (rclpy's executors run `async`
callbacks as tasks); a guard condition (in the node's default callback group) wakes the executor when the result
is in. The service must have a callback group of its own: a callback that awaits keeps its group busy, and in
the default group it would hold back the poses and timers. The core's kernels release the GIL, so the answers
go on beside the work; under `realtime_priority` the worker thread runs one priority below the answers
(`background.background_thread`), so it never holds a CPU they need.
"""

from __future__ import annotations

from concurrent.futures import Future as ThreadFuture
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable

from rclpy.task import Future

from ..runtime.background import answering_policy, in_background_thread


class Offload:
    """One worker thread for a node's slow service work; requests queue in order."""

    def __init__(self, node, name: str):
        self._node = node
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)
        self._wake = node.create_guard_condition(lambda: None)

    async def run(self, fn: Callable[..., Any], *args) -> Any:
        """fn(*args) in the worker thread; its result (or exception) once done."""
        result = Future()

        def done(work: ThreadFuture) -> None:
            exc = work.exception()
            if exc is not None:
                result.set_exception(exc)
            else:
                result.set_result(work.result())
            self._wake.trigger()  # the executor wakes and resumes the awaiting task

        self._pool.submit(in_background_thread, answering_policy(), fn, *args).add_done_callback(done)
        return await result

    def close(self) -> None:
        """Wait for the work in hand, drop the queued work, release the guard condition."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._node.destroy_guard_condition(self._wake)
