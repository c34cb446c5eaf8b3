"""Distinct boundary surfaces: the grouping and the closure test over them."""

import numpy as np
import pytest

from cdpr_workspace.core.closure import closure_of_values, side_tables
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.polynomials import evaluate_polynomials
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import CONFIG


@pytest.mark.parametrize("name,count", [("ipanema1.yaml", 9), ("spatial8.yaml", 28), ("planar4.yaml", 4)])
def test_surfaces_group_proportional_minors_and_keep_the_closure(name, count):
    robot = load_robot(CONFIG / name)
    rot = np.eye(3) if robot.dim == 2 else rpy_to_matrix(0.05, -0.03, 0.1)
    model = build_model(robot, rotation=rot)
    sf = model.surfaces
    assert sf.count == count
    coeffs = model.polys.coeffs
    for s, k in enumerate(sf.of_minor):
        if k < 0:
            assert not np.any(coeffs[s])
        else:  # each minor is its surface times a constant
            ratio = coeffs[s] @ sf.coeffs[k] / (sf.coeffs[k] @ sf.coeffs[k])
            assert np.allclose(coeffs[s], ratio * sf.coeffs[k], rtol=1e-9, atol=1e-12 * np.abs(coeffs[s]).max())
    # the closure over surfaces equals the closure over every minor
    rng = np.random.default_rng(9)
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    pts = rng.uniform(lo, hi, size=(5000, robot.dim))
    minor_index, sign = side_tables(robot.num_cables, robot.pattern.dof)
    full = np.empty(len(pts), dtype=np.bool_)
    closure_of_values(model.minor_values(pts), minor_index, sign, full)
    assert full.any() and not full.all()
    via_surfaces = np.empty(len(pts), dtype=np.bool_)
    values = np.empty((len(pts), sf.count))
    evaluate_polynomials(sf.coeffs, model.polys.basis.tree, np.ascontiguousarray(model.to_scaled(pts)), values)
    closure_of_values(values, sf.index, sf.sign, via_surfaces)
    assert np.array_equal(full, via_surfaces)
