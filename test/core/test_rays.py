"""Ray polynomials and the first boundary crossing along a ray."""

import numpy as np

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.rays import first_crossing, ray_coefficients, taylor_shift
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.sphere import octahedron_sphere

from references import CONFIG


def test_bounded_crossing_equals_the_unbounded_one_below_the_limit():
    """Skipping minors with no root before 2 x limit never changes a crossing before the limit."""
    model = build_model(load_robot(CONFIG / "../test/data/robots/r7.yaml"), center=(2, 1.5, 1))
    coeffs, pa, pb, pg, pf, tree, degree_start = model.query_tables[:7]
    n = coeffs.shape[0]
    shifted = np.empty_like(coeffs)
    ray = np.empty((n, 4))
    mono = np.empty(tree.shape[0])
    roots = np.empty(3 * n + 3)
    owner = np.empty(3 * n + 3, dtype=np.int64)
    values = np.empty(n)
    rng = np.random.default_rng(8)
    dirs = octahedron_sphere(2).directions
    compared = 0
    for _ in range(30):
        p = model.to_scaled(model.hull.center + rng.uniform(-1.5, 1.5, size=3))
        taylor_shift(coeffs, pa, pb, pg, pf, np.ascontiguousarray(p), shifted)
        status = bool(model.contains(model.robot.frame_center + p * model.robot.frame_scale)[0])
        for d in dirs:
            ray_coefficients(shifted, tree, degree_start, d, mono, ray)
            t_all, s_all = first_crossing(ray, model.surfaces.index, model.surfaces.sign, status, roots, owner, values, np.inf)
            for limit in (0.02, 0.1, 0.4):
                t, s = first_crossing(ray, model.surfaces.index, model.surfaces.sign, status, roots, owner, values, limit)
                if t_all < limit * (1 - 1e-9):
                    assert (t, s) == (t_all, s_all)
                    compared += 1
                elif t_all > limit * (1 + 1e-9):
                    assert t == np.inf and s == -1
    assert compared > 500
