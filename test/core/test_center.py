"""Automatic hull centre: found wherever the workspace is (suspended, flat, thin), always inside."""

import numpy as np
import pytest

from cdpr_workspace.core.model import UNBOUNDED_RADIUS, build_model
from cdpr_workspace.core.robot import load_robot, make_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import BUNDLED, CONFIG, ROOT, closure_reference, structure_matrix_metres


def lp_inside(model, point) -> bool:
    return closure_reference(structure_matrix_metres(model.robot, model.rotation, np.asarray(point)),
                             model.robot.pattern.dof)


def flat_suspended():
    """The bundled suspended robot with every anchor within 1 cm of 5.5 m and the platform frame at its
    bottom face: its workspace is a slab below the anchor layer, out of the anchors' (flat) box."""
    robot = load_robot(CONFIG / "suspended8.yaml")
    top = robot.platform[:, 2] > 0
    anchors = robot.anchors.copy()
    anchors[:, 2] = np.where(top, 5.51, 5.49)
    platform = robot.platform.copy()
    platform[:, 2] = np.where(top, 1.0, 0.0)
    return make_robot("flat_suspended8", anchors, platform)


def test_suspended_centre_is_in_the_thin_slab():
    model = build_model(load_robot(CONFIG / "suspended8.yaml"))
    c = model.hull.center
    assert model.valid and 5.375 < c[2] < 5.625
    assert lp_inside(model, c)


def test_flat_anchor_layout_centre_is_found_below_the_anchors():
    model = build_model(flat_suspended())
    lo, hi = model.robot.anchors.min(axis=0), model.robot.anchors.max(axis=0)
    # the anchors' box, where the centre used to be sought, holds no closure position (LP)
    grid = np.stack(np.meshgrid(*[np.linspace(a, b, 7) for a, b in zip(lo, hi)], indexing="ij"), -1).reshape(-1, 3)
    assert not any(lp_inside(model, p) for p in grid[::7])
    assert model.valid, model.hull.message
    c = model.hull.center
    assert c[2] < lo[2] and lp_inside(model, c)


@pytest.mark.parametrize("name", BUNDLED + ["suspended8.yaml", "r7"])
@pytest.mark.parametrize("rpy", [(0, 0, 0), (0.05, -0.04, 0.08)])
def test_automatic_centre_is_inside(name, rpy):
    robot = load_robot(ROOT / "test/data/robots/r7.yaml") if name == "r7" else load_robot(CONFIG / name)
    if robot.pattern.planar:
        rpy = (0, 0, rpy[2])
    model = build_model(robot, rpy_to_matrix(*rpy))
    if not model.valid:
        assert "no wrench-closure position found" in model.hull.message
        return
    c = model.hull.center
    assert model.contains(c)[0] and lp_inside(model, c), (name, rpy, c)


def test_empty_workspace_message_says_where_it_looked():
    model = build_model(load_robot(ROOT / "test/data/robots/r7.yaml"), rpy_to_matrix(0.0, 0.0, 0.5))
    assert not model.valid
    msg = model.hull.message
    assert "lines parallel to every axis" in msg and "a_i - R b_i" in msg and " m " in msg


def test_long_finite_radii_are_not_capped():
    """A platform much larger than the anchor frame puts the workspace far beyond 10 scaled units."""
    r7 = load_robot(ROOT / "test/data/robots/r7.yaml")
    middle = r7.anchors.mean(axis=0)
    platform = -12.0 * (r7.anchors - middle) * np.array([1.0, 0.9, 1.1]) + 0.01 * np.arange(21).reshape(7, 3)
    model = build_model(make_robot("big_platform7", r7.anchors, platform))
    hull = model.hull
    assert model.valid and hull.bounded
    far = np.nonzero(hull.radii > 1.05 * UNBOUNDED_RADIUS * model.robot.frame_scale)[0]
    assert far.size > 0
    for k in far[:: max(1, far.size // 6)]:  # each long radius is a genuine exit (LP on both sides)
        d, r = hull.directions[k], hull.radii[k]
        assert lp_inside(model, hull.center + 0.999 * r * d)
        assert not lp_inside(model, hull.center + 1.001 * r * d)
