"""Signed distance to the wrench-feasible boundary, with the certification rule of the closure distance.

`distance` is never larger than the true signed distance and `distance_upper` never smaller:

- inside, `distance` is the radius of the ball the facets' slacks certify (`margin.ball_radius`, and
  within TIGHT_WITHIN of the boundary `certificate.certified_radius`, each facet following its own
  normal; and the `bounds` faces), `distance_upper` the distance to a verified boundary point (a sign
  change of the margin bracketed and solved to `rays.ROOT_TOL`);
- outside, `distance` is minus the distance to a verified boundary point, `distance_upper` minus
  the radius of the ball the (negative) margin certifies infeasible (or the distance to `bounds`).

The boundary point is the nearest hull vertex (each one is verified), improved along the
margin's descent (ascent outside) direction and towards that vertex, then along the boundary
normal at the best point found, a few times (until one gains less than REFINED and the normal
there points back): at the nearest point the normal points back at the query.  A direction is first probed at the best
distance so far: one evaluation rejects one that cannot beat it, and it asks only for the side of the boundary
(`_other_side`: the margin's value is needed only where it has crossed).  `nearest` and `direction`
refer to that point.
"""

from __future__ import annotations

import math
import weakref
from typing import Callable

import numpy as np
from numba import njit

from ..boxes import box_margin
from ..dispatch import entry_point
from ..distance import DistanceResult
from ..model import check_position
from ..ordering import insert_sorted
from .certificate import certified_radius, new_certificate_scratch
from .illinois import closing_point, illinois_update
from .margin import (
    MIN_CABLE,
    ball_margin,
    ball_radius,
    bounded_margin,
    capacity_margin,
    facet_gradient,
    new_scratch,
    tracked_margin,
)
from .rays import ROOT_TOL

#: Within this distance (m) of a verified boundary point, inside, the facet-following certificate tightens the
#: ball's (`certificate`: near the boundary 1.0-1.05 of the truth against 1.3-2.6 for the ball alone; it costs
#: about 110 us on 8 cables, and deeper inside it gains only 1.1-1.5x, where the margin is large anyway).
TIGHT_WITHIN = 0.05
#: Normal refinements of the boundary point; they stop once one gains less than REFINED (m) and the
#: normal at the new point is ALIGNED with its direction (1 - cos below it; the pattern search's test too).
REFINEMENTS = 8
REFINED = 2.5e-7
ALIGNED = 1e-8
#: Finite-difference step of the margin's gradient (m), at edges only: elsewhere it is the active facet's (or face's).
GRADIENT_STEP = 1e-6
#: A point is at an edge when another facet (or face of `bounds`) is within this of the active one, in level (m;
#: on facets the margin's gap is EDGE times the query's `rate`, the bound of the margin's slopes).
EDGE = 1e-5
#: Hull vertices nearest the query whose directions are searched.
NEAREST_SEEDS = 4
#: Ring search around the best direction at edges and corners: start and end angle (rad), polls per ring.
PATTERN_START = 0.1
PATTERN_END = 2e-4
PATTERN_POLLS = 8
#: The rings stop at the angle below which none can gain 1 - POLL_GAIN of the distance to first order on a smooth facet,
#: (1 - POLL_GAIN) / tan(psi) for a normal at psi to the direction, but not above COARSE_END (the coarse rings find
#: other parts of the boundary too), until a poll gains.  (Where the normal iteration stalls on the roots' rounding, psi
#: is small: on the bench's 4000 points of spatial8 and suspended8 those finer rings cost a quarter of the evaluations
#: and gained nothing.)
COARSE_END = 0.02
#: A poll counts when it finds the boundary nearer than this fraction of the best distance (one evaluation when not).
POLL_GAIN = 0.9999
#: Without a boundary point yet, a direction is first probed at this fraction of the search reach.
GUESS = 0.6
#: A root's bracket closes from within this fraction of ROOT_TOL of one end (`illinois.closing_point`): the distance
#: found along a direction is then within that of the crossing, well below REFINED, so the refinements still
#: compare directions by their distances.
CLOSING = 0.005
#: Growth of the bracket search along a direction.
GROWTH = 1.6
#: The cap (N) of `_other_side`'s margin inside: > 0, its square a normal number (the margin's skip tests square it).
SIDE_CAP = 1e-150


@njit(cache=True, nogil=True, inline="always")
def _level(t, p, scale, scratch):
    """min(capacity margin / scale, signed distance to the `bounds` faces): > 0 exactly where feasible (m)."""
    return min(capacity_margin(t, p, scratch) / scale, box_margin(t.lower, t.upper, p))


@njit(cache=True, nogil=True, inline="always")
def _other_side(t, p, scale, inside, scratch):
    """`_level` at p, bit for bit, where it is on the other side of the boundary from a query `inside` (or not);
    elsewhere some value on the query's side (`margin.bounded_margin`: inside, only the negative facets are
    normalised; outside, nothing after the first facet at or below 0, nor the margin beyond `bounds`)."""
    box = box_margin(t.lower, t.upper, p)
    if inside and box > 0.0:
        return min(bounded_margin(t, p, SIDE_CAP, -np.inf, scratch) / scale, box)
    if not inside and box > 0.0:
        return min(bounded_margin(t, p, np.inf, 0.0, scratch) / scale, box)
    if not inside:
        return box
    return _level(t, p, scale, scratch)


@njit(cache=True, nogil=True)
def _gradient(t, p, value, margin, scale, scratch, probe, grad):
    """Gradient of `_level` at p into grad; returns its norm.  value is the level at p and margin the capacity
    margin of the evaluation at p that left its minimum in scratch (with the gap EDGE * scale).

    Exact from the active facet (`facet_gradient`) or face of `bounds`; by forward differences at an edge.
    """
    d = p.shape[0]
    box = box_margin(t.lower, t.upper, p)
    exact = False
    if box < margin / scale - EDGE:  # on one face of `bounds`, unless two are near
        faces = 0
        for j in range(d):
            grad[j] = 0.0
            if p[j] - t.lower[j] < box + EDGE:
                grad[j] = 1.0
                faces += 1
            if t.upper[j] - p[j] < box + EDGE:
                grad[j] = -1.0
                faces += 1
        exact = faces == 1
    elif margin / scale < box - EDGE and facet_gradient(t, p, margin, EDGE * scale, scratch, grad):
        for j in range(d):
            grad[j] /= scale
        exact = True
    norm = 0.0
    for j in range(d):
        if not exact:
            probe[:] = p
            probe[j] += GRADIENT_STEP
            grad[j] = (_level(t, probe, scale, scratch) - value) / GRADIENT_STEP
        norm += grad[j] * grad[j]
    return math.sqrt(norm)


@njit(cache=True, nogil=True)
def _level_gradient(t, p, scale, scratch, probe, grad):
    """The gradient of `_level` at p into grad (`_gradient`, after one evaluation at p); returns its norm."""
    margin = tracked_margin(t, p, EDGE * scale, scratch)
    return _gradient(t, p, min(margin / scale, box_margin(t.lower, t.upper, p)), margin, scale, scratch, probe, grad)


@njit(cache=True, nogil=True)
def _crossing(t, p, value, e, guess, reach, scale, scratch, probe):
    """Distance along unit e from p (level `value`) to a sign change of the level, solved to ROOT_TOL.

    Looks from `guess` on, growing by GROWTH up to `reach` (one evaluation when guess = reach, which asks only for
    the side: `_other_side`); inf when the sign never changes there.  Returns the end of the final bracket on the far side
    of the change.
    """
    inside = value > 0.0
    lo, v_lo = 0.0, value
    s = max(guess, 1e-6)
    hi = np.inf
    v_hi = 0.0
    while s <= reach:
        for j in range(p.shape[0]):
            probe[j] = p[j] + s * e[j]
        # at the reach the value matters only on the other side (the bracket's end); the sign is enough here
        v = _other_side(t, probe, scale, inside, scratch) if s == reach else _level(t, probe, scale, scratch)
        if (v > 0.0) != inside:
            hi, v_hi = s, v
            break
        lo, v_lo = s, v
        s = min(s * GROWTH, reach) if s < reach else reach * 2.0
    if hi == np.inf:
        return np.inf
    side = 0
    while hi - lo > ROOT_TOL:
        x = closing_point(lo, v_lo, hi, v_hi, CLOSING * ROOT_TOL)
        for j in range(p.shape[0]):
            probe[j] = p[j] + x * e[j]
        v = _level(t, probe, scale, scratch)
        keeps_low = (v > 0.0) == inside
        lo, v_lo, hi, v_hi, side = illinois_update(x, v, keeps_low, lo, v_lo, hi, v_hi, side)
    return hi


@njit(cache=True, nogil=True)
def _nearest_seeds(seeds, position, count, dirs, out):
    """Distance to the nearest seed (verified boundary points, rows), its point into out[0], and the unit
    directions to the `count` nearest into dirs (rows); returns (distance, number of directions)."""
    d = position.shape[0]
    keys = np.full(count, np.inf)
    ids = np.full(count, -1, dtype=np.int64)
    for k in range(seeds.shape[0]):
        acc = 0.0
        for j in range(d):
            acc += (seeds[k, j] - position[j]) ** 2
        if acc < keys[count - 1]:
            insert_sorted(keys, ids, count - 1, acc, k)  # keeps the `count` smallest
    rows = 0
    for c in range(count):
        if ids[c] < 0 or keys[c] == 0.0:
            continue
        dist = math.sqrt(keys[c])
        for j in range(d):
            dirs[rows, j] = (seeds[ids[c], j] - position[j]) / dist
        rows += 1
    if ids[0] < 0:
        return np.inf, 0
    out[0] = seeds[ids[0]]
    for j in range(d):
        out[1, j] = dirs[0, j]
    return math.sqrt(keys[0]), rows


@njit(cache=True, nogil=True, inline="always")
def _aligned(normal, scale, direction):
    """Whether scale * normal (a unit vector) is ALIGNED with the unit `direction`: the nearest point's test."""
    dot = 0.0
    for j in range(direction.shape[0]):
        dot += scale * normal[j] * direction[j]
    return dot > 1.0 - ALIGNED


@njit(cache=True, nogil=True)
def _pattern_search(t, position, value, normal, best, rate, scratch, probe, trial, out):
    """Directions around the best one, on a shrinking ring, while they lead to nearer boundary points.

    Only when the boundary normal at the best point does not point back at the query (an edge
    or corner, where the normal iteration stalls); down to the angle COARSE_END describes, until a
    poll gains.  Returns the best distance; updates out.
    """
    if _aligned(normal, 1.0, out[1]):
        return best
    cos = normal[0] * out[1, 0] + normal[1] * out[1, 1] + normal[2] * out[1, 2]
    tan = math.sqrt(max(0.0, 1.0 - cos * cos)) / cos if cos > 0.0 else np.inf
    end = max(PATTERN_END, min(COARSE_END, (1.0 - POLL_GAIN) / tan))
    e1 = np.zeros(3)
    e1[0 if abs(out[1, 0]) < 0.9 else 1] = 1.0
    step = PATTERN_START
    while step > end:
        improved = False
        proj = e1[0] * out[1, 0] + e1[1] * out[1, 1] + e1[2] * out[1, 2]
        for j in range(3):
            e1[j] -= proj * out[1, j]
        n1 = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
        for j in range(3):
            e1[j] /= n1
        e2 = np.array([out[1, 1] * e1[2] - out[1, 2] * e1[1], out[1, 2] * e1[0] - out[1, 0] * e1[2],
                       out[1, 0] * e1[1] - out[1, 1] * e1[0]])
        for m in range(PATTERN_POLLS):
            ang = 2.0 * math.pi * m / PATTERN_POLLS
            norm = 0.0
            for j in range(3):
                trial[j] = out[1, j] + step * (math.cos(ang) * e1[j] + math.sin(ang) * e2[j])
                norm += trial[j] * trial[j]
            norm = math.sqrt(norm)
            for j in range(3):
                trial[j] /= norm
            s = _crossing(t, position, value, trial, best * POLL_GAIN, best * POLL_GAIN, rate, scratch, probe)
            if s < best:
                best = s
                for j in range(3):
                    out[0, j] = position[j] + s * trial[j]
                    out[1, j] = trial[j]
                improved = True
                end = PATTERN_END
                break
        if not improved:
            step *= 0.5
    return best


@njit(cache=True, nogil=True)
def distance_kernel(t, position, seeds, reach, out):
    """(lower, upper, inside, found) signed distances (m) at `position`; out[0] nearest point, out[1] direction.

    `seeds` are verified boundary points (the hull's vertices): the nearest bounds the search
    and gives its second direction; `reach` bounds the searches when there are none (m).
    found is False when no boundary point was verified.
    """
    d = position.shape[0]
    scratch = new_scratch(t)
    probe = np.empty(d)
    grad = np.empty(d)
    e = np.empty(d)
    margin = ball_margin(t, position, scratch)
    rate = 0.0
    for i in range(t.exits.shape[0]):  # scratch[1]: the cable lengths at the position
        rate += t.f_max[i] * t.stretch[i] / max(scratch[1][i], MIN_CABLE)
    box = box_margin(t.lower, t.upper, position)
    value = min(margin / rate, box)
    inside = value > 0.0
    certified = ball_radius(t, scratch, margin) if (margin > 0.0) == inside else 0.0
    if inside:
        certified = min(certified, box)
    elif box < 0.0:
        certified = max(certified, -box)
    out[1, :] = 0.0
    seed_dirs = np.empty((NEAREST_SEEDS + 2 * d, d))
    best, nseeds = _nearest_seeds(seeds, position, NEAREST_SEEDS, seed_dirs, out)
    for j in range(2 * d):  # and the axes, both ways: a boundary the hull cannot see from its centre
        seed_dirs[nseeds] = 0.0
        seed_dirs[nseeds, j // 2] = 1.0 if j % 2 == 0 else -1.0
        nseeds += 1
    if inside and box < best:  # the nearest face of `bounds` is nearer still: exact
        best = box
        for j in range(d):
            out[0, j] = position[j]
            out[1, j] = 0.0
            if position[j] - t.lower[j] == box:
                out[0, j] = t.lower[j]
                out[1, j] = -1.0
                break
            if t.upper[j] - position[j] == box:
                out[0, j] = t.upper[j]
                out[1, j] = 1.0
                break
        for j in range(d):
            out[0, j] = position[j] + box * out[1, j]
    norm = _gradient(t, position, value, margin, rate, scratch, probe, grad)
    sign = -1.0 if inside else 1.0
    for attempt in range(nseeds + 1 + REFINEMENTS):
        if attempt <= nseeds:  # down (up) the gradient, then towards the nearest seeds
            if attempt > 0:
                for j in range(d):
                    e[j] = seed_dirs[attempt - 1, j]
            elif norm > 0.0:
                for j in range(d):
                    e[j] = sign * grad[j] / norm
            else:
                continue
        else:
            if norm == 0.0:
                break
            for j in range(d):
                e[j] = sign * grad[j] / norm
        limit = min(best, reach)  # a direction that cannot beat the best costs one evaluation, at the best
        s = _crossing(t, position, value, e, limit if best < np.inf else GUESS * limit, limit, rate, scratch, probe)
        small = False
        if s < best:
            small = attempt > nseeds and best - s < REFINED  # converged, unless the normal there turns
            best = s
            for j in range(d):
                out[0, j] = position[j] + s * e[j]
                out[1, j] = e[j]
        elif attempt > nseeds:
            break  # the normal no longer leads closer
        if attempt < nseeds or best == np.inf:
            continue
        # the boundary normal at the best point: at the nearest point it points back at the query
        norm = _level_gradient(t, out[0].copy(), rate, scratch, probe, grad)
        if small and norm > 0.0 and _aligned(grad, sign / norm, e):
            break  # converged, and the normal there points back at the query: no pattern search either
    if best < np.inf and d == 3 and norm > 0.0:
        best = _pattern_search(t, position, value, sign * grad / norm, best, rate, scratch, probe, e, out)
    if inside and margin > 0.0 and best <= TIGHT_WITHIN:  # facet by facet, each following its normal (up to best)
        certified = max(certified, certified_radius(t, position, margin, certified, min(best, box), 1.0,
                                                    new_certificate_scratch(t)))  # at most its cap
    if best == np.inf:
        out[0, :] = position
        return (certified if inside else -np.inf), (np.inf if inside else -certified), inside, False
    if inside:
        return min(certified, best), best, True, True
    return -best, -min(certified, best), False, True


#: Per model (weakly, as the closure distance's `_PREPARED`), the compiled entry point of `distance_kernel` for its
#: tables and seeds (`dispatch.entry_point`): a query skips Numba's type dispatch, about 4 us on spatial8.  Kept out
#: of the model, which a worker process pickles (an entry point lives in one process).
_ENTRIES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _entry(model, pos, reach, out) -> Callable:
    """The entry point of `distance_kernel` for `model` and arguments of the types `feasible_distance` makes."""
    entry = _ENTRIES.get(model)
    if entry is None:
        entry = _ENTRIES[model] = entry_point(distance_kernel, model.tables, pos, model.seed_points, reach, out)
    return entry


def feasible_distance(model, position) -> DistanceResult:
    """Signed distance (m) from `position` to the wrench-feasible boundary, with its upper bound.

    Positive inside.  On an empty workspace (no feasible centre) nothing can be verified from
    outside: distance -inf, found False.
    """
    robot = model.robot
    dim = robot.dim
    pos = np.array(position, dtype=np.float64)  # a new writable array, the type of the entry point
    if pos.shape != (dim,):
        pos = np.array(check_position(robot, position))  # reshapes, or names what is wrong
    offset = 0.0  # |pos - the frame's centre|^2 (nan when pos is not finite)
    for j in range(dim):
        offset += (float(pos[j]) - float(robot.frame_center[j])) ** 2
    if not math.isfinite(offset):
        check_position(robot, pos)
    out = np.zeros((2, dim))
    reach = 4.0 * robot.frame_scale + math.sqrt(offset)  # twice the anchors' largest extent, and the offset
    lower, upper, inside, found = _entry(model, pos, reach, out)(model.tables, pos, model.seed_points, reach, out)
    return DistanceResult(lower, bool(inside), out[0], out[1], bool(found), upper)
