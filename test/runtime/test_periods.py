"""Control periods judged by time: one answer per period even when ticks come late or are skipped."""

import numpy as np

from cdpr_workspace.runtime.periods import ControlPeriods


def _run(pose_times, tick_times, period, start=0.0):
    """Replay poses and ticks in time order; the periods (by the definition, computed here) of every answer."""
    periods = ControlPeriods(period, start)
    events = sorted([(t, "pose") for t in pose_times] + [(t, "tick") for t in tick_times])
    answers = []
    for t, kind in events:
        if (periods.claim_pose(t) if kind == "pose" else periods.claim_tick(t)):
            answers.append((t, kind))
    return answers


def test_poses_every_millisecond_late_and_skipped_ticks():
    period = 0.002
    poses = np.arange(1, 4000) * 0.001 + 0.0003
    ticks = list(np.arange(1, 2000) * period + 1e-5)
    del ticks[500:502]  # a stall: the tick at 1.002 s fires 3 ms late, rcl skips the next one
    ticks.insert(500, 1.005)
    answers = _run(poses, ticks, period)
    pose_periods = [int(np.floor(t / period)) for t, kind in answers if kind == "pose"]
    assert len(pose_periods) == len(set(pose_periods))  # never two answers in one period
    assert set(pose_periods) == {int(np.floor(t / period)) for t in poses}  # every period with a pose answered
    assert all(kind == "pose" for _, kind in answers)  # poses came in every period: ticks had nothing to add


def test_ticks_fill_periods_without_poses():
    period = 0.002
    poses = [0.0005, 0.0105]  # periods 0 and 5
    ticks = np.arange(1, 10) * period + 2e-5
    answers = _run(poses, ticks, period)
    # ticks end periods 0 to 8; periods 0 and 5 had their pose, the 7 others get the tick's answer
    assert [kind for _, kind in answers] == ["pose"] + ["tick"] * 4 + ["pose"] + ["tick"] * 3


def test_a_tick_late_by_less_than_half_a_period_still_ends_its_own_period():
    periods = ControlPeriods(0.002, 10.0)
    assert periods.claim_pose(10.0005)            # period 0
    assert not periods.claim_tick(10.0029)        # end of period 0, 0.9 ms late: period 0 has its answer
    assert periods.claim_tick(10.0041)            # end of period 1: no pose in it
    assert periods.claim_pose(10.0043)            # period 2's first pose
    assert not periods.claim_pose(10.0045)        # period 2's second pose: no second answer


def test_periods_without_any_answer_are_counted():
    periods = ControlPeriods(0.002, 0.0)
    assert periods.claim_pose(0.0005) and periods.missed == 0
    assert periods.claim_pose(0.0075) and periods.missed == 2  # periods 1 and 2: the process was held up
    assert not periods.claim_tick(0.0081)  # end of period 3, which had its pose
    assert periods.claim_tick(0.0101) and periods.missed == 2  # period 4 ends with its tick answer


def test_a_tick_deferred_to_next_tick_comes_only_for_periods_without_a_pose():
    """The node's timer rule (`WorkspaceLogic._defer_tick`), simulated: a pose that claims its period moves the next
    tick to `next_tick`, a tick is followed by one a period later. Every period gets exactly one answer, a pose's
    when it had one, and a tick ends only periods without a pose."""
    period, start = 0.002, 5.0
    rng = np.random.default_rng(7)
    # poses every 0.7 to 1.3 ms, with gaps of 3 to 9 periods without any pose
    gaps = rng.uniform(0.0007, 0.0013, 3000)
    gaps[rng.choice(gaps.size, 40, replace=False)] = rng.uniform(3 * period, 9 * period, 40)
    poses = list(start + 0.0001 + np.cumsum(gaps))
    periods = ControlPeriods(period, start)
    tick = start + period  # rcl's first tick
    answers = []  # (period index, kind)
    ticks = 0
    while poses:
        if poses[0] < tick:
            t = poses.pop(0)
            if periods.claim_pose(t):
                answers.append((periods.index(t), "pose"))
                tick = periods.next_tick(t)
        else:
            t = tick + 1e-5  # the tick's callback runs a little after it is due
            ticks += 1
            if periods.claim_tick(t):
                answers.append((periods.index(t - period), "tick"))
            tick += period
    with_pose = {periods.index(t) for t in start + 0.0001 + np.cumsum(gaps)}
    got = [k for k, _ in answers]
    assert got == list(range(got[0], got[-1] + 1)) and periods.missed == 0  # one answer for every period
    assert {k for k, kind in answers if kind == "pose"} == with_pose
    assert not {k for k, kind in answers if kind == "tick"} & with_pose
    # a tick for each period without a pose, no other (a tick per period: 3000 more)
    assert ticks == sum(kind == "tick" for _, kind in answers) == got[-1] + 1 - got[0] - len(with_pose) > 100


def test_a_tick_dispatched_after_a_pose_re_armed_the_timer_leaves_no_period_without_an_answer():
    """The EventsExecutor finds a tick due, then a pose of the new period is handled (it re-arms the timer to the end
    of the next period), then the stale tick fires: rcl's call moves the timer one period past the deferred tick.
    The node re-arms after a tick that claims nothing (`WorkspaceLogic._on_timer`), so when poses then stop every
    period still ends with an answer; without that re-arm one period stays silent."""
    period, start = 0.002, 0.0
    for re_arm in (True, False):
        periods = ControlPeriods(period, start)
        assert periods.claim_pose(0.0005)  # period 0
        tick = periods.next_tick(0.0005)  # deferred to the end of period 1 (0.004): period 1 has no pose
        assert tick == 0.004
        assert periods.claim_tick(tick + 1e-5)  # period 1 ends with its tick's answer
        tick += period  # the next tick due at 0.006 (end of period 2) ...
        # ... but the process is held up past half of period 3: a pose of period 3 is handled first and re-arms it
        # (period 2 ends without an answer)
        assert periods.claim_pose(0.0071)
        tick = periods.next_tick(0.0071)
        assert tick == 0.010
        tick += period  # the stale dispatch: rcl_timer_call moves the next call time one period on (0.012)
        assert not periods.claim_tick(0.0072)
        if re_arm:
            tick = periods.next_tick(0.0072)
        answered = []  # no pose any more: the ticks of periods 4, 5, 6
        while tick < 0.0145:
            if periods.claim_tick(tick + 1e-5):
                answered.append(periods.index(tick + 1e-5 - period))
            tick += period
        assert (answered == [4, 5, 6]) == re_arm, (re_arm, answered)


def test_next_tick_stays_on_the_grid_after_a_late_answer():
    """An answer that ran past the deferred tick: the next tick is the end of the current period, on the grid and
    after now (not at once, which would put the ticks off the grid)."""
    periods = ControlPeriods(0.002, 1.0)
    assert periods.claim_pose(1.0005)  # period 0
    assert periods.next_tick(1.0011) == 1.004  # the end of period 1
    late = 1.0057  # the answer of period 0 ran into period 2
    assert periods.next_tick(late) == 1.0 + 3 * 0.002  # the end of period 2, not 1.004 (past)
    assert periods.next_tick(late) > late


def test_a_pose_just_after_a_period_without_answer_answers_it_whichever_the_executor_runs_first():
    """The process was held up across the end of period 1 (no pose arrived in it): its tick and a pose of period 2
    are both due when it runs again. Whichever the executor dispatches first, period 1 gets the first answer (late
    by less than half a period) and period 2 the next: no period is missed, none has two answers."""
    period = 0.002
    for order in ("tick first", "pose first"):
        periods = ControlPeriods(period, 0.0)
        assert periods.claim_pose(0.0005)  # period 0
        if order == "tick first":
            assert periods.claim_tick(0.0041)  # the end of period 1, 0.05 periods late
            assert periods.claim_pose(0.0042)  # the first pose of period 2
            assert not periods.claim_pose(0.0051)
        else:
            assert periods.claim_pose(0.0041)  # period 1's answer
            assert not periods.claim_tick(0.0042)  # the late tick of period 1: answered already
            assert periods.claim_pose(0.0051)  # period 2's next pose
        assert (periods.answered, periods.missed) == (2, 0), order
        assert not periods.claim_pose(0.0059)  # period 2 has its answer


def test_a_pose_answers_the_period_before_only_within_half_a_period_of_its_end():
    """The grace is the late tick's: half a period. A pose 0.45 periods after the end of an unanswered period answers
    it; one 0.55 periods after answers its own period, and the one before counts as missed."""
    for late, answered, missed in ((0.45, 1, 0), (0.55, 2, 1)):
        periods = ControlPeriods(0.002, 0.0)
        assert periods.claim_pose(0.0005)  # period 0
        assert periods.claim_pose(0.004 + late * 0.002)
        assert (periods.answered, periods.missed) == (answered, missed), late


def test_answers_published_more_than_half_a_period_after_their_period_are_counted_late():
    periods = ControlPeriods(0.002, 0.0)
    assert periods.claim_pose(0.0031)  # period 1
    periods.published(0.0039)  # within it
    periods.published(0.0049)  # 0.45 of a period after its end
    assert periods.late == 0
    periods.published(0.0051)  # 0.55 after
    assert periods.late == 1
    assert periods.claim_tick(0.0069)  # a late tick answers period 2 at 0.45 past its end
    periods.published(0.0069)
    assert periods.late == 1
