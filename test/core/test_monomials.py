"""Monomial tables: powers and derivatives against direct formulas."""

import numpy as np
import pytest

from cdpr_workspace.core.monomials import (
    derivative_rows,
    derivative_tables,
    monomial_exponents,
    monomial_tree,
    monomial_values,
)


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
