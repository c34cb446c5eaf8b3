"""The whole wrench-feasible workspace (`volume_full` of the feasible kind) against Monte Carlo with the LP."""

import numpy as np
import pytest
import yaml
from feasible_references import (
    lp_feasible,
    monte_carlo_feasible_volume,
    validated_feasible_contains,
)
from volume_refs import closure_box_metres, not_star_robot

from cdpr_workspace.core.feasible.lines import line_box
from cdpr_workspace.core.feasible.model import build_feasible_model
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import Feasibility, load_robot, make_robot, robot_from_dict
from cdpr_workspace.core.rotation import rpy_to_matrix
from cdpr_workspace.core.volume_full import star_fraction
from cdpr_workspace.core.workspaces import full_volume_of

from references import CONFIG


def _file(name):
    return yaml.safe_load((CONFIG / name).read_text())


CASES = {  # every bundled robot with forces clips to its frame: `bounds` holds its workspace
    "spatial8": lambda: (load_robot(CONFIG / "spatial8.yaml"), np.eye(3)),
    "suspended8": lambda: (load_robot(CONFIG / "suspended8.yaml"), np.eye(3)),
    "planar4_turned": lambda: (load_robot(CONFIG / "planar4.yaml"), rpy_to_matrix(0.0, 0.0, 0.1)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_volume_full_matches_monte_carlo(case):
    robot, rotation = CASES[case]()
    model = build_feasible_model(robot, rotation, subdivisions=1, planar_rays=64)
    full = full_volume_of(model)
    mc, se = monte_carlo_feasible_volume(model, *robot.bounds)
    assert se < 0.001 * mc  # the check below means something
    assert abs(full.volume - mc) <= max(0.005 * mc, 3 * se), (case, full.volume, mc, se)
    assert full.converged and full.error < 0.005 * full.volume, full.message
    assert "certified feasible intervals" in full.message


def _not_star():
    """The 8-cable closure geometry that is not star-shaped from its closure centre, with forces 1 N to 1000 N
    and no load; the hull is cast from that centre."""
    base = not_star_robot()
    m = base.num_cables
    loads = Feasibility(np.full(m, 1.0), np.full(m, 1000.0), 0.0, np.zeros(3), np.array([0.0, 0.0, -9.81]),
                        np.zeros((3, 2)), np.zeros((3, 2)))
    robot = make_robot("not_star8_forces", base.anchors, base.platform, base.pattern, loads)
    return build_feasible_model(robot, center=build_model(base).hull.center)


def test_volume_full_of_a_workspace_not_star_shaped_from_its_centre():
    model = _not_star()
    assert model.valid
    lo, hi = closure_box_metres(model.robot, model.rotation)  # no load: the force rows must span positively
    full = full_volume_of(model)
    mc, se = monte_carlo_feasible_volume(model, lo, hi)
    assert se < 0.002 * mc
    assert abs(full.volume - mc) <= max(0.005 * mc, 3 * se), (full.volume, mc, se)
    assert full.converged, full.message
    # segments from the centre to random feasible points: a fifth of them leave the workspace on the way
    contains = validated_feasible_contains(model, np.random.default_rng(2), lo, hi)
    pts = np.random.default_rng(3).uniform(lo, hi, size=(60000, 3))
    pts = pts[contains(pts)][:2000]
    t = np.linspace(0.0, 1.0, 49)[1:-1, None, None]
    seg = (model.hull.center + t * (pts - model.hull.center)).reshape(-1, 3)
    visible = float(contains(seg).reshape(t.shape[0], -1).all(axis=0).mean())
    assert visible < 0.9, visible
    assert model.hull.volume < 0.9 * full.volume  # what the hull misses, the lines count
    assert abs(star_fraction(model.hull.volume, full) - visible) < 0.03


def test_an_empty_workspace_is_zero_and_says_so():
    data = _file("spatial8.yaml")
    data["platform"]["mass"] = 1e4  # 98 kN: more than the eight cables' 8 kN
    robot = robot_from_dict(data)
    model = build_feasible_model(robot, subdivisions=1)
    full = full_volume_of(model)
    assert full.volume == 0.0 and full.converged
    assert "empty" in full.message
    pts = np.random.default_rng(4).uniform(*robot.bounds, size=(300, 3))
    assert not lp_feasible(robot, np.eye(3), pts).any()


def test_nothing_is_feasible_beyond_the_box_of_the_lines():
    """The lines' box (the c_i's box on the sides the required forces close, else `bounds`): the LP finds no
    feasible point outside it, with a wrench box and a turned platform."""
    data = _file("spatial8.yaml")
    data.pop("bounds")
    data.update(platform={"mass": 10.0, "center_of_mass": [0.02, -0.01, 0.03]},
                wrench_set={"force": [[-15.0, 15.0], [-5.0, 20.0], [0.0, 0.0]]})
    robot = robot_from_dict(data)
    rotation = rpy_to_matrix(0.1, -0.05, 0.2)
    model = build_feasible_model(robot, rotation, subdivisions=1)
    lo, hi, sides = line_box(model)
    assert sides == ["z-"]  # the weight opens the bottom; the force boxes hold zero, which closes x and y
    c_lo, c_hi = closure_box_metres(robot, rotation)
    assert np.allclose(lo[:2], c_lo[:2]) and np.allclose(hi, c_hi)
    rng = np.random.default_rng(5)
    pts = rng.uniform(c_lo - 1.0, c_hi + 1.0, size=(4000, 3))
    outside = pts[np.any((pts[:, :2] < lo[:2]) | (pts[:, :2] > hi[:2]), axis=1) | (pts[:, 2] > hi[2])][:600]
    assert len(outside) > 300
    assert not lp_feasible(robot, rotation, outside).any()
    below = pts[(pts[:, 2] < c_lo[2]) & np.all((pts[:, :2] > lo[:2]) & (pts[:, :2] < hi[:2]), axis=1)][:300]
    assert lp_feasible(robot, rotation, below).any()  # and the open side is open: the platform hangs below


def test_a_side_nothing_bounds_is_reported_as_a_lower_bound():
    """planar4 without its frame and with 20 kg: it hangs below its anchors down to the hull's cap, so the
    measure stops there, and says so."""
    data = _file("planar4.yaml")
    data.pop("bounds")
    data["platform"]["mass"] = 20.0
    model = build_feasible_model(robot_from_dict(data), planar_rays=64)
    lo, hi, sides = line_box(model)
    assert sides == ["y-"]
    full = full_volume_of(model)
    assert not full.converged
    assert "bounded neither" in full.message and "a lower bound" in full.message
    deep = np.column_stack([np.linspace(1.0, 2.0, 50), np.full(50, lo[1] + 0.01)])
    assert lp_feasible(model.robot, model.rotation, deep).any()  # feasible at the cap indeed
