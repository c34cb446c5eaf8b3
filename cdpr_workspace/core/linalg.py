"""Small dense linear algebra for kernels: one Gaussian elimination with partial pivoting.

Used for determinants (`structure.det_inplace`), the basis solve of `structure.minors_via_basis`
and the Gauss-Newton steps of the distance projections: all in place, allocation-free.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def swap_rows(a, i, k, start, stop):
    """Swap rows i and k of `a` over the columns start:stop (the row exchange of every pivoting here)."""
    for j in range(start, stop):
        t = a[i, j]
        a[i, j] = a[k, j]
        a[k, j] = t


@njit(cache=True, nogil=True)
def eliminate(a, n, rhs, nrhs):
    """Reduce a[:n, :n] to upper triangular form in place (partial pivoting), applying the same
    row operations to rhs[:n, :nrhs]; returns det(a[:n, :n]), or 0.0 at a zero pivot (then
    `a` and `rhs` are left partly reduced and must not be back-substituted)."""
    det = 1.0
    for k in range(n):
        p = k
        best = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > best:
                best = v
                p = i
        if best == 0.0:
            return 0.0
        if p != k:
            swap_rows(a, k, p, k, n)
            swap_rows(rhs, k, p, 0, nrhs)
            det = -det
        pivot = a[k, k]
        det *= pivot
        for i in range(k + 1, n):
            f = a[i, k] / pivot
            for j in range(k + 1, n):
                a[i, j] -= f * a[k, j]
            for j in range(nrhs):
                rhs[i, j] -= f * rhs[k, j]
    return det


@njit(cache=True, nogil=True)
def back_substitute(a, n, rhs, nrhs):
    """rhs[:n, :nrhs] <- a^-1 rhs for the upper triangular a[:n, :n] left by `eliminate`."""
    for j in range(nrhs):
        for i in range(n - 1, -1, -1):
            acc = rhs[i, j]
            for c in range(i + 1, n):
                acc -= a[i, c] * rhs[c, j]
            rhs[i, j] = acc / a[i, i]
