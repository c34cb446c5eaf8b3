"""Monomial tables and the bounded ray crossing, against direct formulas."""

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.monomials import (derivative_rows, derivative_tables, monomial_exponents, monomial_tree,
                                      monomial_values)
from cdpr_workspace.core.rays import first_crossing, ray_coefficients, taylor_shift
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.sphere import octahedron_sphere

from references import CONFIG


@pytest.mark.parametrize("dim,degree", [(2, 2), (3, 3), (3, 1)])
def test_monomial_tree_gives_the_powers(dim, degree):
    exps = monomial_exponents(dim, degree)
    tree = monomial_tree(exps)
    rng = np.random.default_rng(3)
    for _ in range(20):
        u = rng.normal(size=dim)
        out = np.empty(len(exps))
        monomial_values(tree, u, out)
        direct = np.prod(u[None, :] ** exps[:, :dim], axis=1)
        assert np.allclose(out, direct, rtol=1e-13, atol=1e-15)


def test_derivative_tables_match_finite_differences():
    exps = monomial_exponents(3, 3)
    tree = monomial_tree(exps)
    index, factor = derivative_tables(exps)
    rng = np.random.default_rng(5)
    coeffs = rng.normal(size=(4, len(exps)))
    derived = np.empty((3, len(exps)))
    mono = np.empty(len(exps))

    def value(c, u):
        monomial_values(tree, u, mono)
        return float(c @ mono)

    for s in range(4):
        derivative_rows(coeffs, s, index, factor, derived)
        u = rng.normal(size=3)
        for j in range(3):
            h = np.zeros(3)
            h[j] = 1e-6
            fd = (value(coeffs[s], u + h) - value(coeffs[s], u - h)) / 2e-6
            assert value(derived[j], u) == pytest.approx(fd, rel=1e-6, abs=1e-8)


def test_bounded_crossing_equals_the_unbounded_one_below_the_limit():
    """Skipping minors with no root before 2 x limit never changes a crossing before the limit."""
    model = build_model(load_robot(CONFIG / "../test/data/robots/r7.yaml"), center=(2, 1.5, 1))
    basis = model.polys.basis
    coeffs, tree, degree_start = model.surfaces.coeffs, basis.tree, basis.degree_start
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
        taylor_shift(coeffs, basis.shift, np.ascontiguousarray(p), shifted)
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


@pytest.mark.parametrize("name", ["../test/data/robots/r7.yaml", "ipanema1.yaml", "spatial8.yaml", "planar4.yaml"])
def test_hull_radii_with_neighbour_limits_equal_unlimited_casts(name):
    """Looking first within 1.5 x the neighbours' radii is only a shortcut: same radii."""
    from cdpr_workspace.core.hull import cast_hull, hull_directions

    model = build_model(load_robot(CONFIG / name))
    directions, _, neighbours = hull_directions(model.dim, 4, 360)
    u0 = np.ascontiguousarray(model.to_scaled(model.hull.center))
    hinted = cast_hull(model.surfaces, model.polys.basis, u0, directions, neighbours)
    plain = cast_hull(model.surfaces, model.polys.basis, u0, directions, np.full_like(neighbours, -1))
    assert np.array_equal(hinted, plain)
    assert np.all(np.isfinite(plain)) and np.all(plain > 0)
