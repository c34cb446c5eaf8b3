"""The kernels' small symmetric eigen-decomposition against LAPACK (numpy's eigh), the independent reference."""

import numpy as np
import pytest

from cdpr_workspace.core.linalg import symmetric_eigen


def _matrices(n, count, rng):
    """Random symmetric matrices of every scale, with the awkward cases: diagonal, repeated and nearly
    repeated eigenvalues, zero, and off-diagonals at the edge of underflow."""
    for k in range(count):
        b = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-8, 8)
        m = b + b.T
        kind = k % 6
        if kind == 1:
            m = np.diag(np.diag(m))
        elif kind == 2:
            q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            d = np.full(n, rng.normal())
            d[0] += 1e-12 * (k % 2)
            m = q @ np.diag(d) @ q.T
            m = 0.5 * (m + m.T)
        elif kind == 3:
            m = np.zeros((n, n))
        elif kind == 4:
            m[0, 1] = m[1, 0] = 1e-300
        yield m


@pytest.mark.parametrize("n", [2, 3])
def test_eigenpairs_agree_with_lapack(n):
    rng = np.random.default_rng(n)
    for m in _matrices(n, 3000, rng):
        lam, vec = np.empty(n), np.empty((n, n))
        symmetric_eigen(m.copy(), lam, vec)
        scale = max(float(np.abs(m).max()), 1e-300)
        assert np.all(np.diff(lam) >= 0.0)  # ascending, as eigh gives them
        assert np.abs(lam - np.linalg.eigvalsh(m)).max() <= 1e-14 * scale
        assert np.abs(m @ vec - vec * lam).max() <= 1e-14 * scale  # A v = lambda v, column by column
        assert np.abs(vec.T @ vec - np.eye(n)).max() <= 1e-14  # orthonormal
