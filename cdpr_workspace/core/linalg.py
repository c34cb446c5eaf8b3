"""Small dense linear algebra for kernels: one Gaussian elimination with partial pivoting, and the
eigen-decomposition of small symmetric matrices.

The elimination serves the determinants (`structure.det_inplace`), the basis solve of
`structure.minors_via_basis` and the Gauss-Newton steps of the distance projections
(`structure._basis_solves` runs its very operations on the matrices of many points at once); the
eigen-decomposition the trust-region radius of the certified distance (`distance.certify`), where
LAPACK's `eigh` cost a workspace query and allocations per 3 x 3 matrix (1.7 us against 0.6 us).
The elimination works in place and allocates nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .ordering import insert_sorted

#: Jacobi sweeps stop when the off-diagonal part is below this fraction of the matrix (Frobenius norms).
JACOBI_TOL = 1e-18
JACOBI_SWEEPS = 60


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


@njit(cache=True, nogil=True)
def symmetric_eigen(a, lam, vec):
    """Eigenvalues of the small symmetric matrix `a` into lam (ascending) and unit eigenvectors into the
    columns of vec, by cyclic Jacobi rotations (accurate to rounding relative to the matrix's norm, which
    LAPACK's `eigh` also gives); `a` is overwritten (its diagonal ends as the eigenvalues)."""
    n = a.shape[0]
    rot = np.eye(n)  # the product of the rotations: eigenvectors in the order of a's diagonal
    for _ in range(JACOBI_SWEEPS):
        off = 0.0
        diag = 0.0
        for p in range(n):
            diag += a[p, p] * a[p, p]
            for q in range(p + 1, n):
                off += a[p, q] * a[p, q]
        if off <= JACOBI_TOL * JACOBI_TOL * (diag + 2.0 * off):
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                # the rotation by phi in the (p, q) plane with cot(2 phi) = theta zeroes a[p, q]; t = tan(phi)
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                if abs(theta) > 1e150:
                    t = 0.5 / theta
                else:
                    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    if theta < 0.0:
                        t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                a[p, p] -= t * apq
                a[q, q] += t * apq
                a[p, q] = 0.0
                a[q, p] = 0.0
                for r in range(n):
                    if r != p and r != q:
                        arp = a[r, p]
                        arq = a[r, q]
                        a[r, p] = a[p, r] = c * arp - s * arq
                        a[r, q] = a[q, r] = s * arp + c * arq
                for r in range(n):
                    vrp = rot[r, p]
                    vrq = rot[r, q]
                    rot[r, p] = c * vrp - s * vrq
                    rot[r, q] = s * vrp + c * vrq
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        insert_sorted(lam, order, i, a[i, i], i)
    for k in range(n):
        for r in range(n):
            vec[r, k] = rot[r, order[k]]
