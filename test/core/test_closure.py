"""The sign-based closure test agrees with an independent LP / nullspace test."""

import numpy as np
import pytest
from test_distance_certified import closure_batch

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import (
    BUNDLED,
    CONFIG,
    closure_reference,
    near_reference_boundary,
    structure_matrix_metres,
)

POINTS = 10_000
#: Of them, checked with the LP too (one solve each; the kernel-sign test covers all of them).
LP_POINTS = 1_500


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
    reference = closure_batch(robot, rot, points)  # kernel signs by SVD (redundancy 1 or 2)
    lp = np.array([closure_reference(structure_matrix_metres(robot, rot, p), n) for p in points[:LP_POINTS]])
    assert np.count_nonzero(lp != reference[:LP_POINTS]) <= 1  # two independent references agree
    disagree = np.nonzero(ours != reference)[0]
    assert len(disagree) <= POINTS // 1000, (name, disagree)
    for i in disagree:  # only where the reference itself changes its answer within a micrometre
        assert near_reference_boundary(robot, rot, points[i], n, 1e-6 * robot.frame_scale), (name, points[i], ours[i])
    # both classes occur, so the comparison means something
    assert 0.05 < reference.mean() < 0.95
