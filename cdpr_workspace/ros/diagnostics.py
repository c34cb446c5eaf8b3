"""The node's health on /diagnostics (diagnostic_msgs/DiagnosticArray, once a second).

`Counters` counts what happens between reports (answers, stale answers, answers from a model that is behind the
orientation); `report` turns them and the tracker into one DiagnosticStatus with a level and its reasons:
ERROR when there is no model or the workspace is empty at this orientation, WARN when answers were stale or poses
were rejected since the last report or no pose arrived yet, OK otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from ..runtime.tracking import WorkspaceTracker

STATUS_NAME = "cdpr_workspace_node: workspace"


@dataclass
class Counters:
    """Totals since start; `since` holds the totals at the previous report."""

    poses: int = 0
    ticks: int = 0  # control timer ticks (timer mode)
    answers: int = 0
    stale: int = 0
    behind: int = 0
    last_recompute_s: float = float("nan")  # time the last model was swapped in (node clock)
    last_build_ms: float = float("nan")
    since: dict = field(default_factory=dict)

    def count(self, stale: bool, behind: bool) -> None:
        self.answers += 1
        self.stale += stale
        self.behind += behind


def _kv(key: str, value) -> KeyValue:
    text = f"{value:.6g}" if isinstance(value, float) else str(value)
    return KeyValue(key=key, value=text)


def report(counters: Counters, tracker: WorkspaceTracker | None, now: float, period: float,
           hardware: str, periods_missed: int = 0, answers_late: int = 0) -> DiagnosticStatus:
    """One status for the last `period` seconds; updates `counters.since`. `periods_missed`: control periods
    (timer mode) that got no answer, so far; `answers_late`: answers that went out more than half a period after
    the end of the period they answer."""
    prev = counters.since
    rejects = vars(tracker.rejects).copy() if tracker is not None else {}
    totals = {"answers": counters.answers, "stale": counters.stale, "behind": counters.behind, **rejects}
    delta = {k: v - prev.get(k, 0) for k, v in totals.items()}
    counters.since = totals
    status = DiagnosticStatus(name=STATUS_NAME, hardware_id=hardware)
    errors, warnings = [], []
    if tracker is None or tracker.model is None:
        errors.append("no model (robot not loaded)")
    elif not tracker.model.valid:
        errors.append("workspace empty at this orientation: " + tracker.model.hull.message)
    if not counters.poses:
        warnings.append("no pose received yet")
    if delta["stale"]:
        warnings.append(f"{delta['stale']} stale answers")
    rejected = {k: delta[k] for k in rejects if delta[k]}
    if rejected:
        warnings.append("poses rejected: " + ", ".join(f"{k} {v}" for k, v in rejected.items()))
    if errors:
        status.level, status.message = DiagnosticStatus.ERROR, "; ".join(errors + warnings)
    elif warnings:
        status.level, status.message = DiagnosticStatus.WARN, "; ".join(warnings)
    else:
        status.level, status.message = DiagnosticStatus.OK, "answering"
    model = tracker.model if tracker is not None else None
    values = [
        _kv("model_valid", bool(model is not None and model.valid)),
        _kv("model_generation", tracker.generation if tracker is not None else 0),
        _kv("volume_m3", float(model.hull.volume) if model is not None else float("nan")),
        _kv("distance_messages_per_s", delta["answers"] / period if period > 0 else float("nan")),
        _kv("distance_messages_total", counters.answers),
        _kv("poses_received_total", counters.poses),
        _kv("control_ticks_total", counters.ticks),
        _kv("control_periods_missed_total", periods_missed),
        _kv("control_answers_late_total", answers_late),
        _kv("stale_answers", delta["stale"]),
        _kv("stale_answers_total", counters.stale),
        _kv("answers_from_previous_model", delta["behind"]),
        _kv("last_recompute_age_s", now - counters.last_recompute_s),
        _kv("last_recompute_ms", counters.last_build_ms),
        _kv("order_guard_resets", tracker.guard_resets if tracker is not None else 0),
    ]
    values += [_kv(f"rejected_{k}", delta[k]) for k in rejects]
    values += [_kv(f"rejected_{k}_total", v) for k, v in rejects.items()]
    status.values = values
    return status


def array(status: DiagnosticStatus, stamp_msg) -> DiagnosticArray:
    out = DiagnosticArray()
    out.header.stamp = stamp_msg
    out.status = [status]
    return out
