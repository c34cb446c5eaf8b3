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


def test_vanishing_minors_have_no_surface_and_sign_zero():
    """of_minor is -1 exactly for the minors that vanish identically; their closure entries carry sign 0
    (and a valid index), every other entry refers to its minor's surface."""
    robot = load_robot(CONFIG / "ipanema1.yaml")  # 4 cables through one platform point: 3 zero minors
    model = build_model(robot)
    sf, polys = model.surfaces, model.polys
    zero = ~np.any(polys.coeffs, axis=1)
    assert zero.sum() == 3 and np.array_equal(sf.of_minor < 0, zero)
    minor_index, _ = side_tables(robot.num_cables, robot.pattern.dof)
    assert np.all((sf.index >= 0) & (sf.index < sf.count))
    assert np.all(sf.sign[zero[minor_index]] == 0)
    live = ~zero[minor_index]
    assert np.array_equal(sf.index[live], sf.of_minor[minor_index][live]) and np.all(sf.sign[live] != 0)


def test_all_vanishing_minors_keep_minus_one():
    """Every minor zero (a degenerate orientation): one placeholder surface, of_minor still -1 throughout."""
    from cdpr_workspace.core.surfaces import distinct_surfaces

    minor_index, sign = side_tables(5, 3)
    sf = distinct_surfaces(np.zeros((10, 20)), minor_index, sign)
    assert sf.count == 1 and not np.any(sf.coeffs)
    assert np.all(sf.of_minor == -1) and np.all(sf.index == 0) and np.all(sf.sign == 0)
    out = np.empty(3, dtype=np.bool_)
    closure_of_values(np.zeros((3, 1)), sf.index, sf.sign, out)
    assert not out.any()  # no point is wrench-closure
