"""The facet-following certified radius of the wrench-feasible set, against the LP: dense samples of each ball."""

import numpy as np
import pytest
from feasible_references import lp_force_margin
from test_feasible import CASES

from cdpr_workspace.core.feasible.certificate import certified_radius, new_certificate_scratch
from cdpr_workspace.core.feasible.margin import (
    UNIT_CURVATURE,
    ball_margin,
    ball_radius,
    new_scratch,
)
from cdpr_workspace.core.feasible.model import build_feasible_model, search_box
from cdpr_workspace.core.robot import load_robot

from references import CONFIG

#: Interior points per robot, and LP samples per ball (uniform in it, then on its sphere).
POINTS = 10
IN_BALL = 250
ON_SPHERE = 150


def _robot(case):
    if case in CASES:
        return CASES[case]()
    return load_robot(CONFIG / f"{case}.yaml"), np.eye(3)


def _interior(robot, rotation, count, seed):
    model = build_feasible_model(robot, rotation, subdivisions=1)
    lo, hi = search_box(robot)
    cand = np.random.default_rng(seed).uniform(lo, hi, size=(60 * count, robot.dim))
    return cand[model.contains(cand)][:count], model.tables


def _ball_samples(rng, p, r, dim):
    d = rng.normal(size=(IN_BALL + ON_SPHERE, dim))
    d /= np.linalg.norm(d, axis=1)[:, None]
    radii = np.concatenate([r * rng.uniform(size=IN_BALL) ** (1.0 / dim), np.full(ON_SPHERE, r)])
    return p + radii[:, None] * d, d


def _radii(t, points, remainder, fallback):
    scratch, cert = new_scratch(t), new_certificate_scratch(t)
    out = []
    for p in points:
        margin = ball_margin(t, p, scratch)
        old = ball_radius(t, scratch, margin) if fallback else 0.0
        out.append((certified_radius(t, p, margin, old, np.inf, remainder, cert), ball_radius(t, scratch, margin)))
    return np.array(out)


def _infeasible_samples(robot, rotation, points, radii, seed):
    """LP-infeasible samples of the balls that are not within 1e-6 m of the boundary (their point 1e-6 m nearer
    the centre is infeasible too)."""
    rng = np.random.default_rng(seed)
    samples, dirs = [], []
    for p, r in zip(points, radii):
        s, d = _ball_samples(rng, p, r, robot.dim)
        samples.append(s)
        dirs.append(d)
    samples, dirs = np.vstack(samples), np.vstack(dirs)
    bad = lp_force_margin(robot, rotation, samples) <= 0.0
    if not bad.any():
        return samples[:0]
    nearer = samples[bad] - 1e-6 * dirs[bad]
    return samples[bad][lp_force_margin(robot, rotation, nearer) <= 0.0]


@pytest.mark.parametrize("case", ["spatial8", "planar4", "suspended8", "ipanema1_wirex8", "spatial8_turned_loaded",
                                  "ipanema1_2r3t", "point_3t_wrench_box"])
def test_certified_balls_hold_only_feasible_points(case):
    """The facet bounds alone (no fallback): every LP sample of every ball is feasible, and the balls are not tiny."""
    robot, rotation = _robot(case)
    points, t = _interior(robot, rotation, POINTS, 3)
    radii = _radii(t, points, 1.0, fallback=False)[:, 0]
    assert len(points) == POINTS and np.all(radii > 0.0)
    bad = _infeasible_samples(robot, rotation, points, radii, 4)
    assert len(bad) == 0, bad[:3]


@pytest.mark.parametrize("case", ["spatial8", "planar4", "suspended8", "ipanema1_wirex8"])
def test_certified_balls_near_the_boundary_hold_only_feasible_points(case):
    """Where the certificate is tight (1e-4 to 1e-2 of a hull radius inside, certified close to the truth): every LP
    sample of every ball is feasible."""
    robot, rotation = _robot(case)
    model = build_feasible_model(robot, rotation, subdivisions=2)
    hull = model.hull
    pick = np.random.default_rng(7).choice(len(hull.radii), size=POINTS, replace=False)
    fractions = np.resize([0.99, 0.999, 0.9999], POINTS)
    points = hull.center + fractions[:, None] * (hull.vertices[pick] - hull.center)
    radii = _radii(model.tables, points, 1.0, fallback=True)[:, 0]
    assert np.all(radii > 0.0)
    bad = _infeasible_samples(robot, rotation, points, radii, 8)
    assert len(bad) == 0, bad[:3]


def test_dropping_the_remainder_lets_infeasible_points_in():
    """Mutation check: the first-order radius alone (remainder 0) overstates somewhere; the LP sees it."""
    robot, rotation = _robot("spatial8")
    points, t = _interior(robot, rotation, 40, 5)
    radii = _radii(t, points, 0.0, fallback=False)[:, 0]
    assert len(_infeasible_samples(robot, rotation, points, radii, 6)) > 0


def test_unit_vector_curvature_bound():
    """|u''| <= UNIT_CURVATURE / l^2 for the unit vector from p + s e to a fixed point, by central differences,
    and the bound is nearly attained."""
    rng = np.random.default_rng(8)
    worst = 0.0
    for _ in range(3000):
        v = rng.normal(size=3)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        h = 1e-4 * np.linalg.norm(v)
        u = [(v - s * e) / np.linalg.norm(v - s * e) for s in (-h, 0.0, h)]
        second = np.linalg.norm(u[0] - 2.0 * u[1] + u[2]) / h ** 2
        ratio = second * np.dot(v, v) / UNIT_CURVATURE
        assert ratio <= 1.0 + 1e-5
        worst = max(worst, ratio)
    assert worst > 0.95


@pytest.mark.parametrize("name", ["spatial8", "planar4"])
def test_near_the_boundary_the_published_distance_is_the_tight_one(name):
    """Points just inside the hull (0.99 of a vertex's radius, within TIGHT_WITHIN of the boundary): the published
    inside distance is never above the dense marching distance (`test_feasible_distance`) and, with the
    facet-following certificate, close to it (the ball alone gives 1.3 to 2.6 times less there)."""
    from test_feasible_distance import _reference

    from cdpr_workspace.core.feasible.distance import TIGHT_WITHIN, feasible_distance

    robot = load_robot(CONFIG / f"{name}.yaml")
    model = build_feasible_model(robot, subdivisions=2)
    hull = model.hull
    rng = np.random.default_rng(3)
    ratios = []
    for k in rng.choice(len(hull.radii), size=6, replace=False):
        direction = hull.vertices[k] - hull.center
        p = hull.center + 0.99 * direction
        res = feasible_distance(model, p)
        if not (res.inside and res.distance_upper <= TIGHT_WITHIN):
            continue
        ref = _reference(model, p, 2.0 * res.distance_upper)
        assert res.distance <= ref + 1e-6
        ratios.append(ref / res.distance)
    assert len(ratios) >= 3
    assert np.median(ratios) < 1.15, ratios
