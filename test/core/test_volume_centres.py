"""The hull volume from three interior centres per robot against randomised QMC of the whole workspace.

Each centre is checked to see the whole workspace (segments to random closure points stay inside,
with the LP-validated membership test of `volume_refs`), so the star-shaped part the hull measures
is the whole set whose Monte Carlo volume is the reference.
"""

import numpy as np
import pytest
from volume_refs import monte_carlo_volume, visible_fraction

from cdpr_workspace.core.model import build_model, hull_at
from cdpr_workspace.core.robot import load_robot, make_robot

from references import CONFIG, ROOT, closure_reference, structure_matrix_metres

TOLERANCE = 0.005


def elongated_robot():
    """The r7 benchmark robot stretched six times along x: a workspace about 23 m x 2.7 m x 1 m."""
    r7 = load_robot(ROOT / "test/data/robots/r7.yaml")
    return make_robot("long7", r7.anchors * np.array([6.0, 1.0, 1.0]), r7.platform)


ROBOTS = {
    "ipanema1": (lambda: load_robot(CONFIG / "ipanema1.yaml"), [(1.2, 1.0, 0.6), (2.2, 2.0, 1.2)]),
    "planar4": (lambda: load_robot(CONFIG / "planar4.yaml"), [(0.9, 1.3), (2.6, 0.5)]),
    "spatial8": (lambda: load_robot(CONFIG / "spatial8.yaml"), [(1.0, 0.8, 0.5), (3.0, 2.2, 1.6)]),
    "r7": (lambda: load_robot(ROOT / "test/data/robots/r7.yaml"), [(2.0, 1.5, 1.0), (2.7, 1.2, 0.3)]),
    "elongated": (elongated_robot, [(8.0, 1.0, 0.6), (16.0, 1.0, 0.6)]),
}
_CACHE: dict = {}


def _reference(name):
    if name not in _CACHE:
        model = build_model(ROBOTS[name][0]())
        _CACHE[name] = (model, *monte_carlo_volume(model))
    return _CACHE[name]


@pytest.mark.parametrize("name, which", [(n, k) for n in ROBOTS for k in range(3)])
def test_volume_from_three_centres(name, which):
    model, mc, se = _reference(name)
    assert se < 0.001 * mc
    center = model.hull.center if which == 0 else np.array(ROBOTS[name][1][which - 1])
    dof = model.robot.pattern.dof
    assert closure_reference(structure_matrix_metres(model.robot, model.rotation, center), dof)
    assert visible_fraction(model, center, count=1500) == 1.0  # the hull's star-shaped part is the whole set
    hull = model.hull if which == 0 else hull_at(model, center)
    assert hull.volume_converged, hull.message
    assert abs(hull.volume - mc) < TOLERANCE * mc + 2 * se, (name, center.tolist(), hull.volume, mc, se)


SLAB_CENTRES = [None, (2.4, -2.6, 5.51), (-3.0, 1.0, 5.45)]


@pytest.mark.parametrize("which", range(3))
def test_thin_slab_volume_converges_from_three_centres(which):
    """Suspended robot (slab 0.25 m thick, 14 m wide): its rim lies within a degree of the horizon seen from
    inside, where the cones cannot converge at the default level; the exact closure intervals along parallel
    lines, every one seen from the centre, give the volume instead, and the message says how it was made."""
    if "suspended" not in _CACHE:
        model = build_model(load_robot(CONFIG / "suspended8.yaml"))
        _CACHE["suspended"] = (model, *monte_carlo_volume(model))
    model, mc, se = _CACHE["suspended"]
    center = model.hull.center if SLAB_CENTRES[which] is None else np.array(SLAB_CENTRES[which])
    assert visible_fraction(model, center, count=1500) == 1.0
    hull = model.hull if which == 0 else hull_at(model, center)
    assert hull.volume_converged, hull.message
    assert "parallel lines, every interval seen from the centre" in hull.message
    assert abs(hull.volume - mc) < TOLERANCE * mc + 2 * se, (center.tolist(), hull.volume, mc, se)
