"""Whole-workspace measure (`volume_full`) against Monte Carlo with an LP-validated membership test."""

import pytest
from volume_refs import monte_carlo_volume, not_star_robot, visible_fraction

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix
from cdpr_workspace.core.volume_full import closure_box, full_volume, seen_volume

from references import CONFIG, ROOT

CASES = [("ipanema1.yaml", (0, 0, 0)), ("planar4.yaml", (0, 0, 0.1)), ("spatial8.yaml", (0.1, -0.05, 0.2)),
         ("suspended8.yaml", (0, 0, 0)), ("r7", (0, 0, 0))]


def _robot(name):
    return load_robot(ROOT / "test/data/robots/r7.yaml") if name == "r7" else load_robot(CONFIG / name)


@pytest.mark.parametrize("name, rpy", CASES)
def test_volume_full_matches_monte_carlo(name, rpy):
    model = build_model(_robot(name), rpy_to_matrix(*rpy))
    full = full_volume(model)
    mc, se = monte_carlo_volume(model)
    assert se < 0.0015 * mc
    assert abs(full.volume - mc) < 0.005 * mc, (name, full.volume, mc, se)
    assert full.converged and full.error < 0.005 * full.volume


def test_volume_full_of_a_workspace_not_star_shaped_from_its_centre():
    """The hull misses part of this workspace (checked with segments), the line measure does not."""
    model = build_model(not_star_robot())
    assert model.valid
    visible = visible_fraction(model, model.hull.center)
    assert visible < 0.9, visible  # genuinely not star-shaped from the centre
    full = full_volume(model)
    mc, se = monte_carlo_volume(model)
    assert se < 0.002 * mc
    assert abs(full.volume - mc) < 0.005 * mc, (full.volume, mc, se)
    assert model.hull.volume < 0.95 * full.volume  # the star-shaped part is smaller, and the fraction says so
    assert abs(model.hull.volume / full.volume - visible) < 0.03
    # the line measure of the hull's volume declines here: some closure interval is hidden from the centre
    seen = seen_volume(model.surfaces, model.polys.basis, closure_box(model.polys.cs), model.to_scaled(model.hull.center))
    assert not seen.all_seen
    assert "parallel lines" not in model.hull.message


def test_volume_full_is_zero_for_an_empty_workspace():
    robot = load_robot(ROOT / "test/data/robots/r7.yaml")
    model = build_model(robot, rpy_to_matrix(0.0, 0.0, 0.5))  # empty at this yaw (see test_hull)
    assert not model.valid
    assert full_volume(model).volume == 0.0


def test_too_few_lines_is_an_error():
    model = build_model(_robot("r7"))
    with pytest.raises(ValueError, match="at least 8 lines"):
        full_volume(model, 4)
