"""Property-based tests on the core with random geometries (hypothesis)."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cdpr_workspace.core.distance import signed_distance
from cdpr_workspace.core.errors import RobotFileError
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import make_robot, robot_from_dict
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import closure_reference, near_reference_boundary, structure_matrix_metres

# derandomized: the same examples on every machine and run, so a failure is reproducible and CI is not flaky
SETTINGS = settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
CORNERS = np.array([(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)],
                   float)


@st.composite
def spatial_robots(draw, max_aspect=8.0):
    """Eight-cable box robots with crossed cables, randomly sized and perturbed, and an orientation."""
    frame = np.array([draw(st.floats(1.0, 8.0)) for _ in range(3)])
    frame = np.minimum(frame, max_aspect * frame.min())
    plat = np.array([draw(st.floats(0.05, 0.4)) for _ in range(3)]) * frame.min() / 2
    noise = np.array(draw(st.lists(st.floats(-0.05, 0.05), min_size=48, max_size=48))).reshape(2, 8, 3)
    anchors = (CORNERS + noise[0]) * frame / 2
    platform = (CORNERS[[5, 4, 7, 6, 1, 0, 3, 2]] + noise[1]) * plat
    rpy = [draw(st.floats(-0.08, 0.08)) for _ in range(3)]
    return make_robot("random8", anchors, platform), rpy_to_matrix(*rpy)


@SETTINGS
@given(spatial_robots())
def test_hull_vertices_lie_on_the_closure_boundary(case):
    robot, rot = case
    model = build_model(robot, rot, subdivisions=2)
    assume(model.hull.center_inside and model.hull.bounded)
    hull = model.hull
    rng = np.random.default_rng(0)
    for k in rng.choice(len(hull.directions), size=12, replace=False):
        d, lam = hull.directions[k], hull.radii[k]
        v = hull.center + lam * d
        values = model.minor_values(v)[0]
        scale = np.abs(model.minor_values(hull.center)[0]).max()
        assert np.min(np.abs(values)) < 1e-7 * scale  # on the zero set of some minor
        eps = 1e-5 * robot.frame_scale
        assert closure_reference(structure_matrix_metres(robot, rot, v - eps * d), 6)
        assert not closure_reference(structure_matrix_metres(robot, rot, v + eps * d), 6)


@SETTINGS
@given(spatial_robots(), st.integers(0, 2 ** 31))
def test_distance_sign_agrees_with_independent_closure(case, seed):
    robot, rot = case
    model = build_model(robot, rot, subdivisions=1)
    rng = np.random.default_rng(seed)
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    for p in rng.uniform(lo, hi, size=(8, 3)):
        res = signed_distance(model, p)
        inside = closure_reference(structure_matrix_metres(robot, rot, p), 6)
        agree = (res.distance > 0) == inside == res.inside
        # a disagreement is allowed only where the reference itself changes its answer within a micrometre
        assert agree or near_reference_boundary(robot, rot, p, 6, 1e-6 * robot.frame_scale), (p, res, inside)


@SETTINGS
@given(spatial_robots(max_aspect=2.0), st.floats(0.1, 20.0), st.lists(st.floats(-100, 100), min_size=3, max_size=3),
       st.integers(0, 3))
def test_volume_invariant_under_rigid_motion_and_cubic_in_scale(case, scale, offset, quarter_turns):
    robot, rot = case
    model = build_model(robot, rot, subdivisions=3)
    assume(model.hull.center_inside and model.hull.bounded)
    c = model.hull.center
    # rigid motion of the whole robot by a symmetry of the ray set (quarter turns about z) and a shift
    q = rpy_to_matrix(0, 0, quarter_turns * math.pi / 2)
    moved = make_robot("moved", robot.anchors @ q.T + offset, robot.platform, robot.pattern)
    moved_model = build_model(moved, q @ rot, center=q @ c + offset, subdivisions=3)
    assert moved_model.hull.volume == pytest.approx(model.hull.volume, rel=1e-7)
    assert moved_model.hull.surface == pytest.approx(model.hull.surface, rel=1e-7)
    # any rotation: the same up to the ray discretisation.  Elongated workspaces are the worst
    # case: before the adaptive refinement a 5:1 one differed by 4 % at level 4 and 2.3 % at level 6,
    # an 8:1 one by 8.8 % at level 5 between two orientations of the ray set; so frames up to 2:1 here.
    q2 = rpy_to_matrix(0.3, -0.2, 0.7)
    turned = make_robot("turned", robot.anchors @ q2.T, robot.platform, robot.pattern)
    turned_model = build_model(turned, q2 @ rot, center=q2 @ c, subdivisions=5)
    assert turned_model.hull.volume == pytest.approx(build_model(robot, rot, center=c, subdivisions=5).hull.volume,
                                                     rel=0.05)
    scaled = robot.transformed(scale)
    scaled_model = build_model(scaled, rot, center=c * scale, subdivisions=3)
    assert scaled_model.hull.volume == pytest.approx(model.hull.volume * scale ** 3, rel=1e-7)


JUNK = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=5),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(
        st.sampled_from(["name", "cables", "a", "b", "motion_pattern", "x"]), children, max_size=4),
    max_leaves=20)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(JUNK)
def test_random_robot_descriptions_never_crash(data):
    try:
        robot = robot_from_dict(data)
    except RobotFileError as exc:
        assert str(exc)
    else:
        assert robot.num_cables >= robot.pattern.min_cables


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.fixed_dictionaries({"a": st.lists(st.floats(-3, 3), min_size=2, max_size=3),
                                       "b": st.lists(st.floats(-0.3, 0.3), min_size=2, max_size=3)}),
                min_size=0, max_size=9),
       st.sampled_from([None, "2T", "1R2T", "3T", "2R3T", "3R3T"]))
def test_random_cable_lists_are_valid_or_clearly_rejected(cables, pattern):
    data = {"name": "r", "cables": cables}
    if pattern:
        data["motion_pattern"] = pattern
    try:
        robot = robot_from_dict(data)
    except RobotFileError as exc:
        assert str(exc)
        return
    model = build_model(robot, subdivisions=1, planar_rays=16)
    assert np.isfinite(model.hull.volume) and model.hull.volume >= 0
