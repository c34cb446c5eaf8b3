"""First crossing of the wrench-feasible boundary along a ray, certified, and the hull's radii.

The margin along p + s e is only piecewise smooth and its zero set can be thin, so the search
never steps blindly: the certified front advances by the length `margin.ray_length` proves
(every facet of the available wrench set keeps a positive slack there, from the facets' rates
along the ray).  Probes ahead of the front (a neighbouring ray's radius, or LEAP certified
steps on) are kept when their own certified interval backwards joins the front; a probe with a
non-positive margin gives a bracket, solved by the Illinois method to `ROOT_TOL` with the
plain margin, and the front is then carried up to the bracket (a non-positive margin met on
the way gives an earlier bracket).  All rays start beyond the centre's certified ball.

Near the boundary the certified length shrinks with the margin, so the front would crawl.
So an uncertified gap of at most `resolution` times the distance from the origin (and THIN)
is allowed after each certified interval: only a region thinner than that along a ray can be
passed unseen.  The hull passes a tenth of its rays' angular spacing, so such a region would
also fit between neighbouring rays; a gap that ends beyond the root brackets it, and Illinois
solves it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..boxes import box_exit
from .illinois import illinois_point, illinois_update
from .margin import ball_margin, ball_radius, capacity_margin, new_scratch, ray_length, ray_margin

#: Roots are solved, and thin regions resolved, to this length (m).
ROOT_TOL = 1e-6
#: Uncertified gaps are never longer than this (m), nor than `resolution` times the distance travelled.
THIN = 1e-5
#: Predicted roots are probed this much beyond the prediction (relative), so they bracket.
OVERSHOOT = 1.1
#: A probe ahead of the front goes this many certified lengths on.
LEAP = 1.8
#: Evaluations one ray may spend before it reports what it has (the front, a lower bound).
MAX_EVALUATIONS = 400


@njit(cache=True, nogil=True)
def _at(origin, e, s, point):
    for j in range(origin.shape[0]):
        point[j] = origin[j] + s * e[j]
    return point


@njit(cache=True, nogil=True)
def _carry(t, origin, e, front, goal, m_goal, hint, aim, resolution, scratch, point):
    """Carries the certified front along unit e from `front` ([0, front] certified) towards `goal`.

    m_goal: the margin at goal when it is a bracket's non-positive end, else +inf (goal is the
    ray's limit).  hint: a first probe (or inf); aim: the predicted root (or inf), where leaps
    are placed so that their certified interval backwards just joins the front.
    Returns (covered, lo, m_lo, hi, m_hi, evaluations): [0, covered] is certified; with a bracket
    margin(lo) > 0 >= margin(hi) and covered <= hi; without one hi is inf and the limit was
    reached (the margin just before it checked when a gap reached it); out of evaluations, -inf.
    """
    evaluations = 0
    covered = front
    prev, m_prev = front, 1.0  # the last point evaluated positive: the low end of a bracket
    s = front
    while True:
        m = ray_margin(t, _at(origin, e, s, point), e, scratch)
        evaluations += 1
        while True:  # the facet rates in scratch are those at s (margin m)
            if m <= 0.0:  # only at the end of a gap (or at `front` by round-off): the root lies in the gap
                return covered, prev, m_prev, s, m, evaluations
            prev, m_prev = s, m
            r = ray_length(t, scratch, 1.0)
            covered = s + r
            floor = max(THIN, resolution * s)
            reach = covered + floor if r < floor else covered
            if reach >= goal:
                if m_goal <= 0.0:
                    return min(covered, goal), s, m, goal, m_goal, evaluations
                if covered < goal:
                    end = goal - ROOT_TOL
                    m_end = capacity_margin(t, _at(origin, e, end, point), scratch)
                    evaluations += 1
                    if m_end <= 0.0:
                        return covered, s, m, end, m_end, evaluations
                return goal, 0.0, 0.0, np.inf, 0.0, evaluations
            if evaluations >= MAX_EVALUATIONS:
                return covered, 0.0, 0.0, -np.inf, 0.0, evaluations
            if hint < np.inf and hint > reach:
                target = min(hint * OVERSHOOT, goal)
                hint = np.inf
            elif aim < np.inf and aim > reach:  # the back interval of a point short of the root is about as long
                target = min(s + 2.0 * r / (1.0 + r / (aim - s)), goal)
            else:
                target = min(s + LEAP * r, goal)
            if target <= reach or (target >= goal and m_goal <= 0.0):  # (the goal's margin is known)
                break
            m_target = ray_margin(t, _at(origin, e, target, point), e, scratch)
            evaluations += 1
            if m_target <= 0.0:
                return covered, s, m, target, m_target, evaluations
            if target - ray_length(t, scratch, -1.0) > reach:
                break  # the probe's certified interval does not join the front: step on
            if target >= goal:
                return goal, 0.0, 0.0, np.inf, 0.0, evaluations
            s, m = target, m_target
        s = reach


@njit(cache=True, nogil=True)
def first_exit(t, origin, e, start, limit, hint, resolution, scratch, point, counts):
    """Distance along unit e from origin ([0, start] certified feasible) to the first point that is not strictly
    feasible.

    Returns `limit` (box exit or cap) when the ray gets there first.  `hint` (> 0, or inf) is
    a guess of the root (a neighbouring ray's radius).  A bracket is only solved once the
    certified front has come within a gap of its non-positive end (so the bracket is short and
    the root in it is the first); until then the front is carried towards that end.
    counts[0] += margin evaluations.
    """
    front = start
    goal = limit
    m_goal = np.inf
    aim = hint
    spent = 0
    while True:
        covered, lo, m_lo, hi, m_hi, evaluations = _carry(t, origin, e, front, goal, m_goal, hint, aim, resolution,
                                                          scratch, point)
        spent += evaluations
        hint = np.inf
        if hi == -np.inf or spent >= MAX_EVALUATIONS:
            counts[0] += spent
            return covered
        if hi == np.inf:
            counts[0] += spent
            return limit
        if covered + max(THIN, resolution * lo) < hi:  # carry the front on towards the bracket's end
            front, goal, m_goal = covered, hi, m_hi
            aim = hi - m_hi * (hi - lo) / (m_hi - m_lo)
            continue
        side = 0
        while hi - lo > ROOT_TOL:
            x = illinois_point(lo, m_lo, hi, m_hi, ROOT_TOL)
            m_x = capacity_margin(t, _at(origin, e, x, point), scratch)
            spent += 1
            lo, m_lo, hi, m_hi, side = illinois_update(x, m_x, m_x > 0.0, lo, m_lo, hi, m_hi, side)
        counts[0] += spent
        return 0.5 * (lo + hi)


@njit(cache=True, nogil=True)
def hull_radii(t, center, directions, neighbours, cap, resolution, radii, counts):
    """Radius (m) of the first exit from the wrench-feasible set along every direction from `center`.

    neighbours[k]: two earlier rays next to ray k (-1: none); their radii are the first probe.
    Rays that reach `cap` get cap (unbounded in that direction).  `resolution`: see `first_exit`.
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
        radii[k] = first_exit(t, center, e, start, limit, hint, resolution, scratch, point, counts)
