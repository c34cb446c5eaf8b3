"""Structure matrix minors: the shared-basis shortcut against one determinant per minor."""

import numpy as np
import pytest

from cdpr_workspace.core.structure import basis_minor_tables, minor_subsets, minors_via_basis


@pytest.mark.parametrize("n, m", [(2, 3), (3, 4), (3, 5), (5, 7), (6, 7), (6, 8)])
def test_shared_basis_minors_equal_one_lu_per_minor(n, m):
    rng = np.random.default_rng(n * 10 + m)
    subsets = minor_subsets(m, n)
    for trial in range(20):
        a = rng.normal(size=(n, m))
        if trial == 0:
            a[:, 1] = a[:, 0]  # singular basis block: must fall back, still right
        direct = np.array([np.linalg.det(a[:, list(s)]) for s in subsets])
        out = np.empty(len(subsets))
        minors_via_basis(a, *basis_minor_tables(m, n), subsets, np.empty((n, n)), np.empty((n, m - n)),
                         np.empty((n, n)), out)
        assert np.allclose(out, direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max())
