"""Wrench-feasible workspace: membership against an LP, hull and volume against Monte Carlo, limit cases."""

import numpy as np
import pytest
import yaml
from feasible_references import lp_feasible, lp_force_margin
from volume_refs import not_star_robot

from cdpr_workspace.core.errors import RobotFileError
from cdpr_workspace.core.feasible.model import build_feasible_model, search_box
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import Feasibility, load_robot, make_robot, robot_from_dict
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import CONFIG


def _file(name):
    return yaml.safe_load((CONFIG / name).read_text())


def _ipanema_2r3t():
    data = _file("ipanema1.yaml")
    data.update(forces={"min": 5.0, "max": 500.0}, platform={"mass": 2.0, "center_of_mass": [-0.0625, 0.125, 0.0]})
    return robot_from_dict(data)


def _point_3t():
    data = _file("spatial8.yaml")
    data.pop("bounds")
    for cable in data["cables"]:
        cable["b"] = [0.0, 0.0, 0.0]
    data.update(motion_pattern="3T", platform={"mass": 5.0},
                wrench_set={"force": [[-20.0, 20.0], [-10.0, 10.0], [-5.0, 5.0]]})
    return robot_from_dict(data)


def _spatial_loaded():
    data = _file("spatial8.yaml")
    data.update(platform={"mass": 10.0, "center_of_mass": [0.02, -0.01, 0.03]},
                wrench_set={"force": [[-15.0, 15.0], [0.0, 0.0], [0.0, 0.0]], "moment": [[0, 0], [0, 0], [-2.0, 2.0]]})
    return robot_from_dict(data)


CASES = {
    "spatial8": lambda: (load_robot(CONFIG / "spatial8.yaml"), np.eye(3)),
    "spatial8_turned_loaded": lambda: (_spatial_loaded(), rpy_to_matrix(0.1, -0.05, 0.2)),
    "planar4": lambda: (load_robot(CONFIG / "planar4.yaml"), rpy_to_matrix(0.0, 0.0, 0.1)),
    "suspended8": lambda: (load_robot(CONFIG / "suspended8.yaml"), np.eye(3)),
    "ipanema1_2r3t": lambda: (_ipanema_2r3t(), rpy_to_matrix(0.05, 0.0, 0.0)),
    "point_3t_wrench_box": lambda: (_point_3t(), np.eye(3)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_membership_agrees_with_the_lp(case):
    robot, rotation = CASES[case]()
    model = build_feasible_model(robot, rotation, subdivisions=1)
    lo, hi = search_box(robot)
    pts = np.random.default_rng(7).uniform(lo, hi, size=(5000, robot.dim))
    ref = lp_feasible(robot, rotation, pts)
    mine = model.contains(pts)
    assert 0.05 < ref.mean() < 0.98, "the sample must hold both feasible and infeasible points"
    wrong = np.flatnonzero(mine != ref)
    for k in wrong:  # only within 1e-6 m of the boundary: some neighbour that close is classified otherwise
        near = pts[k] + 1e-6 * np.vstack([np.eye(robot.dim), -np.eye(robot.dim)])
        assert np.any(lp_feasible(robot, rotation, near) != ref[k]), f"{case}: {pts[k]} misclassified"
    assert len(wrong) <= 2


def test_margin_sign_follows_the_lp_force_margin():
    """The capacity margin (wrench space) and the LP's force margin have the same sign along a ray."""
    robot, rotation = CASES["spatial8_turned_loaded"]()
    model = build_feasible_model(robot, rotation, subdivisions=1)
    c = model.hull.center
    e = np.array([0.3, -0.8, 0.52]) / np.linalg.norm([0.3, -0.8, 0.52])
    s = np.linspace(0.0, 3.0, 61)
    pts = c + s[:, None] * e
    margins, _ = model.margins(pts)
    t = lp_force_margin(robot, rotation, pts)
    assert np.all(np.sign(margins[np.abs(t) > 1e-6]) == np.sign(t[np.abs(t) > 1e-6]))


def _dense_exit(model, center, direction, reach, count=20001):
    s = np.linspace(0.0, reach, count)
    inside = model.contains(center + s[:, None] * direction)
    first = int(np.argmax(~inside)) if not inside.all() else count
    return s[first - 1], s[1] - s[0]


@pytest.mark.parametrize("case", ["spatial8", "planar4", "ipanema1_2r3t", "point_3t_wrench_box"])
def test_hull_radii_are_the_first_exit(case):
    """Every hull radius is the first exit along its ray, against dense marching with the (LP-checked) test."""
    robot, rotation = CASES[case]()
    model = build_feasible_model(robot, rotation, subdivisions=2, planar_rays=72)
    hull = model.hull
    assert hull.center_inside and hull.bounded
    for k in range(0, len(hull.directions), 3):
        ref, step = _dense_exit(model, hull.center, hull.directions[k], 1.5 * hull.radii[k] + 1e-3)
        assert abs(hull.radii[k] - ref) <= step + 1e-6, (k, hull.radii[k], ref)


def test_hull_radii_stop_at_the_first_exit_where_rays_leave_and_come_back():
    """A workspace not star-shaped from the centre (forces 1 N to 1000 N, no load): every ray that comes back
    inside after its first exit stops at that exit, against dense marching with the (LP-checked) test."""
    base = not_star_robot()
    m = base.num_cables
    loads = Feasibility(np.full(m, 1.0), np.full(m, 1000.0), 0.0, np.zeros(3), np.array([0.0, 0.0, -9.81]),
                        np.zeros((3, 2)), np.zeros((3, 2)))
    robot = make_robot("not_star8_forces", base.anchors, base.platform, base.pattern, loads)
    model = build_feasible_model(robot, center=build_model(base).hull.center, subdivisions=2)
    hull = model.hull
    assert hull.center_inside
    comes_back = 0
    for k in range(len(hull.directions)):
        reach = 3.0 * hull.radii[k] + 1e-3
        ref, step = _dense_exit(model, hull.center, hull.directions[k], reach)
        assert abs(hull.radii[k] - ref) <= step + 1e-6, (k, hull.radii[k], ref)
        s = np.linspace(hull.radii[k], reach, 2001)
        comes_back += bool(model.contains(hull.center + s[:, None] * hull.directions[k]).any())
    assert comes_back >= 5, comes_back  # the case means something


#: Centres 3e-5 to 1e-4 m inside the boundary of the not-star-shaped robot (found in review): from them some
#: near-tangent rays run out of evaluations at level 5.
NEAR_BOUNDARY_CENTRES = ([2.362116603461046, 0.9344983261321139, 1.1710889575313375],
                         [1.8621510181201155, 1.054502966221942, 1.4476694917562545],
                         [1.6367517802059903, 0.7643137330625966, 1.5007062010808978])


def test_rays_out_of_evaluations_are_said_and_give_no_boundary_points():
    """A ray that runs out of evaluations reports a lower bound of its radius: flagged, said in the hull's
    message, and its vertex is not a seed of the distance search (which takes seeds as boundary points). Every
    seed is a membership change across its ray (checked at +-1e-6 m), and a flagged radius is at most the
    dense-marching exit."""
    base = not_star_robot()
    m = base.num_cables
    loads = Feasibility(np.full(m, 1.0), np.full(m, 1000.0), 0.0, np.zeros(3), np.array([0.0, 0.0, -9.81]),
                        np.zeros((3, 2)), np.zeros((3, 2)))
    robot = make_robot("not_star8_forces", base.anchors, base.platform, base.pattern, loads)
    flagged = 0
    for centre in NEAR_BOUNDARY_CENTRES:
        model = build_feasible_model(robot, center=centre, subdivisions=5)
        hull = model.hull
        assert hull.center_inside
        seeds = model.seed_points
        unit = (seeds - hull.center) / np.linalg.norm(seeds - hull.center, axis=1)[:, None]
        assert model.contains(seeds - 1e-6 * unit).all() and not model.contains(seeds + 1e-6 * unit).any()
        short = np.flatnonzero(model.exhausted)
        flagged += len(short)
        assert len(seeds) == len(hull.radii) - len(short)  # every ray bounded here: only those are left out
        if len(short):
            assert "ran out of evaluations" in hull.message
        for k in short:
            ref, step = _dense_exit(model, hull.center, hull.directions[k], 1.5 * hull.radii[k] + 1e-3)
            assert hull.radii[k] <= ref + step, (k, hull.radii[k], ref)
    assert flagged > 0  # the path is exercised


@pytest.mark.parametrize("case", ["spatial8", "planar4"])
def test_volume_matches_monte_carlo(case):
    """Star-shaped workspaces: the converged hull volume equals a Monte Carlo estimate within 0.5 %."""
    robot, rotation = CASES[case]()
    model = build_feasible_model(robot, rotation, subdivisions=4, planar_rays=720)
    lo, hi = search_box(robot)
    pts = np.random.default_rng(3).uniform(lo, hi, size=(400000, robot.dim))
    frac = model.contains(pts).mean()
    mc = frac * np.prod(hi - lo)
    sigma = np.prod(hi - lo) * np.sqrt(frac * (1 - frac) / len(pts))
    assert abs(model.hull.volume - mc) <= max(0.005 * mc, 3 * sigma), (model.hull.volume, mc)


def test_huge_force_ratio_without_load_is_the_closure_workspace():
    """f in [1, 1e6] N, no load: the wrench-feasible workspace tends to wrench closure (within 0.5 %, at the
    default level 4: the feasible hull's volume is the unrefined lambda^3 quadrature, 1.7 % off at level 3)."""
    data = _file("spatial8.yaml")
    data.pop("bounds")
    data.update(forces={"min": 1.0, "max": 1e6}, platform={"mass": 0.0})
    robot = robot_from_dict(data)
    closure = build_model(robot, subdivisions=4)
    feasible = build_feasible_model(robot, center=closure.hull.center, subdivisions=4)
    assert feasible.valid
    assert abs(feasible.hull.volume - closure.hull.volume) <= 0.005 * closure.hull.volume


def test_suspended_robot_hangs_with_its_weight_and_never_without_gravity():
    robot = load_robot(CONFIG / "suspended8.yaml")
    model = build_feasible_model(robot, subdivisions=2)
    assert model.valid and model.hull.volume > 1.0
    data = _file("suspended8.yaml")
    data["platform"] = {"mass": 0.0}
    weightless = robot_from_dict(data)
    lo, hi = search_box(weightless)
    pts = np.random.default_rng(5).uniform(lo, hi, size=(20000, 3))
    upward = np.all(weightless.anchors[None, :, 2] > pts[:, None, 2] + weightless.platform[None, :, 2], axis=1)
    assert upward.sum() > 1000
    free = build_feasible_model(weightless, subdivisions=1)
    assert not np.any(free.contains(pts[upward]))
    assert not np.any(lp_feasible(weightless, np.eye(3), pts[upward][:300]))


def _wirex_sufficient(robot, position):
    """WireX's closed-form force distribution: f = f_mid - pinv(A^T)(A^T f_mid + w), accepted inside the box."""
    from feasible_references import unit_structure

    a = unit_structure(robot, np.eye(3), position)
    feas = robot.feasibility
    f_mid = 0.5 * (feas.f_min + feas.f_max)
    f = f_mid - np.linalg.pinv(a) @ (a @ f_mid)
    return bool(np.all(f >= feas.f_min - 1e-12) and np.all(f <= feas.f_max + 1e-12))


def test_exact_workspace_contains_wirex_sufficient_region():
    robot = load_robot(CONFIG / "ipanema1_wirex8.yaml")
    model = build_feasible_model(robot, center=[0.0, 0.0, 1.0], subdivisions=3)
    pts = np.random.default_rng(11).uniform(robot.anchors.min(axis=0), robot.anchors.max(axis=0), size=(4000, 3))
    sufficient = np.array([_wirex_sufficient(robot, p) for p in pts])
    assert sufficient.sum() > 300
    assert np.all(model.contains(pts[sufficient]))
    assert model.hull.volume >= 5.7314


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(forces={"min": 10.0, "max": 10.0}), r"forces: minimum force 10 N >= maximum"),
    (lambda d: d.update(forces={"min": -1.0, "max": 10.0}), r"negative"),
    (lambda d: d.update(platform={"mass": -2.0}), r"platform.mass is -2 kg"),
    (lambda d: d.update(platform={"mass": float("nan")}), r"platform.mass must be a finite number"),
    (lambda d: d.update(bounds={"min": [0, 0, 3], "max": [4, 3, 2.5]}), r"bounds.*min\[2\].*inverted"),
    (lambda d: (d.pop("forces"), d.update(wrench_set={"force": [[-1, 1], [0, 0], [0, 0]]})),
     r"wrench_set.*needs cable force limits"),
    (lambda d: d.update(wrench_set={"force": [[1, -1], [0, 0], [0, 0]]}), r"wrench_set.force\[0\].*min > max"),
    (lambda d: d["cables"][0].update(f_min=20.0, f_max=5.0), r"cables\[0\]: minimum force 20 N >= maximum 5 N"),
    (lambda d: d.update(forces={"min": 1.0}), r"`forces` must be a mapping"),
])
def test_bad_force_fields_name_the_field(change, message):
    data = _file("spatial8.yaml")
    change(data)
    with pytest.raises(RobotFileError, match=message):
        robot_from_dict(data)


def test_planar_mass_needs_gravity_and_2r3t_load_must_stay_on_the_line():
    data = _file("planar4.yaml")
    data.pop("gravity")
    with pytest.raises(RobotFileError, match=r"planar robot.*give `gravity"):
        robot_from_dict(data)
    data = _file("ipanema1.yaml")
    data.update(forces={"min": 1.0, "max": 10.0}, platform={"mass": 1.0, "center_of_mass": [0.0, 0.0, 0.0]})
    with pytest.raises(RobotFileError, match=r"2R3T.*center_of_mass.*off the line"):
        robot_from_dict(data)


def test_feasible_needs_forces():
    from cdpr_workspace.core.workspaces import build_workspace_model

    robot = load_robot(CONFIG / "ipanema1.yaml")
    with pytest.raises(RobotFileError, match=r"no `forces`.*add `forces"):
        build_workspace_model("feasible", robot)
