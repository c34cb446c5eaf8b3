"""The sign-based closure test agrees with an independent LP / nullspace test."""

import numpy as np
import pytest

from cdpr_workspace.core.distance import signed_distance
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import BUNDLED, CONFIG, closure_reference, structure_matrix_metres

POINTS = 10_000


@pytest.mark.parametrize("name", BUNDLED + ["../test/data/robots/r7.yaml"])
def test_closure_matches_lp(name):
    robot = load_robot(CONFIG / name)
    rot = rpy_to_matrix(0, 0, 0.05) if robot.pattern.planar else rpy_to_matrix(0.02, -0.01, 0.03)
    model = build_model(robot, rot, subdivisions=1, planar_rays=16)
    rng = np.random.default_rng(11)
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    points = rng.uniform(lo - 0.1, hi + 0.1, size=(POINTS, robot.dim))
    ours = model.contains(points)
    n = robot.pattern.dof
    reference = np.array([closure_reference(structure_matrix_metres(robot, rot, p), n) for p in points])
    disagree = np.nonzero(ours != reference)[0]
    for i in disagree:
        margin = abs(signed_distance(model, points[i]).distance)
        assert margin < 1e-6, (name, points[i], ours[i], reference[i], margin)
    # both classes occur, so the comparison means something
    assert 0.05 < reference.mean() < 0.95
