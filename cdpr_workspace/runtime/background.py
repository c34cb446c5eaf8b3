"""Recompute off the answering path: the next model is built by a worker while the old one answers.

The answering thread asks for a model (`request`) and, at each answer, takes a finished one (`take`) and swaps
it in. A request made for other settings (another robot, centre or subdivision level) is tagged with an epoch;
a result of an old epoch is dropped, so a swap never installs a model of settings no longer in force.

The worker is a thread (default) or a process. The core's Numba kernels release the GIL (`nogil=True`), so a
worker thread holds it only for the Python parts of a build. A worker process shares no GIL at all: it gets the
robot and rotation pickled (under 1 kB) and returns the model pickled (about 130 kB, 0.3 ms to load), which a
thread of this process takes in (`adopted`) before the answering thread sees it.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np

from ..core.model import WorkspaceModel
from ..core.workspaces import build_workspace_model, prepared
from .tracking import WorkspaceTracker
from .warmup import warm_up

WORKERS = ("thread", "process")


def build_timed(args: dict) -> tuple[WorkspaceModel, float]:
    """build_workspace_model(**args), its volume measured, and the seconds it took (run in the worker)."""
    start = time.perf_counter()
    # the converged volume (the diagnostics report it) and the distance tables are built here, not later on
    # the answering thread, where their first use held up the control loop for about 10 and 13 ms
    model = prepared(build_workspace_model(**args))
    return model, time.perf_counter() - start


def adopted(remote: Future) -> tuple[WorkspaceModel, float]:
    """The model a worker process built (`remote`'s result), made ready in this process too, and the seconds of
    its build. A kernel's entry point lives in one process: the first query of an unpickled model resolves it
    (0.3 to 0.5 ms, under Numba's compiler lock), so `prepared` runs here, off the answering thread."""
    model, seconds = remote.result()
    return prepared(model), seconds


def _demote(tid: int) -> None:
    if os.sched_getscheduler(tid) != os.SCHED_OTHER:
        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))


def background_policy() -> None:
    """Schedule every thread of this process SCHED_OTHER: a worker spawned by a node under SCHED_FIFO inherits
    FIFO, and would then hold a CPU for a whole build at the answering thread's priority (FIFO threads of one
    priority take no turns)."""
    for tid in (int(t) for t in os.listdir("/proc/self/task")):
        _demote(tid)


def answering_policy(tid: int | None = None) -> tuple[int, int]:
    """(policy, priority) of thread `tid` (default: the calling thread): taken where work is handed to a worker
    (`in_background_thread`), or by a worker of its own for the thread it must stay below."""
    tid = threading.get_native_id() if tid is None else tid
    return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority


def background_thread(answering: tuple[int, int]) -> None:
    """Put the calling (worker) thread one real-time priority below the `answering` thread's (policy, priority).

    A worker thread of a node under SCHED_FIFO inherits FIFO (or is raised with every thread by
    `realtime_priority`), and at the answering thread's priority it would hold a CPU for a whole build. It must
    not drop to SCHED_OTHER either: it shares the GIL with the answers, and a normal thread preempted by other
    work while it holds the GIL keeps the answering thread waiting (measured under load: two to three times the
    missed periods of the FIFO worker). One priority below, nothing but the answers preempts it. An answering
    thread at SCHED_OTHER (or FIFO 1) gets a worker of its own policy and priority. Called at the start of each
    piece of background work, relative to the thread that handed it over, so it never drifts.
    """
    policy, priority = answering
    if policy in (os.SCHED_FIFO, os.SCHED_RR) and priority > 1:
        priority -= 1
    os.sched_setscheduler(threading.get_native_id(), policy, os.sched_param(priority))


def in_background_thread(answering: tuple[int, int], fn, *args):
    """fn(*args), the calling (worker) thread first put below the `answering` thread (`background_thread`)."""
    background_thread(answering)
    return fn(*args)


def _warm_worker() -> None:
    background_policy()
    warm_up()  # the worker process loads the compiled kernels once, before its first build


class BackgroundRecompute:
    """One worker building models for a tracker; at most one build in flight."""

    def __init__(self, tracker: WorkspaceTracker, worker: str = "thread"):
        if worker not in WORKERS:
            raise ValueError(f"worker must be one of {WORKERS}, got {worker!r}")
        self.tracker = tracker
        self.worker = worker
        if worker == "process":
            # spawn, not fork: the parent runs DDS threads, which a fork would copy in an unknown state
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_warm_worker)
            self._pool.submit(int).result()  # start and warm the process now, not at the first recompute
            # a thread here takes each model in from the process (`adopted`), one priority below the answers
            self._adopt = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cdpr_adopt")
        else:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cdpr_recompute")
            self._adopt = None
        self._future: Future | None = None
        self._future_epoch = -1
        self.epoch = 0
        self.failures = 0
        self.last_error = ""
        self.last_build_s = float("nan")

    def invalidate(self) -> None:
        """The tracker's robot or settings changed: a build in flight is of no use any more."""
        self.epoch += 1

    @property
    def busy(self) -> bool:
        return self._future is not None

    def request(self, rotation: np.ndarray) -> bool:
        """Start building the model at `rotation` unless a build is in flight; True if started."""
        if self._future is not None:
            return False
        self._future_epoch = self.epoch
        args = self.tracker.build_args(rotation)
        if self.worker == "thread":
            self._future = self._pool.submit(in_background_thread, answering_policy(), build_timed, args)
        else:
            remote = self._pool.submit(build_timed, args)
            self._future = self._adopt.submit(in_background_thread, answering_policy(), adopted, remote)
        return True

    def take(self) -> WorkspaceModel | None:
        """A finished model of the current epoch, or None; a failed build is counted and dropped."""
        future = self._future
        if future is None or not future.done():
            return None
        self._future = None
        exc = future.exception()
        if exc is not None:
            self.failures += 1
            self.last_error = str(exc)
            return None
        model, self.last_build_s = future.result()
        return model if self._future_epoch == self.epoch else None

    def close(self) -> None:
        """Stop the worker (a build in flight finishes first)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        if self._adopt is not None:
            self._adopt.shutdown(wait=True, cancel_futures=True)
        self._future = None
