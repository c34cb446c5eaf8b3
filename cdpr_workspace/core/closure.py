"""Wrench-closure test from the signs of the maximal minors, for any redundancy.

The m columns of the (projected) structure matrix positively span R^n iff the
matrix has rank n and, for every (n-1)-subset J of columns that spans a
hyperplane, the remaining columns lie on both open sides of it.  The side of
column k is the sign of det(A_J, a_k), which is +-(the minor of the sorted
subset J + {k}).  So the test is a sign test on the boundary polynomials
themselves; for m = n + 1 it reduces to the paper's "all N_i of equal sign".
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
from numba import njit


@functools.lru_cache(maxsize=None)
def side_tables(num_cables: int, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """For each (n-1)-subset J and each k not in J: the minor index and sign of det(A_J, a_k).

    Returns (minor_index, sign), both of shape (C(m, n-1), m - n + 1).
    """
    subsets = list(itertools.combinations(range(num_cables), dof))
    index = {s: i for i, s in enumerate(subsets)}
    rows_idx, rows_sign = [], []
    for J in itertools.combinations(range(num_cables), dof - 1):
        idx, sgn = [], []
        for k in range(num_cables):
            if k in J:
                continue
            position = sum(1 for j in J if j < k)
            idx.append(index[tuple(sorted(J + (k,)))])
            sgn.append(1.0 if (dof - 1 - position) % 2 == 0 else -1.0)
        rows_idx.append(idx)
        rows_sign.append(sgn)
    minor_index = np.array(rows_idx, dtype=np.int64)
    sign = np.array(rows_sign, dtype=np.float64)
    minor_index.setflags(write=False)
    sign.setflags(write=False)
    return minor_index, sign


@njit(cache=True, nogil=True)
def row_sides(values, index, sign, j):
    """(some term of row j is positive, some is negative), the terms being sign[j, c] * values[index[j, c]]: the
    sign pattern of a row of minors (`is_closure`) or of a subset's Cramer values (`distance.cells`)."""
    pos = False
    neg = False
    for c in range(index.shape[1]):
        v = sign[j, c] * values[index[j, c]]
        if v > 0.0:
            pos = True
        elif v < 0.0:
            neg = True
    return pos, neg


@njit(cache=True, nogil=True)
def is_closure(values, minor_index, sign):
    """Wrench closure from the minor values at one pose (exact zeros count as 'on the plane')."""
    nonzero = False
    for s in range(values.shape[0]):
        if values[s] != 0.0:
            nonzero = True
            break
    if not nonzero:
        return False
    for j in range(minor_index.shape[0]):
        pos, neg = row_sides(values, minor_index, sign, j)
        if pos != neg:  # all columns on one closed side of a spanned hyperplane
            return False
    return True


@njit(cache=True, nogil=True)
def closure_of_values(values, minor_index, sign, out):
    """Closure for many poses: values (npts x nminors) -> out (npts,) bool."""
    for p in range(values.shape[0]):
        out[p] = is_closure(values[p], minor_index, sign)


#: A cable shorter than this (scaled units) exerts no force: such a pose is on the
#: boundary, not inside, whatever the (then rounding-level) minor signs say.
PINCH_TOL = 1e-9


@njit(cache=True, nogil=True)
def min_cable_length(cs, u):
    """Shortest cable (scaled units) at scaled position u: min |cs_i - u|."""
    best = np.inf
    for i in range(cs.shape[0]):
        d2 = 0.0
        for j in range(u.shape[0]):
            d2 += (cs[i, j] - u[j]) ** 2
        best = min(best, d2)
    return math.sqrt(best)


@njit(cache=True, nogil=True)
def clear_slack(cs, points, out):
    """out[p] = False where a cable has (near) zero length at scaled point p."""
    for p in range(points.shape[0]):
        if out[p] and min_cable_length(cs, points[p]) <= PINCH_TOL:
            out[p] = False
