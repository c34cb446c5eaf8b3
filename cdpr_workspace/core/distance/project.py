"""Phase 2 of a distance query: Gauss-Newton foot points on faces, edges, corners and nodal curves.

From the best scan hit, the origin (the query point) is projected onto the surfaces nearest
that hit (faces), onto the intersections of two and three distinct ones (edges, corners),
and onto the nodal curves of factored minors.  A foot point counts when the ray towards it
meets the boundary exactly there (`confirm`): then it is a verified local minimum of the
distance.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numba import njit

from ..linalg import back_substitute, eliminate
from ..monomials import derivative_rows, monomial_jet
from ..ordering import insert_sorted
from ..rays import ROOT_MERGE_TOL
from .scan import cast

#: Surfaces nearest the best hit tried as faces, edges and corners.
CANDIDATE_SURFACES = 4
#: After a verified face foot point, other faces are projected onto only when their
#: first-order distance is below this multiple of the best distance so far.
FACE_SKIP_FACTOR = 1.5
#: Gauss-Newton steps of one projection (quadratic convergence needs 4 to 6 from a near start).
PROJECTION_ITERATIONS = 25
#: A projection has converged when its squared step is below this (scaled units^2: steps of 1e-13).
STEP_TOL_SQ = 1e-26
#: After this many steps, a projection still farther than WANDER_FACTOR x the cap gives up.
WANDER_CHECK_AFTER = 3
WANDER_FACTOR = 2.0
#: A ray meets a projected foot point when its hit is this close (scaled units, relative):
#: twice the root-merge tolerance, since roots closer than that are not told apart.
VERIFY_TOL = 2.0 * ROOT_MERGE_TOL
#: Casts and caps reach this far (relative) beyond the best hit, so a hit at it survives rounding.
CAST_SLACK = 1e-9
#: A verified foot point no farther than this (relative) beyond the best hit confirms it.
TIE_TOL = 1e-12
#: Two surfaces are one zero set at a point when their first-order distances agree to this
#: (scaled units) and their unit normals to this (1 - |cos|): a common factor of two minors.
SAME_DISTANCE_TOL = 1e-10
PARALLEL_TOL = 1e-9

#: Every face, edge and corner of CANDIDATE_SURFACES candidates, in the order tried: rows
#: (count, i, j, k) of positions in the candidate list, -1 where unused, pairs and triples
#: in lexicographic order.
COMBINATIONS = np.array([(len(c),) + c + (-1,) * (3 - len(c))
                         for n in (1, 2, 3) for c in itertools.combinations(range(CANDIDATE_SURFACES), n)],
                        dtype=np.int64)


@njit(cache=True, nogil=True, inline="always")
def value_gradient(coeffs, s, mono, dmono, grad):
    """Value and gradient of polynomial s of `coeffs` from a monomial jet (see `monomials.monomial_jet`)."""
    value = 0.0
    for j in range(grad.shape[0]):
        grad[j] = 0.0
    for k in range(mono.shape[0]):
        c = coeffs[s, k]
        if c == 0.0:
            continue
        value += c * mono[k]
        for j in range(grad.shape[0]):
            grad[j] += c * dmono[k, j]
    return value


@njit(cache=True, nogil=True)
def project_direction(coeffs, tree, surfaces, count, start, cap, proj):
    """Direction (into proj.trial) from the query point (origin) to the nearest point on the
    intersection of `count` (1 to dim) polynomial surfaces of `coeffs` near `start`: face,
    edge or corner.  Returns the distance to that point, or 0 when the iteration failed or the
    point is farther than `cap` (it could not improve on a known hit, so it is not worth a ray).

    Gauss-Newton: each step projects the origin onto the intersection of the tangent
    planes at the current point, q = G^T (G G^T)^-1 (G q - f).
    """
    q, grads, f, gram, rhs = proj.point, proj.grads, proj.f, proj.gram, proj.rhs
    dim = start.shape[0]
    q[:] = start
    far = (WANDER_FACTOR * cap) * (WANDER_FACTOR * cap)
    for it in range(PROJECTION_ITERATIONS):
        monomial_jet(tree, q, proj.mono, proj.dmono)
        for c in range(count):
            f[c] = value_gradient(coeffs, surfaces[c], proj.mono, proj.dmono, grads[c])
        for a in range(count):
            acc = -f[a]
            for j in range(dim):
                acc += grads[a, j] * q[j]
            rhs[a, 0] = acc
            for b in range(count):
                acc = 0.0
                for j in range(dim):
                    acc += grads[a, j] * grads[b, j]
                gram[a, b] = acc
        if eliminate(gram, count, rhs, 1) == 0.0:
            return 0.0
        back_substitute(gram, count, rhs, 1)
        change = 0.0
        for j in range(dim):
            nq = 0.0
            for c in range(count):
                nq += grads[c, j] * rhs[c, 0]
            change += (nq - q[j]) ** 2
            q[j] = nq
        if not math.isfinite(change):
            return 0.0
        if change < STEP_TOL_SQ:
            break
        if it >= WANDER_CHECK_AFTER:
            size = 0.0
            for j in range(dim):
                size += q[j] * q[j]
            if size > far:
                return 0.0  # still wandering far beyond the best hit: give up early
    norm = 0.0
    for j in range(dim):
        norm += q[j] * q[j]
    norm = math.sqrt(norm)
    if norm == 0.0 or not math.isfinite(norm) or norm > cap:
        return 0.0
    for j in range(dim):
        proj.trial[j] = q[j] / norm
    return norm


@njit(cache=True, nogil=True)
def confirm(caster, trial, reach, inside, best, verified, best_dir):
    """Cast towards a projected foot point at distance `reach` (direction `trial`); returns
    the updated (best_t, best_s, verified).

    Verified: the ray meets the boundary at the foot point itself (a true local minimum of
    the distance), and no hit found so far is closer.  Only hits no farther than the best
    matter, so the cast stops looking just beyond it.
    """
    best_t, best_s = best
    t, s = cast(caster, trial, inside, best_t * (1.0 + CAST_SLACK))
    exact = abs(t - reach) <= VERIFY_TOL * (1.0 + reach)
    if t < best_t:
        best_dir[:] = trial
        return t, s, exact
    if exact and t <= best_t * (1.0 + TIE_TOL):
        return best_t, best_s, True
    return best_t, best_s, verified


@njit(cache=True, nogil=True)
def project_nodal(shifted, tree, derivative, s, start, cap, proj):
    """Like `project_direction` onto the nodal curve of surface s nearest `start`: where its
    gradient vanishes.  Of the partial derivatives, the two whose gradients (Hessian rows)
    at `start` span the largest area are the constraints (the Hessian has rank 2 there).
    """
    dim = start.shape[0]
    derived = np.empty((dim, shifted.shape[1]))
    grad = np.empty(dim)
    pair = np.empty(2, dtype=np.int64)
    derivative_rows(shifted, s, derivative[0], derivative[1], derived)
    monomial_jet(tree, start, proj.mono, proj.dmono)
    hess = proj.grads
    for j in range(dim):
        value_gradient(derived, j, proj.mono, proj.dmono, grad)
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
    return project_direction(derived, tree, pair, 2, start, cap, proj)


@njit(cache=True, nogil=True)
def first_order_distance(shifted, s, dim):
    """|f(0)| / |grad f(0)| of shifted polynomial s: first-order distance from the query point.

    The linear monomials are the ones right after the constant (graded order, see `monomials`).
    """
    g = 0.0
    for j in range(1, dim + 1):
        g += shifted[s, j] * shifted[s, j]
    return abs(shifted[s, 0]) / math.sqrt(g) if g > 0.0 else np.inf


@njit(cache=True, nogil=True)
def candidate_surfaces(shifted, tree, start, best_s, proj):
    """(faces, distinct): up to CANDIDATE_SURFACES surfaces passing nearest `start`
    (first-order distance), the hit's own first; and the same with surfaces of the same zero
    set there (a common factor: equal distance, parallel normals) counted once, for edges
    and corners, which are never sought between a surface and itself.  Faces keep them
    all: a factored minor's other sheet may hold the nearest point.
    """
    dim = start.shape[0]
    nsurf = shifted.shape[0]
    est = np.full(nsurf, np.inf)
    normals = np.zeros((nsurf, dim))
    grad = np.empty(dim)
    monomial_jet(tree, start, proj.mono, proj.dmono)
    for s in range(nsurf):
        f = value_gradient(shifted, s, proj.mono, proj.dmono, grad)
        g = 0.0
        for j in range(dim):
            g += grad[j] * grad[j]
        if g == 0.0:
            continue
        g = math.sqrt(g)
        est[s] = abs(f) / g
        for j in range(dim):
            normals[s, j] = grad[j] / g
    # order by distance, the hit's own surface first
    order = np.empty(nsurf, dtype=np.int64)
    keys = np.empty(nsurf)
    for s in range(nsurf):
        insert_sorted(keys, order, s, -1.0 if s == best_s else est[s], s)
    faces = np.empty(CANDIDATE_SURFACES, dtype=np.int64)
    nfaces = 0
    while nfaces < min(CANDIDATE_SURFACES, nsurf) and est[order[nfaces]] < np.inf:
        faces[nfaces] = order[nfaces]
        nfaces += 1
    chosen = np.empty(CANDIDATE_SURFACES, dtype=np.int64)
    count = 0
    for k in range(nsurf):
        s = order[k]
        if count == CANDIDATE_SURFACES or est[s] == np.inf:
            break
        same = False
        for c in range(count):
            o = chosen[c]
            dot = 0.0
            for j in range(dim):
                dot += normals[s, j] * normals[o, j]
            if abs(est[s] - est[o]) <= SAME_DISTANCE_TOL and abs(dot) > 1.0 - PARALLEL_TOL:
                same = True
                break
        if not same:
            chosen[count] = s
            count += 1
    return faces[:nfaces], chosen[:count]


@njit(cache=True, nogil=True)
def faces_edges_corners(caster, proj, inside, start, best, best_dir, own_t, own_dir, stats):
    """Foot points on the faces near the best hit (each from its own best scan hit), then, if
    none is verified, on edges, then corners (COMBINATIONS).  Returns (best_t, best_s, verified)."""
    dim = start.shape[0]
    best_t, best_s = best
    shifted, tree, trial = caster.shifted, caster.tree, proj.trial
    faces, distinct = candidate_surfaces(shifted, tree, start, best_s, proj)
    verified = False
    combo = np.empty(3, dtype=np.int64)
    for count in range(1, dim + 1):
        cand = faces if count == 1 else distinct
        nc = cand.shape[0]
        for row in range(COMBINATIONS.shape[0]):
            if COMBINATIONS[row, 0] != count or COMBINATIONS[row, count] >= nc:
                continue  # another count, or a candidate beyond the list (the last index is the largest)
            for c in range(count):
                combo[c] = cand[COMBINATIONS[row, 1 + c]]
            first = COMBINATIONS[row, 1]
            origin = start
            if count == 1:
                if first > 0 and verified and first_order_distance(shifted, combo[0], dim) > \
                        FACE_SKIP_FACTOR * best_t:
                    continue  # this face is clearly farther than a verified foot point
                if own_t[combo[0]] < np.inf:
                    origin = own_dir[combo[0]] * own_t[combo[0]]
            reach = project_direction(shifted, tree, combo, count, origin, best_t * (1.0 + CAST_SLACK), proj)
            stats[1] += 1
            if reach > 0.0:
                stats[2] += 1
                best_t, best_s, verified = confirm(caster, trial, reach, inside, (best_t, best_s), verified, best_dir)
        if verified:
            break
    return best_t, best_s, verified, faces


@njit(cache=True, nogil=True)
def nodal_curves(caster, proj, derivative, inside, start, faces, best, best_dir, stats):
    """Foot points on nodal curves: two sheets of one factored minor's surface crossing (as when
    four cables lie in one plane); there the surface is singular and the edge projection cannot
    see it, but the two partial derivatives that vary most vanish on it.  `derivative`: the
    basis' (index, factor) tables of d/du_j.  Returns (best_t, best_s, verified)."""
    best_t, best_s = best
    verified = False
    for i in range(faces.shape[0]):
        reach = project_nodal(caster.shifted, caster.tree, derivative, faces[i], start, best_t * (1.0 + CAST_SLACK),
                              proj)
        stats[1] += 1
        if reach > 0.0:
            stats[2] += 1
            best_t, best_s, verified = confirm(caster, proj.trial, reach, inside, (best_t, best_s), verified, best_dir)
    return best_t, best_s, verified
