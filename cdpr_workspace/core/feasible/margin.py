"""Capacity margin: exact wrench feasibility by hyperplane shifting, and its Lipschitz certificates.

The available wrench set is the zonotope Z = {A^T f : f_min <= f <= f_max}.  Every facet of Z
is parallel to n - 1 independent cable columns a_J; its normal c_J is a null vector of A_J^T.
The required set W is a box (shifted by gravity), and -W lies in Z iff for every J

    sum_i |c.a_i| f_half_i - sum_q |c.g_q| - |c.(A^T f_mid + w_mid)|  >=  0     (c = c_J / |c_J|),

(g_q: the box's half-width generators).  The smallest left-hand side is the capacity margin M
(Guay et al. 2014): the distance (in the scaled wrench space, N) from the worst wrench of -W to
the boundary of Z when positive, a negative number when some wrench is out of reach.

Certificates (per facet, directional).  Moving by r along a direction, the columns move by
da_i = r a_i' + R_i with the exact rates a_i' (`column_rates`, `column_jacobians`) and
|R_i| <= stretch_i C r^2 / (2 (l_i - r)^2), C = `UNIT_CURVATURE` (for the unit vector u towards a fixed point at
distance l, moving along a line at an angle theta to u, |u''|^2 = sin^2 theta (1 + 3 cos^2 theta) / l^4 <= C^2 / l^4).
Keeping feasibility: the support of Z is h_Z(c) = sum_i g_i(c.a_i), g_i(x) = f_mid_i x + f_half_i |x|
convex, so h_Z'(c) >= h_Z(c) + sum_i s_i c.da_i for subgradients s_i of g_i at c.a_i.  On a cell of the
arrangement {c : c.a_i = 0} (the signs of every c.a_i fixed) the s_i are fixed too (f_min or f_max), so
h_Z'(c) - h_-W(c) is bounded below by a concave, positively homogeneous function of c, non-negative on the
cell when it is so on the cell's extreme rays: the facet normals +-c_J.  At c_J the sign of c.a_i is known
for the cables off J and the worst is taken for those on J (c_J.a_i = 0).  So the slack of +-c_J falls at
most r (taut spread sum_{i in J} f_half_i |c.a_i'| - signed spread sum_{i not in J} f_half_i sign(c.a_i)
c.a_i' -+ drift c.sum_i f_mid_i a_i') + sum_i f_max_i stretch_i |R_i|, and -W stays in Z' while every such
bound stays positive: a concave function of r, solved from below (`certified_length`).  Proving
infeasibility needs one c only: a negative slack stays negative while h_Z'(c) <= h_Z(c) + sum_i
(f_mid_i c.da_i + f_half_i |c.da_i|) stays below h_-W(c), the mirrored bound with the spread over every cable.
Facets far above the minimum get a long reach, so the step is
set by the few near-active facets and the directions that really move them.

Gradient.  Away from edges the margin is one facet side's slack, a smooth function of p (its normal follows the
cables of J): `facet_gradient` differentiates it exactly from the minimum an evaluation tracked (`tracked_margin`),
and says when another facet is within a gap of it (an edge, where the caller falls back on its own means).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..boxes import box_margin
from ..linalg import back_substitute, eliminate, swap_rows
from ..structure import wrench_rows
from .illinois import illinois_update

#: A cable subset whose elimination meets a pivot below this spans no facet (columns are unit wrenches).
PIVOT_TOL = 1e-10
#: Gauss-Jordan pivots below this mean A^T has rank < n at the pose (no interior, margin 0).
BASIS_TOL = 1e-9
#: A cable whose |c.a_i| is below this (relative to its terms) counts as on the facet's subset: its sign is
#: not trusted (`margin_of_columns`, the signed spread).
SIGN_TOL = 1e-9
#: Shorter cables (m) make the pose singular: margin 0, no certificate.
MIN_CABLE = 1e-9
#: |u''| <= UNIT_CURVATURE / l^2 for the unit vector u from a point moving along a line to a fixed one at distance
#: l: |u''|^2 l^4 = sin^2 (1 + 3 cos^2) of the angle between them, at most 4 / 3 (at cos^2 = 1 / 3).
UNIT_CURVATURE = 2.0 / math.sqrt(3.0)
#: The remainder of the columns' Taylor expansion is at most sum_i f_max_i stretch_i REMAINDER r^2 / (l_i - r)^2.
REMAINDER = 0.5 * UNIT_CURVATURE
#: A certified length is solved to this relative tolerance (from below), in at most this many steps.
LENGTH_TOL = 1e-2
MAX_ITERATIONS_LENGTH = 12
#: Comparisons that skip work without changing a result must win by this much (relative to the terms compared):
#: far above the rounding of the few operations behind either side.
ROUNDING = 1e-12


@njit(cache=True, nogil=True, inline="always")
def place_column(t, i, ux, uy, uz, out, k):
    """out[:, k] = the scaled wrench [u; (R b_i / rho) x u] of cable i for the vector u, reduced to the pattern's rows
    (`structure.wrench_rows`): unit directions (the columns) and their derivatives (the rates) alike."""
    wrench_rows(t.code, t.projection, t.rb[i, 0], t.rb[i, 1], t.rb[i, 2], ux, uy, uz, out, k)


@njit(cache=True, nogil=True, inline="always")
def unit_columns(t, p, cols, lengths):
    """Fill cols (n x m) with the scaled unit wrenches of the cables at position p; lengths (m).

    Returns the shortest cable length.
    """
    m = t.exits.shape[0]
    d = p.shape[0]
    shortest = np.inf
    for i in range(m):
        ux = t.exits[i, 0] - p[0]
        uy = t.exits[i, 1] - p[1]
        uz = t.exits[i, 2] - p[2] if d == 3 else 0.0
        length = math.sqrt(ux * ux + uy * uy + uz * uz)
        lengths[i] = length
        shortest = min(shortest, length)
        inv = 1.0 / max(length, MIN_CABLE)
        place_column(t, i, ux * inv, uy * inv, uz * inv, cols, i)
    return shortest


@njit(cache=True, nogil=True, inline="always")
def column_rates(t, p, e, lengths, out):
    """out[:, i] = d a_i / ds of the columns at p + s e, s = 0 (e unit): du_i/ds = -(e - (e.u_i) u_i) / l_i.

    `lengths` from `unit_columns` at p.
    """
    ez = e[2] if p.shape[0] == 3 else 0.0
    for i in range(t.exits.shape[0]):
        inv = 1.0 / max(lengths[i], MIN_CABLE)
        ux = (t.exits[i, 0] - p[0]) * inv
        uy = (t.exits[i, 1] - p[1]) * inv
        uz = (t.exits[i, 2] - p[2]) * inv if p.shape[0] == 3 else 0.0
        along = e[0] * ux + e[1] * uy + ez * uz
        place_column(t, i, (along * ux - e[0]) * inv, (along * uy - e[1]) * inv, (along * uz - ez) * inv, out, i)


@njit(cache=True, nogil=True, inline="always")
def column_jacobians(t, p, lengths, out):
    """out[:, d i + k] = d a_i / d p_k of the columns at p (d columns per cable); `lengths` from `unit_columns`."""
    d = p.shape[0]
    for i in range(t.exits.shape[0]):
        inv = 1.0 / max(lengths[i], MIN_CABLE)
        ux = (t.exits[i, 0] - p[0]) * inv
        uy = (t.exits[i, 1] - p[1]) * inv
        uz = (t.exits[i, 2] - p[2]) * inv if d == 3 else 0.0
        for k in range(d):
            comp = ux if k == 0 else (uy if k == 1 else uz)
            place_column(t, i, (comp * ux - (1.0 if k == 0 else 0.0)) * inv, (comp * uy - (1.0 if k == 1 else 0.0)) * inv,
                         (comp * uz - (1.0 if k == 2 else 0.0)) * inv, out, d * i + k)


@njit(cache=True, nogil=True)
def null_vector(work, k, n, perm, out):
    """Null vector of the k x n matrix work[:k, :n] (k = n - 1) into out[:n]; False when rank < k.

    Gaussian elimination with complete pivoting (destroys `work`); the column left without a
    pivot is the free one, set to 1.
    """
    for c in range(n):
        perm[c] = c
    for s in range(k):
        best = 0.0
        br = s
        bc = s
        for r in range(s, k):
            for c in range(s, n):
                v = abs(work[r, perm[c]])
                if v > best:
                    best = v
                    br = r
                    bc = c
        if best < PIVOT_TOL:
            return False
        if br != s:
            swap_rows(work, s, br, 0, n)
        if bc != s:
            tmp = perm[s]
            perm[s] = perm[bc]
            perm[bc] = tmp
        pc = perm[s]
        piv = work[s, pc]
        for r in range(s + 1, k):
            f = work[r, pc] / piv
            if f != 0.0:
                for c in range(s + 1, n):
                    work[r, perm[c]] -= f * work[s, perm[c]]
    out[perm[k]] = 1.0
    for s in range(k - 1, -1, -1):
        acc = 0.0
        for c in range(s + 1, n):
            acc += work[s, perm[c]] * out[perm[c]]
        out[perm[s]] = -acc / work[s, perm[s]]
    return True


@njit(cache=True, nogil=True, inline="always")
def reduce_to_basis(cols, t, extra, count, jordan, coord, gram):
    """Gauss-Jordan with complete pivoting on [A^T | ... | I] (n rows): picks n basis cables B.

    Afterwards jordan[:, :m] = C = B^-1 A^T (unit column s at basis cable s), jordan[:, m] =
    B^-1 (A^T f_mid + w_mid), jordan[:, m+1:m+1+q] = B^-1 g_q, the next `count` columns
    B^-1 extra[:, :count]; coord[i] = the basis coordinate of cable i (-1 when it is not in the
    basis); gram = B^-1 B^-T.  False when A^T has rank < n.
    """
    n, m = cols.shape
    q = t.w_gen.shape[1]
    width = m + 1 + q + count
    for r in range(n):
        acc = t.w_mid[r]
        for i in range(m):
            jordan[r, i] = cols[r, i]
            acc += cols[r, i] * t.f_mid[i]
        jordan[r, m] = acc
        for g in range(q):
            jordan[r, m + 1 + g] = t.w_gen[r, g]
        for k in range(count):
            jordan[r, m + 1 + q + k] = extra[r, k]
        for c in range(n):
            jordan[r, width + c] = 1.0 if c == r else 0.0
    for i in range(m):
        coord[i] = -1
    total = width + n
    for s in range(n):
        best = 0.0
        br = s
        bc = 0
        for r in range(s, n):
            for i in range(m):
                if coord[i] < 0:
                    v = abs(jordan[r, i])
                    if v > best:
                        best = v
                        br = r
                        bc = i
        if best < BASIS_TOL:
            return False
        if br != s:
            swap_rows(jordan, s, br, 0, total)
        coord[bc] = s
        inv = 1.0 / jordan[s, bc]
        for c in range(total):
            jordan[s, c] *= inv
        for r in range(n):
            if r != s:
                f = jordan[r, bc]
                if f != 0.0:
                    for c in range(total):
                        jordan[r, c] -= f * jordan[s, c]
    for a in range(n):
        for b in range(a + 1):
            acc = 0.0
            for c in range(n):
                acc += jordan[a, width + c] * jordan[b, width + c]
            gram[a, b] = acc
            gram[b, a] = acc
    return True


@njit(cache=True, nogil=True)
def margin_of_columns(t, cols, extra, group, scratch, facets):
    """Capacity margin (N) of the unit wrenches `cols` (n x m) against the required set.

    The facet normal of subset J is c = B^-T e with e orthogonal to the columns of C over J: e vanishes
    on the basis coordinates of J's basis cables, so it lives on the others (`support`, 1 + h of them,
    h = |J - B|) and is a null vector of a tiny system; then c.a_i = e.C_i (0 on J, |e_a| at basis
    coordinate a, so only the cables off J and off B, `outside`, are summed) and |c|^2 = e.G e.  The
    subsets are enumerated as (J - B, support) pairs (`tables._sets_by_size`): no bookkeeping per subset,
    and h, hence the shape of the work, is constant over long runs.  For the margin alone, a facet whose
    slack cannot go below the smallest so far skips |c| (|c| <= sum_a |e_a| sqrt(G_aa), G being positive
    semi-definite), and then the square root and the division.  0 when A^T has rank < n (a flat available
    set has no interior).
    With group > 0, `extra` holds m groups of `group` columns (cable i's rates, group i) and each row of
    `facets` (one per subset, in the order of this enumeration) gets a subset's slack on the side +c, on
    the side -c, the spread sum_i f_half_i |c.extra_i|, the drift sum_i f_mid_i c.extra_i (`group`
    components), the taut spread (the spread over the cables of J alone) and the signed spread
    sum_{i not in J} f_half_i sign(c.a_i) c.extra_i (`group` components), unit c (norms of the groups for
    |.| when group > 1); subsets that span no facet get +inf slacks.
    `track` (the last scratch array) reports the minimum for `facet_gradient`: track[1] its row (-1 when the
    margin is 0 for want of rank), track[2] the smallest other row's slack when below the minimum plus
    track[0] (the caller's gap, N; 0 leaves every skip as it is), else at least that.  track[3] (cap, > 0) and
    track[4] (floor, <= 0) narrow the question for `bounded_margin` (inf and -inf: the margin itself).
    """
    jordan, coord, gram, radii, half, nonbasis, work, perm, e, support, inside, outside, on_c, mag_c, cable_of, track = scratch
    gap = track[0]
    track[1] = -1.0
    second = np.inf  # (locals in the loop, track written at the end)
    best_row = -1
    n, m = cols.shape
    q = t.w_gen.shape[1]
    if not reduce_to_basis(cols, t, extra, group * m, jordan, coord, gram):
        return 0.0
    for a in range(n):
        radii[a] = math.sqrt(gram[a, a])
    free = 0
    for i in range(m):
        if coord[i] >= 0:
            half[coord[i]] = t.f_half[i]
            cable_of[coord[i]] = i
        else:
            nonbasis[free] = i
            free += 1
    supports = t.supports
    support_start = t.support_start
    helds = t.helds
    held_start = t.held_start
    f_half = t.f_half
    f_mid = t.f_mid
    best = track[3]  # the cap: facets that cannot go below it are skipped like those above the minimum
    floor = track[4]
    spanned = False
    row = -1
    for held in range(held_start.shape[0] - 1):
        size = held + 1
        off = free - held
        for ti in range(held_start[held], held_start[held + 1]):
            for r in range(held):
                inside[r] = nonbasis[helds[ti, r]]
            for x in range(off):
                outside[x] = nonbasis[helds[ti, held + x]]
            for si in range(support_start[size], support_start[size + 1]):
                row += 1
                if group > 0:
                    facets[row, 0] = np.inf
                    facets[row, 1] = np.inf
                    for c in range(2 + 2 * group):
                        facets[row, 2 + c] = 0.0
                for a in range(size):
                    support[a] = supports[si, a]
                if held == 0:
                    e[0] = 1.0
                elif held == 1:  # e orthogonal to one 2-vector
                    j = inside[0]
                    e[0] = jordan[support[1], j]
                    e[1] = -jordan[support[0], j]
                    if abs(e[0]) + abs(e[1]) < PIVOT_TOL:
                        continue
                elif held == 2:  # e orthogonal to two 3-vectors: their cross product
                    j1 = inside[0]
                    j2 = inside[1]
                    x0, x1, x2 = jordan[support[0], j1], jordan[support[1], j1], jordan[support[2], j1]
                    y0, y1, y2 = jordan[support[0], j2], jordan[support[1], j2], jordan[support[2], j2]
                    e[0] = x1 * y2 - x2 * y1
                    e[1] = x2 * y0 - x0 * y2
                    e[2] = x0 * y1 - x1 * y0
                    if abs(e[0]) + abs(e[1]) + abs(e[2]) < PIVOT_TOL:
                        continue
                else:
                    for r in range(held):
                        for c in range(size):
                            work[r, c] = jordan[support[c], inside[r]]
                    if not null_vector(work, held, size, perm, e):
                        continue
                spanned = True
                reach = 0.0
                bound = 0.0
                for a in range(size):
                    sa = support[a]
                    reach += abs(e[a]) * half[sa]
                    if group == 0:  # the skip test below, for the margin alone
                        bound += abs(e[a]) * radii[sa]
                for x in range(off):
                    i = outside[x]
                    acc = 0.0
                    for a in range(size):
                        acc += e[a] * jordan[support[a], i]
                    reach += abs(acc) * f_half[i]
                for g in range(q):
                    acc = 0.0
                    for a in range(size):
                        acc += e[a] * jordan[support[a], m + 1 + g]
                    reach -= abs(acc)
                dot = 0.0
                for a in range(size):
                    dot += e[a] * jordan[support[a], m]
                slack = reach - abs(dot)
                if group == 0 and 0.0 <= slack and best < np.inf and slack >= (best + gap) * bound:
                    continue  # slack / |c| >= best (+ gap) as |c| <= sum_a |e_a| sqrt(G_aa) (Cauchy-Schwarz): no new minimum
                norm2 = 0.0
                for a in range(size):
                    sa = support[a]
                    for b in range(size):
                        norm2 += e[a] * e[b] * gram[sa, support[b]]
                if group == 0 and 0.0 <= slack and best < np.inf and slack * slack >= (best + gap) ** 2 * norm2:
                    continue  # slack / |c| >= best (+ gap): no new minimum (the square root and the division saved)
                inv_norm = 1.0 / math.sqrt(norm2)
                value = slack * inv_norm
                if value < best:
                    second = best
                    best_row = row
                    best = value
                    if best <= floor:  # at or below the floor: the answer `bounded_margin` needs
                        track[1] = best_row
                        track[2] = second
                        return best
                elif value < second:
                    second = value
                if group > 0:
                    facets[row, 0] = (reach + dot) * inv_norm
                    facets[row, 1] = (reach - dot) * inv_norm
                    # c.a_i (unscaled) and the size of its terms: 0 on J (the held cables, the basis cables off
                    # the support); e_a at the support's cables; summed for the cables off J and off B
                    magnitude = 0.0
                    for a in range(size):
                        magnitude += abs(e[a])
                    for i in range(m):
                        on_c[i] = 0.0
                        mag_c[i] = 0.0
                    for a in range(size):
                        i = cable_of[support[a]]
                        on_c[i] = e[a]
                        mag_c[i] = magnitude
                    for x in range(off):
                        i = outside[x]
                        on = 0.0
                        mag = 0.0
                        for a in range(size):
                            v = e[a] * jordan[support[a], i]
                            on += v
                            mag += abs(v)
                        on_c[i] = on
                        mag_c[i] = mag
                    spread = 0.0
                    taut = 0.0
                    for i in range(m):
                        on = on_c[i]
                        on_facet = abs(on) <= SIGN_TOL * mag_c[i]  # on J, or too near it to trust the sign
                        signed = f_half[i] if on > 0.0 else -f_half[i]
                        norm2 = 0.0
                        for g in range(group):
                            acc = 0.0
                            for a in range(size):
                                acc += e[a] * jordan[support[a], m + 1 + q + group * i + g]
                            norm2 += acc * acc
                            facets[row, 3 + g] += f_mid[i] * acc * inv_norm
                            if not on_facet:
                                facets[row, 4 + group + g] += signed * acc * inv_norm
                        size_i = f_half[i] * (abs(acc) if group == 1 else math.sqrt(norm2))
                        spread += size_i
                        if on_facet:
                            taut += size_i
                    facets[row, 2] = spread * inv_norm
                    facets[row, 3 + group] = taut * inv_norm
    track[1] = best_row
    track[2] = second
    return best if spanned and best < np.inf else 0.0


@njit(cache=True, nogil=True)
def new_scratch(t):
    """Scratch of the margin kernels: (cols, lengths, inner, extra, facets, pairs).

    inner is the scratch of `margin_of_columns`: (jordan, coord, gram, radii, half, nonbasis, work, perm, e,
    support, inside, outside, on_c, mag_c, cable_of, track), track = (0, -1, inf, inf, -inf); extra holds up to d m rate columns, facets one row per
    cable subset (see `margin_of_columns`), pairs two (slack, rate) rows per subset.
    """
    n = t.w_mid.shape[0]
    m, d = t.exits.shape
    q = t.w_gen.shape[1]
    subsets = 0  # C(m, n - 1), as margin_of_columns enumerates them
    for h in range(t.held_start.shape[0] - 1):
        subsets += (t.held_start[h + 1] - t.held_start[h]) * (t.support_start[h + 2] - t.support_start[h + 1])
    inner = (np.empty((n, m + 1 + q + d * m + n)), np.empty(m, dtype=np.int64), np.empty((n, n)), np.empty(n),
             np.empty(n), np.empty(m, dtype=np.int64), np.empty((n, n)), np.empty(n, dtype=np.int64), np.empty(n),
             np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64), np.empty(m, dtype=np.int64), np.empty(m),
             np.empty(m), np.empty(n, dtype=np.int64), np.array([0.0, -1.0, np.inf, np.inf, -np.inf]))
    return (np.empty((n, m)), np.empty(m), inner, np.empty((n, d * m)), np.empty((subsets, 4 + 2 * d)),
            np.empty((2 * subsets, 2)))


@njit(cache=True, nogil=True, inline="always")
def capacity_margin(t, p, scratch):
    """Capacity margin (N) at position p (m), ignoring `bounds`; 0 when a cable has zero length."""
    cols, lengths, inner, extra, facets, _ = scratch
    if unit_columns(t, p, cols, lengths) < MIN_CABLE:
        return 0.0
    return margin_of_columns(t, cols, extra, 0, inner, facets)


@njit(cache=True, nogil=True)
def tracked_margin(t, p, gap, scratch):
    """`capacity_margin` at p, its minimum tracked to `gap` (N) for `facet_gradient` (a few more facets computed)."""
    track = scratch[2][15]
    track[0] = gap
    track[1] = -1.0  # (no facet unless this evaluation finds one)
    margin = capacity_margin(t, p, scratch)
    track[0] = 0.0
    return margin


@njit(cache=True, nogil=True, inline="always")
def bounded_margin(t, p, cap, floor, scratch):
    """`capacity_margin` M at p where only part of it is wanted: min(M, cap) (cap > 0), bit for bit when M < cap;
    once a facet is at or below `floor` (<= 0) its value instead, so the result is <= floor exactly when M is.

    Why: a search that asks only whether a point is on the other side of the boundary needs no more.  Facets
    whose slack cannot fall below the cap are skipped as those above the minimum are (inside, all but the
    negative ones), and the facets after one at or below the floor are not computed (outside).
    """
    track = scratch[2][15]
    track[3] = cap
    track[4] = floor
    margin = capacity_margin(t, p, scratch)
    track[3] = np.inf
    track[4] = -np.inf
    return margin


@njit(cache=True, nogil=True)
def ray_margin(t, p, e, scratch):
    """Capacity margin (N) at p, leaving in scratch the facet rates along unit e (for `ray_length`)."""
    cols, lengths, inner, extra, facets, _ = scratch
    if unit_columns(t, p, cols, lengths) < MIN_CABLE:
        return 0.0
    column_rates(t, p, e, lengths, extra)
    return margin_of_columns(t, cols, extra, 1, inner, facets)


@njit(cache=True, nogil=True)
def ball_margin(t, p, scratch):
    """Capacity margin (N) at p, leaving in scratch the facet Jacobians (for `ball_radius`)."""
    cols, lengths, inner, extra, facets, _ = scratch
    if unit_columns(t, p, cols, lengths) < MIN_CABLE:
        return 0.0
    column_jacobians(t, p, lengths, extra)
    return margin_of_columns(t, cols, extra, p.shape[0], inner, facets)


@njit(cache=True, nogil=True)
def margins_at(t, points, margins, inside):
    """Capacity margin of each position (rows of points, m) and feasibility including `bounds`."""
    scratch = new_scratch(t)
    for k in range(points.shape[0]):
        margins[k] = capacity_margin(t, points[k], scratch)
        inside[k] = margins[k] > 0.0 and box_margin(t.lower, t.upper, points[k]) > 0.0


@njit(cache=True, nogil=True, inline="always")
def _remainder(t, r, lengths):
    """Bound (N) of the second-order part of the drift after moving r (m): sum f_max stretch REMAINDER r^2 / (l - r)^2."""
    acc = 0.0
    for i in range(lengths.shape[0]):
        x = r / (max(lengths[i], MIN_CABLE) - r)
        acc += t.f_max[i] * t.stretch[i] * REMAINDER * x * x
    return acc


@njit(cache=True, nogil=True, inline="always")
def _lowest(t, pairs, count, r, lengths):
    """min over the (slack, rate) rows of slack - r rate, less the remainder: concave in r."""
    best = np.inf
    for k in range(count):
        best = min(best, pairs[k, 0] - r * pairs[k, 1])
    return best - _remainder(t, r, lengths)


@njit(cache=True, nogil=True, inline="always")
def remainder_curve(t, lengths):
    """(curve, shortest): the remainder is at least curve r^2 (r / (l - r) >= r / l); the shortest cable length
    (`lengths` at p, at least MIN_CABLE)."""
    shortest = np.inf
    curve = 0.0
    for i in range(lengths.shape[0]):
        length = max(lengths[i], MIN_CABLE)
        shortest = min(shortest, length)
        curve += REMAINDER * t.f_max[i] * t.stretch[i] / (length * length)
    return curve, shortest


@njit(cache=True, nogil=True, inline="always")
def row_root(slack, rate, curve):
    """The positive root of slack - r rate - curve r^2 (slack > 0, curve >= 0): a certified length ends before it."""
    if curve > 0.0:
        return 2.0 * slack / (rate + math.sqrt(rate * rate + 4.0 * curve * slack))
    return slack / rate if rate > 0.0 else np.inf


@njit(cache=True, nogil=True, inline="always")
def clearly_above(a, b, scale):
    """a > b by more than rounding (ROUNDING relative to `scale`, the size of the terms a and b came from)."""
    return a - b > ROUNDING * scale


@njit(cache=True, nogil=True, inline="always")
def certified_length(t, pairs, count, lengths):
    """Largest r found (from below) with every slack - r rate - remainder > 0; 0 when none is positive at r = 0.

    The function is concave, so a secant from a point where it is positive never overshoots far;
    each accepted r has been checked.  r stays below the shortest cable length, and below each row's root
    with the remainder's quadratic lower bound (a bracket near the root even where rates are negative): hi, the
    smallest.  A row whose bound is still clearly positive at the current hi has its root beyond it (concave,
    positive at 0): its root is not computed.  The search then never leaves [0, hi], where a row that lies clearly
    above the row of the smallest root at 0 and at hi (two lines) lies above it throughout: it never sets the
    minimum, and is dropped from `pairs` (the caller's scratch, reordered).  Both skips leave every value the search
    computes bit for bit as over all rows (ROUNDING keeps the comparisons far from rounding).
    """
    curve, shortest = remainder_curve(t, lengths)
    hi = 0.999 * shortest
    low = -1  # the row whose root is hi (-1: the cables' bound)
    least = np.inf
    for k in range(count):  # each row's slack - r rate - curve r^2 must stay positive: its root bounds r
        slack, rate = pairs[k, 0], pairs[k, 1]
        least = min(least, slack)
        if clearly_above(slack, hi * (rate + curve * hi), slack + hi * (abs(rate) + curve * hi)):
            continue
        root = row_root(slack, rate, curve)
        if root < hi:
            hi = root
            low = k
    value = least - _remainder(t, 0.0, lengths)  # (`_lowest` at 0)
    if not value > 0.0:
        return 0.0
    if low >= 0:  # drop the rows above row `low` on [0, hi]; the minimum at hi on the way (`_lowest` at hi)
        s_low, r_low = pairs[low, 0], pairs[low, 1]
        at_low = s_low - hi * r_low
        kept = 0
        least = np.inf
        for k in range(count):
            slack, rate = pairs[k, 0], pairs[k, 1]
            at_hi = slack - hi * rate
            least = min(least, at_hi)
            scale = slack + s_low + hi * (abs(rate) + abs(r_low))
            if k == low or not (clearly_above(slack, s_low, scale) and clearly_above(at_hi, at_low, scale)):
                pairs[kept, 0] = slack
                pairs[kept, 1] = rate
                kept += 1
        count = kept
        v_hi = least - _remainder(t, hi, lengths)
    else:
        v_hi = _lowest(t, pairs, count, hi, lengths)
    lo, v_lo = 0.0, value
    if v_hi > 0.0:
        return hi
    side = 0
    for _ in range(MAX_ITERATIONS_LENGTH):
        x = lo + v_lo * (hi - lo) / (v_lo - v_hi)
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        v = _lowest(t, pairs, count, x, lengths)
        lo, v_lo, hi, v_hi, side = illinois_update(x, v, v > 0.0, lo, v_lo, hi, v_hi, side)
        if hi - lo <= LENGTH_TOL * hi:
            break
    return lo


@njit(cache=True, nogil=True)
def ray_length(t, scratch, sign):
    """A length r with the margin positive on [p, p + r sign e], from the facet rates `ray_margin` left at p
    along e (0 when the margin there is not positive)."""
    _, lengths, _, _, facets, pairs = scratch
    count = 0
    for s in range(facets.shape[0]):
        if facets[s, 0] == np.inf:
            continue
        pairs[count, 0] = facets[s, 0]
        pairs[count, 1] = facets[s, 4] - sign * (facets[s, 3] + facets[s, 5])
        pairs[count + 1, 0] = facets[s, 1]
        pairs[count + 1, 1] = facets[s, 4] + sign * (facets[s, 3] - facets[s, 5])
        count += 2
    return certified_length(t, pairs, count, lengths)


@njit(cache=True, nogil=True)
def negative_ray_length(t, scratch, sign):
    """A length r with the margin negative on [p, p + r sign e], from the facet rates `ray_margin` left at p
    along e (0 unless some facet's slack there is negative).

    The mirrored bound keeps a negative slack negative: slack(r) <= slack + r (spread +- drift) + the
    remainder, and for r <= q l_min each r / (l_i - r) <= r / ((1 - q) l_i), so the remainder is at most
    K_q r^2 with K_q = sum REMAINDER f_max stretch / ((1 - q) l_i)^2.  The quadratic is solved in closed form for
    q = 1/2, 1/4, 1/10 and every facet side with a negative slack; the longest valid r is kept.
    """
    _, lengths, _, _, facets, _ = scratch
    k, shortest = remainder_curve(t, lengths)
    best = 0.0
    for s in range(facets.shape[0]):
        if facets[s, 0] == np.inf:
            continue
        for side in range(2):
            if facets[s, side] < 0.0:
                depth = -facets[s, side]
                rate = facets[s, 2] + (sign if side == 0 else -sign) * facets[s, 3]
                for q in (0.5, 0.25, 0.1):
                    best = max(best, min(row_root(depth, rate, k / ((1.0 - q) * (1.0 - q))), q * shortest))
    return best


@njit(cache=True, nogil=True)
def ball_radius(t, scratch, margin):
    """Radius of a ball around p where the margin keeps the sign of `margin`, from the facet Jacobians
    `ball_margin` left at p.

    Positive: every facet must stay positive, and the slack on the side +-c falls at most r (taut spread
    + |drift +- signed spread|) plus the remainder (module docstring); negative: one facet with a negative
    slack must stay negative, and its slack rises at most r (spread + |drift|) plus the remainder.
    """
    _, lengths, _, _, facets, pairs = scratch
    if margin == 0.0:
        return 0.0
    d = t.exits.shape[1]
    count = 0
    best = 0.0
    for s in range(facets.shape[0]):
        if facets[s, 0] == np.inf:
            continue
        drift = 0.0
        plus = 0.0
        minus = 0.0
        for k in range(d):
            drift += facets[s, 3 + k] ** 2
            plus += (facets[s, 3 + k] + facets[s, 4 + d + k]) ** 2
            minus += (facets[s, 3 + k] - facets[s, 4 + d + k]) ** 2
        if margin > 0.0:
            pairs[count, 0] = facets[s, 0]
            pairs[count, 1] = facets[s, 3 + d] + math.sqrt(plus)
            pairs[count + 1, 0] = facets[s, 1]
            pairs[count + 1, 1] = facets[s, 3 + d] + math.sqrt(minus)
            count += 2
        else:
            for side in range(2):
                if facets[s, side] < 0.0:
                    pairs[0, 0] = -facets[s, side]
                    pairs[0, 1] = facets[s, 2] + math.sqrt(drift)
                    best = max(best, certified_length(t, pairs, 1, lengths))
    if margin > 0.0:
        return certified_length(t, pairs, count, lengths)
    return best


@njit(cache=True, nogil=True)
def _facet_cables(t, row, nonbasis, cable_of, cables):
    """The n - 1 cables J of the subset in `row` of `margin_of_columns`' enumeration into cables (its basis's
    nonbasis and cable_of)."""
    n = t.w_mid.shape[0]
    for held in range(t.held_start.shape[0] - 1):
        size = held + 1
        supports = t.support_start[size + 1] - t.support_start[size]
        count = (t.held_start[held + 1] - t.held_start[held]) * supports
        if row >= count:
            row -= count
            continue
        ti = t.held_start[held] + row // supports
        si = t.support_start[size] + row % supports
        for r in range(held):
            cables[r] = nonbasis[t.helds[ti, r]]
        k = held
        for a in range(n):
            on_support = False
            for b in range(size):
                on_support = on_support or t.supports[si, b] == a
            if not on_support:
                cables[k] = cable_of[a]
                k += 1
        return



@njit(cache=True, nogil=True)
def facet_gradient(t, p, margin, gap, scratch, grad):
    """Gradient (N/m) of the capacity margin at p into grad, from the evaluation at p that just returned `margin`
    and left its minimum in scratch (`tracked_margin` with this gap, N, or `ball_margin`);
    False (grad undefined) at an edge: another facet (or the other side of the same one) within gap of it, a cable off
    the facet or a generator of the required set too near its plane, or no facet (rank < n).

    The active slack is c.X - sum_q |c.g_q| for the unit normal c of the cables J (c.a_i = 0 on J) and
    X = sum_{i not in J} (f_mid_i + f_half_i sign(c.a_i)) a_i + sum_{i in J} f_i a_i + w_mid with any f_i on J;
    c moves with p, dc.c = 0 and dc.a_i = -c.da_i on J.  Writing X - sum_q sign(c.g_q) g_q = lambda c +
    sum_{i in J} mu_i a_i, the dc terms collapse: d slack = c.dX - sum_{i in J} mu_i c.da_i (f_i = f_mid_i).
    """
    cols, lengths, inner, extra, _, _ = scratch
    _, _, _, _, _, nonbasis, work, perm, c, _, cables, _, on_c, force, cable_of, track = inner
    n, m = cols.shape
    d = p.shape[0]
    if track[1] < 0.0 or track[2] < margin + gap:
        return False
    _facet_cables(t, int(track[1]), nonbasis, cable_of, cables)
    for r in range(n - 1):
        for k in range(n):
            work[r, k] = cols[k, cables[r]]
    if not null_vector(work, n - 1, n, perm, c):
        return False
    norm = 0.0
    for k in range(n):
        norm += c[k] * c[k]
    norm = math.sqrt(norm)
    for k in range(n):
        c[k] /= norm
    for i in range(m):
        force[i] = t.f_mid[i]  # on J; off J f_half_i sign(c.a_i) follows
    reach = 0.0
    dot = 0.0
    for k in range(n):
        dot += c[k] * t.w_mid[k]
    for i in range(m):
        acc = 0.0
        for k in range(n):
            acc += c[k] * cols[k, i]
        on_c[i] = acc
        dot += t.f_mid[i] * acc
    for r in range(n - 1):
        on_c[cables[r]] = 0.0
    for i in range(m):
        reach += t.f_half[i] * abs(on_c[i])
    for g in range(t.w_gen.shape[1]):
        acc = 0.0
        for k in range(n):
            acc += c[k] * t.w_gen[k, g]
        reach -= abs(acc)
    if abs(2.0 * dot) < gap or abs(min(reach + dot, reach - dot) - margin) > gap:
        return False  # both sides of the facet active, or not the evaluation's minimum
    sigma = 1.0 if dot < 0.0 else -1.0  # the side reach - |dot|: c now its outward normal
    for k in range(n):
        c[k] *= sigma
    rhs = np.empty((n, 1))
    for k in range(n):
        rhs[k, 0] = t.w_mid[k]
    for i in range(m):
        on_c[i] *= sigma
        member = False
        for r in range(n - 1):
            member = member or cables[r] == i
        if not member:
            if abs(on_c[i]) <= SIGN_TOL:
                return False
            force[i] += t.f_half[i] if on_c[i] > 0.0 else -t.f_half[i]
        for k in range(n):
            rhs[k, 0] += force[i] * cols[k, i]
    for g in range(t.w_gen.shape[1]):
        acc = 0.0
        size = 0.0
        for k in range(n):
            acc += c[k] * t.w_gen[k, g]
            size += abs(t.w_gen[k, g])
        if abs(acc) <= SIGN_TOL * size and size > 0.0:
            return False
        for k in range(n):
            rhs[k, 0] -= (1.0 if acc > 0.0 else -1.0) * t.w_gen[k, g]
    for k in range(n):  # [c | a_J] (lambda, mu) = X - sum_q sign(c.g_q) g_q
        work[k, 0] = c[k]
        for r in range(n - 1):
            work[k, 1 + r] = cols[k, cables[r]]
    if eliminate(work, n, rhs, 1) == 0.0:
        return False
    back_substitute(work, n, rhs, 1)
    for r in range(n - 1):
        force[cables[r]] -= rhs[1 + r, 0]
    column_jacobians(t, p, lengths, extra)
    for k in range(d):
        acc = 0.0
        for i in range(m):
            rate = 0.0
            for j in range(n):
                rate += c[j] * extra[j, d * i + k]
            acc += force[i] * rate
        grad[k] = acc
    return True
