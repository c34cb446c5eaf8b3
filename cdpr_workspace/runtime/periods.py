"""Control periods of the node's timer mode, judged by time rather than by counting timer ticks.

A period is [start + k * period, start + (k + 1) * period) on the steady clock, `start` being when the control
timer was created (rcl's timers tick at start + n * period). The first pose of a period is answered as it
arrives; the tick at the end of a period answers only if that period had no answer. rcl skips the ticks a late
timer missed; counting periods by time keeps a late tick from swallowing the answers of the periods after it.
A period that has just ended without an answer takes the first one given within half a period after its end,
whether a tick's or a pose's: which of the two the executor dispatches first (both are due when the process
was held up across the end) then decides nothing, and the pose's period stays open for the pose or tick after.
A period answered by a pose needs no tick at its end: the node defers the tick to `next_tick` (the end of the
next period), so a steady pose stream wakes the node only for its poses.
"""

from __future__ import annotations

import math

#: A period's answer may come this fraction of a period after its end (a late tick's, or a pose's) and count as its.
GRACE = 0.5


class ControlPeriods:
    """Which control period a moment falls in, and the last period that has its answer."""

    def __init__(self, period_s: float, start: float):
        self.period = float(period_s)
        self.start = float(start)
        self.answered = -1  # index of the last period that had its answer
        self.missed = 0  # periods that ended without an answer (the process was held up for a whole period)
        self.late = 0  # answers published more than half a period after the end of the period they answer

    def index(self, t: float) -> int:
        return math.floor((t - self.start) / self.period)

    def due(self, t: float) -> int:
        """The period whose answer is due at `t`: the one that ended less than GRACE of a period before, in the first
        part of a period, else `t`'s own."""
        return self.index(t - GRACE * self.period)

    def claim_pose(self, t: float) -> bool:
        """A pose arrived at `t`: True if it is to be answered now, as the answer of the period just ended when that
        one has none and `t` is within the grace after its end (as a late tick's would be), else as the first pose of
        its own period."""
        due = self.due(t)
        return self._claim(due if due > self.answered else self.index(t))

    def claim_tick(self, t: float) -> bool:
        """The timer ticked at `t` (at or after the end of a period): True if the period that just ended had no
        answer (answer now with the newest pose)."""
        return self._claim(self.due(t))

    def next_tick(self, t: float) -> float:
        """The tick needed if no pose answers the next period: the end of the period after the last answered one,
        or, when `t` (now) is already past that (an answer that ran late), the end of the period `t` is in; always
        on the grid and after `t`."""
        return self.start + max(self.answered + 2, self.index(t) + 1) * self.period

    def published(self, t: float) -> None:
        """The answer of the last claimed period went out at `t`: counted in `late` when that is past the grace after
        the period's end. A claim is judged when its callback starts; this says when the answer left (checks, a
        held-up process or the GIL may come between)."""
        if self.due(t) > self.answered:
            self.late += 1

    def _claim(self, k: int) -> bool:
        if k <= self.answered:
            return False
        if self.answered >= 0:
            self.missed += k - self.answered - 1
        self.answered = k
        return True
