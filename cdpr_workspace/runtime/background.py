"""Recompute off the answering path: the next model is built in a worker thread while the old one answers.

The answering thread asks for a model (`request`) and, at each answer, takes a finished one (`take`) and swaps
it in. A request made for other settings (another robot, centre or subdivision level) is tagged with an epoch;
a result of an old epoch is dropped, so a swap never installs a model of settings no longer in force.
"""

from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from ..core.model import WorkspaceModel, build_model
from .tracking import WorkspaceTracker


class BackgroundRecompute:
    """One worker thread building models for a tracker; at most one build in flight."""

    def __init__(self, tracker: WorkspaceTracker):
        self.tracker = tracker
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cdpr_recompute")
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
        tracker = self.tracker
        robot, center, level = tracker.robot, tracker.center, tracker.subdivisions
        self._future_epoch = self.epoch
        self._future = self._pool.submit(self._build, robot, np.array(rotation, dtype=float), center, level)
        return True

    def _build(self, robot, rotation, center, level) -> WorkspaceModel:
        start = time.perf_counter()
        model = build_model(robot, rotation, center=center, subdivisions=level)
        self.last_build_s = time.perf_counter() - start
        return model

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
        return future.result() if self._future_epoch == self.epoch else None

    def close(self) -> None:
        """Stop the worker (a build in flight finishes first)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._future = None
