"""The closure workspace clipped to the robot's `bounds`: membership, distance bounds and volumes against
references written here (the scipy LP closure test of `references` and a box test of the bounds)."""

import numpy as np
import pytest
from scipy.stats import qmc
from volume_refs import closure_box_metres, validated_contains

from cdpr_workspace.core.clipped import ClippedModel
from cdpr_workspace.core.errors import CdprError
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix
from cdpr_workspace.core.workspaces import (
    build_workspace_model,
    full_volume_of,
    signed_distance_of,
)

from references import CONFIG, closure_reference, structure_matrix_metres

CLIPPED = ["planar4.yaml", "spatial8.yaml"]
_MODELS: dict = {}


def _model(name):
    if name not in _MODELS:
        robot = load_robot(CONFIG / name)
        rotation = np.eye(3) if robot.dim == 3 else rpy_to_matrix(0.0, 0.0, 0.05)
        _MODELS[name] = build_workspace_model("closure", robot, rotation)
    return _MODELS[name]


def _in_reference(model, p) -> bool:
    """Wrench closure by LP, and strictly inside the bounds."""
    lo, hi = model.robot.bounds
    if not (np.all(p > lo) and np.all(p < hi)):
        return False
    return closure_reference(structure_matrix_metres(model.robot, model.rotation, p), model.robot.pattern.dof)


def _sample_ball(rng, center, radius, count):
    d = rng.normal(size=(count, center.size))
    d /= np.linalg.norm(d, axis=1)[:, None]
    r = radius * np.concatenate([np.ones(count // 2), rng.uniform(0, 1, count - count // 2) ** (1 / center.size)])
    return center + r[:, None] * d


@pytest.mark.parametrize("name", CLIPPED)
def test_a_robot_with_bounds_gets_the_clipped_workspace(name):
    model = _model(name)
    assert isinstance(model, ClippedModel) and model.valid
    assert "clipped to the bounds" in model.hull.message
    lo, hi = model.robot.bounds
    assert np.all(model.hull.vertices >= lo - 1e-9) and np.all(model.hull.vertices <= hi + 1e-9)
    rng = np.random.default_rng(3)
    pts = rng.uniform(lo - 0.3, hi + 0.3, size=(300, model.dim))
    ours = model.contains(pts)
    ref = np.array([_in_reference(model, p) for p in pts])
    assert ref.any() and not ref.all()
    assert np.array_equal(ours, ref), pts[ours != ref].tolist()


@pytest.mark.parametrize("name", CLIPPED)
def test_clipped_distance_never_overstates_the_margin(name):
    """Inside: the certified ball holds no point outside W n B.  Outside: no point of W n B is nearer than the
    certified lower bound, and the reported nearest point has points of W n B right next to it."""
    model = _model(name)
    rng = np.random.default_rng(5)
    lo, hi = model.robot.bounds
    pts = np.vstack([rng.uniform(lo - 0.3, hi + 0.3, size=(24, model.dim)),
                     lo + rng.uniform(-0.05, 0.05, size=(8, model.dim)) * (hi - lo)])  # near a corner of the box
    for p in pts:
        r = signed_distance_of(model, p)
        assert r.found and r.distance <= r.distance_upper + 1e-9
        assert r.inside == _in_reference(model, p)
        if r.inside:
            assert r.distance > 0.0
            ball = _sample_ball(rng, p, r.distance * (1.0 - 1e-9), 30)
            assert all(_in_reference(model, q) for q in ball), (p.tolist(), r.distance)
            assert np.linalg.norm(r.nearest - p) == pytest.approx(r.distance_upper, abs=1e-9)
        else:
            certified = -r.distance_upper
            if certified > 0.0:
                ball = _sample_ball(rng, p, certified * (1.0 - 1e-9), 30)
                assert not any(_in_reference(model, q) for q in ball), (p.tolist(), certified)
            assert np.linalg.norm(r.nearest - p) == pytest.approx(-r.distance, abs=1e-9)
            near = _sample_ball(rng, r.nearest, 1e-5, 60)
            assert any(_in_reference(model, q) for q in near), (p.tolist(), r.nearest.tolist())


def _clipped_monte_carlo(model):
    """Measure of W n B: QMC over the c_i box clipped to the bounds, membership validated against the LP."""
    rng = np.random.default_rng(0)
    lo, hi = closure_box_metres(model.robot, model.rotation)
    contains = validated_contains(model.base, rng, lo, hi)
    blo, bhi = model.robot.bounds
    lo, hi = np.maximum(lo, blo), np.minimum(hi, bhi)
    fracs = []
    for r in range(8):
        pts = qmc.Sobol(model.dim, scramble=True, seed=20 + r).random(1 << 17) * (hi - lo) + lo
        fracs.append(np.mean(contains(pts) & np.all((pts > blo) & (pts < bhi), axis=1)))
    box = float(np.prod(hi - lo))
    return float(np.mean(fracs)) * box, float(np.std(fracs, ddof=1)) * box / np.sqrt(8)


@pytest.mark.parametrize("name", CLIPPED)
def test_clipped_volumes_match_monte_carlo(name):
    model = _model(name)
    mc, se = _clipped_monte_carlo(model)
    assert se < 0.001 * mc
    assert model.hull.volume_converged, model.hull.message
    assert abs(model.hull.volume - mc) < 0.005 * mc + 2 * se, (model.hull.volume, mc)
    full = full_volume_of(model)
    assert abs(full.volume - mc) < 0.005 * mc + 2 * se, (full.volume, mc)
    assert full.volume < full_volume_of(model.base).volume  # the box cuts some of W away on these robots


def test_a_centre_outside_the_bounds_is_an_error_naming_them():
    robot = load_robot(CONFIG / "spatial8.yaml")
    with pytest.raises(CdprError, match="outside the robot's bounds"):
        build_workspace_model("closure", robot, center=np.array([-0.1, 1.5, 1.0]))
