"""Monte Carlo references for the volume tests, built on an LP-validated membership test.

Monte Carlo needs about a million samples for 0.5 %, too many for the LP closure test.  So each
reference first checks the package's `contains` against `references.closure_reference` (scipy LP,
no polynomials) on random points of the same box, and only then counts a million samples with it.
The box is the bounding box of the points c_i = a_i - R b_i, computed here from the robot's
anchors and platform: wrench closure needs the force rows c_i - r to span positively, so every
closure position lies inside it.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

from cdpr_workspace.core.robot import make_robot

from references import closure_reference, structure_matrix_metres

VALIDATION_POINTS = 150
SAMPLES = 1 << 20
#: Independently scrambled Sobol sets: their spread is the estimate's standard error (randomised QMC).
REPLICATES = 8
SEGMENT_STEPS = 48


def closure_box_metres(robot, rotation) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of a_i - R b_i (metres), written independently of the package."""
    rot = np.asarray(rotation)[: robot.dim, : robot.dim]
    c = robot.anchors - robot.platform @ rot.T
    return c.min(axis=0), c.max(axis=0)


def validated_contains(model, rng, lo, hi):
    """The model's `contains`, after it agrees with the LP reference on random points of the box."""
    pts = rng.uniform(lo, hi, size=(VALIDATION_POINTS, model.dim))
    many = rng.uniform(lo, hi, size=(200 * VALIDATION_POINTS, model.dim))
    pts = np.vstack([pts, many[model.contains(many)][: VALIDATION_POINTS // 2]])  # and some it calls inside
    ours = model.contains(pts)
    ref = np.array([closure_reference(structure_matrix_metres(model.robot, model.rotation, p), model.robot.pattern.dof)
                    for p in pts])
    assert ref.any(), "no validation point inside: the box or the robot is wrong"
    assert np.array_equal(ours, ref), f"contains disagrees with the LP reference at {pts[ours != ref].tolist()}"
    return model.contains


def monte_carlo_volume(model, seed: int = 0) -> tuple[float, float]:
    """(measure, standard error) of the whole closure set: randomised quasi-Monte Carlo over the c_i box."""
    rng = np.random.default_rng(seed)
    lo, hi = closure_box_metres(model.robot, model.rotation)
    contains = validated_contains(model, rng, lo, hi)
    coarse = qmc.Sobol(model.dim, scramble=True, seed=seed + 1).random(1 << 16) * (hi - lo) + lo
    inside = coarse[contains(coarse)]
    if inside.shape[0] > 100:  # shrink the box to the workspace, with a margin of a tenth of the c_i box
        pad = 0.1 * (hi - lo)
        lo, hi = np.maximum(lo, inside.min(axis=0) - pad), np.minimum(hi, inside.max(axis=0) + pad)
    box = float(np.prod(hi - lo))
    fracs = [contains(qmc.Sobol(model.dim, scramble=True, seed=seed + 10 + r).random(SAMPLES // REPLICATES)
                      * (hi - lo) + lo).mean() for r in range(REPLICATES)]
    return float(np.mean(fracs)) * box, float(np.std(fracs, ddof=1)) * box / np.sqrt(REPLICATES)


def visible_fraction(model, center, seed: int = 1, count: int = 4000) -> float:
    """Share of random closure points whose segment to `center` stays in the workspace (1: star-shaped)."""
    rng = np.random.default_rng(seed)
    lo, hi = closure_box_metres(model.robot, model.rotation)
    contains = validated_contains(model, rng, lo, hi)
    pts = rng.uniform(lo, hi, size=(40 * count, model.dim))
    pts = pts[contains(pts)][:count]
    t = np.linspace(0.0, 1.0, SEGMENT_STEPS + 1)[1:-1, None, None]
    seg = (center + t * (pts - center)).reshape(-1, model.dim)
    return float(contains(seg).reshape(t.shape[0], -1).all(axis=0).mean())


#: An 8-cable robot (rounded from a random draw) whose workspace is not star-shaped from its centre.
NOT_STAR = np.array([
    [0.4, 0.81, 1.99, 0.03, -0.15, -0.18], [1.51, 2.57, 0.43, 0.22, -0.22, 0.11],
    [1.21, 0.35, 0.75, -0.1, 0.2, 0.2], [3.93, 0.7, 1.46, -0.14, 0.12, 0.29],
    [2.1, 1.08, 1.98, -0.04, -0.13, -0.18], [0.71, 0.09, 1.46, 0.07, 0.07, -0.04],
    [2.38, 0.48, 1.22, -0.11, -0.22, -0.18], [3.22, 0.23, 1.86, 0.24, 0.17, -0.0]])


def not_star_robot():
    return make_robot("not_star8", NOT_STAR[:, :3], NOT_STAR[:, 3:])
