"""Phase 1 of a distance query: rays from the query point, each hit a boundary point.

Directions towards known boundary points (the hull centre and the nearest seed points)
come first, then a fixed scan; every cast only looks for a hit closer than the best so far,
so the best is an upper bound on the distance and most casts are cheap (see
`rays.first_crossing`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..ordering import insert_sorted
from ..rays import first_crossing, ray_coefficients

#: Scan hits up to this multiple of the best so far are kept as their surface's own seed.
SEED_SLACK = 1.25
#: Seed points nearest the query point whose directions join the scan.
NEAREST_SEEDS = 4


@njit(cache=True, nogil=True, inline="always")
def cast(caster, direction, inside, limit):
    """First boundary crossing (t, surface) before `limit` along one direction from the query point."""
    ray_coefficients(caster.columns, caster.tree, caster.degree_start, direction, caster.mono, caster.ray)
    return first_crossing(caster.ray, caster.surface_index, caster.side_sign, inside, caster.roots, caster.owner,
                          caster.values, limit)


@njit(cache=True, nogil=True)
def directions_to_nearest(points, u, count):
    """Unit directions from u to points[:, 0] (the centre) and to the `count` nearest of the
    other columns of points (dim x n), and the distance to the nearest of those (inf if none):
    they are boundary points, so that bounds the distance sought.  Squared distances first in
    one pass over contiguous rows, then a selection that rarely has to insert."""
    dim = u.shape[0]
    n = points.shape[1]
    if n == 0:
        return np.zeros((0, dim)), np.inf
    d2 = np.zeros(n)
    for j in range(dim):
        row = points[j]
        c = u[j]
        for i in range(n):
            d2[i] += (row[i] - c) ** 2
    k = min(count, n - 1)
    best_i = np.full(k, -1, dtype=np.int64)
    best_d = np.full(k, np.inf)
    for i in range(1, n if k > 0 else 1):
        if d2[i] < best_d[k - 1]:
            insert_sorted(best_d, best_i, k - 1, d2[i], i)
    out = np.zeros((k + 1, dim))
    rows = 0
    for c in range(k + 1):
        idx = 0 if c == 0 else best_i[c - 1]
        if idx < 0:
            continue
        norm = 0.0
        for j in range(dim):
            out[rows, j] = points[j, idx] - u[j]
            norm += out[rows, j] ** 2
        norm = math.sqrt(norm)
        if norm > 0.0:
            for j in range(dim):
                out[rows, j] /= norm
            rows += 1
    return out[:rows], (math.sqrt(best_d[0]) if k > 0 else np.inf)


@njit(cache=True, nogil=True, inline="always")
def _scan_set(caster, dirs, inside, bound, best, best_dir, own_t, own_dir, stats):
    """Cast `dirs`, each within SEED_SLACK x the best hit so far (or `bound`); updates the best
    (t, surface), returned, its direction and each surface's own best hit."""
    best_t, best_s = best
    for k in range(dirs.shape[0]):
        t, s = cast(caster, dirs[k], inside, SEED_SLACK * min(best_t, bound))
        stats[0] += 1
        if t < own_t[s]:
            own_t[s] = t
            own_dir[s] = dirs[k]
        if t < best_t:
            best_t = t
            best_s = s
            best_dir[:] = dirs[k]
    return best_t, best_s


@njit(cache=True, nogil=True)
def scan(caster, seeds, scan_dirs, u, inside, best_dir, own_t, own_dir, stats):
    """Best hit (t, surface) of the casts towards the centre and the nearest `seeds`, then
    of `scan_dirs`; its direction into best_dir, each surface's own best hit (up to SEED_SLACK
    x the best) into own_t, own_dir.  When every cast misses within the seeds' bound, the scan
    is cast again without a limit (the seeds can be farther than the boundary seen from u)."""
    extra, bound = directions_to_nearest(seeds, u, NEAREST_SEEDS)
    best = (np.inf, -1)
    best = _scan_set(caster, extra, inside, bound, best, best_dir, own_t, own_dir, stats)
    best = _scan_set(caster, scan_dirs, inside, bound, best, best_dir, own_t, own_dir, stats)
    if not math.isfinite(best[0]) and math.isfinite(bound):
        best = _scan_set(caster, scan_dirs, inside, np.inf, best, best_dir, own_t, own_dir, stats)
    return best
