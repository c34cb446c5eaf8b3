"""Phase 4 of a distance query: a certified bound on the distance, from the other side.

The boundary lies in the union of the surfaces' zero sets (and the points where a cable has
zero length).  The sphere of directions around the query point is covered by cones
(octahedron triangles, or arcs in the plane, subdivided adaptively); in each cone a
polynomial bound on every surface along every direction of the cone shows how far the
surface keeps its sign.  From those radii and the closure tables, the radius up to which
the closure status cannot change in the cone follows; the smallest over the cones is a
certified lower bound on the distance to the boundary.

Cone bound.  Let e be the cone's axis, e1 (e2) tangent, tau = tan(half-angle).  Every
direction of the cone is (e + v) / |e + v| with v = a e1 + b e2, |v| <= tau.  With the
Taylor coefficients c_alpha at the query point, p(s (e + v)) = sum_k s^k h_k(e + v), h_k
the homogeneous part of degree k, and exactly h_k(e + v) = h_k(e) + grad h_k(e) . v + R_k
with |R_k| <= A_k sum_{j >= 2} C(k, j) tau^j, A_k = sum_{|alpha| = k} |c_alpha| (each
coordinate of e is at most 1 and of v at most tau).  So sign(p(0)) p(s (e + v)) is at least
min over sigma in {-1, 1}^2 of the cubic
    |p(0)| + sum_k s^k (sign(p(0)) h_k(e) - tau (sigma_1 g1_k + sigma_2 g2_k) - R_k),
gj_k = grad h_k(e) . e_j, and the surface keeps its sign for s below the first positive
root of every such cubic; points of the cone at distance t have s <= t.  The bound is exact
to second order in tau: near the nearest point the tangential gradient vanishes.

Closure from the radii: inside, a row of the closure tables keeps both signs while one
positive and one negative term keep theirs, so the status holds up to
min over rows of min(max over positive terms, max over negative terms) of the radii.
Outside, a row whose terms all have one strict sign keeps the pose outside up to the
smallest radius of its terms.  For redundant robots a surface's zero set can cross the
interior; the bound stays valid (a sign change of one term does not change the status, and
the max over terms allows for it), it is only less tight where all of a row's terms of one
sign change sign near the point without the status changing: there the status itself is
followed over cells of cones and shells (`cells`), which knows the order of the sign changes.
Outside, where that falls short, the surfaces' linear factors (`factors`) give the radius from
the sign patterns of the factors (`flip_radius`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..closure import is_closure
from ..linalg import symmetric_eigen
from ..rays import real_roots, root_free, taylor_shift
from .cells import CELL_DEPTH, cell_radius
from .cones import (
    MAX_DEPTH,
    STACK_SIZE,
    axis_jet,
    cone_axis,
    cone_terms,
    first_cover,
    push_children,
    remainders,
    tangents,
)
from .polyhedra import polyhedron_distance
from .scan import cast

#: Cones are subdivided until their bound is within this (metres) of the verified distance:
#: half the 1 mm gap promised at the 99th percentile.
GAP_TARGET = 0.5e-3
#: Cones of single surfaces, or cells of the status (`cells`, inside on a redundant robot, or
#: outside), evaluated at most per query (a bound on the cost; the bound stays safe when it stops).
#: Outside a robot without plane factors, where no flip sets follow the cells, up to
#: OUTSIDE_CELL_BUDGET: the far points of turned spatial8 take up to 7800 cells to reach their
#: verified distance, with cells down to `cells.CELL_DEPTH`.
CONE_BUDGET = 48
CELL_BUDGET = 3000
OUTSIDE_CELL_BUDGET = 12000
#: The published bound is lowered by this (relative) for the rounding of the shifted coefficients.
ROUNDING_MARGIN = 1e-9
#: Golden-section steps over the combinations of two terms of a row side (`pair_radius`).
PAIR_STEPS = 12
GOLDEN = 0.6180339887498949
#: Bisection steps on the trust-region multiplier (the radius to ~1e-12 relative).
BISECTIONS = 60
#: Factors up to which `flip_radius` enumerates every flip set (2^this at most; past it, a branch
#: and bound: measured on r7, whose points need at most this many, enumeration costs less), the
#: factors its branch and bound assigns at most (bits of a mask), the flip sets it takes off its
#: heap at most per query (a bound on the cost; the bound stays safe when it stops), and the
#: bisections of its pair bounds (the radius to 1e-6 of the bracket: far below the tolerance).
FREE_FACTORS = 10
SEARCH_FACTORS = 62
FLIP_NODES = 4096
PAIR_BISECTIONS = 20


@njit(cache=True, nogil=True)
def _first_root(a0, a1, a2, a3, limit, tmp):
    """First root in (0, limit) of a0 + a1 s + a2 s^2 + a3 s^3 with a0 > 0; `limit` if none."""
    if root_free(a0, a1, a2, a3, limit):
        return limit
    best = limit
    for i in range(real_roots(a0, a1, a2, a3, tmp)):
        if 0.0 < tmp[i] < best:
            best = tmp[i]
    return best


@njit(cache=True, nogil=True)
def cone_radius(shifted, s, degree_start, norms, e, tau, limit, mono, de1, de2, tmp, terms):
    """No point of the cone (axis e, tan of half-angle tau) nearer than this is a zero of surface
    s; at most `limit`.  mono: the monomials at e, de1, de2 their derivatives along the tangents;
    tmp (3,), terms (3, 3): scratch."""
    c0 = shifted[s, 0]
    if c0 == 0.0:
        return 0.0
    sg = 1.0 if c0 > 0.0 else -1.0
    cone_terms(shifted, s, degree_start, mono, de1, de2, terms)
    b2, b3 = remainders(norms[s], tau)
    r = limit
    for i in range(2):
        s1 = 1.0 if i == 0 else -1.0
        for m in range(2 if e.shape[0] == 3 else 1):
            s2 = 1.0 if m == 0 else -1.0
            a1 = sg * terms[0, 0] - tau * (s1 * terms[0, 1] + s2 * terms[0, 2])
            a2 = sg * terms[1, 0] - tau * (s1 * terms[1, 1] + s2 * terms[1, 2]) - b2
            a3 = sg * terms[2, 0] - tau * (s1 * terms[2, 1] + s2 * terms[2, 2]) - b3
            r = _first_root(abs(c0), a1, a2, a3, r, tmp)
    return r


@njit(cache=True, nogil=True)
def surface_norms(shifted, degree_start, weights, norms):
    """norms[s] = (|grad|, F_2, F_3): F_k = sqrt(sum over |alpha| = k of c_alpha^2 / multinomial(alpha)),
    the Frobenius norm of the symmetric tensor of degree k, which bounds |h_k(w)| by F_k |w|^k."""
    for s in range(shifted.shape[0]):
        for k in range(1, 4):
            acc = 0.0
            for a in range(degree_start[k], degree_start[k + 1]):
                acc += shifted[s, a] * shifted[s, a] * weights[a]
            norms[s, k - 1] = math.sqrt(acc)


@njit(cache=True, nogil=True)
def ball_radius(c0, norms, limit, tmp):
    """No zero of a surface nearer than this (at most `limit`): |p(w) - p(0)| <= |grad| |w| +
    F_2 |w|^2 + F_3 |w|^3."""
    if c0 == 0.0:
        return 0.0
    return _first_root(abs(c0), -norms[0], -norms[1], -norms[2], limit, tmp)


@njit(cache=True, nogil=True)
def status_radius(values, radii, surface_index, side_sign, inside, limit, row_bounds, limiting):
    """Radius (at most `limit`) up to which the closure status at the point cannot change, given
    the surfaces' sign-keeping radii (see the module docstring) and, inside, bounds of whole
    sides of rows (row_bounds[j, 0] positive terms, [j, 1] negative ones, see `pair_radius`).
    limiting[:] = (surface, row, side) that limit it (-1 when none)."""
    limiting[:] = -1
    if inside:
        out = limit
        for j in range(surface_index.shape[0]):
            pos = row_bounds[j, 0]
            neg = row_bounds[j, 1]
            pos_s = -1
            neg_s = -1
            terms = False
            for c in range(surface_index.shape[1]):
                if side_sign[j, c] == 0.0:
                    continue  # an identically zero minor: never on either side
                terms = True
                s = surface_index[j, c]
                v = side_sign[j, c] * values[s]
                if v > 0.0 and radii[s] >= pos:
                    pos = radii[s]
                    pos_s = s
                elif v < 0.0 and radii[s] >= neg:
                    neg = radii[s]
                    neg_s = s
            if not terms:
                continue  # every minor of the row vanishes identically: it never fails
            if pos < out:
                out = pos
                limiting[0], limiting[1], limiting[2] = pos_s, j, 0
            if neg < out:
                out = neg
                limiting[0], limiting[1], limiting[2] = neg_s, j, 1
        return out
    out = 0.0
    for j in range(surface_index.shape[0]):
        pos = False
        neg = False
        zero = False
        terms = False
        r = limit
        r_s = -1
        for c in range(surface_index.shape[1]):
            if side_sign[j, c] == 0.0:
                continue  # an identically zero minor: never on either side
            terms = True
            s = surface_index[j, c]
            v = side_sign[j, c] * values[s]
            if v > 0.0:
                pos = True
            elif v < 0.0:
                neg = True
            else:
                zero = True
            if radii[s] < r:
                r = radii[s]
                r_s = s
        if terms and not zero and not (pos and neg) and r > out:
            out = r  # this row keeps every term on one strict side: still outside
            limiting[0], limiting[1], limiting[2] = r_s, j, -1
    return out


@njit(cache=True, nogil=True)
def _quadratic_form(shifted, s, quadratic_vars, degree_start, hess):
    """hess: the symmetric matrix of the quadratic part of surface s (w^T hess w = h_2(w))."""
    hess[:, :] = 0.0
    for a in range(degree_start[2], degree_start[3]):
        i = quadratic_vars[a, 0]
        j = quadratic_vars[a, 1]
        if i == j:
            hess[i, i] = shifted[s, a]
        else:
            hess[i, j] = 0.5 * shifted[s, a]
            hess[j, i] = 0.5 * shifted[s, a]


@njit(cache=True, nogil=True)
def _trust_region(lam, gam, mu, a, cubic):
    """(radius, margin): the minimiser of gam . y + sum lam_i y_i^2 on the sphere of the radius
    that the multiplier mu gives, and a + that minimum - cubic radius^3 (a lower bound of
    sign(p(0)) p over the ball)."""
    rho2 = 0.0
    val = 0.0
    for i in range(lam.shape[0]):
        y = -gam[i] / (2.0 * (lam[i] + mu))
        rho2 += y * y
        val += gam[i] * y + lam[i] * y * y
    rho = math.sqrt(rho2)
    return rho, a + val - cubic * rho2 * rho


@njit(cache=True, nogil=True)
def quadratic_radius(shifted, s, quadratic_vars, degree_start, norms, limit, hess, toward, bisections=BISECTIONS):
    """No zero of surface s nearer than this (at most `limit`), from the exact minimum of its
    linear and quadratic parts over a ball (the trust-region subproblem, by its multiplier)
    less F_3 r^3 for the cubic part: exact for quadric surfaces, third-order otherwise.  When
    the radius is below `limit`, `toward` gets the unit direction of the minimiser there."""
    c0 = shifted[s, 0]
    if c0 == 0.0:
        return 0.0
    dim = hess.shape[0]
    sg = 1.0 if c0 > 0.0 else -1.0
    _quadratic_form(shifted, s, quadratic_vars, degree_start, hess)
    lam = np.empty(dim)
    vec = np.empty((dim, dim))
    symmetric_eigen(sg * hess, lam, vec)
    gam = np.zeros(dim)
    for i in range(dim):
        for j in range(dim):
            gam[i] += vec[j, i] * sg * shifted[s, 1 + j]
    a = abs(c0)
    cubic = norms[2]
    if lam[0] > 0.0:
        rho0, margin0 = _trust_region(lam, gam, 0.0, a, 0.0)
        if margin0 > 0.0:
            # a convex quadratic part positive at its minimum: only the cubic part can make a zero
            rest = margin0 / cubic if cubic > 0.0 else np.inf
            return min(limit, max(rho0 if a + margin0 - a - cubic * rho0 ** 3 > 0.0 else 0.0, rest ** (1.0 / 3.0)))
    low = max(0.0, -lam[0])
    # mu from high (small ball, margin > 0) down towards `low` (large ball): margin falls monotonically
    high = low + 1.0
    rho, margin = _trust_region(lam, gam, high, a, cubic)
    for _ in range(200):
        if margin > 0.0:
            break
        high = low + 2.0 * (high - low)
        rho, margin = _trust_region(lam, gam, high, a, cubic)
    if margin <= 0.0:
        return 0.0
    if rho >= limit:
        return limit
    lo_x = 0.0
    hi_x = high - low
    for _ in range(bisections):
        mid = 0.5 * (lo_x + hi_x)
        if mid <= 0.0 or mid == hi_x:
            break
        r_mid, m_mid = _trust_region(lam, gam, low + mid, a, cubic)
        if m_mid > 0.0:
            hi_x, rho = mid, r_mid  # certified up to r_mid
            if rho >= limit:
                return limit
        else:
            lo_x = mid
    # the minimiser on that sphere: where the surface comes nearest (exactly so for a quadric)
    mu = low + hi_x
    for j in range(dim):
        acc = 0.0
        for i in range(dim):
            acc += vec[j, i] * (-gam[i] / (2.0 * (lam[i] + mu)))
        toward[j] = acc / rho
    return rho


@njit(cache=True, nogil=True)
def pair_radius(shifted, a, b, sa, sb, quadratic_vars, degree_start, weights, limit, hess, toward,
                bisections=BISECTIONS):
    """A bound for a row side of two terms sa p_a, sb p_b (both positive at the point): the side
    changes sign only where both are <= 0, so where every combination lam sa p_a + (1 - lam)
    sb p_b is too; the largest radius over lam (golden section) of `quadratic_radius` bounds it
    (its bisections: fewer give a bound as safe, less tight)."""
    nmono = shifted.shape[1]
    combo = np.empty((1, nmono))
    norms = np.empty((1, 3))
    lo = 0.0
    hi = 1.0
    best = 0.0
    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1 = _combined_radius(shifted, a, b, sa, sb, x1, combo, norms, quadratic_vars, degree_start, weights, limit,
                          hess, toward, bisections)
    f2 = _combined_radius(shifted, a, b, sa, sb, x2, combo, norms, quadratic_vars, degree_start, weights, limit,
                          hess, toward, bisections)
    for _ in range(PAIR_STEPS):
        if f1 < f2:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + GOLDEN * (hi - lo)
            f2 = _combined_radius(shifted, a, b, sa, sb, x2, combo, norms, quadratic_vars, degree_start, weights,
                                  limit, hess, toward, bisections)
        else:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - GOLDEN * (hi - lo)
            f1 = _combined_radius(shifted, a, b, sa, sb, x1, combo, norms, quadratic_vars, degree_start, weights,
                                  limit, hess, toward, bisections)
        best = max(best, f1, f2)
        if best >= limit:
            break
    return max(best, f1, f2)


@njit(cache=True, nogil=True)
def _combined_radius(shifted, a, b, sa, sb, lam, combo, norms, quadratic_vars, degree_start, weights, limit, hess,
                     toward, bisections):
    for k in range(shifted.shape[1]):
        combo[0, k] = lam * sa * shifted[a, k] + (1.0 - lam) * sb * shifted[b, k]
    surface_norms(combo, degree_start, weights, norms)
    return quadratic_radius(combo, 0, quadratic_vars, degree_start, norms[0], limit, hess, toward, bisections)


@njit(cache=True, nogil=True)
def flip_radius(factors, values, surface_index, side_sign, quadratic_vars, degree_start, weights, limit, tol,
                floor, nearest, stats):
    """Outside: a radius (at most `limit`) within which no point is in closure, from the surfaces'
    factors (`factors.linear_factors`; factors: (atoms, surface_atoms, shift pairs, scaled point)).

    Off the factors' zero sets (a null set: an open closure set that meets the ball meets it off
    them too), a point's surface signs are the query point's with those of every surface holding
    an odd number of the factors that changed sign (its flip set F) reversed.  Each factor a gets the
    radius r_a within which it keeps its sign (`quadratic_radius`, exact for planes and quadric
    quotients); a point whose flip set is F is at least `_flip_set_bound` away (the farthest
    factor of F, the polyhedron of the planes, pairs).  So the bound is the smallest such distance
    over the flip sets F whose signs the closure test accepts, over the factors nearer than
    `limit`: all their flip sets when they are at most FREE_FACTORS, else a branch and bound over
    them (`_flip_search`), of SEARCH_FACTORS at most (the others keep their signs up to the next
    radius, which caps that bound: the kept planes' sides hold within it too); at least the rows'
    bound (`_factored_rows`), which needs no cap.  `floor`: a bound the caller already holds and
    takes the max with; the flip sets stop as soon as they can no longer raise it (the result is
    then at most the floor, which the caller's max replaces: safe, as later flip sets only lower
    the bound).  `nearest` gets the direction of the nearest point of the polyhedron of the flip
    set that limits the bound (zero when none), for a ray: the search can miss it.  stats[4]
    counts the flip sets enumerated and the search nodes (see `certify`)."""
    atoms, surface_atoms, shift, u = factors
    natoms = atoms.shape[0]
    nsurf = values.shape[0]
    if natoms == 0:
        return 0.0
    for s in range(nsurf):
        if values[s] == 0.0:
            return 0.0
    dim = u.shape[0]
    shifted = np.empty(atoms.shape)
    taylor_shift(atoms, shift, u, shifted)
    norms = np.empty((natoms, 3))
    surface_norms(shifted, degree_start, weights, norms)
    radii = np.empty(natoms)
    hess = np.empty((dim, dim))
    toward = np.empty(dim)
    planar = np.zeros(natoms, dtype=np.bool_)
    for a in range(natoms):
        if shifted[a, 0] == 0.0:
            return 0.0
        planar[a] = True
        for k in range(degree_start[2], shifted.shape[1]):
            if shifted[a, k] != 0.0:
                planar[a] = False
                break
        if planar[a]:  # a plane: the distance to it, exactly
            radii[a] = min(limit, abs(shifted[a, 0]) / norms[a, 0]) if norms[a, 0] > 0.0 else limit
        else:
            radii[a] = quadratic_radius(shifted, a, quadratic_vars, degree_start, norms[a], limit, hess, toward)
    rows = _factored_rows(values, radii, surface_atoms, surface_index, side_sign, limit)
    if rows >= limit:
        return limit
    floor = max(floor, rows)
    order = np.argsort(radii)
    nfree = 0
    while nfree < natoms and radii[order[nfree]] < limit:
        nfree += 1
    cap = limit
    if nfree > SEARCH_FACTORS:
        cap = radii[order[SEARCH_FACTORS]]
        nfree = SEARCH_FACTORS
    bit = np.full(natoms, -1, dtype=np.int64)
    for k in range(nfree):
        bit[order[k]] = k
    flips = np.zeros(nsurf, dtype=np.int64)  # per surface, the mask of its free factors
    for s in range(nsurf):
        for k in range(surface_atoms.shape[1]):
            a = surface_atoms[s, k]
            if a >= 0 and bit[a] >= 0:
                flips[s] |= 1 << bit[a]
    nplanes = 0
    for a in range(natoms):
        if planar[a]:
            nplanes += 1
    cells = (np.empty((nplanes, dim)), np.empty(nplanes), np.empty(dim), np.full((nfree, nfree), -1.0))
    geometry = (shifted, planar, bit, order, radii, quadratic_vars, degree_start, weights, hess, toward)
    if nfree > FREE_FACTORS:
        bound = _flip_search(values, surface_index, side_sign, surface_atoms, flips, nfree, geometry, cells, cap,
                             limit, tol, floor, nearest, stats)
        return max(bound, rows)
    signs = np.empty(nsurf)
    bound = cap
    for mask in range(1, 1 << nfree):
        top = _top_bit(mask)
        if radii[order[top]] >= bound:
            break  # every later flip set holds a factor at least this far (radii ascend)
        stats[4] += 1
        _flipped_signs(values, flips, mask, signs)
        if not is_closure(signs, surface_index, side_sign):
            continue
        d, ncell = _flip_set_bound(mask, top, min(bound, limit - tol), geometry, cells)
        if d < bound:
            bound = d
            _limiting_direction(nearest, cells, ncell)
            if bound <= floor:
                break  # later flip sets can only lower the bound: the floor stands
    return max(bound, rows)


@njit(cache=True, nogil=True)
def _flipped_signs(values, flips, mask, signs):
    """signs = values with those of the surfaces holding an odd number of the factors of `mask` reversed."""
    for s in range(values.shape[0]):
        odd = flips[s] & mask
        parity = 0
        while odd:
            parity ^= odd & 1
            odd >>= 1
        signs[s] = -values[s] if parity else values[s]


@njit(cache=True, nogil=True, inline="always")
def _top_bit(mask):
    """Index of the highest set bit of `mask` (> 0): the flip set's farthest factor in radius order."""
    top = 0
    while mask >> (top + 1):
        top += 1
    return top


@njit(cache=True, nogil=True, inline="always")
def _limiting_direction(nearest, cells, ncell):
    """`nearest` := the direction towards the limiting polyhedron's nearest point (`_plane_cell` left it in
    cells[2]), or zero when the flip set's bound came from no polyhedron."""
    if ncell > 0:
        nearest[:] = cells[2]
    else:
        nearest[:] = 0.0


@njit(cache=True, nogil=True)
def _flip_set_bound(mask, top, enough, geometry, cells):
    """(d, rows of the cell): every point whose flip set is `mask` (its farthest factor `top`, free
    factor k flipped when bit k is set) is at least d away: the radius of its farthest factor, the
    distance to the polyhedron of the planes (F's beyond them, the others' on the point's side:
    `_plane_cell`, `polyhedra.polyhedron_distance`, exact when F flips planes only, direction into
    cells[2]), and for a quotient and another factor of F, or the plane that separates the
    polyhedron from the point (`_cell_pair`), their `pair_radius` (where both changed sign, every
    convex combination of the two did).  Refined only while d is below `enough`; pairs of factors
    are kept in cells[3] (by bit, -1 before the first use)."""
    shifted, planar, bit, order, radii, quadratic_vars, degree_start, weights, hess, toward = geometry
    normals, offsets, cell_dir, pairs = cells
    d = radii[order[top]]
    ncell = _plane_cell(shifted, planar, bit, mask, normals, offsets, bit.shape[0]) if d < enough else 0
    if ncell > 0:
        cell = polyhedron_distance(normals, offsets, ncell, cell_dir)
        d = max(d, cell)
        for k in range(top + 1):  # the cell's separating plane and each flipped quotient: a pair
            a = order[k]
            if d < enough and cell > 0.0 and (mask >> k) & 1 and not planar[a]:
                d = max(d, _cell_pair(shifted, a, cell, cell_dir, quadratic_vars, degree_start, weights, enough,
                                      hess, toward))
    for y in range(top, -1, -1):  # pairs of the farthest factors first: the likeliest to reach far
        for x in range(y - 1, -1, -1):
            if d >= enough:
                break
            a = order[x]
            b = order[y]
            if (mask >> y) & 1 and (mask >> x) & 1 and not (planar[a] and planar[b]):  # planes: in the cell
                if pairs[x, y] < 0.0:
                    pairs[x, y] = pair_radius(shifted, a, b, 1.0 if shifted[a, 0] > 0.0 else -1.0,
                                              1.0 if shifted[b, 0] > 0.0 else -1.0, quadratic_vars, degree_start,
                                              weights, enough, hess, toward, PAIR_BISECTIONS)
                d = max(d, pairs[x, y])
    return d, ncell


@njit(cache=True, nogil=True)
def _row_needs(surface_index, side_sign, surface_atoms, bit):
    """Per row, the last free factor (bit) its one-signedness depends on: the highest bit of the
    factors held by some but not all of its terms (one held by all reverses every term); -1 when
    none, -2 for a row of identically zero minors (never one-signed)."""
    nrows = surface_index.shape[0]
    need = np.full(nrows, -1, dtype=np.int64)
    count = np.zeros(bit.shape[0], dtype=np.int64)
    for j in range(nrows):
        nterms = 0
        for c in range(surface_index.shape[1]):
            if side_sign[j, c] != 0.0:
                nterms += 1
                for k in range(surface_atoms.shape[1]):
                    a = surface_atoms[surface_index[j, c], k]
                    if a >= 0:
                        count[a] += 1
        if nterms == 0:
            need[j] = -2
        for c in range(surface_index.shape[1]):
            for k in range(surface_atoms.shape[1]):
                a = surface_atoms[surface_index[j, c], k]
                if a >= 0:
                    if side_sign[j, c] != 0.0 and count[a] != nterms and bit[a] > need[j]:
                        need[j] = bit[a]
        for c in range(surface_index.shape[1]):
            for k in range(surface_atoms.shape[1]):
                a = surface_atoms[surface_index[j, c], k]
                if a >= 0:
                    count[a] = 0
    return need


@njit(cache=True, nogil=True)
def _one_signed(values, flips, mask, surface_index, side_sign, j):
    """Whether row j has all its terms strictly on one side under the flips of `mask` (then no
    flip set that extends it is in closure)."""
    pos = False
    neg = False
    for c in range(surface_index.shape[1]):
        if side_sign[j, c] == 0.0:
            continue
        s = surface_index[j, c]
        odd = flips[s] & mask
        parity = 0
        while odd:
            parity ^= odd & 1
            odd >>= 1
        v = side_sign[j, c] * (-values[s] if parity else values[s])
        if v > 0.0:
            pos = True
        elif v < 0.0:
            neg = True
        else:
            return False
    return pos != neg


@njit(cache=True, nogil=True)
def _flip_search(values, surface_index, side_sign, surface_atoms, flips, nfree, geometry, cells, cap, limit, tol,
                 floor, nearest, stats):
    """`flip_radius` over many factors: best-first branch and bound over the flip sets.  A node
    assigns the free factors below its depth k (flipped or kept, in order of radius); every
    point whose flip set extends it is at least its relaxed distance away: the largest radius
    of its flipped factors and the distance to the polyhedron of its assigned planes (the
    unassigned ones dropped), both of which only grow down the tree.  A node is dropped when a
    row whose one-signedness its factors decide is one-signed (no extension is in closure, as
    in `_factored_rows`) or when its relaxed distance reaches the best bound; a complete
    assignment the closure test accepts gives its `_flip_set_bound`.  After FLIP_NODES nodes
    the bound is the smallest relaxed distance left open (still safe).  At most `cap`.
    The caller wants max(floor, the search's minimum) only, which is the minimum of every
    distance raised to `floor`: so the relaxed distances start at `floor`, and the first complete
    flip set within it ends the search (the bound is then the floor, which nothing left can
    raise).  A node nearer than the floor is not dropped: it may hold that flip set, and without
    it a larger minimum over the rest would overstate the bound.  Among nodes at the same distance
    (all those still at the floor) the deepest goes first: a dive to a complete flip set."""
    shifted, planar, bit, order, radii = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4]
    normals, offsets = cells[0], cells[1]
    need = _row_needs(surface_index, side_sign, surface_atoms, bit)
    for j in range(need.shape[0]):
        if need[j] == -1 and _one_signed(values, flips, 0, surface_index, side_sign, j):
            return cap  # a row no free factor can change: outside within the whole ball
    size = 2 * FLIP_NODES + 2
    heap_lb = np.empty(size)
    heap_depth = np.empty(size, dtype=np.int64)
    heap_mask = np.empty(size, dtype=np.int64)
    heap_lb[0], heap_depth[0], heap_mask[0] = floor, 0, 0
    n = 1
    signs = np.empty(values.shape[0])
    scratch = np.empty(nearest.shape[0])
    bound = cap
    nodes = 0
    nearest[:] = 0.0
    while n > 0:
        lb, k, mask = heap_lb[0], heap_depth[0], heap_mask[0]
        if lb >= bound:
            break  # every open node is at least this far
        if nodes >= FLIP_NODES:
            bound = lb  # the nearest open node: no closer point is left unexamined
            nearest[:] = 0.0
            break
        nodes += 1
        stats[4] += 1
        n -= 1
        _heap_pop(heap_lb, heap_depth, heap_mask, n)
        if k == nfree:
            _flipped_signs(values, flips, mask, signs)
            if mask == 0 or not is_closure(signs, surface_index, side_sign):
                continue
            d, ncell = _flip_set_bound(mask, _top_bit(mask), min(bound, limit - tol), geometry, cells)
            d = max(d, lb)
            if d < bound:
                bound = d
                _limiting_direction(nearest, cells, ncell)
            continue
        a = order[k]
        for flip in range(2):
            child = mask | (flip << k)
            rejected = False
            for j in range(need.shape[0]):
                if need[j] == k and _one_signed(values, flips, child, surface_index, side_sign, j):
                    rejected = True
                    break
            if rejected:
                continue
            clb = max(lb, radii[a]) if flip else lb
            if planar[a] and clb < bound:
                ncell = _plane_cell(shifted, planar, bit, child, normals, offsets, k + 1)
                if ncell > 0:
                    clb = max(clb, polyhedron_distance(normals, offsets, ncell, scratch))
            if clb < bound:
                _heap_push(heap_lb, heap_depth, heap_mask, n, clb, k + 1, child)
                n += 1
    return min(bound, cap)


@njit(cache=True, nogil=True)
def _heap_push(keys, depth, mask, n, key, k, m):
    """Insert (key, k, m) into the binary min-heap of the first n entries (by key, then deepest k)."""
    i = n
    while i > 0:
        parent = (i - 1) // 2
        if keys[parent] < key or (keys[parent] == key and depth[parent] >= k):
            break
        keys[i], depth[i], mask[i] = keys[parent], depth[parent], mask[parent]
        i = parent
    keys[i], depth[i], mask[i] = key, k, m


@njit(cache=True, nogil=True)
def _heap_pop(keys, depth, mask, n):
    """Remove the top of the binary min-heap of n + 1 entries (n of them stay; order of `_heap_push`)."""
    key, k, m = keys[n], depth[n], mask[n]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= n:
            break
        if child + 1 < n and (keys[child + 1] < keys[child] or
                              (keys[child + 1] == keys[child] and depth[child + 1] > depth[child])):
            child += 1
        if keys[child] > key or (keys[child] == key and depth[child] <= k):
            break
        keys[i], depth[i], mask[i] = keys[child], depth[child], mask[child]
        i = child
    keys[i], depth[i], mask[i] = key, k, m


@njit(cache=True, nogil=True)
def _cell_pair(shifted, a, cell, cell_dir, quadratic_vars, degree_start, weights, limit, hess, toward):
    """`pair_radius` of factor a (row of shifted) and the plane cell - cell_dir . w, which is
    positive at the point and at most 0 on the polyhedron of `polyhedra.polyhedron_distance`
    (bound `cell`, direction `cell_dir`): where the flip set holds, both are <= 0."""
    rows = np.zeros((2, shifted.shape[1]))
    rows[0, 0] = cell
    for j in range(cell_dir.shape[0]):
        rows[0, 1 + j] = -cell_dir[j]
    rows[1, :] = shifted[a, :]
    return pair_radius(rows, 0, 1, 1.0, 1.0 if shifted[a, 0] > 0.0 else -1.0, quadratic_vars, degree_start, weights,
                       limit, hess, toward, PAIR_BISECTIONS)


@njit(cache=True, nogil=True)
def _plane_cell(shifted, planar, bit, mask, normals, offsets, depth):
    """The polyhedron holding the points whose flip set is `mask` (free factor k flipped when bit k
    is set), from the planes alone: its rows normals . w <= offsets, the flipped planes' far sides
    and the others' near sides (shifted: the factors at the point, nonzero there); the free planes
    of bit `depth` and on are left out (not assigned yet: `_flip_search`).  Returns the number of
    rows, 0 when the mask flips no plane (the cell then holds the point)."""
    dim = normals.shape[1]
    row = 0
    flipped = False
    for a in range(shifted.shape[0]):
        if not planar[a]:
            continue
        steep = 0.0
        for j in range(dim):
            steep += abs(shifted[a, 1 + j])
        if steep == 0.0 or bit[a] >= depth:
            continue  # a nonzero constant: never changes sign; or not assigned
        flip = bit[a] >= 0 and (mask >> bit[a]) & 1 == 1
        flipped = flipped or flip
        side = (1.0 if shifted[a, 0] > 0.0 else -1.0) * (1.0 if flip else -1.0)
        for j in range(dim):
            normals[row, j] = side * shifted[a, 1 + j]
        offsets[row] = -side * shifted[a, 0]
        row += 1
    return row if flipped else 0


@njit(cache=True, nogil=True)
def _factored_rows(values, radii, surface_atoms, surface_index, side_sign, limit):
    """The rows' part of `flip_radius`, which needs no cap on the factors: a row whose terms share
    one strict sign keeps it while every factor not shared by all its terms keeps its sign (a
    shared one reverses every term).  The largest such radius over the rows, at most `limit`."""
    count = np.zeros(radii.shape[0], dtype=np.int64)
    out = 0.0
    for j in range(surface_index.shape[0]):
        pos = False
        neg = False
        nterms = 0
        for c in range(surface_index.shape[1]):
            if side_sign[j, c] != 0.0:  # an identically zero minor is never on either side
                nterms += 1
                if side_sign[j, c] * values[surface_index[j, c]] > 0.0:
                    pos = True
                else:
                    neg = True  # values are nonzero here
        if nterms == 0 or (pos and neg):
            continue
        for c in range(surface_index.shape[1]):
            if side_sign[j, c] != 0.0:
                for k in range(surface_atoms.shape[1]):
                    a = surface_atoms[surface_index[j, c], k]
                    if a >= 0:
                        count[a] += 1
        r = limit
        for c in range(surface_index.shape[1]):
            for k in range(surface_atoms.shape[1]):
                a = surface_atoms[surface_index[j, c], k]
                if a >= 0:
                    if side_sign[j, c] != 0.0 and count[a] != nterms:
                        r = min(r, radii[a])
        for c in range(surface_index.shape[1]):
            for k in range(surface_atoms.shape[1]):
                a = surface_atoms[surface_index[j, c], k]
                if a >= 0:
                    count[a] = 0
        out = max(out, r)
    return out


@njit(cache=True, nogil=True)
def _surface_tree(caster, proj, s, norms, best, best_dir, inside, tol, stats, budget):
    """Smallest cone radius of surface s over an adaptive cover of the sphere, at most the best
    hit t; returns (radius, t, surface, budget left).  Cones more than `tol` short of t are
    subdivided, and a ray is cast along their axis: a closer hit replaces the best."""
    shifted = caster.shifted
    nmono = shifted.shape[1]
    dim = best_dir.shape[0]
    best_t, best_s = best
    mono, dmono = proj.mono, proj.dmono
    de1 = np.empty(nmono)
    de2 = np.empty(nmono)
    tmp = np.empty(3)
    terms = np.empty((3, 3))
    e = np.empty(dim)
    e1 = np.zeros(dim)
    e2 = np.zeros(dim)
    stack = np.empty((STACK_SIZE, 4, 3))
    n = first_cover(dim, stack)
    radius = best_t
    while n > 0:
        n -= 1
        cone = stack[n].copy()
        tau = cone_axis(cone, dim, e)
        tangents(e, e1, e2)
        axis_jet(caster.tree, e, e1, e2, mono, dmono, de1, de2)
        r = cone_radius(shifted, s, caster.degree_start, norms, e, tau, best_t, mono, de1, de2, tmp, terms)
        budget -= 1
        stats[4] += 1
        if r < best_t - tol:
            t, hit = cast(caster, e, inside, best_t)  # a closer boundary along the axis?
            stats[0] += 1
            if t < best_t:
                best_t, best_s = t, hit
                best_dir[:] = e
        if r >= best_t - tol or cone[3, 0] >= MAX_DEPTH or budget <= 0 or n + 4 > STACK_SIZE:
            radius = min(radius, r)  # certified to the target, or refined as far as allowed
        else:
            n = push_children(stack, n, cone, dim)
    return min(radius, best_t), best_t, best_s, budget


@njit(cache=True, nogil=True)
def _pair_of(values, radii, index, side_sign, row, side, out):
    """The two terms of largest radius on one side of a row into out[0], out[1]; False if fewer."""
    first = -1
    second = -1
    for c in range(index.shape[1]):
        if side_sign[row, c] == 0.0:
            continue
        s = index[row, c]
        v = side_sign[row, c] * values[s]
        if (v > 0.0) if side == 0 else (v < 0.0):
            if first < 0 or radii[s] > radii[first]:
                second = first
                first = s
            elif second < 0 or radii[s] > radii[second]:
                second = s
    out[0] = first
    out[1] = second
    return second >= 0


@njit(cache=True, nogil=True)
def _term_sign(side_sign, index, row, s, side):
    """Factor making the term of surface s on that side of the row positive at the point."""
    for c in range(index.shape[1]):
        if index[row, c] == s and side_sign[row, c] != 0.0:
            return side_sign[row, c] if side == 0 else -side_sign[row, c]
    return 0.0


@njit(cache=True, nogil=True)
def certify(caster, proj, subsets, factors, weights, quadratic_vars, values, best, best_dir, inside, tol, stats):
    """Certified radius around the query point (origin of caster.shifted) within which the
    closure status cannot change, at most the best hit t; returns (radius, t, surface).

    values: the surfaces' values at the point; weights: 1 / multinomial(alpha) per monomial;
    subsets: (subset_surface, subset_sign) of `union.subset_tables`, the balls of `pinch.pinch_radii`,
    the zero-length points and the query point, for the cells (`cells.cell_radius`); factors: the
    surfaces' linear factors (`flip_radius`), outside when the rest falls short.
    Every surface first gets a ball radius (`ball_radius`); while the status radius over them
    falls more than `tol` short of the best hit, the surface that limits it is refined, first
    by the trust-region bound (`quadratic_radius`), then, on one side of a row inside, by a pair
    of its terms (`pair_radius`), then over cones of directions: inside a non-redundant
    robot (or one without subset tables), the cones of that surface (`_surface_tree`); inside
    a redundant robot, or outside a planar or redundant one, the status itself over cells of cones and shells
    (`cells.cell_radius`), once: there the order in which terms change sign matters (two
    surfaces must change sign near an edge seen from outside; a zero set crosses the interior
    where another term has changed sign first), which radii of single surfaces cannot tell.
    stats[4] counts the certificate's units of work: cones, cells, flip sets enumerated and branch
    and bound nodes (`flip_radius`; one count, for the cost).
    """
    shifted = caster.shifted
    nsurf = shifted.shape[0]
    best_t, best_s = best
    norms = np.empty((nsurf, 3))
    surface_norms(shifted, caster.degree_start, weights, norms)
    radii = np.empty(nsurf)
    tmp = np.empty(3)
    hess = np.empty((best_dir.shape[0], best_dir.shape[0]))
    toward = np.empty(best_dir.shape[0])
    for s in range(nsurf):
        radii[s] = ball_radius(values[s], norms[s], best_t, tmp)
    level = np.zeros(nsurf, dtype=np.int64)  # 0 ball, 1 trust region, 2 cones
    index, side_sign = caster.surface_index, caster.side_sign
    row_bounds = np.zeros((index.shape[0], 2))
    paired = np.zeros((index.shape[0], 2), dtype=np.bool_)
    limiting = np.empty(3, dtype=np.int64)
    # cells where the subsets apply (no minor vanishes identically): inside a redundant robot, and
    # outside a redundant or planar one; outside a non-redundant spatial robot (r7) they stall at
    # curves where several minors vanish together (measured: no gain, 15 times the time), and
    # without subsets (IPAnema 1) they gained little at 20 times the p99 time
    redundant = index.shape[1] > 2
    decomposable = subsets[0].shape[0] > 0
    per_surface = inside and not (redundant and decomposable)
    use_cells = decomposable and (redundant or (not inside and best_dir.shape[0] == 2))
    # outside a robot without plane factors no flip sets follow the cells: they go deeper and further
    unfactored = not inside and factors[0].shape[0] == 0
    budget = CONE_BUDGET if per_surface else (OUTSIDE_CELL_BUDGET if unfactored else CELL_BUDGET)
    cells = 0.0
    while True:
        r = status_radius(values, radii, index, side_sign, inside, best_t, row_bounds, limiting)
        s, row, side = limiting[0], limiting[1], limiting[2]
        if max(r, cells) >= best_t - tol or s < 0 or budget <= 0:
            break
        if level[s] == 0:
            level[s] = 1
            toward[:] = 0.0
            q = quadratic_radius(shifted, s, quadratic_vars, caster.degree_start, norms[s], best_t, hess, toward)
            radii[s] = max(radii[s], q)
            if 0.0 < q < best_t - tol:
                t, hit = cast(caster, toward, inside, best_t)  # is the surface's nearest point on the boundary?
                stats[0] += 1
                if t < best_t:
                    best_t, best_s = t, hit
                    best_dir[:] = toward
        elif inside and side >= 0 and not paired[row, side] and _pair_of(values, radii, index, side_sign, row, side,
                                                                          limiting):
            paired[row, side] = True
            a, b = limiting[0], limiting[1]
            sa = _term_sign(side_sign, index, row, a, side)
            sb = _term_sign(side_sign, index, row, b, side)
            row_bounds[row, side] = pair_radius(shifted, a, b, sa, sb, quadratic_vars, caster.degree_start, weights,
                                                best_t, hess, toward)
        elif per_surface and level[s] == 1:
            level[s] = 2
            cones, best_t, best_s, budget = _surface_tree(caster, proj, s, norms, (best_t, best_s), best_dir, inside,
                                                          tol, stats, budget)
            radii[s] = max(radii[s], cones)
        elif use_cells and level[s] == 1:
            level[:] = 2
            cells, best_t, best_s, budget = cell_radius(caster, proj, subsets, norms, radii, values, r,
                                                        (best_t, best_s), best_dir, inside, tol, stats, budget,
                                                        CELL_DEPTH if unfactored else MAX_DEPTH)
        else:
            break  # refined as far as it goes
    r = max(status_radius(values, radii, index, side_sign, inside, best_t, row_bounds, limiting), cells)
    if not inside and r < best_t - tol:
        toward[:] = 0.0
        r = max(r, flip_radius(factors, values, index, side_sign, quadratic_vars, caster.degree_start, weights,
                               best_t, tol, r, toward, stats))
        if r < best_t - tol and np.any(toward != 0.0):
            t, hit = cast(caster, toward, inside, best_t)  # the limiting cell's nearest point: closer than the best?
            stats[0] += 1
            if t < best_t:
                best_t, best_s = t, hit
                best_dir[:] = toward
    return min(r, best_t) * (1.0 - ROUNDING_MARGIN), best_t, best_s
