"""Numerically hard cases: right, or flagged, never silently wrong."""

import numpy as np
import pytest

from cdpr_workspace.core.distance import signed_distance
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot, make_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import (
    CONFIG,
    closure_reference,
    grid,
    near_reference_boundary,
    structure_matrix_metres,
)

R7 = CONFIG / "../test/data/robots/r7.yaml"
#: Platform points almost on one line: 3R3T, but barely (rotation about the line is weak).
NEARLY_2R3T = ([(0, 0, 0), (4, 0, 0), (4, 3, 0), (0, 3, 0), (0, 0, 2), (4, 0, 2), (2, 3, 2)],
               [(-0.125, 0, 0), (-0.125, 0, 0), (0, 0.25, 1e-4), (0, 0.25, 0), (-0.125, 0, 0), (-0.125, 0, 1e-4),
                (0, 0.25, 0)])


def test_positions_at_anchors_and_zero_length_cables_are_not_inside():
    robot = load_robot(R7)
    model = build_model(robot)
    pinches = [a - b for a, b in zip(robot.anchors, robot.platform)]  # cable i has zero length there
    for p in list(robot.anchors) + pinches:
        res = signed_distance(model, p)
        assert not res.inside and res.distance <= 0 and np.isfinite(res.distance)
        assert not model.contains(p)[0]
        assert not closure_reference(structure_matrix_metres(robot, np.eye(3), p), 6)


def test_coincident_platform_points_are_handled():
    # IPAnema 1 has four cables on one platform point and three on another
    robot = load_robot(CONFIG / "ipanema1.yaml")
    model = build_model(robot)
    assert model.polys.structural_zero.sum() == 3  # minors of four cables through one point
    assert model.hull.volume > 7.0


@pytest.mark.parametrize("yaw, nonempty", [(0.02, True), (0.05, True), (0.08, False), (0.5, False)])
def test_shrinking_workspace_is_measured_then_reported_empty(yaw, nonempty):
    """R7's workspace shrinks as it turns: measured while the independent test finds closure points,
    reported empty (not a confident zero-volume hull) once it finds none on a grid."""
    robot = load_robot(R7)
    rot = rpy_to_matrix(0, 0, yaw)
    pts = grid(robot.anchors.min(axis=0), robot.anchors.max(axis=0), 16)
    found = sum(closure_reference(structure_matrix_metres(robot, rot, p), 6) for p in pts)
    assert (found > 0) == nonempty, found
    model = build_model(robot, rot)
    assert model.hull.center_inside == nonempty == model.valid
    if nonempty:
        assert 0 < model.hull.volume < build_model(robot).hull.volume
        assert closure_reference(structure_matrix_metres(robot, rot, model.hull.center), 6)
        # the star-shaped hull is part of the workspace: not larger than the grid's inside share, with margin
        box = float(np.prod(robot.anchors.max(axis=0) - robot.anchors.min(axis=0)))
        assert model.hull.volume < 1.5 * box * found / len(pts) + 0.05
    else:
        assert model.hull.volume == 0 and "empty" in model.hull.message


@pytest.mark.parametrize("scale", [0.01, 1000.0])
def test_tiny_and_huge_robots_scale_exactly(scale):
    robot = load_robot(CONFIG / "spatial8.yaml")
    base = build_model(robot).hull
    big = build_model(robot.transformed(scale)).hull
    assert big.volume == pytest.approx(base.volume * scale ** 3, rel=1e-9)
    p = base.center + 0.3
    scaled = signed_distance(build_model(robot.transformed(scale)), p * scale)
    ref = signed_distance(build_model(robot), p)
    # the verified boundary point scales exactly; the certified bound stops within an absolute
    # tolerance (metres) of it, so it scales only up to that: a bound, and near the unscaled one
    assert scaled.distance_upper == pytest.approx(ref.distance_upper * scale, rel=1e-7)
    assert 0.9 * ref.distance * scale <= scaled.distance <= scaled.distance_upper


def test_near_degenerate_geometry_still_matches_the_reference():
    anchors, platform = NEARLY_2R3T
    robot = make_robot("nearly_2r3t", anchors, platform)
    assert robot.pattern.value == "3R3T"
    model = build_model(robot)
    rng = np.random.default_rng(1)
    pts = rng.uniform([0, 0, 0], [4, 3, 2], size=(300, 3))
    ours = model.contains(pts)
    ref = np.array([closure_reference(structure_matrix_metres(robot, np.eye(3), p), 6) for p in pts])
    assert not ref.any()  # the reference finds no closure pose at all here: the package must claim none either
    disagree = np.nonzero(ours != ref)[0]
    for i in disagree:  # only where the reference itself changes its answer within a micrometre
        assert near_reference_boundary(robot, np.eye(3), pts[i], 6, 1e-6), (pts[i], ours[i], ref[i])


def test_near_degenerate_geometry_claims_no_workspace_the_reference_lacks():
    anchors, platform = NEARLY_2R3T
    robot = make_robot("nearly_2r3t", anchors, platform)
    model = build_model(robot)
    rng = np.random.default_rng(4)
    near_centre = model.hull.center + 0.05 * rng.normal(size=(200, 3))
    found = sum(closure_reference(structure_matrix_metres(robot, np.eye(3), p), 6) for p in near_centre)
    if model.valid:  # a claimed workspace must be one the reference sees around the centre
        assert closure_reference(structure_matrix_metres(robot, np.eye(3), model.hull.center), 6)
        assert found > 0 and model.hull.bounded
