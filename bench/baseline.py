"""The per-point method the paper compares against, Numba-compiled for a fair race.

Each ray is searched by bisection on a Boolean wrench-closure test of the
directly computed structure matrix: the kernel vector of the 6 x 7 matrix
(SVD) must have entries of one strict sign.  Used only by the benchmark.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _closure_svd(anchors, rb, r):
    m = anchors.shape[0]
    mat = np.empty((6, m))
    for i in range(m):
        lx = anchors[i, 0] - r[0] - rb[i, 0]
        ly = anchors[i, 1] - r[1] - rb[i, 1]
        lz = anchors[i, 2] - r[2] - rb[i, 2]
        mat[0, i], mat[1, i], mat[2, i] = lx, ly, lz
        mat[3, i] = rb[i, 1] * lz - rb[i, 2] * ly
        mat[4, i] = rb[i, 2] * lx - rb[i, 0] * lz
        mat[5, i] = rb[i, 0] * ly - rb[i, 1] * lx
    u, s, vt = np.linalg.svd(mat)
    if s[5] <= 1e-12 * s[0]:
        return False
    k = vt[m - 1]
    pos = True
    neg = True
    for i in range(m):
        if k[i] <= 0.0:
            pos = False
        if k[i] >= 0.0:
            neg = False
    return pos or neg


@njit(cache=True)
def baseline_radii(anchors, rb, center, directions, step, eps, rmax):
    """March with `step` to the first non-closure point, then bisect to `eps` (metres)."""
    out = np.empty(directions.shape[0])
    r = np.empty(3)
    for k in range(directions.shape[0]):
        d = directions[k]
        lo = 0.0
        hi = step
        while hi < rmax:
            for j in range(3):
                r[j] = center[j] + hi * d[j]
            if not _closure_svd(anchors, rb, r):
                break
            lo = hi
            hi += step
        while hi - lo > eps:
            mid = 0.5 * (lo + hi)
            for j in range(3):
                r[j] = center[j] + mid * d[j]
            if _closure_svd(anchors, rb, r):
                lo = mid
            else:
                hi = mid
        out[k] = 0.5 * (lo + hi)
    return out
