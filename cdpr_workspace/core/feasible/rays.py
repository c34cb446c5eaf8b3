"""First crossing of the wrench-feasible boundary along a ray, certified, and the hull's radii.

The margin along p + s e is only piecewise smooth and its zero set can be thin, so the search
never steps blindly: the certified front advances by the length `margin.ray_length` proves
(every facet of the available wrench set keeps a positive slack there, from the facets' rates
along the ray).  Those rates cost several plain margins, so everything that needs only a sign
uses the plain margin: the first probe (a neighbouring ray's radius, a little beyond), and the
Illinois steps that narrow a bracket (a non-positive end ahead of the front) to a fraction of
the gap below, then solve it to `ROOT_TOL` once the front has come within a gap of its
non-positive end (a non-positive margin met on the way gives an earlier bracket).  The leaps
of the front are placed so that their certified interval backwards just joins it, predicted
from the bracket's root (or the margin's trend) and the last back length; a leap that does not
join is followed by a step to the front's end.  All rays start beyond the centre's certified ball.

Near the boundary the certified length shrinks with the margin, so the front would crawl.
So an uncertified gap of the larger of `resolution` times the distance from the origin and THIN
is allowed after each certified interval: only a region thinner than that along a ray can be
passed unseen.  The hull passes a tenth of its rays' angular spacing, so such a region would
also fit between neighbouring rays; a gap that ends beyond the root brackets it, and Illinois
solves it.  A ray that runs out of evaluations (MAX_EVALUATIONS) reports the end of its certified
stretch, a lower bound of its radius that is no boundary point, and says so (`hull_radii`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..boxes import box_exit
from .illinois import illinois_point, illinois_update
from .margin import ball_margin, ball_radius, capacity_margin, new_scratch, ray_length, ray_margin

#: Roots are solved, and thin regions resolved, to this length (m).
ROOT_TOL = 1e-6
#: Uncertified gaps are at most the larger of this (m) and `resolution` times the distance travelled.
THIN = 1e-5
#: A neighbour's radius is probed this much beyond (relative), so that it brackets the root.
OVERSHOOT = 1.1
#: Without a predicted root, a probe ahead of the front goes this many certified lengths on.
LEAP = 1.8
#: A bracket is narrowed (with the plain margin) to this fraction of the gap before the leaps aim at it.
AIM_TOL = 0.5
#: Leaps are placed for this fraction of the back length predicted from the last one (so they join).
SAFETY = 0.9
#: Evaluations one ray may spend before it reports what it has (the front, a lower bound).
MAX_EVALUATIONS = 400


@njit(cache=True, nogil=True)
def _at(origin, e, s, point):
    for j in range(origin.shape[0]):
        point[j] = origin[j] + s * e[j]
    return point


@njit(cache=True, nogil=True, inline="always")
def _gap(s, resolution):
    """The uncertified gap allowed after a certified interval that starts from the point at s (m)."""
    return max(THIN, resolution * s)


@njit(cache=True, nogil=True)
def first_exit(t, origin, e, start, limit, hint, resolution, scratch, point, counts):
    """Distance along unit e from origin ([0, start] certified feasible) to the first point that is not strictly
    feasible.

    Returns `limit` (box exit or cap) when the ray gets there first.  `hint` (> 0, or inf) is
    a guess of the root (a neighbouring ray's radius), probed first with the plain margin.  The
    front is the last certified point s (margin m_s, forward length r: [0, s + r] certified);
    a bracket (lo, m_lo > 0; hi, m_hi <= 0) is narrowed with the plain margin to AIM_TOL of the
    gap, which places the leaps, and solved to ROOT_TOL once the front has come within a gap of
    hi (so the root in it is the first).  counts[0] += margin evaluations; out of evaluations it
    returns the end of its certified stretch (a lower bound, no boundary point) and counts[1] += 1.
    """
    m_s = ray_margin(t, _at(origin, e, start, point), e, scratch)
    spent = 1
    if m_s <= 0.0:
        counts[0] += spent
        return start
    s = start
    r = ray_length(t, scratch, 1.0)
    s_prev, m_prev = s, m_s  # the front point before
    beta = 1.0  # observed back / forward certified length at the last accepted point (predicts the next leap)
    hi, m_hi = limit, np.inf  # the goal: the limit, or a bracket's non-positive end
    lo, m_lo = s, m_s  # the bracket's positive end (evaluated, not necessarily certified)
    while True:
        covered = s + r
        gap = _gap(s, resolution)
        reach = covered + gap
        if lo < s or lo >= hi:  # (a bracket's positive end beyond a new, earlier non-positive end)
            lo, m_lo = s, m_s
        if reach >= hi:
            if m_hi > 0.0:  # the limit
                if covered >= hi:
                    break
                end = hi - ROOT_TOL  # a gap reaches the limit: check the margin just before it
                m_end = capacity_margin(t, _at(origin, e, end, point), scratch)
                spent += 1
                if m_end > 0.0:
                    break
                hi, m_hi = end, m_end
            side = 0
            while hi - lo > ROOT_TOL:
                x = illinois_point(lo, m_lo, hi, m_hi, ROOT_TOL)
                m_x = capacity_margin(t, _at(origin, e, x, point), scratch)
                spent += 1
                lo, m_lo, hi, m_hi, side = illinois_update(x, m_x, m_x > 0.0, lo, m_lo, hi, m_hi, side)
            counts[0] += spent
            return 0.5 * (lo + hi)
        if spent >= MAX_EVALUATIONS:
            counts[0] += spent
            counts[1] += 1
            return covered
        if hint < np.inf:  # first probe: a neighbour's radius, a little beyond
            x = hint * OVERSHOOT
            hint = np.inf
            if reach < x < hi:
                m_x = capacity_margin(t, _at(origin, e, x, point), scratch)
                spent += 1
                if m_x <= 0.0:
                    hi, m_hi = x, m_x
                    continue
        if m_hi <= 0.0:  # narrow the bracket with the plain margin: the leaps aim at its root
            side = 0
            while hi - lo > AIM_TOL * gap and spent < MAX_EVALUATIONS:
                x = illinois_point(lo, m_lo, hi, m_hi, ROOT_TOL)
                m_x = capacity_margin(t, _at(origin, e, x, point), scratch)
                spent += 1
                lo, m_lo, hi, m_hi, side = illinois_update(x, m_x, m_x > 0.0, lo, m_lo, hi, m_hi, side)
            if reach >= hi:
                continue
            aim = lo
        else:  # the margin's trend over the last two front points
            aim = s + m_s * (s - s_prev) / (m_prev - m_s) if m_prev > m_s else np.inf
        if s < aim < np.inf:
            q = SAFETY * beta * r / (aim - s)  # the back length at x predicted to shrink linearly to 0 at aim
            target = min((reach + q * aim) / (1.0 + q), hi)
        else:
            target = min(s + LEAP * r, hi)
        if target <= reach or target >= hi and m_hi <= 0.0:
            target = reach  # step on (no leap fits)
        m_t = ray_margin(t, _at(origin, e, target, point), e, scratch)
        spent += 1
        if m_t <= 0.0:
            hi, m_hi = target, m_t
            continue
        back = ray_length(t, scratch, -1.0) if target > reach else 0.0
        forward = ray_length(t, scratch, 1.0)
        if target - back > reach:  # its certified interval does not join the front: step on to the front's end
            if m_hi <= 0.0 and target > lo:
                lo, m_lo = target, m_t
            m_x = ray_margin(t, _at(origin, e, reach, point), e, scratch)
            spent += 1
            if m_x <= 0.0:
                hi, m_hi = reach, m_x
                continue
            r_x = ray_length(t, scratch, 1.0)
            if reach + r_x + _gap(reach, resolution) < target - back:  # the step does not join the leap either
                target, m_t, back, forward = reach, m_x, 0.0, r_x
            elif target >= hi:
                break
            else:  # the leap is kept: the step bridged the gap before it
                if back > 0.0 and forward > 0.0:
                    beta = back / forward
                s_prev, m_prev = reach, m_x
                s, m_s, r = target, m_t, forward
                continue
        if target >= hi:  # (the limit: the probe's interval joined)
            break
        if back > 0.0 and forward > 0.0:
            beta = back / forward
        s_prev, m_prev = s, m_s
        s, m_s, r = target, m_t, forward
    counts[0] += spent
    return limit


@njit(cache=True, nogil=True)
def hull_radii(t, center, directions, neighbours, cap, resolution, radii, exhausted, counts):
    """Radius (m) of the first exit from the wrench-feasible set along every direction from `center`.

    neighbours[k]: two earlier rays next to ray k (-1: none); their radii are the first probe.
    Rays that reach `cap` get cap (unbounded in that direction).  `resolution`: see `first_exit`.
    exhausted[k]: ray k ran out of evaluations (its radius a lower bound, not a boundary point).
    counts: (margin evaluations, exhausted rays).
    """
    d = center.shape[0]
    scratch = new_scratch(t)
    point = np.empty(d)
    e = np.empty(d)
    start = ball_radius(t, scratch, ball_margin(t, center, scratch))  # every ray starts beyond the centre's ball
    for k in range(directions.shape[0]):
        for j in range(d):
            e[j] = directions[k, j]
        limit = min(cap, box_exit(t.lower, t.upper, center, e))
        exhausted[k] = False
        if start >= limit:
            radii[k] = limit
            continue
        hint = np.inf
        a = neighbours[k, 0]
        b = neighbours[k, 1]
        if a >= 0 and b >= 0:
            hint = 0.5 * (radii[a] + radii[b])
        elif a >= 0:
            hint = radii[a]
        before = counts[1]
        radii[k] = first_exit(t, center, e, start, limit, hint, resolution, scratch, point, counts)
        exhausted[k] = counts[1] > before
