"""The per-orientation model: one immutable object that a worker process can build and send back."""

import pickle

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot

from references import CONFIG


@pytest.mark.parametrize("name", ["spatial8.yaml", "planar4.yaml", "ipanema1.yaml"])
def test_a_model_pickles_with_its_lazy_volume(name):
    model = build_model(load_robot(CONFIG / name))
    copy = pickle.loads(pickle.dumps(model))  # before the volume was measured: the measurement travels
    assert np.array_equal(copy.hull.radii, model.hull.radii)
    assert copy.hull.volume == model.hull.volume and copy.hull.message == model.hull.message
    assert np.array_equal(copy.contains(model.hull.vertices[:50] * 0.999 + 0.001 * model.hull.center),
                          model.contains(model.hull.vertices[:50] * 0.999 + 0.001 * model.hull.center))


@pytest.mark.parametrize("name", ["ipanema1.yaml", "spatial8.yaml", "planar4.yaml"])
def test_centre_candidates_are_inside_and_clear_of_every_surface(name):
    """`clear_inside` (the centre search's test) against references written here: the surfaces evaluated
    from the basis exponents, each above CENTER_MARGIN times its largest coefficient, and the LP
    closure test (points within 1e-6 m of its boundary skipped)."""
    from cdpr_workspace.core.model import CENTER_MARGIN, clear_inside

    from references import closure_reference, near_reference_boundary, structure_matrix_metres

    robot = load_robot(CONFIG / name)
    model = build_model(robot)
    sf, basis = model.surfaces, model.polys.basis
    rng = np.random.default_rng(4)
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    pad = 0.25 * (hi - lo)  # beyond the anchors too: outside points on every robot
    pts = np.vstack([rng.uniform(lo - pad, hi + pad, size=(150, robot.dim)),  # and near the centre, mostly inside
                     model.hull.center + rng.normal(scale=0.05 * (hi - lo), size=(50, robot.dim)),
                     model.hull.vertices[:20]])  # on a surface: never clear
    scaled = np.ascontiguousarray(model.to_scaled(pts))
    ok = np.empty(len(pts), dtype=np.bool_)
    clear_inside(sf.coeffs, basis.tree, sf.index, sf.sign, model.polys.cs, scaled, ok)
    values = np.prod(scaled[:, None, :] ** basis.exponents[None, :, :robot.dim], axis=2) @ sf.coeffs.T
    margin = np.min(np.abs(values) / np.abs(sf.coeffs).max(axis=1), axis=1)
    rot = np.eye(3)
    checked = 0
    for p, got, clear in zip(pts, ok, margin):
        if abs(clear / CENTER_MARGIN - 1.0) < 1e-6:
            continue
        inside = closure_reference(structure_matrix_metres(robot, rot, p), robot.pattern.dof)
        if got != (inside and clear > CENTER_MARGIN):  # only where the reference itself is undecided
            assert near_reference_boundary(robot, rot, p, robot.pattern.dof, 1e-6), (p, got, inside, clear)
            continue
        checked += 1
    assert checked > 150 and 10 < ok.sum() < len(pts) - 10 and not ok[-20:].any()
