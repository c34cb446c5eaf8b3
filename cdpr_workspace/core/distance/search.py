"""Phase 3 of a distance query: a shrinking pattern search on the sphere of directions.

Used when no projected foot point was verified (edges and corners the projection missed).
Before the step is halved, the polls in between the last ones are tried: a kink between two
surfaces leaves only a narrow cone of descent, which a fixed set of polls can miss.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .cones import tangent_basis
from .scan import cast

#: First angular step (radians, about 3 degrees): the scan's hit is within a few of the minimum.
FIRST_STEP = 0.05
#: The search stops when the step is below this (radians): the distance is then flat to ~1e-14.
LAST_STEP = 1e-7
#: Polls around the current direction per step: a circle in space, both sides in the plane.
POLLS_SPATIAL = 16
POLLS_PLANAR = 2
#: Rays the search may cast at most (a bound on its cost; it usually stops far below).
POLL_BUDGET = 400
#: Offset (in poll spacings) of the in-between polls tried before the step is halved.
POLL_OFFSET = 0.5
#: A direction component above this is "along" that axis: the first tangent starts from another one.
ALONG_AXIS = 0.9


@njit(cache=True, nogil=True)
def pattern_search(caster, trial, inside, best, best_dir, stats):
    """Shrinking polls around best_dir (each into `trial`), each cast only looking for a closer
    hit; returns the best (t, surface) and leaves its direction in best_dir."""
    best_t, best_s = best
    dim = best_dir.shape[0]
    e1 = np.zeros(dim)
    e2 = np.zeros(dim)
    if dim == 3:
        e1[0 if abs(best_dir[0]) < ALONG_AXIS else 1] = 1.0  # any axis not along the direction
    tangent_basis(best_dir, e1, e2)
    step = FIRST_STEP
    nsteps = POLLS_SPATIAL if dim == 3 else POLLS_PLANAR
    budget = POLL_BUDGET
    offset = 0.0
    while step > LAST_STEP and budget > 0:
        improved = False
        for m in range(nsteps):
            ang = 2.0 * math.pi * (m + offset) / nsteps
            ca = math.cos(ang) * step
            sa = math.sin(ang) * step
            norm = 0.0
            for j in range(dim):
                trial[j] = best_dir[j] + ca * e1[j] + sa * e2[j]
                norm += trial[j] * trial[j]
            norm = math.sqrt(norm)
            for j in range(dim):
                trial[j] /= norm
            budget -= 1
            stats[3] += 1
            t, s = cast(caster, trial, inside, best_t)
            if t < best_t:
                best_t = t
                best_s = s
                best_dir[:] = trial
                tangent_basis(best_dir, e1, e2)  # re-orthonormalise around the new direction
                improved = True
                break
        if improved:
            continue
        if offset == 0.0 and dim == 3:
            offset = POLL_OFFSET
        else:
            offset = 0.0
            step *= 0.5
    return best_t, best_s
