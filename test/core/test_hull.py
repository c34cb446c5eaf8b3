"""Hull volume against an independent Monte Carlo estimate of the star-shaped region."""

import numpy as np
import pytest

from cdpr_workspace.core.hull import cast_hull, hull_directions
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import CONFIG

CASES = {
    "ipanema1.yaml": [(0, 0, 0), (0.05, 0.0, 0.0), (0.1, -0.05, 0.2)],
    "spatial8.yaml": [(0, 0, 0), (0.1, -0.05, 0.2), (0.0, 0.05, -0.1)],
    "planar4.yaml": [(0, 0, 0), (0, 0, 0.1), (0, 0, -0.25)],
    "../test/data/robots/r7.yaml": [(0, 0, 0), (0.0, 0.0, 0.01), (0.005, 0.0, 0.0)],
}
SAMPLES = 1_000_000
SEGMENT_STEPS = 24


def star_shaped_monte_carlo(model, rng):
    """Fraction of a box whose points see the centre along a segment inside the workspace."""
    hull = model.hull
    lo = hull.vertices.min(axis=0)
    hi = hull.vertices.max(axis=0)
    pad = 0.06 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    box = float(np.prod(hi - lo))
    pts = rng.uniform(lo, hi, size=(SAMPLES, model.dim))
    inside = model.contains(pts)
    cand = pts[inside]
    for f in np.linspace(0.0, 1.0, SEGMENT_STEPS + 1)[1:-1]:  # each step tests only the points still seeing it
        cand = cand[model.contains(hull.center + f * (cand - hull.center))]
    frac = cand.shape[0] / SAMPLES
    se = box * np.sqrt(frac * (1 - frac) / SAMPLES)
    return box * frac, se


@pytest.mark.parametrize("name, rpy", [(n, r) for n, rs in CASES.items() for r in rs])
def test_volume_matches_monte_carlo(name, rpy):
    robot = load_robot(CONFIG / name)
    model = build_model(robot, rpy_to_matrix(*rpy))
    assert model.hull.center_inside and model.hull.volume > 0
    mc, se = star_shaped_monte_carlo(model, np.random.default_rng(5))
    assert se < 0.002 * mc
    assert abs(model.hull.volume - mc) < 0.005 * mc, (name, rpy, model.hull.volume, mc, se)
    # the inscribed polyhedron underestimates
    assert model.hull.volume_polyhedron < model.hull.volume + 1e-9


def test_r7_matches_wirex_polyhedron():
    """Our inscribed polyhedron equals WireX's for the same rays (issue 5 figures)."""
    robot = load_robot(CONFIG / "../test/data/robots/r7.yaml")
    for level, wirex in ((3, 6.0659), (4, 6.3277), (5, 6.3850)):
        hull = build_model(robot, center=(2, 1.5, 1), subdivisions=level).hull
        assert abs(hull.volume_polyhedron - wirex) < 5e-4, (level, hull.volume_polyhedron)


def test_outside_centre_and_empty_workspace_are_reported():
    robot = load_robot(CONFIG / "../test/data/robots/r7.yaml")
    hull = build_model(robot, center=(10.0, 10.0, 10.0)).hull
    assert not hull.center_inside and hull.volume == 0 and "outside" in hull.message
    hull = build_model(robot, rpy_to_matrix(0.0, 0.0, 0.5)).hull
    assert not hull.center_inside and "empty" in hull.message


@pytest.mark.parametrize("name", ["../test/data/robots/r7.yaml", "ipanema1.yaml", "spatial8.yaml", "planar4.yaml"])
def test_hull_radii_with_neighbour_limits_equal_unlimited_casts(name):
    """Looking first within 1.5 x the neighbours' radii is only a shortcut: same radii."""
    model = build_model(load_robot(CONFIG / name))
    directions, _, neighbours = hull_directions(model.dim, 4, 360)
    u0 = np.ascontiguousarray(model.to_scaled(model.hull.center))
    hinted = cast_hull(model.surfaces, model.polys.basis, u0, directions, neighbours)
    plain = cast_hull(model.surfaces, model.polys.basis, u0, directions, np.full_like(neighbours, -1))
    assert np.array_equal(hinted, plain)
    assert np.all(np.isfinite(plain)) and np.all(plain > 0)
