"""The per-facet certificates of the capacity margin: certified segments and balls against the LP."""

from types import SimpleNamespace

import numpy as np
import pytest
from feasible_references import lp_force_margin
from test_feasible import CASES

from cdpr_workspace.core.feasible.margin import (
    LENGTH_TOL,
    _remainder,
    ball_margin,
    ball_radius,
    certified_length,
    negative_ray_length,
    new_scratch,
    ray_length,
    ray_margin,
)
from cdpr_workspace.core.feasible.model import search_box
from cdpr_workspace.core.feasible.tables import build_tables

#: Where each certified segment is checked with the LP (fractions of its length; its end, where a bound
#: that overstates shows first, included).
SEGMENT_FRACTIONS = (0.25, 0.5, 0.75, 0.9, 1.0)


def _unit(rng, count, dim):
    d = rng.normal(size=(count, dim))
    return d / np.linalg.norm(d, axis=1)[:, None]


def _positions(robot, count, seed):
    lo, hi = search_box(robot)
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, robot.dim))


@pytest.mark.parametrize("case", ["spatial8", "spatial8_turned_loaded", "planar4", "ipanema1_2r3t",
                                  "point_3t_wrench_box"])
def test_certified_segments_stay_feasible(case):
    """Forward and backward certified lengths along random rays: the LP finds every sampled point feasible."""
    robot, rotation = CASES[case]()
    t = build_tables(robot, rotation)
    scratch = new_scratch(t)
    rng = np.random.default_rng(11)
    samples, lengths = [], []
    for p, e in zip(_positions(robot, 400, 5), _unit(rng, 400, robot.dim)):
        if ray_margin(t, p, e, scratch) <= 0.0:
            continue
        forward, backward = ray_length(t, scratch, 1.0), ray_length(t, scratch, -1.0)
        lengths.append(forward)
        for s in SEGMENT_FRACTIONS:
            samples += [p + s * forward * e, p - s * backward * e]
        if len(lengths) == 40:
            break
    assert len(lengths) == 40 and min(lengths) > 0.0
    margins = lp_force_margin(robot, rotation, np.array(samples))
    assert np.all(margins > 0.0), np.array(samples)[margins <= 0.0][:3]


@pytest.mark.parametrize("case", ["spatial8", "spatial8_turned_loaded", "planar4", "ipanema1_2r3t",
                                  "point_3t_wrench_box"])
def test_certified_infeasible_segments_stay_infeasible(case):
    """`negative_ray_length` (the lines of volume_full) forwards and backwards from infeasible points along random
    rays: the LP finds no sampled point feasible, and the lengths are not all tiny."""
    robot, rotation = CASES[case]()
    t = build_tables(robot, rotation)
    scratch = new_scratch(t)
    rng = np.random.default_rng(12)
    samples, lengths = [], []
    for p, e in zip(_positions(robot, 2000, 6), _unit(rng, 2000, robot.dim)):
        if ray_margin(t, p, e, scratch) >= 0.0:
            continue
        forward, backward = negative_ray_length(t, scratch, 1.0), negative_ray_length(t, scratch, -1.0)
        lengths += [forward, backward]
        for s in SEGMENT_FRACTIONS:
            samples += [p + s * forward * e, p - s * backward * e]
        if len(lengths) == 80:
            break
    assert len(lengths) == 80 and min(lengths) > 0.0 and np.median(lengths) > 1e-3
    margins = lp_force_margin(robot, rotation, np.array(samples))
    assert np.all(margins <= 0.0), np.array(samples)[margins > 0.0][:3]


@pytest.mark.parametrize("case", ["spatial8", "spatial8_turned_loaded", "planar4", "ipanema1_2r3t"])
def test_certified_balls_keep_the_sign(case):
    """Inside and outside: points on and within the certified ball have the centre's LP sign."""
    robot, rotation = CASES[case]()
    t = build_tables(robot, rotation)
    scratch = new_scratch(t)
    rng = np.random.default_rng(12)
    samples, signs, radii = [], [], []
    for p in _positions(robot, 60, 6):
        margin = ball_margin(t, p, scratch)
        if margin == 0.0:
            continue
        r = ball_radius(t, scratch, margin)
        radii.append(r)
        for q in p + r * _unit(rng, 12, robot.dim) * rng.uniform(0.5, 1.0, size=(12, 1)) ** 0.2:
            samples.append(q)
            signs.append(margin > 0.0)
    assert min(radii) > 0.0 and 0.05 < np.mean(signs) < 0.95
    margins = lp_force_margin(robot, rotation, np.array(samples))
    assert np.all((margins > 0.0) == np.array(signs))


def test_unit_vector_remainder_bound():
    """|u(s) - u(0) - s u'(0)| <= 3 s^2 / (2 (l - s)^2) for u(s) the unit vector from p + s e to q: the bound
    the kernels use (`margin._remainder`, one cable of unit force and stretch), on random and nearly worst-case
    geometry."""
    one_cable = SimpleNamespace(f_max=np.ones(1), stretch=np.ones(1))
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(4000):
        v = rng.normal(size=3)
        length = np.linalg.norm(v)
        e = _unit(rng, 1, 3)[0]
        if rng.uniform() < 0.3:  # nearly across the cable, where u turns fastest
            e = np.cross(v, rng.normal(size=3))
            e /= np.linalg.norm(e)
        s = length * rng.uniform(0.0, 0.95)
        u0 = v / length
        du = -(e - (e @ u0) * u0) / length
        w = v - s * e
        rem = np.linalg.norm(w / np.linalg.norm(w) - u0 - s * du)
        bound = _remainder.py_func(one_cable, s, np.array([length]))
        assert rem <= bound + 1e-12
        worst = max(worst, rem / max(bound, 1e-300))
    assert worst > 0.2  # the bound is not vacuous either


def _rows_along(t, scratch, sign):
    """The (slack, rate) rows `ray_length` solves, rebuilt here from the facet data `ray_margin` left."""
    facets = scratch[4][scratch[4][:, 0] < np.inf]
    taut, drift, turn = facets[:, 4], facets[:, 3], facets[:, 5]
    return np.concatenate([np.c_[facets[:, 0], taut - sign * (drift + turn)], np.c_[facets[:, 1], taut + sign * (drift - turn)]])


def _root_of_bound(t, rows, lengths):
    """Independent reference: the zero of min_k (slack_k - r rate_k) - remainder(r) on (0, 0.999 l_min), by
    bisection (the bound is concave and positive at 0, so it has one zero there), remainder written out here."""
    def value(r):
        rem = sum(t.f_max[i] * t.stretch[i] * 0.5 * (2.0 / np.sqrt(3.0)) * (r / (lengths[i] - r)) ** 2
                  for i in range(len(lengths)))
        return np.min(rows[:, 0] - r * rows[:, 1]) - rem

    top = 0.999 * lengths.min()
    if value(top) > 0.0:
        return top
    lo, hi = 0.0, top
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if value(mid) > 0.0 else (lo, mid)
    return lo


@pytest.mark.parametrize("case", ["spatial8", "suspended8", "ipanema1_2r3t"])
def test_certified_length_is_the_root_of_its_bound_from_below(case):
    """`certified_length` on the rows `ray_length` solves at real poses: never beyond the zero of the bound
    computed here independently, and within LENGTH_TOL of it; a 5 % longer length (mutation) would be beyond
    it on most rows."""
    robot, rotation = CASES[case]()
    t = build_tables(robot, rotation)
    scratch = new_scratch(t)
    rng = np.random.default_rng(21)
    ratios = []
    for p, e in zip(_positions(robot, 300, 8), _unit(rng, 300, robot.dim)):
        if ray_margin(t, p, e, scratch) <= 0.0:
            continue
        for sign in (1.0, -1.0):
            rows = _rows_along(t, scratch, sign)
            truth = _root_of_bound(t, rows, scratch[1])
            length = certified_length(t, np.ascontiguousarray(rows), rows.shape[0], scratch[1])
            assert length == ray_length(t, scratch, sign)
            assert length <= truth * (1.0 + 1e-12)
            ratios.append(length / truth)
        if len(ratios) >= 80:
            break
    ratios = np.array(ratios)
    assert len(ratios) >= 80 and ratios.min() > 1.0 - 2.0 * LENGTH_TOL
    assert np.mean(1.05 * ratios > 1.0) > 0.5  # the check above would catch a 5 % overstatement



def _remainder_reference(t, r, lengths):
    """The remainder bound sum_i f_max_i stretch_i REMAINDER (r / (l_i - r))^2, in the kernel's order of operations."""
    acc = 0.0
    for i in range(len(lengths)):
        x = r / (max(float(lengths[i]), 1e-9) - r)
        acc += float(t.f_max[i]) * float(t.stretch[i]) * (0.5 * (2.0 / np.sqrt(3.0))) * x * x
    return acc


def _length_over_every_row(t, rows, lengths):
    """Independent reference: the certified length's search written out over every row (the closed-form root of
    each row bounds hi, then secant steps with Illinois' halving), none of `certified_length`'s skips."""
    def lowest(r):
        return min(float(s) - r * float(q) for s, q in rows) - _remainder_reference(t, r, lengths)

    value = lowest(0.0)
    if not value > 0.0:
        return 0.0, 0
    ls = np.maximum(lengths, 1e-9)
    curve = 0.0
    for i in range(len(ls)):
        curve += (0.5 * (2.0 / np.sqrt(3.0))) * float(t.f_max[i]) * float(t.stretch[i]) / (float(ls[i]) * float(ls[i]))
    hi = 0.999 * float(ls.min())
    roots = [2.0 * float(s) / (float(q) + np.sqrt(float(q) * float(q) + 4.0 * curve * float(s))) for s, q in rows]
    hi = min([hi] + roots)
    low = int(np.argmin(roots))
    above = int(np.sum((rows[:, 0] > rows[low, 0]) & (rows[:, 0] - hi * rows[:, 1] > rows[low, 0] - hi * rows[low, 1])))
    lo, v_lo, v_hi, side = 0.0, value, lowest(hi), 0
    if v_hi > 0.0:
        return hi, above
    for _ in range(12):
        x = lo + v_lo * (hi - lo) / (v_lo - v_hi)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        v = lowest(x)
        if v > 0.0:
            if side == 1:
                v_hi *= 0.5
            lo, v_lo, side = x, v, 1
        else:
            if side == -1:
                v_lo *= 0.5
            hi, v_hi, side = x, v, -1
        if hi - lo <= LENGTH_TOL * hi:
            break
    return lo, above


@pytest.mark.parametrize("case", ["spatial8", "suspended8"])
def test_ray_lengths_are_those_of_every_row(case):
    """`ray_length` forwards and backwards after `ray_margin`, at random points and directions: bit for bit the
    length of the search over every (slack, rate) row (the reference above), though `certified_length` skips the
    roots of rows clearly positive at hi and drops the rows that lie above the row of the smallest root (most of
    them: checked, so that the skips are exercised)."""
    robot, rotation = CASES[case]()
    t = build_tables(robot, rotation)
    scratch = new_scratch(t)
    rng = np.random.default_rng(31)
    compared, above, rows_seen = 0, 0, 0
    for p, e in zip(_positions(robot, 400, 9), _unit(rng, 400, robot.dim)):
        if ray_margin(t, p, e, scratch) <= 0.0:
            continue
        for sign in (1.0, -1.0):
            rows = _rows_along(t, scratch, sign)
            reference, dominated = _length_over_every_row(t, rows, scratch[1])
            assert ray_length(t, scratch, sign) == reference
            compared += 1
            above += dominated
            rows_seen += rows.shape[0]
        if compared >= 120:
            break
    assert compared >= 120 and above > 0.5 * rows_seen
