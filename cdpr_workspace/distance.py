"""Signed translational distance from a position to the workspace boundary.

The distance is measured to the true closure boundary (the zero sets of the
boundary polynomials where the closure status changes), not to the
triangulated hull, and from the query point itself, so points the
star-shaped hull cannot see are handled too:

1. cast rays from the query point p in a fixed set of directions (closed-form
   roots, first change of the closure status) -- every hit is a boundary
   point, so the smallest hit is an upper bound of the distance;
2. refine the best hits: foot-point iteration onto the polynomial surface
   that produced the hit, then a ray cast towards the foot point (which
   keeps the result a verified boundary point);
3. polish the direction with a shrinking pattern search on the sphere, which
   also finds minima on edges and corners where two surfaces meet.

Positive inside, negative outside.  All in scaled units inside the kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .closure import PINCH_TOL, is_closure, min_cable_length
from .rays import first_crossing, ray_coefficients, taylor_shift
from .sphere import circle_directions, octahedron_sphere

#: Octahedron level of the first ray scan (66 directions).
SCAN_LEVEL = 1
#: Rays of the first scan for planar robots.
SCAN_RAYS_PLANAR = 36
#: Surfaces nearest the best hit tried as faces, edges and corners.
CANDIDATE_SURFACES = 5
#: After a verified face foot point, other faces are projected onto only when their
#: first-order distance is below this multiple of the best distance so far.
FACE_SKIP_FACTOR = 1.5
#: Hull vertices nearest the query point whose directions join the scan.
NEAREST_HULL_VERTICES = 8


@dataclass(frozen=True)
class DistanceResult:
    """Signed distance (m), inside flag, nearest boundary point (m) and unit direction to it."""

    distance: float
    inside: bool
    nearest: np.ndarray
    direction: np.ndarray
    found: bool  # False when no boundary was reached in any direction (empty or unbounded workspace)


@njit(cache=True)
def _cast(shifted, exps, tdeg, direction, minor_index, sign, status0, ray, mono, roots, owner, values):
    ray_coefficients(shifted, exps, tdeg, direction, mono, ray)
    return first_crossing(ray, minor_index, sign, status0, roots, owner, values)


@njit(cache=True)
def _gradient_value(shifted, exps, w, s, grad):
    """Value and gradient of shifted polynomial s at offset w (from the query point)."""
    dim = w.shape[0]
    value = 0.0
    for j in range(dim):
        grad[j] = 0.0
    for k in range(exps.shape[0]):
        c = shifted[s, k]
        if c == 0.0:
            continue
        term = 1.0
        for j in range(dim):
            for _ in range(exps[k, j]):
                term *= w[j]
        value += c * term
        for j in range(dim):
            e = exps[k, j]
            if e == 0:
                continue
            d = c * e
            for i in range(dim):
                p = exps[k, i] - (1 if i == j else 0)
                for _ in range(p):
                    d *= w[i]
            grad[j] += d
    return value


@njit(cache=True)
def _project_direction(shifted, exps, surfaces, count, start, out_dir):
    """Direction from the query point (origin) to the nearest point on the intersection of
    `count` (1 to dim) polynomial surfaces near `start`: face, edge or corner.
    Returns the distance to that point (0 when the iteration failed).

    Gauss-Newton: each step projects the origin onto the intersection of the tangent
    planes at the current point, q = G^T (G G^T)^-1 (G q - f).
    """
    dim = start.shape[0]
    q = start.copy()
    grads = np.empty((count, dim))
    f = np.empty(count)
    g = np.empty(dim)
    gram = np.empty((count, count))
    rhs = np.empty(count)
    for _ in range(25):
        for c in range(count):
            f[c] = _gradient_value(shifted, exps, q, surfaces[c], g)
            grads[c] = g
        for a in range(count):
            acc = -f[a]
            for j in range(dim):
                acc += grads[a, j] * q[j]
            rhs[a] = acc
            for b in range(count):
                acc = 0.0
                for j in range(dim):
                    acc += grads[a, j] * grads[b, j]
                gram[a, b] = acc
        # solve gram * mu = rhs (count <= 3, Gaussian elimination with pivoting)
        for k in range(count):
            piv = k
            for i in range(k + 1, count):
                if abs(gram[i, k]) > abs(gram[piv, k]):
                    piv = i
            if gram[piv, k] == 0.0:
                return 0.0
            if piv != k:
                for j in range(count):
                    tmp = gram[k, j]
                    gram[k, j] = gram[piv, j]
                    gram[piv, j] = tmp
                tmp = rhs[k]
                rhs[k] = rhs[piv]
                rhs[piv] = tmp
            for i in range(k + 1, count):
                fac = gram[i, k] / gram[k, k]
                for j in range(k, count):
                    gram[i, j] -= fac * gram[k, j]
                rhs[i] -= fac * rhs[k]
        for k in range(count - 1, -1, -1):
            acc = rhs[k]
            for j in range(k + 1, count):
                acc -= gram[k, j] * rhs[j]
            rhs[k] = acc / gram[k, k]
        change = 0.0
        for j in range(dim):
            nq = 0.0
            for c in range(count):
                nq += grads[c, j] * rhs[c]
            change += (nq - q[j]) ** 2
            q[j] = nq
        if not np.isfinite(change):
            return 0.0
        if change < 1e-26:
            break
    norm = 0.0
    for j in range(dim):
        norm += q[j] * q[j]
    norm = math.sqrt(norm)
    if norm == 0.0 or not np.isfinite(norm):
        return 0.0
    for j in range(dim):
        out_dir[j] = q[j] / norm
    return norm


@njit(cache=True)
def _first_order_distance(shifted, s, dim):
    """|f(0)| / |grad f(0)| of shifted polynomial s: first-order distance from the query point.

    The linear monomials are the ones right after the constant (see `monomial_exponents`).
    """
    g = 0.0
    for j in range(1, dim + 1):
        g += shifted[s, j] * shifted[s, j]
    return abs(shifted[s, 0]) / math.sqrt(g) if g > 0.0 else np.inf


@njit(cache=True)
def _tangent_basis(d, e1, e2):
    """Orthonormal tangent vectors of unit d: e1 from its old value by Gram-Schmidt, e2 = d x e1.

    In the plane e1 is d turned by 90 degrees and e2 stays zero.
    """
    if d.shape[0] == 2:
        e1[0] = -d[1]
        e1[1] = d[0]
        return
    dot = e1[0] * d[0] + e1[1] * d[1] + e1[2] * d[2]
    for j in range(3):
        e1[j] -= dot * d[j]
    n1 = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
    for j in range(3):
        e1[j] /= n1
    e2[0] = d[1] * e1[2] - d[2] * e1[1]
    e2[1] = d[2] * e1[0] - d[0] * e1[2]
    e2[2] = d[0] * e1[1] - d[1] * e1[0]


@njit(cache=True)
def _insert_smallest(keys, ids, key, ident):
    """Keep `keys` (ascending) the smallest seen so far, with their ids; insert one candidate."""
    k = keys.shape[0]
    if k == 0 or not key < keys[k - 1]:
        return
    m = k - 1
    while m > 0 and keys[m - 1] > key:
        keys[m] = keys[m - 1]
        ids[m] = ids[m - 1]
        m -= 1
    keys[m] = key
    ids[m] = ident


@njit(cache=True)
def _directions_to_nearest(points, u, count):
    """Unit directions from u to points[0] (the centre) and to the `count` nearest of points[1:]."""
    dim = u.shape[0]
    n = points.shape[0]
    if n == 0:
        return np.zeros((0, dim))
    k = min(count, n - 1)
    best_i = np.full(k, -1, dtype=np.int64)
    best_d = np.full(k, np.inf)
    for i in range(1, n):
        d2 = 0.0
        for j in range(dim):
            d2 += (points[i, j] - u[j]) ** 2
        _insert_smallest(best_d, best_i, d2, i)
    out = np.zeros((k + 1, dim))
    rows = 0
    for c in range(k + 1):
        idx = 0 if c == 0 else best_i[c - 1]
        if idx < 0:
            continue
        norm = 0.0
        for j in range(dim):
            out[rows, j] = points[idx, j] - u[j]
            norm += out[rows, j] ** 2
        norm = math.sqrt(norm)
        if norm > 0.0:
            for j in range(dim):
                out[rows, j] /= norm
            rows += 1
    return out[:rows]


@njit(cache=True)
def distance_kernel(coeffs, pa, pb, pg, pf, exps, tdeg, minor_index, sign, cs, u, scan, hull_points, out_dir, stats):
    """Core of `signed_distance`: returns (t, inside) in scaled units; direction into out_dir.

    `hull_points` (scaled) are known boundary points, the hull centre first: the directions
    towards the centre and the nearest few of them join the scan.  stats (int64[4]) counts
    scan rays, projections, projection rays and pattern-search rays.
    """
    extra = _directions_to_nearest(hull_points, u, NEAREST_HULL_VERTICES)
    dim = u.shape[0]
    nminors = coeffs.shape[0]
    shifted = np.empty_like(coeffs)
    taylor_shift(coeffs, pa, pb, pg, pf, u, shifted)
    values = np.empty(nminors)
    for s in range(nminors):
        values[s] = shifted[s, 0]
    inside = is_closure(values, minor_index, sign)
    if inside and min_cable_length(cs, u) <= PINCH_TOL:
        # a cable of zero length exerts no force: the pose is on the boundary, not inside
        out_dir[:] = 0.0
        return 0.0, False
    ray = np.empty((nminors, 4))
    mono = np.empty(exps.shape[0])
    roots = np.empty(3 * nminors + 3)
    owner = np.empty(3 * nminors + 3, dtype=np.int64)
    # 1. first scan: the best hit and the surface (minor) it lies on
    best_t = np.inf
    best_s = -1
    best_dir = np.zeros(dim)
    for set_id in range(2):
        dirs = scan if set_id == 0 else extra
        for k in range(dirs.shape[0]):
            t, s = _cast(shifted, exps, tdeg, dirs[k], minor_index, sign, inside, ray, mono, roots, owner, values)
            stats[0] += 1
            if t < best_t:
                best_t = t
                best_s = s
                best_dir[:] = dirs[k]
    if not np.isfinite(best_t):
        out_dir[:] = 0.0
        return np.inf, inside
    # 2. faces, edges and corners of the surfaces nearest the best hit
    start = best_dir * best_t
    cand = np.full(CANDIDATE_SURFACES, -1, dtype=np.int64)
    cand_d = np.full(CANDIDATE_SURFACES, np.inf)
    grad = np.empty(dim)
    for s in range(nminors):
        f = _gradient_value(shifted, exps, start, s, grad)
        g = 0.0
        for j in range(dim):
            g += grad[j] * grad[j]
        if g == 0.0:
            continue
        est = -1.0 if s == best_s else abs(f) / math.sqrt(g)
        _insert_smallest(cand_d, cand, est, s)
    trial = np.empty(dim)
    combo = np.empty(3, dtype=np.int64)
    verified = False
    nc = 0
    while nc < CANDIDATE_SURFACES and cand[nc] >= 0:
        nc += 1
    # faces first; edges only if no face foot point was verified, then corners
    for count in range(1, dim + 1):
        for i in range(nc):
            for j in range(i + 1 if count >= 2 else nc, nc if count >= 2 else nc + 1):
                for k in range(j + 1 if count == 3 else nc, nc if count == 3 else nc + 1):
                    combo[0] = cand[i]
                    if count >= 2:
                        combo[1] = cand[j]
                    if count == 3:
                        combo[2] = cand[k]
                    if count == 1 and i > 0 and verified and _first_order_distance(shifted, cand[i], dim) > \
                            FACE_SKIP_FACTOR * best_t:
                        continue  # this face is clearly farther than a verified foot point
                    reach = _project_direction(shifted, exps, combo, count, start, trial)
                    stats[1] += 1
                    if reach > 0.0:
                        stats[2] += 1
                        t, s = _cast(shifted, exps, tdeg, trial, minor_index, sign, inside, ray, mono, roots,
                                     owner, values)
                        exact = abs(t - reach) <= 1e-9 * (1.0 + reach)
                        if t < best_t:
                            best_t = t
                            best_s = s
                            best_dir[:] = trial
                            verified = exact
                        elif exact and t <= best_t * (1.0 + 1e-12):
                            verified = True
                        # exact: the ray meets the boundary at the projected point, a true local minimum
        if verified:
            break
    if verified:
        out_dir[:] = best_dir
        return best_t, inside
    # 3. pattern search on the sphere around the best direction (edges and corners the projection missed)
    e1 = np.zeros(dim)
    e2 = np.zeros(dim)
    if dim == 3:
        e1[0 if abs(best_dir[0]) < 0.9 else 1] = 1.0  # any axis not along the direction
    _tangent_basis(best_dir, e1, e2)
    step = 0.05
    nsteps = 16 if dim == 3 else 2
    budget = 240
    while step > 1e-7 and budget > 0:
        improved = False
        for m in range(nsteps):
            ang = 2.0 * math.pi * m / nsteps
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
            t, s = _cast(shifted, exps, tdeg, trial, minor_index, sign, inside, ray, mono, roots, owner, values)
            if t < best_t:
                best_t = t
                best_s = s
                # re-orthonormalise the tangent basis around the new direction
                for j in range(dim):
                    best_dir[j] = trial[j]
                _tangent_basis(best_dir, e1, e2)
                improved = True
                break
        if not improved:
            step *= 0.5
    out_dir[:] = best_dir
    return best_t, inside


def scan_directions(dim: int) -> np.ndarray:
    """Directions of the first ray scan."""
    return circle_directions(SCAN_RAYS_PLANAR) if dim == 2 else octahedron_sphere(SCAN_LEVEL).directions


def signed_distance(model, position, stats=None) -> DistanceResult:
    """Signed distance (m) from `position` (m) to the workspace boundary at the model's orientation.

    `stats` (optional int64[4]) accumulates the work done (see `distance_kernel`).
    """
    from .model import check_position

    robot = model.robot
    pos = check_position(robot, position)
    u = np.ascontiguousarray(model.to_scaled(pos))
    direction = np.zeros(robot.dim)
    stats = np.zeros(4, dtype=np.int64) if stats is None else stats
    t, inside = distance_kernel(model.polys.coeffs, *model.shift, model.polys.basis.exponents, model.tdeg,
                                model.minor_index, model.sign, model.polys.cs, u, scan_directions(robot.dim),
                                model.boundary_points, direction,
                                stats)
    if not np.isfinite(t):
        return DistanceResult(math.inf if inside else -math.inf, bool(inside), pos.copy(), direction, False)
    dist = t * robot.frame_scale
    nearest = pos + dist * direction
    return DistanceResult(dist if inside else -dist, bool(inside), nearest, direction.copy(), True)


