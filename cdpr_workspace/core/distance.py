"""Signed translational distance from a position to the workspace boundary.

The distance is measured to the true closure boundary (the zero sets of the
boundary polynomials where the closure status changes), not to the
triangulated hull, and from the query point itself, so points the
star-shaped hull cannot see are handled too:

1. cast rays from the query point towards the hull centre and the nearest hull
   vertices, then in a fixed scan (closed-form roots, first change of the
   closure status), each only looking for a hit closer than the best so far
   -- every hit is a boundary point, so the best is an upper bound;
2. Gauss-Newton foot points on the faces near the best hit (each from its own
   best hit), on edges and corners between distinct surfaces, then on nodal
   curves of factored minors; a foot point counts when the ray towards it
   meets the boundary exactly there (a verified local minimum);
3. when none is verified, a shrinking pattern search on the sphere.

Positive inside, negative outside.  All in scaled units inside the kernel.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .closure import PINCH_TOL, is_closure, min_cable_length
from .model import check_position
from .monomials import derivative_rows, monomial_jet
from .rays import ROOT_MERGE_TOL, first_crossing, ray_coefficients, taylor_shift
from .sphere import circle_directions, octahedron_sphere

#: Octahedron level of the first ray scan (18 directions).
SCAN_LEVEL = 1
#: Rays of the first scan for planar robots.
SCAN_RAYS_PLANAR = 36
#: Surfaces nearest the best hit tried as faces, edges and corners.
CANDIDATE_SURFACES = 4
#: After a verified face foot point, other faces are projected onto only when their
#: first-order distance is below this multiple of the best distance so far.
FACE_SKIP_FACTOR = 1.5
#: Gauss-Newton steps of one projection (quadratic convergence needs 4 to 6 from a near start).
PROJECTION_ITERATIONS = 25
#: A ray meets a projected foot point when its hit is this close (scaled units, relative):
#: twice the root-merge tolerance, since roots closer than that are not told apart.
VERIFY_TOL = 2.0 * ROOT_MERGE_TOL
#: Scan hits up to this multiple of the best so far are kept as their surface's own seed.
SEED_SLACK = 1.25
#: Hull vertices nearest the query point whose directions join the scan.
NEAREST_HULL_VERTICES = 4


class DistanceResult(NamedTuple):
    """Signed distance (m), inside flag, nearest boundary point (m) and unit direction to it.

    A named tuple: built once per query at control rate, it must cost next to nothing.
    """

    distance: float
    inside: bool
    nearest: np.ndarray
    direction: np.ndarray
    found: bool  # False when no boundary was reached in any direction (empty or unbounded workspace)
    distance_upper: float = math.nan  # the other bound: distance <= true signed distance <= distance_upper


@njit(cache=True, inline="always")
def _cast(shifted, tree, degree_start, direction, minor_index, sign, status0, ray, mono, roots, owner, values, limit):
    """First boundary crossing before `limit` along one direction from the query point."""
    ray_coefficients(shifted, tree, degree_start, direction, mono, ray)
    return first_crossing(ray, minor_index, sign, status0, roots, owner, values, limit)


@njit(cache=True, inline="always")
def _value_gradient(shifted, s, mono, dmono, grad):
    """Value and gradient of shifted polynomial s from a monomial jet (see `monomials.monomial_jet`)."""
    value = 0.0
    for j in range(grad.shape[0]):
        grad[j] = 0.0
    for k in range(mono.shape[0]):
        c = shifted[s, k]
        if c == 0.0:
            continue
        value += c * mono[k]
        for j in range(grad.shape[0]):
            grad[j] += c * dmono[k, j]
    return value


@njit(cache=True)
def _project_direction(shifted, tree, surfaces, count, start, cap, out_dir, jet, scratch):
    """Direction from the query point (origin) to the nearest point on the intersection of
    `count` (1 to dim) polynomial surfaces near `start`: face, edge or corner.
    Returns the distance to that point, or 0 when the iteration failed or the point is
    farther than `cap` (it could not improve on a known hit, so it is not worth a ray).

    Gauss-Newton: each step projects the origin onto the intersection of the tangent
    planes at the current point, q = G^T (G G^T)^-1 (G q - f).  Scratch reused across
    calls: `jet` = (mono, dmono) of `monomials.monomial_jet`, `scratch` = (q (dim), gradients
    (3 x dim), values (3), Gram matrix (3 x 3), right-hand side (3)).
    """
    mono, dmono = jet
    q, grads, f, gram, rhs = scratch
    dim = start.shape[0]
    q[:] = start
    far = 4.0 * cap * cap
    for it in range(PROJECTION_ITERATIONS):
        monomial_jet(tree, q, mono, dmono)
        for c in range(count):
            f[c] = _value_gradient(shifted, surfaces[c], mono, dmono, grads[c])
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
        if not math.isfinite(change):
            return 0.0
        if change < 1e-26:
            break
        if it >= 3:
            size = 0.0
            for j in range(dim):
                size += q[j] * q[j]
            if size > far:
                return 0.0  # still wandering twice as far as the best hit: give up early
    norm = 0.0
    for j in range(dim):
        norm += q[j] * q[j]
    norm = math.sqrt(norm)
    if norm == 0.0 or not math.isfinite(norm) or norm > cap:
        return 0.0
    for j in range(dim):
        out_dir[j] = q[j] / norm
    return norm


@njit(cache=True)
def _confirm(shifted, tree, degree_start, trial, reach, minor_index, sign, inside, ray, mono, roots, owner, values,
             best_t, best_s, verified, best_dir):
    """Cast towards a projected foot point at distance `reach`; returns the updated (best_t, best_s, verified).

    Verified: the ray meets the boundary at the foot point itself (a true local minimum of
    the distance), and no hit found so far is closer.  Only hits no farther than the best
    matter, so the cast stops looking just beyond it.
    """
    t, s = _cast(shifted, tree, degree_start, trial, minor_index, sign, inside, ray, mono, roots, owner, values,
                 best_t * (1.0 + 1e-9))
    exact = abs(t - reach) <= VERIFY_TOL * (1.0 + reach)
    if t < best_t:
        best_dir[:] = trial
        return t, s, exact
    if exact and t <= best_t * (1.0 + 1e-12):
        return best_t, best_s, True
    return best_t, best_s, verified


@njit(cache=True)
def _project_nodal(shifted, s, tree, dindex, dfactor, start, cap, out_dir, jet, scratch, derived, grad, pair):
    """Like `_project_direction` onto the nodal curve of surface s nearest `start`: where its
    gradient vanishes.  Of the partial derivatives, the two whose gradients (Hessian rows)
    at `start` span the largest area are the constraints (the Hessian has rank 2 there).
    """
    dim = start.shape[0]
    derivative_rows(shifted, s, dindex, dfactor, derived)
    monomial_jet(tree, start, jet[0], jet[1])
    hess = scratch[1]
    for j in range(dim):
        _value_gradient(derived, j, jet[0], jet[1], grad)
        hess[j] = grad
    best = -1.0
    for a in range(dim):
        for b in range(a + 1, dim):
            area = 0.0
            for i in range(dim):
                for k in range(i + 1, dim):
                    area += (hess[a, i] * hess[b, k] - hess[a, k] * hess[b, i]) ** 2
            if area > best:
                best = area
                pair[0] = a
                pair[1] = b
    if best <= 0.0:
        return 0.0
    return _project_direction(derived, tree, pair, 2, start, cap, out_dir, jet, scratch)


@njit(cache=True)
def _first_order_distance(shifted, s, dim):
    """|f(0)| / |grad f(0)| of shifted polynomial s: first-order distance from the query point.

    The linear monomials are the ones right after the constant (graded order, see `monomials`).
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
def _candidate_surfaces(shifted, tree, start, best_s, jet):
    """(faces, distinct): up to CANDIDATE_SURFACES minors whose surfaces pass nearest `start`
    (first-order distance), the hit's own first; and the same with minors of the same zero
    set there (a common factor: equal distance, parallel normals) counted once, for edges
    and corners, which are never sought between a surface and itself.  Faces keep them
    all: a factored minor's other sheet may hold the nearest point.
    """
    dim = start.shape[0]
    nminors = shifted.shape[0]
    est = np.full(nminors, np.inf)
    normals = np.zeros((nminors, dim))
    grad = np.empty(dim)
    monomial_jet(tree, start, jet[0], jet[1])
    for s in range(nminors):
        f = _value_gradient(shifted, s, jet[0], jet[1], grad)
        g = 0.0
        for j in range(dim):
            g += grad[j] * grad[j]
        if g == 0.0:
            continue
        g = math.sqrt(g)
        est[s] = abs(f) / g
        for j in range(dim):
            normals[s, j] = grad[j] / g
    # order by distance, the hit's own surface first (insertion sort: a few dozen minors)
    order = np.empty(nminors, dtype=np.int64)
    for s in range(nminors):
        key = -1.0 if s == best_s else est[s]
        m = s
        while m > 0 and (-1.0 if order[m - 1] == best_s else est[order[m - 1]]) > key:
            order[m] = order[m - 1]
            m -= 1
        order[m] = s
    faces = np.empty(CANDIDATE_SURFACES, dtype=np.int64)
    nfaces = 0
    while nfaces < min(CANDIDATE_SURFACES, nminors) and est[order[nfaces]] < np.inf:
        faces[nfaces] = order[nfaces]
        nfaces += 1
    chosen = np.empty(CANDIDATE_SURFACES, dtype=np.int64)
    count = 0
    for k in range(nminors):
        s = order[k]
        if count == CANDIDATE_SURFACES or est[s] == np.inf:
            break
        same = False
        for c in range(count):
            o = chosen[c]
            dot = 0.0
            for j in range(dim):
                dot += normals[s, j] * normals[o, j]
            if abs(est[s] - est[o]) <= 1e-10 and abs(dot) > 1.0 - 1e-9:
                same = True
                break
        if not same:
            chosen[count] = s
            count += 1
    return faces[:nfaces], chosen[:count]


@njit(cache=True)
def _directions_to_nearest(points, u, count):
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
            _insert_smallest(best_d, best_i, d2[i], i)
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


@njit(cache=True)
def distance_kernel(coeffs, pa, pb, pg, pf, tree, degree_start, dindex, dfactor, minor_index, sign, cs, seeds,
                    frame_center, frame_scale, scan, position, out, stats):
    """Core of `signed_distance`, from a position in metres to everything in metres.

    Returns (signed distance, inside, code): code 0 found, 1 no boundary in any direction
    (distance +-inf), 2 position not finite.  out[0] = nearest boundary point, out[1] = unit
    direction to it.  `seeds` (scaled, one per column) are known boundary points, the hull
    centre first: the directions towards the centre and the nearest few of them are cast first, so
    the fixed scan after them only looks for closer hits (cheap: see `first_crossing`).
    stats (int64[4]) counts scan rays, projections, projection rays and pattern-search rays.
    """
    dim = position.shape[0]
    u = np.empty(dim)
    for j in range(dim):
        if not math.isfinite(position[j]):
            return np.nan, False, 2
        u[j] = (position[j] - frame_center[j]) / frame_scale
    t, inside = _scaled_distance(coeffs, pa, pb, pg, pf, tree, degree_start, dindex, dfactor, minor_index, sign, cs,
                                 seeds, scan, u, out[1], stats)
    if not math.isfinite(t):
        out[0] = position
        out[1] = 0.0
        return (np.inf if inside else -np.inf), inside, 1
    dist = t * frame_scale
    for j in range(dim):
        out[0, j] = position[j] + dist * out[1, j]
    return (dist if inside else -dist), inside, 0


@njit(cache=True)
def _scaled_distance(coeffs, pa, pb, pg, pf, tree, degree_start, dindex, dfactor, minor_index, sign, cs, seeds, scan,
                     u, out_dir, stats):
    """Unsigned distance t (scaled units) and inside flag at scaled u; the direction into out_dir."""
    extra, bound = _directions_to_nearest(seeds, u, NEAREST_HULL_VERTICES)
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
    nmono = tree.shape[0]
    mono = np.empty(nmono)
    roots = np.empty(3 * nminors + 3)
    owner = np.empty(3 * nminors + 3, dtype=np.int64)
    jet = (np.empty(nmono), np.empty((nmono, dim)))
    scratch = (np.empty(dim), np.empty((3, dim)), np.empty(3), np.empty((3, 3)), np.empty(3))
    # 1. directions to known boundary points, then the scan: the best hit and the surface (minor) it lies on
    # each surface's own best hit too (up to SEED_SLACK x the best): its face projection starts there
    best_t = np.inf
    best_s = -1
    best_dir = np.zeros(dim)
    own_t = np.full(nminors, np.inf)
    own_dir = np.empty((nminors, dim))
    for set_id in range(2):
        dirs = extra if set_id == 0 else scan
        for k in range(dirs.shape[0]):
            t, s = _cast(shifted, tree, degree_start, dirs[k], minor_index, sign, inside, ray, mono, roots, owner,
                         values, SEED_SLACK * min(best_t, bound))
            stats[0] += 1
            if t < own_t[s]:
                own_t[s] = t
                own_dir[s] = dirs[k]
            if t < best_t:
                best_t = t
                best_s = s
                best_dir[:] = dirs[k]
    if not math.isfinite(best_t):
        out_dir[:] = 0.0
        return np.inf, inside
    # 2. faces, edges and corners of the surfaces nearest the best hit
    start = best_dir * best_t
    faces, distinct = _candidate_surfaces(shifted, tree, start, best_s, jet)
    trial = np.empty(dim)
    combo = np.empty(3, dtype=np.int64)
    verified = False
    grad = np.empty(dim)
    # faces first; edges only if no face foot point was verified, then corners
    for count in range(1, dim + 1):
        cand = faces if count == 1 else distinct
        nc = cand.shape[0]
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
                    origin = start
                    if count == 1 and own_t[cand[i]] < np.inf:
                        origin = own_dir[cand[i]] * own_t[cand[i]]
                    reach = _project_direction(shifted, tree, combo, count, origin, best_t * (1.0 + 1e-9), trial, jet,
                                               scratch)
                    stats[1] += 1
                    if reach > 0.0:
                        stats[2] += 1
                        best_t, best_s, verified = _confirm(shifted, tree, degree_start, trial, reach, minor_index,
                                                            sign, inside, ray, mono, roots, owner, values, best_t,
                                                            best_s, verified, best_dir)
        if verified:
            break
    if not verified:
        # 3. nodal curves: two sheets of one minor's surface crossing (a factored minor, as when
        # four cables lie in one plane); there the surface is singular and the edge projection
        # above cannot see it, but the two partial derivatives that vary most vanish on it
        derived = np.empty((dim, nmono))
        for i in range(faces.shape[0]):
            reach = _project_nodal(shifted, faces[i], tree, dindex, dfactor, start, best_t * (1.0 + 1e-9), trial, jet,
                                   scratch, derived, grad, combo)
            stats[1] += 1
            if reach > 0.0:
                stats[2] += 1
                best_t, best_s, verified = _confirm(shifted, tree, degree_start, trial, reach, minor_index, sign,
                                                    inside, ray, mono, roots, owner, values, best_t, best_s,
                                                    verified, best_dir)
    if verified:
        out_dir[:] = best_dir
        return best_t, inside
    # 4. pattern search on the sphere around the best direction (edges and corners the projection missed);
    # before the step is halved, the polls in between the last ones are tried: a kink between two
    # surfaces leaves only a narrow cone of descent, which a fixed set of polls can miss
    e1 = np.zeros(dim)
    e2 = np.zeros(dim)
    if dim == 3:
        e1[0 if abs(best_dir[0]) < 0.9 else 1] = 1.0  # any axis not along the direction
    _tangent_basis(best_dir, e1, e2)
    step = 0.05
    nsteps = 16 if dim == 3 else 2
    budget = 400
    offset = 0.0
    while step > 1e-7 and budget > 0:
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
            t, s = _cast(shifted, tree, degree_start, trial, minor_index, sign, inside, ray, mono, roots, owner, values,
                         best_t)
            if t < best_t:
                best_t = t
                best_s = s
                # re-orthonormalise the tangent basis around the new direction
                for j in range(dim):
                    best_dir[j] = trial[j]
                _tangent_basis(best_dir, e1, e2)
                improved = True
                break
        if improved:
            continue
        if offset == 0.0 and dim == 3:
            offset = 0.5
        else:
            offset = 0.0
            step *= 0.5
    out_dir[:] = best_dir
    return best_t, inside


#: Directions of the first ray scan, by dimension.
SCAN_DIRECTIONS = {2: circle_directions(SCAN_RAYS_PLANAR), 3: octahedron_sphere(SCAN_LEVEL).directions}


def signed_distance(model, position, stats=None) -> DistanceResult:
    """Signed distance (m) from `position` (m) to the workspace boundary at the model's orientation.

    `stats` (optional int64[4]) accumulates the work done (see `distance_kernel`).  The
    arrays of the model come as one prepared tuple (`WorkspaceModel.query_tables`), so a
    query costs one Numba call and two small arrays besides the kernel itself.
    """
    dim = model.robot.dim
    pos = np.asarray(position, dtype=np.float64)
    if pos.shape != (dim,):
        pos = check_position(model.robot, position)  # reshapes, or names what is wrong
    out = np.empty((2, dim))
    dist, inside, code = distance_kernel(*model.query_tables, SCAN_DIRECTIONS[dim], pos, out,
                                         np.zeros(4, dtype=np.int64) if stats is None else stats)
    if code == 2:
        check_position(model.robot, pos)  # raises the error that names the bad coordinate
    return DistanceResult(dist, inside, out[0], out[1], code == 0)
