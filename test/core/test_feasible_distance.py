"""Feasible signed distance against ray marching with the (LP-checked) membership, from the query point."""

import numpy as np
import pytest
from feasible_references import facet_slacks, lp_feasible

from cdpr_workspace.core.feasible.distance import feasible_distance
from cdpr_workspace.core.feasible.margin import facet_gradient, new_scratch, tracked_margin
from cdpr_workspace.core.feasible.model import build_feasible_model, search_box
from cdpr_workspace.core.robot import load_robot

from references import CONFIG


def _sphere(count, dim, seed):
    d = np.random.default_rng(seed).normal(size=(count, dim))
    return d / np.linalg.norm(d, axis=1)[:, None]


def _crossings(model, p, dirs, reach, steps=160):
    """First change of membership along each direction (inf where none), marched then bisected to 1e-7 m."""
    s = np.linspace(0.0, reach, steps + 1)[1:]
    start = model.contains(p[None])[0]
    pts = p[None, None, :] + s[None, :, None] * dirs[:, None, :]
    inside = model.contains(pts.reshape(-1, p.size)).reshape(len(dirs), steps)
    changed = inside != start
    first = np.where(changed.any(axis=1), changed.argmax(axis=1), -1)
    out = np.full(len(dirs), np.inf)
    hit = np.flatnonzero(first >= 0)
    lo = np.where(first[hit] > 0, s[first[hit] - 1], 0.0)
    hi = s[first[hit]]
    active = hi - lo > 1e-7
    while active.any():  # every direction's bisection in one batch per step, each stopping on its own
        k = np.flatnonzero(active)
        mid = 0.5 * (lo[k] + hi[k])
        same = model.contains(p[None, :] + mid[:, None] * dirs[hit[k]]) == start
        lo[k[same]], hi[k[~same]] = mid[same], mid[~same]
        active[k] = hi[k] - lo[k] > 1e-7
    out[hit] = hi
    return out


def _reference(model, p, reach):
    """Distance from p to the membership boundary: dense directions, then a local refinement of the best."""
    dirs = _sphere(1500, p.size, 1) if p.size == 3 else np.column_stack(
        [np.cos(np.linspace(0, 2 * np.pi, 720, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 720, endpoint=False))])
    hits = _crossings(model, p, dirs, reach)
    best = np.argsort(hits)[:3]
    ref = hits[best[0]]
    for k in best:
        if not np.isfinite(hits[k]):
            continue
        local = dirs[k] + 0.06 * _sphere(300, p.size, 2 + int(k))
        local /= np.linalg.norm(local, axis=1)[:, None]
        ref = min(ref, np.min(_crossings(model, p, local, min(reach, 1.5 * hits[k]), steps=60)))
    return ref


@pytest.mark.parametrize("name, count", [("spatial8.yaml", 10), ("planar4.yaml", 10)])
def test_distance_bounds_the_truth_and_its_upper_bound_is_within_a_millimetre(name, count):
    robot = load_robot(CONFIG / name)
    model = build_feasible_model(robot, subdivisions=3)
    lo, hi = search_box(robot)
    pts = np.random.default_rng(4).uniform(lo, hi, size=(count, robot.dim))
    inside_lp = lp_feasible(robot, np.eye(3), pts)
    reach = float(np.max(hi - lo))
    for p, lp in zip(pts, inside_lp):
        res = feasible_distance(model, p)
        assert res.inside == lp and res.found
        ref = _reference(model, p, reach)  # an upper bound of the unsigned distance, from sampled directions
        assert res.distance <= res.distance_upper
        # within 1 mm, or 0.2 % far from the boundary: the local search can settle in a second local
        # minimum of the distance (spatial8, 1.22 m inside: 2 mm off; said in docs/notes/feasible.md)
        tol = max(1e-3, 2e-3 * ref)
        if res.inside:
            assert res.distance <= ref + 1e-6, (p, res, ref)       # never larger than the truth
            assert abs(res.distance_upper - ref) <= tol, (p, res, ref)
        else:
            assert abs(-res.distance - ref) <= tol, (p, res, ref)
        # `nearest` is a boundary point (the LP changes its answer across it), so |distance| outside and
        # distance_upper inside are at least the true distance: the signed distance is never overstated
        q = res.nearest
        step = 1e-5 * res.direction
        assert lp_feasible(robot, np.eye(3), np.array([q - step, q + step])).tolist() == [res.inside, not res.inside]


def test_empty_workspace_is_reported_not_zero():
    """A platform far too heavy for the cables: no feasible position, said so, never a made-up number."""
    import yaml

    from cdpr_workspace.core.robot import robot_from_dict

    data = yaml.safe_load((CONFIG / "spatial8.yaml").read_text())
    data["platform"] = {"mass": 1e5}
    model = build_feasible_model(robot_from_dict(data), subdivisions=1)
    assert not model.valid and "empty" in model.hull.message and model.hull.volume == 0.0
    res = feasible_distance(model, np.array([2.0, 1.5, 1.25]))
    assert not res.inside and not res.found and res.distance == -np.inf


def test_nearly_aligned_points_keep_the_coarse_rings():
    """Two of the bench's spatial8 points where the search ends with the normal within 1.4e-3 rad of its direction (so
    the ring search runs its coarse rings only, to COARSE_END): they find a boundary point as near as dense LP
    marching's (a search without those rings is 3.0 mm and 0.8 mm farther there, one that keeps only the first ring
    0.6 mm at the second), and the certified distance stays below it."""
    robot = load_robot(CONFIG / "spatial8.yaml")
    model = build_feasible_model(robot)
    lo, hi = search_box(robot)
    pts = np.array([[1.2829605910593158, 2.1109477849136358, 1.5701583425698782],
                    [2.500505567303711, 1.7675257993292022, 1.25]])
    assert lp_feasible(robot, np.eye(3), pts).all()
    for p in pts:
        res = feasible_distance(model, p)
        ref = _reference(model, p, float(np.max(hi - lo)))
        assert res.inside and res.found
        assert res.distance <= ref + 1e-6 and res.distance_upper <= ref + 1e-4, (p, res, ref)
        q, step = res.nearest, 1e-5 * res.direction
        assert lp_feasible(robot, np.eye(3), np.array([q - step, q + step])).tolist() == [True, False]


def test_a_found_root_closes_its_bracket_with_one_evaluation():
    """`closing_point` on linear levels with a known root: when the secant has the root (at an end whose level is
    exactly 0, or within the gap of an end), the next point lies just past it, so the bracket closes to the gap.
    (`illinois_point` in its place bisects: a `bounds` face exactly at the probe cost 20 evaluations.)"""
    from cdpr_workspace.core.feasible.illinois import closing_point

    gap = 5e-9
    # the level 1 - x / 0.9 (inside below its root 0.9): the probe at the root itself reads exactly 0
    x = closing_point(0.0, 1.0, 0.9, 0.0, gap)
    assert 0.9 - gap * 1.001 <= x < 0.9 and 1.0 - x / 0.9 > 0.0  # inside, within the gap of the root: closed
    # root at 0.3 + 1e-12, the low end at 0.3: the secant lands on the root; the point is kept past it
    root = 0.3 + 1e-12
    x = closing_point(0.3, root - 0.3, 0.8, root - 0.8, gap)
    assert root < x <= 0.3 + gap * 1.001
    # far from the ends the secant point itself (exact on a linear level)
    assert closing_point(0.0, 0.5, 1.0, -0.5, gap) == 0.5


def test_crossings_are_lp_boundary_points_within_the_root_tolerance():
    """`_crossing` along random directions from spatial8 points (and straight down to its floor, a `bounds` face hit
    exactly by the probe): the distance it returns has the LP's membership change within ROOT_TOL before it, against
    a bisection of the LP's answer."""
    from cdpr_workspace.core.feasible import distance as fd
    from cdpr_workspace.core.feasible.margin import new_scratch

    robot = load_robot(CONFIG / "spatial8.yaml")
    model = build_feasible_model(robot, subdivisions=2)
    t = model.tables
    rng = np.random.default_rng(7)
    pts = model.hull.center + rng.uniform(-0.6, 0.6, size=(4, 3))
    scratch = new_scratch(t)
    probe = np.empty(3)
    for p, start in zip(pts, lp_feasible(robot, np.eye(3), pts)):
        value = fd._level(t, p, 1.0, scratch)
        assert (value > 0.0) == start
        dirs = list(_sphere(3, 3, int(1e3 * p[0])))
        if start:
            dirs.append(np.array([0.0, 0.0, -1.0]))
        for e in dirs:
            floor = e[2] == -1.0
            s = fd._crossing(t, p, value, e, float(p[2]) if floor else 1e-3, 6.0, 1.0, scratch, probe)
            if floor and lp_feasible(robot, np.eye(3), p + (p[2] - 1e-6) * e)[0]:
                assert s == p[2]  # the floor, exactly
            if not np.isfinite(s):
                continue
            lo, hi = 0.0, s  # the LP's membership along e: bisected from the start to s (where it has changed)
            assert lp_feasible(robot, np.eye(3), p + (s + 1e-7) * e)[0] != start
            while hi - lo > 1e-8:
                mid = 0.5 * (lo + hi)
                if lp_feasible(robot, np.eye(3), p + mid * e)[0] == start:
                    lo = mid
                else:
                    hi = mid
            assert hi <= s + 1e-7 and s - hi <= fd.ROOT_TOL + 1e-7, (p, e, s, hi)


def test_the_margins_gradient_is_the_active_facets_and_edges_are_said():
    """facet_gradient against central differences of the brute-force margin (facet_slacks) where one facet side
    is the minimum by far (more than twice the gap); within half the gap of another it must say it is at an edge."""
    robot = load_robot(CONFIG / "spatial8.yaml")
    model = build_feasible_model(robot)
    t, hull = model.tables, model.hull
    rng = np.random.default_rng(5)
    scratch, grad, gap, h = new_scratch(t), np.zeros(3), 2.0, 1e-5
    smooth = edges = 0
    for v in hull.vertices[rng.integers(len(hull.vertices), size=60)]:
        p = hull.center + rng.uniform(0.3, 1.2) * (v - hull.center)
        slacks = facet_slacks(robot, np.eye(3), p)
        margin = tracked_margin(t, p, gap, scratch)
        assert margin == pytest.approx(slacks[0], abs=1e-9 * np.abs(slacks).max())  # the reference's own check
        ok = facet_gradient(t, p, margin, gap, scratch, grad)
        if slacks[1] - slacks[0] < 0.5 * gap:
            assert not ok
            edges += 1
        elif slacks[1] - slacks[0] > 2.0 * gap:
            fd = [(facet_slacks(robot, np.eye(3), p + h * e)[0] - facet_slacks(robot, np.eye(3), p - h * e)[0]) / (2 * h)
                  for e in np.eye(3)]
            assert ok
            assert np.linalg.norm(grad - fd) <= 1e-5 * np.linalg.norm(fd)
            smooth += 1
    assert smooth >= 20 and edges >= 1


def test_a_probe_asks_only_for_the_side_and_gets_the_level_where_it_crossed():
    """`margin.bounded_margin` against the brute-force facet slacks (facet_slacks) and bit for bit against the full
    margin: min(margin, cap) below the cap, and at or below the floor exactly when the margin is; `_other_side` has the
    sign of `_level` everywhere and its value where the level is on the other side from the query (spatial8, with
    points beyond its bounds)."""
    from cdpr_workspace.core.feasible import distance as fd
    from cdpr_workspace.core.feasible.margin import bounded_margin, capacity_margin

    robot = load_robot(CONFIG / "spatial8.yaml")
    model = build_feasible_model(robot, subdivisions=2)
    t, hull = model.tables, model.hull
    rng = np.random.default_rng(11)
    scratch = new_scratch(t)
    pts = [hull.center + rng.uniform(0.2, 1.4) * (v - hull.center) for v in hull.vertices[rng.integers(len(hull.vertices), size=60)]]
    pts += [hull.center + (1.0 + d) * (v - hull.center)  # near the boundary, both sides: margins of a few N
            for v, d in zip(hull.vertices[rng.integers(len(hull.vertices), size=40)], rng.uniform(-3e-3, 3e-3, 40))]
    pts += [np.array([2.0, 1.5, -0.2]), np.array([4.3, 1.5, 1.0])]  # below the floor, beyond a wall
    signs = set()
    for p in pts:
        ref = facet_slacks(robot, np.eye(3), p)[0]
        margin = capacity_margin(t, p, scratch)
        assert margin == pytest.approx(ref, abs=1e-9 * max(1.0, abs(ref)))
        for cap in (1e-150, 0.5 * abs(ref), 2.0 * abs(ref), np.inf):
            assert bounded_margin(t, p, cap, -np.inf, scratch) == min(margin, cap)
        for floor in (0.0, -0.5 * abs(ref)):
            low = bounded_margin(t, p, np.inf, floor, scratch)
            assert (low <= floor) == (margin <= floor) and (margin <= floor or low == margin)
        level = fd._level(t, p, 1000.0, scratch)
        for inside in (True, False):
            side = fd._other_side(t, p, 1000.0, inside, scratch)
            assert (side > 0.0) == (level > 0.0)
            if (level > 0.0) != inside:
                assert side == level
        signs.add((margin > 0.0, level > 0.0))
    assert signs == {(True, True), (False, False), (True, False)}  # both sides, and feasible beyond the bounds
