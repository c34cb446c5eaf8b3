"""First crossing of the wrench-feasible boundary along a ray, certified, and the hull's radii.

The margin along p + s e is only piecewise smooth and its zero set can be thin, so the search
never steps blindly: every interval it passes is certified by `margin.segment_step` (the
margin cannot change sign there).  Probes ahead of the certified front (the predicted root,
or a neighbouring ray's radius) are only used when their own certified interval backwards
joins the front; a probe with a negative margin gives a bracket, solved by the Illinois
method to `ROOT_TOL`, and the front is then carried up to the root.

The certificate is a worst case over all cables, often 5 to 20 times the margin's actual
slope, so near the boundary it would crawl (and with force ratios of 1e6 almost stop).  So
no step is shorter than `resolution` times the distance from the origin (and THIN): a
region thinner than that along a ray can be passed unseen.  The hull passes a tenth of its
rays' angular spacing, so such a region would also fit between neighbouring rays; a step
that lands beyond the root brackets it, and Illinois solves it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .margin import capacity_margin, new_scratch, segment_step, unit_columns

#: Roots are solved, and thin regions resolved, to this length (m).
ROOT_TOL = 1e-6
#: Steps are never shorter than this (m), nor than `resolution` times the distance travelled.
THIN = 1e-5
#: Predicted roots are probed this much beyond the prediction (relative), so they bracket.
OVERSHOOT = 1.1
#: A probe ahead of the front goes this many certified steps on.
LEAP = 1.8
#: Evaluations one ray may spend before it reports what it has (the front, a lower bound).
MAX_EVALUATIONS = 400


@njit(cache=True, nogil=True)
def box_exit(t, origin, e):
    """Distance along unit e from origin to the `bounds` box's faces (inf without a box)."""
    best = np.inf
    for j in range(origin.shape[0]):
        if e[j] > 0.0:
            best = min(best, (t.upper[j] - origin[j]) / e[j])
        elif e[j] < 0.0:
            best = min(best, (t.lower[j] - origin[j]) / e[j])
    return best


@njit(cache=True, nogil=True)
def _margin_along(t, origin, e, s, point, scratch):
    for j in range(origin.shape[0]):
        point[j] = origin[j] + s * e[j]
    return capacity_margin(t, point, scratch)


@njit(cache=True, nogil=True)
def _step_from(t, origin, e, s, margin, sign, point, direction, lengths):
    """Certified length from origin + s e in direction sign * e; `lengths` are the cable lengths there."""
    for j in range(origin.shape[0]):
        point[j] = origin[j] + s * e[j]
        direction[j] = sign * e[j]
    return segment_step(t, point, direction, margin, lengths)


@njit(cache=True, nogil=True)
def first_exit(t, origin, e, m0, limit, hint, resolution, scratch, point, direction, counts):
    """Distance along unit e from origin (margin m0 > 0) to the first point that is not strictly feasible.

    Returns `limit` (box exit or cap) when the ray gets there first.  `hint` (> 0, or inf) is
    a guess of the root (a neighbouring ray's radius).  No step is shorter than `resolution`
    times the distance travelled (see the module docstring).  counts[0] += margin evaluations.
    """
    front = 0.0           # [0, front] certified feasible (up to steps of THIN)
    m_front = m0
    known = True          # m_front and the cable lengths in scratch[1] are those at the front
    unit_columns(t, origin, scratch[0], scratch[1])
    last = 0.0            # the last front point with a positive margin, and its margin
    m_last = m0
    evaluations = 0
    while True:
        if not known:
            m_front = _margin_along(t, origin, e, front, point, scratch)
            evaluations += 1
            if m_front <= 0.0:  # a THIN step passed the root: it lies in [last, front]
                return _solved(t, origin, e, last, m_last, front, m_front, resolution, point, direction, scratch, counts,
                               evaluations)
        known = False
        last = front
        m_last = m_front
        r = _step_from(t, origin, e, front, m_front, 1.0, point, direction, scratch[1])
        reach = front + max(r, THIN, resolution * front)  # a thinner region may be stepped over
        if reach >= limit:
            if front + r < limit:  # the floor, not the certificate, reached the limit: look there
                end = limit - ROOT_TOL
                m_end = _margin_along(t, origin, e, end, point, scratch)
                evaluations += 1
                if m_end <= 0.0:
                    return _solved(t, origin, e, front, m_front, end, m_end, resolution, point, direction, scratch,
                                   counts, evaluations)
            counts[0] += evaluations
            return limit
        if evaluations >= MAX_EVALUATIONS:
            counts[0] += evaluations
            return front
        # a probe ahead (the hint first, then LEAP certified steps on): kept when its own certified
        # interval backwards joins the front, a bracket when its margin is not positive
        target = min(front + LEAP * r, limit)
        if hint < np.inf and hint > reach:
            target = min(hint * OVERSHOOT, limit)
            hint = np.inf
        if target > reach:
            m_probe = _margin_along(t, origin, e, target, point, scratch)
            evaluations += 1
            if m_probe <= 0.0:
                return _solved(t, origin, e, front, m_front, target, m_probe, resolution, point, direction, scratch, counts,
                               evaluations)
            back = _step_from(t, origin, e, target, m_probe, -1.0, point, direction, scratch[1])
            if target - back <= reach:
                if target >= limit:
                    counts[0] += evaluations
                    return limit
                front = target
                m_front = m_probe
                known = True
                continue
        front = reach


@njit(cache=True, nogil=True)
def illinois_point(lo, v_lo, hi, v_hi):
    """Next point of the Illinois (modified regula falsi) method in the bracket (lo, hi); the midpoint when the
    secant leaves the bracket or the bracket is down to a few ROOT_TOL."""
    x = hi - v_hi * (hi - lo) / (v_hi - v_lo)
    if not (lo < x < hi) or hi - lo < 4.0 * ROOT_TOL:
        x = 0.5 * (lo + hi)
    return x


@njit(cache=True, nogil=True)
def illinois_update(x, v, keeps_low, lo, v_lo, hi, v_hi, side):
    """The bracket after evaluating v at x (`keeps_low`: x is on the low end's side); an end kept twice in a row
    has the other end's value halved (Illinois), so the secant cannot stall. Returns (lo, v_lo, hi, v_hi, side)."""
    if keeps_low:
        if side == 1:
            v_hi *= 0.5
        return x, v, hi, v_hi, 1
    if side == -1:
        v_lo *= 0.5
    return lo, v_lo, x, v, -1


@njit(cache=True, nogil=True)
def _solved(t, origin, e, a, m_a, b, m_b, resolution, point, direction, scratch, counts, evaluations):
    """The first root in [a, b] (margin > 0 at the certified front a, <= 0 at b), to ROOT_TOL.

    Illinois brackets a root; the certified front is then carried up to it, and when the front
    meets a non-positive margin first, the root before it is solved instead.
    """
    front = a
    lo, m_lo, hi, m_hi = a, m_a, b, m_b
    while True:
        side = 0
        while hi - lo > ROOT_TOL:
            x = illinois_point(lo, m_lo, hi, m_hi)
            m_x = _margin_along(t, origin, e, x, point, scratch)
            evaluations += 1
            lo, m_lo, hi, m_hi, side = illinois_update(x, m_x, m_x > 0.0, lo, m_lo, hi, m_hi, side)
        earlier = False
        known = False
        m_front = 0.0
        while front < lo and evaluations < MAX_EVALUATIONS:
            if not known:
                m_front = _margin_along(t, origin, e, front, point, scratch)
                evaluations += 1
            known = False
            if m_front <= 0.0:
                earlier = True
                break
            last, m_last = front, m_front
            r = _step_from(t, origin, e, front, m_front, 1.0, point, direction, scratch[1])
            reach = front + max(r, THIN, resolution * front)
            if reach >= lo:
                break
            target = min(front + LEAP * r, lo)  # a leap, kept when certified back to the front
            if target > reach:
                m_t = _margin_along(t, origin, e, target, point, scratch)
                evaluations += 1
                if m_t <= 0.0:
                    front, m_front = target, m_t
                    earlier = True
                    break
                back = _step_from(t, origin, e, target, m_t, -1.0, point, direction, scratch[1])
                if target - back <= reach:
                    front, m_front = target, m_t
                    known = True
                    continue
            front = reach
        if not earlier:
            counts[0] += evaluations
            return 0.5 * (lo + hi)
        lo, m_lo, hi, m_hi = last, m_last, front, m_front
        front = last


@njit(cache=True, nogil=True)
def hull_radii(t, center, directions, neighbours, cap, resolution, radii, counts):
    """Radius (m) of the first exit from the wrench-feasible set along every direction from `center`.

    neighbours[k]: two earlier rays next to ray k (-1: none); their radii are the first probe.
    Rays that reach `cap` get cap (unbounded in that direction).  `resolution`: see `first_exit`.
    """
    d = center.shape[0]
    scratch = new_scratch(t.w_mid.shape[0], t.exits.shape[0], t.w_gen.shape[1])
    point = np.empty(d)
    direction = np.empty(d)
    e = np.empty(d)
    m0 = capacity_margin(t, center, scratch)
    for k in range(directions.shape[0]):
        for j in range(d):
            e[j] = directions[k, j]
        limit = min(cap, box_exit(t, center, e))
        hint = np.inf
        a = neighbours[k, 0]
        b = neighbours[k, 1]
        if a >= 0 and b >= 0:
            hint = 0.5 * (radii[a] + radii[b])
        elif a >= 0:
            hint = radii[a]
        radii[k] = first_exit(t, center, e, m0, limit, hint, resolution, scratch, point, direction, counts)
