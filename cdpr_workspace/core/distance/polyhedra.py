"""Certified distance from the origin to a polyhedron {w : N w <= b}, for the certificate outside.

Where every factor that a flip set reverses is a plane, the points with that flip set lie in a
polyhedron: the flipped planes' half-spaces beyond them and the other planes' on the point's
side.  The bound from single planes and pairs of them stops short where three or more planes
(or a kept one) shape that cell (measured on IPAnema 1, whose surfaces are all products of
planes: 10.5 mm short at p99 outside, up to 20 mm).

The bound is weak duality: for any lam >= 0 and every w of the polyhedron,
    -b . lam <= -(N^T lam) . w <= |N^T lam| |w|,
so |w| >= -b . lam / |N^T lam| (no point at all when N^T lam = 0 and -b . lam > 0).  It holds
for whatever lam the solver returns; the solver only makes it tight.  The multipliers come from
the least-distance problem solved as a non-negative least-squares problem (Lawson and Hanson,
Solving Least Squares Problems, ch. 23): min |E u - f| over u >= 0, E = [-N^T; -b^T] (rows
normalised), f = (0, ..., 0, 1); at its solution lam = u gives the exact distance, and E u the
direction of the nearest point.  The offsets are relaxed by SLACK before, so a cell thinner than
the rounding of the coefficients is not called empty.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..linalg import back_substitute, eliminate

#: Each offset b_i is relaxed by this times (|b_i| + |N_i|) (scaled units) before the bound.
SLACK = 1e-12
#: Relative rounding allowance of the dot products of the weak-duality bound, per term.
DOT_ROUNDING = 4.0 * 2.0 ** -52
#: Outer steps of the non-negative least squares, per constraint (it needs at most one per
#: constraint that enters in exact arithmetic; stopping early leaves a safe, looser bound).
NNLS_STEPS = 3


@njit(cache=True, nogil=True)
def _passive_solve(e, k, passive, z, gram, rhs):
    """z[passive] <- least squares of e[:, passive] z = f (f the last unit vector), z 0 elsewhere;
    False when those columns are dependent."""
    rows = e.shape[0]
    p = 0
    for j in range(k):
        if passive[j]:
            p += 1
    if p > rows:
        return False
    p = 0
    for j in range(k):
        if passive[j]:
            q = 0
            for i in range(k):
                if passive[i]:
                    acc = 0.0
                    for r in range(rows):
                        acc += e[r, j] * e[r, i]
                    gram[p, q] = acc
                    q += 1
            rhs[p, 0] = e[rows - 1, j]
            p += 1
    if eliminate(gram, p, rhs, 1) == 0.0:
        return False
    back_substitute(gram, p, rhs, 1)
    p = 0
    for j in range(k):
        if passive[j]:
            z[j] = rhs[p, 0]
            p += 1
        else:
            z[j] = 0.0
    return True


@njit(cache=True, nogil=True)
def _nnls(e, k, u):
    """u[:k] >= 0 near the minimiser of |e[:, :k] u - f| (Lawson-Hanson active set)."""
    rows = e.shape[0]
    u[:k] = 0.0
    passive = np.zeros(k, dtype=np.bool_)
    z = np.empty(k)
    gram = np.empty((rows, rows))
    rhs = np.empty((rows, 1))
    resid = np.zeros(rows)
    for _ in range(NNLS_STEPS * k):
        for r in range(rows):
            acc = -1.0 if r == rows - 1 else 0.0
            for j in range(k):
                acc += e[r, j] * u[j]
            resid[r] = -acc  # f - e u
        enter = -1
        top = 1e-14
        for j in range(k):
            if not passive[j]:
                w = 0.0
                for r in range(rows):
                    w += e[r, j] * resid[r]
                if w > top:
                    top = w
                    enter = j
        if enter < 0:
            return  # optimal: no constraint would lower the residual
        passive[enter] = True
        first = True
        while True:
            if not _passive_solve(e, k, passive, z, gram, rhs) or (first and z[enter] <= 0.0):
                return  # degenerate or rounding-bound: keep the last u (its bound stays valid)
            first = False
            step = 1.0
            leave = -1
            for j in range(k):
                if passive[j] and z[j] <= 0.0 and u[j] - z[j] > 0.0 and u[j] / (u[j] - z[j]) < step:
                    step = u[j] / (u[j] - z[j])
                    leave = j
            if leave < 0:
                for j in range(k):
                    u[j] = z[j]
                break
            # back towards z until the first passive u reaches 0; it (and any other at 0) leaves
            for j in range(k):
                if passive[j]:
                    u[j] += step * (z[j] - u[j])
            u[leave] = 0.0
            for j in range(k):
                if passive[j] and u[j] <= 0.0 or j == leave:
                    u[j] = 0.0
                    passive[j] = False


@njit(cache=True, nogil=True)
def polyhedron_distance(normals, offsets, k, toward):
    """A certified lower bound on the distance from the origin to {w : normals[i] . w <= offsets[i],
    i < k} (0 when the origin may be in it; huge when the polyhedron is certainly empty), and
    `toward` = the unit direction of its nearest point (zero when none), -N^T lam normalised: every
    point w of the polyhedron has toward . w >= the bound (a separating plane, up to rounding).
    The normals must be nonzero."""
    dim = normals.shape[1]
    e = np.empty((dim + 1, k))
    relaxed = np.empty(k)
    scale = np.empty(k)
    for i in range(k):
        size = 0.0
        for j in range(dim):
            size += normals[i, j] * normals[i, j]
        size = math.sqrt(size)  # nonzero: the caller's planes
        relaxed[i] = offsets[i] + SLACK * (abs(offsets[i]) + size)
        scale[i] = 1.0 / size
        for j in range(dim):
            e[j, i] = -normals[i, j] * scale[i]
        e[dim, i] = -relaxed[i] * scale[i]
    u = np.empty(k)
    _nnls(e, k, u)
    toward[:] = 0.0
    num = 0.0
    num_err = 0.0
    den_err = 0.0
    for i in range(k):
        lam = u[i] * scale[i]  # any lam >= 0 will do: these are near-optimal
        num -= relaxed[i] * lam
        num_err += abs(relaxed[i]) * lam
        for j in range(dim):
            toward[j] += normals[i, j] * lam
            den_err += abs(normals[i, j]) * lam
    num -= DOT_ROUNDING * (k + 1) * num_err
    if not num > 0.0:
        toward[:] = 0.0
        return 0.0
    size = 0.0
    for j in range(dim):
        size += toward[j] * toward[j]
    size = math.sqrt(size)
    den = size + DOT_ROUNDING * (k + 1) * den_err  # at least the exact |N^T lam|
    if den == 0.0:
        return np.inf  # every multiplier zero but the bound positive: cannot happen, kept safe
    if size > 0.0:
        for j in range(dim):
            toward[j] = -toward[j] / size  # the nearest point lies along -N^T lam
    return num / den
