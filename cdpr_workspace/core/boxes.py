"""The `bounds` box of a robot file (floor, walls, ceiling): where a ray leaves it, how far a point is from it.

Both kinds of workspace clip to the box; the wrench-feasible kernels and the clipped closure
workspace (`clipped`) use these, with -inf / inf bounds where a robot has no box.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def box_exit(lower, upper, origin, e):
    """Distance along unit e from origin (inside) to the faces of the box [lower, upper] (inf without one)."""
    best = np.inf
    for j in range(origin.shape[0]):
        if e[j] > 0.0:
            best = min(best, (upper[j] - origin[j]) / e[j])
        elif e[j] < 0.0:
            best = min(best, (lower[j] - origin[j]) / e[j])
    return best


@njit(cache=True, nogil=True)
def box_margin(lower, upper, p):
    """Signed distance from p to the nearest face of the box: > 0 inside (inf without a box)."""
    best = np.inf
    for j in range(p.shape[0]):
        best = min(best, p[j] - lower[j], upper[j] - p[j])
    return best


@njit(cache=True, nogil=True)
def box_exits(lower, upper, origin, directions, out):
    """`box_exit` along every row of directions, into out."""
    for k in range(directions.shape[0]):
        out[k] = box_exit(lower, upper, origin, directions[k])


def in_box(points: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Rows of points strictly inside box = [lower, upper]."""
    pts = np.atleast_2d(points)
    return np.all((pts > box[0]) & (pts < box[1]), axis=1)


def exits_from(center: np.ndarray, directions: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Distance from `center` (inside the box) along each unit direction (rows) to the box's faces."""
    out = np.empty(directions.shape[0])
    # fresh (writable) arrays: one kernel signature, compiled by the warm-up, whatever the callers hold
    box_exits(np.array(box[0], dtype=float), np.array(box[1], dtype=float), np.array(center, dtype=float),
              np.array(directions, dtype=float), out)
    return out


def box_distance(position: np.ndarray, box: np.ndarray) -> tuple[float, np.ndarray]:
    """(signed distance to the box's boundary, > 0 inside; the nearest boundary point)."""
    lower, upper = box
    if np.all(position > lower) and np.all(position < upper):
        gaps = np.concatenate([position - lower, upper - position])
        k = int(np.argmin(gaps))
        nearest = position.copy()
        nearest[k % position.size] = (lower if k < position.size else upper)[k % position.size]
        return float(gaps[k]), nearest
    nearest = np.clip(position, lower, upper)
    return -float(np.linalg.norm(position - nearest)), nearest
