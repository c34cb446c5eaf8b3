"""Ray polynomials and the first boundary crossing along a ray."""

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.rays import first_crossing, ray_coefficients, real_roots, shifted_columns
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.sphere import octahedron_sphere

from references import CONFIG


def test_bounded_crossing_equals_the_unbounded_one_below_the_limit():
    """Skipping minors with no root before 2 x limit never changes a crossing before the limit."""
    model = build_model(load_robot(CONFIG / "../test/data/robots/r7.yaml"), center=(2, 1.5, 1))
    basis = model.polys.basis
    coeffs, tree, degree_start = model.surfaces.coeffs, basis.tree, basis.degree_start
    n = coeffs.shape[0]
    ray = np.empty((4, n))
    mono = np.empty(tree.shape[0])
    roots = np.empty(3 * n + 3)
    owner = np.empty(3 * n + 3, dtype=np.int64)
    values = np.empty(n)
    rng = np.random.default_rng(8)
    dirs = octahedron_sphere(2).directions
    compared = 0
    for _ in range(30):
        p = model.to_scaled(model.hull.center + rng.uniform(-1.5, 1.5, size=3))
        columns = shifted_columns(coeffs, basis.shift, np.ascontiguousarray(p))
        status = bool(model.contains(model.robot.frame_center + p * model.robot.frame_scale)[0])
        for d in dirs:
            ray_coefficients(columns, tree, degree_start, d, mono, ray)
            t_all, s_all = first_crossing(ray, model.surfaces.index, model.surfaces.sign, status, roots, owner, values, np.inf)
            for limit in (0.02, 0.1, 0.4):
                t, s = first_crossing(ray, model.surfaces.index, model.surfaces.sign, status, roots, owner, values, limit)
                if t_all < limit * (1 - 1e-9):
                    assert (t, s) == (t_all, s_all)
                    compared += 1
                elif t_all > limit * (1 + 1e-9):
                    assert t == np.inf and s == -1
    assert compared > 500


NEARLY_QUADRATIC = (-1.43352743e-01, 4.67570575e-01, -9.25732268e-04)  # a surface's ray polynomial seen in a hull
#: Once lost: just above DEGREE_DROP_TOL * max |c| the cubic formula alone loses the small root.
LOST = [1e-13, -1e-13, 6.30337197e-14]
LEADING = [s * 10.0 ** e for e in range(-15, -7) for s in (1.0, -1.0) if s * 10.0 ** e not in LOST]


def _bracketed_root(c0, c1, c2, c3):
    """The root near the quadratic part's small root, bracketed by a sign change (no root formula)."""
    f = np.polynomial.Polynomial([c0, c1, c2, c3])
    lo, hi = 0.2, 0.4
    assert np.sign(f(lo)) != np.sign(f(hi))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(f(mid)) == np.sign(f(lo)) else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("c3", LEADING + LOST)
def test_real_roots_keep_the_small_root_of_a_nearly_quadratic_cubic(c3):
    out = np.empty(3)
    n = real_roots(*NEARLY_QUADRATIC, c3, out)
    root = _bracketed_root(*NEARLY_QUADRATIC, c3)
    assert np.min(np.abs(out[:n] - root)) < 1e-9, (c3, out[:n], root)


def test_real_roots_find_every_real_root_of_random_cubics():
    """Against numpy's companion-matrix eigenvalues, on cubics built from known roots (one to three
    real ones, magnitudes over six decades, so that one root may dwarf the others)."""
    rng = np.random.default_rng(7)
    out = np.empty(3)
    for _ in range(3000):
        scale = 10.0 ** rng.uniform(-3, 3, size=3)
        roots = rng.choice([-1.0, 1.0], size=3) * scale
        if rng.uniform() < 0.3:  # a complex pair instead of two real roots
            re, im = roots[1], abs(roots[2])
            poly = np.polynomial.polynomial.polyfromroots([roots[0], complex(re, im), complex(re, -im)]).real
            real = roots[:1]
        else:
            poly = np.polynomial.polynomial.polyfromroots(roots)
            real = roots
        n = real_roots(*poly, out)
        found = np.sort(out[:n])
        for r in real:
            assert np.min(np.abs(found - r)) <= 1e-7 * (1.0 + abs(r)), (poly, real, found)


def test_status_cache_gives_the_closure_test_of_every_sign_pattern():
    """Many points with repeated sign patterns, exact zeros and more patterns than the cache holds:
    the cached status is always the closure test run afresh on the values."""
    from cdpr_workspace.core.closure import is_closure, side_tables
    from cdpr_workspace.core.rays import STATUS_CACHE_SLOTS, status_at, status_cache

    index, sign = side_tables(8, 6)
    rng = np.random.default_rng(5)
    cache = status_cache()
    values = np.empty(28)
    patterns = rng.choice([-1.0, 1.0], size=(40, 28))
    for trial in range(3 * STATUS_CACHE_SLOTS):
        ray = np.zeros((4, 28))
        ray[0] = patterns[trial % 40] * rng.uniform(0.5, 2.0, 28) if trial % 3 else rng.normal(size=28)
        if trial % 7 == 0:
            ray[0, rng.integers(28)] = 0.0  # on a surface: no sign pattern
        got = status_at(ray, 0.0, index, sign, values, cache)
        assert got == is_closure(ray[0].copy(), index, sign), trial
    assert np.sum(cache[0] >= 0) > 40  # random patterns filled it beyond the repeated ones


@pytest.mark.parametrize("name,few", [("../test/data/robots/r7.yaml", True), ("ipanema1.yaml", True),
                                      ("spatial8.yaml", False)])
def test_ray_coefficients_are_the_surfaces_along_the_ray(name, few):
    """Both ways of summing (a few surfaces one by one, many in vector loops: `FEW_SURFACES`) give the
    cubic in t whose values are the surfaces at u0 + t d, evaluated here from the basis exponents alone."""
    from cdpr_workspace.core.rays import FEW_SURFACES

    model = build_model(load_robot(CONFIG / name))
    basis, coeffs = model.polys.basis, model.surfaces.coeffs
    assert (coeffs.shape[0] <= FEW_SURFACES) == few
    ray = np.empty((4, coeffs.shape[0]))
    mono = np.empty(basis.tree.shape[0])
    rng = np.random.default_rng(11)
    ts = np.array([-0.7, 0.3, 0.9, 1.6])
    for _ in range(40):
        u0 = rng.uniform(-0.5, 0.5, size=3)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        ray_coefficients(shifted_columns(coeffs, basis.shift, u0), basis.tree, basis.degree_start, d, mono, ray)
        points = u0 + ts[:, None] * d
        direct = np.prod(points[:, None, :] ** basis.exponents[None, :, :], axis=2) @ coeffs.T  # (t, surface)
        along = np.vander(ts, 4, increasing=True) @ ray
        assert np.allclose(along, direct, rtol=1e-10, atol=1e-10 * np.abs(direct).max())
