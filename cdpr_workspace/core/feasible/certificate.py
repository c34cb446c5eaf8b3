"""Certified inside radius of the wrench-feasible set, facet by facet, each facet following its own normal.

Why: `margin.ball_radius` keeps the facet normals of the query point fixed, so it pays first order for the
cables on each facet and is 2-6 times short of the truth.  Here each facet is followed exactly to first order.

Derivation.  Columns a_i(x) (scaled unit wrenches), u0 = sum_i f_mid_i a_i + w_mid, box generators g_q.  For a
subset J of n - 1 cables let c~(x) be the generalised cross product of a_J(x): c~.y = det[A_J, y], zero when
A_J loses rank.  -W lies in Z(x) iff for every J and side sigma = +-1 the unnormalised slack
    S(x) = sum_{i not in J} f_half_i |c~.a_i| - sum_q |c~.g_q| - sigma c~.u0  >= 0
(a degenerate J gives 0 >= 0: harmless).  Fix signs at the query point p: s_i = sign(c.a_i(p)), t_q =
sign(c.g_q(p)).  |z| >= s z always and -|z| = -t z - 2 max(0, -t z), so with
    v(x) = sum_{i not in J} s_i f_half_i a_i(x) - sum_q t_q g_q - sigma u0(x),
    S(x) >= det[A_J(x), v(x)] - 2 sum_q max(0, -t_q det[A_J(x), g_q]).
Let c (unit), b_k (dual basis of a_J: b_k.a_l = delta_kl, b_k in span a_J) at p, T = [A_J(p), c]^-1 (rows b_k,
c; det T has the sign of c's orientation, which the sign choices absorb; k = n - 1), beta = (b_k.v(p)) and
w(x) = v(x) - A_J(x) beta = sum_i lambda_i a_i(x) + const, with the FIXED weights lambda_i = s_i f_half_i -
sigma f_mid_i off J and -sigma f_mid_i - beta_k on J.  Column operations leave the determinant alone, so
    F(x) = det[T A_J(x), T w(x)] = det [[K, y], [rho^T, Y]] = det K (Y - rho^T K^-1 y),
with K = B^T A_J(x) (k x k, I at p), rho = A_J(x)^T c, y = B^T w(x), Y = c.w(x) (B: the columns b_k).  At p, y = 0,
rho = 0, Y = phi (the facet's normalised slack) and the gradient of G = Y - rho^T K^-1 y is c^T Dw: the exact first
order of the slack with the facet's moving normal (the cables on J enter through lambda, at their own forces).
Bounds on the ball of radius r, for cable i at a distance <= r: length >= l_i - r, |a_i'| <= stretch_i /
(l_i - r), |a_i''| <= C stretch_i / (l_i - r)^2 (C = 2 / sqrt 3: |u''|^2 = sin^2 (1 + 3 cos^2) / l^4 for the unit
vector towards a fixed point; the mixed second derivative D^2 u[e1, e2] has the same bound, which the
rates' changes over the ball use), ||B|| <= ||T|| <= ||T||_F = sqrt(1 + trace G^-1) (G = A_J^T A_J); each rate is
also bounded by its value at p (a bound of the spectral norm of its exact Jacobian, from the Gram matrix) plus r
times the second-derivative bound.  Then
||K - I|| <= kappa = r |(|T a_j'|)_j| < 1 keeps det K > 0 and ||K^-1|| <= 1 / (1 - kappa), |rho| <= r |(|c.a_j'|)_j|,
|y| <= r |y'|, Y >= phi - r |c^T Dw| - r^2 sum_i |lambda_i| C stretch_i / (2 (l_i - r)^2), so
    G >= phi - r |c^T Dw| - r^2 [sum_i |lambda_i| C stretch_i / (2 (l_i - r)^2) + |rho'| |y'| / (1 - kappa)]
         - 2 sum_q max(0, |T g_q| (prod_j (1 + r |T a_j'|) - 1) - |c.g_q|) / (1 - kappa)^k
(the last term: a generator's sign may flip; the product bounds how far det[T A_J, T g_q] moves from c.g_q,
and det K >= (1 - kappa)^k).  The second-order term has no ||T|| on the normal's own curvature: only the
coupling of its rotation (rho) with the change of the forces on J (y) remains.  Each term grows with r, so the
largest r with a positive right-hand side is found from below (an iteration on the terms frozen at the last
checked r, each accepted r checked); near a smooth boundary
r -> phi / |c^T Dw|, the first-order distance to the moving facet.
Facets whose bound is poor (a nearly dependent a_J: K may turn singular) keep a radius
where the whole capacity margin M stays positive, for each facet's slack is at least M: the one `ball_radius`
certified, or M's Lipschitz bound (for every unit c, h_Z(x)(c) - h_-W(c) >= M(p) - sum_i f_max_i |c.(a_i(x) -
a_i(p))| >= M(p) - sum_i f_max_i stretch_i r / (l_i - r)).  So the radius is the min over facets and sides of
max(that fallback, the facet's radius): every facet stays non-negative on the open ball.  A subset degenerate at p
(a pivot of A_J^T A_J below GRAM_TOL; also the subsets of a 2R3T robot whose cables share platform points, at
every pose) or a non-positive slack makes the whole radius the fallback: `ball_radius`'s, as without this module.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .margin import MIN_CABLE, UNIT_CURVATURE, column_jacobians, unit_columns

#: A subset whose Cholesky pivot of A_J^T A_J falls below this (columns have norm >= 1) keeps the fallback: the
#: derivation takes B^T A_J = I at p, and its rounding grows with 1 / pivot (3.6e-5 measured at a pivot of 1e-10).
GRAM_TOL = 1e-6
#: Radii are solved from below to this absolute tolerance (m) plus 1e-4 relative, in at most RADIUS_STEPS steps.
RADIUS_TOL = 1e-7
RADIUS_STEPS = 12
#: Largest radius as a fraction of the shortest cable.
CABLE_FRACTION = 0.999


@njit(cache=True, nogil=True)
def new_certificate_scratch(t):
    """Scratch of `certified_radius`: per query (cols, lengths, jac, u0, index, aj, gram, inv, dots, on, v0, z0, z1,
    alam, tda, gcn, gb, gm, yq), per subset s (rows: idx, tnorm, dual, normal, lam0, lam1, gc, gcn, rspec, tg, cg), per side
    (phi, gw, estimate)."""
    n = t.w_mid.shape[0]
    m, d = t.exits.shape
    k = n - 1
    q = t.w_gen.shape[1]
    subsets = 1  # C(m, k)
    for a in range(k):
        subsets = subsets * (m - a) // (a + 1)
    query = (np.empty((n, m)), np.empty(m), np.empty((n, d * m)), np.empty(n), np.empty(k, dtype=np.int64),
             np.empty((n, k)), np.empty((k, k)), np.empty((k, k)), np.empty(m), np.empty(m, dtype=np.int64),
             np.empty(n), np.empty(k), np.empty(k), np.empty(m), np.empty(k), np.empty(k), np.empty((m, k, d)),
             np.empty((d, d)), np.empty((k, d)))
    rows = (np.empty((subsets, k), dtype=np.int64), np.empty(subsets), np.empty((subsets, n, k)),
            np.empty((subsets, n)), np.empty((subsets, m)), np.empty((subsets, m)), np.empty((subsets, m, d)),
            np.empty((subsets, k)), np.empty(subsets), np.empty((subsets, q)), np.empty((subsets, q)))
    sides = (np.empty(2 * subsets), np.empty(2 * subsets), np.empty(2 * subsets))
    return query, rows, sides


@njit(cache=True, nogil=True, inline="always")
def _spectral(gm, d):
    """Upper bound of the spectral norm of a matrix M from its d x d Gram matrix gm = M^T M (d <= 3): exact for
    d <= 2, else the square root of the smaller of Gershgorin's bound and the trace."""
    if d == 1:
        return math.sqrt(gm[0, 0])
    if d == 2:
        half = 0.5 * (gm[0, 0] - gm[1, 1])
        return math.sqrt(max(0.0, 0.5 * (gm[0, 0] + gm[1, 1]) + math.sqrt(half * half + gm[0, 1] ** 2)))
    best = 0.0
    trace = 0.0
    for i in range(d):
        row = 0.0
        for j in range(d):
            row += abs(gm[i, j])
        best = max(best, row)
        trace += gm[i, i]
    return math.sqrt(min(best, trace))


@njit(cache=True, nogil=True)
def lipschitz_radius(t, margin, lengths):
    """r with margin - sum_i f_max_i stretch_i r / (l_i - r) >= 0 (a lower bound: every l_i - r >= l_min - r)."""
    if not margin > 0.0:
        return 0.0
    shortest = np.inf
    rate = 0.0
    for i in range(lengths.shape[0]):
        shortest = min(shortest, lengths[i])
        rate += t.f_max[i] * t.stretch[i]
    return margin * shortest / (margin + rate)


@njit(cache=True, nogil=True)
def _facet_terms(t, r, gw, tnorm, index, tda, gcn, rspec, tby, alam, tg, cg, lengths):
    """(rate, second, flips) of the lower bound phi - r rate - r^2 second - flips of G on the ball of radius r
    (module docstring); second = inf when K may turn singular.  Each grows with r.

    gw = |c^T Dw|, tda_k >= ||T Da_jk||, gcn_k = |c^T Da_jk|, rspec >= ||(c^T Da_jk)_k||, tby >= ||B^T Dw|| at p
    (spectral norms; inf where not computed: the coarser bounds through ||T|| |a'| are used)."""
    k = index.shape[0]
    kappa2 = 0.0  # (||K - I||_F / r)^2
    rows2 = 0.0  # (|c^T A_J(x)| / r)^2, row by row
    curves2 = 0.0
    grow = 1.0  # prod (1 + r delta_k) over the cables of J
    for c in range(k):
        j = index[c]
        length = lengths[j] - r
        s = t.stretch[j]
        curve = UNIT_CURVATURE * s / (length * length)
        delta = min(tnorm * s / length, tda[c] + r * tnorm * curve)
        kappa2 += delta * delta
        grow *= 1.0 + r * delta
        row = min(s / length, gcn[c] + r * curve)
        rows2 += row * row
        curves2 += curve * curve
    kappa = r * math.sqrt(kappa2)
    rows = min(math.sqrt(rows2), rspec + r * math.sqrt(curves2))
    lin = 0.0
    quad = 0.0
    for i in range(lengths.shape[0]):
        length = lengths[i] - r
        lin += alam[i] * t.stretch[i] / length
        quad += alam[i] * t.stretch[i] / (length * length)
    rate = min(lin, gw)
    if not kappa < 1.0:
        return rate, np.inf, (np.inf if tg.shape[0] > 0 else 0.0)
    drift = min(tnorm * lin, tby + r * tnorm * UNIT_CURVATURE * quad)  # |d (B^T w)| over the ball
    second = 0.5 * UNIT_CURVATURE * quad + rows * drift / (1.0 - kappa)
    flips = 0.0
    for g in range(tg.shape[0]):
        flips += max(0.0, tg[g] * (grow - 1.0) - abs(cg[g]))
    return rate, second, 2.0 * flips / (1.0 - kappa) ** k


@njit(cache=True, nogil=True)
def _bound_at(t, r, phi, gw, tnorm, index, tda, gcn, rspec, tby, alam, tg, cg, lengths, remainder):
    """Whether the bound of G stays positive on the ball of radius r."""
    rate, second, flips = _facet_terms(t, r, gw, tnorm, index, tda, gcn, rspec, tby, alam, tg, cg, lengths)
    return _value(phi, r, rate, second, flips, remainder) > 0.0


@njit(cache=True, nogil=True, inline="always")
def _value(phi, r, rate, second, flips, remainder):
    """phi - r rate - r^2 second remainder - flips (remainder 0: the second-order term dropped)."""
    return phi - r * rate - (r * r * second * remainder if remainder > 0.0 else 0.0) - flips


@njit(cache=True, nogil=True, inline="always")
def _root(phi, rate, second, flips):
    """Positive root of phi - flips - r rate - r^2 second (0 when phi <= flips)."""
    head = phi - flips
    if not head > 0.0:
        return 0.0
    if second == 0.0:
        return head / rate if rate > 0.0 else np.inf
    return 2.0 * head / (rate + math.sqrt(rate * rate + 4.0 * head * second))


@njit(cache=True, nogil=True)
def _facet_radius(t, cap, phi, gw, tnorm, index, tda, gcn, rspec, tby, alam, tg, cg, lengths, remainder):
    """Largest r <= cap (from below) where phi - r rate - r^2 second - flips stays positive; cap when it does there.

    The terms grow with r, so the root with the terms frozen at an r above the answer is a certified radius,
    and with them frozen at a certified radius an upper bound: the two close in a few steps."""
    if not phi > 0.0:
        return 0.0
    lo = 0.0
    hi = cap
    for _ in range(RADIUS_STEPS):
        rate, second, flips = _facet_terms(t, hi, gw, tnorm, index, tda, gcn, rspec, tby, alam, tg, cg, lengths)
        if _value(phi, hi, rate, second, flips, remainder) > 0.0:
            return hi
        if second == np.inf and remainder > 0.0:
            hi = 0.5 * (lo + hi)
            continue
        r = min(hi, _root(phi, rate, second * remainder if remainder > 0.0 else 0.0, flips)) * (1.0 - 1e-9)
        rate, second, flips = _facet_terms(t, r, gw, tnorm, index, tda, gcn, rspec, tby, alam, tg, cg, lengths)
        if _value(phi, r, rate, second, flips, remainder) > 0.0:
            lo = max(lo, r)
        if second == np.inf and remainder > 0.0:
            hi = r
            continue
        up = _root(phi, rate, second * remainder if remainder > 0.0 else 0.0, flips)  # >= the answer: terms at r are no larger
        hi = min(hi, up)
        if hi - lo <= RADIUS_TOL + 1e-4 * lo:
            break
    return lo


@njit(cache=True, nogil=True)
def _dual_basis(cols, index, aj, gram, inv, dual, normal):
    """Dual basis (columns of dual, n x k) and unit normal of the columns cols[:, index] (copied to aj); returns
    trace G^-1, or -1 when A_J^T A_J has a pivot below GRAM_TOL."""
    n = cols.shape[0]
    k = index.shape[0]
    for r in range(n):
        for a in range(k):
            aj[r, a] = cols[r, index[a]]
    for a in range(k):  # Cholesky of G = A_J^T A_J, lower triangle; the diagonal keeps the reciprocals
        for b in range(a + 1):
            acc = 0.0
            for r in range(n):
                acc += aj[r, a] * aj[r, b]
            for c in range(b):
                acc -= gram[a, c] * gram[b, c]
            if a == b:
                if acc < GRAM_TOL:
                    return -1.0
                gram[a, a] = 1.0 / math.sqrt(acc)
            else:
                gram[a, b] = acc * gram[b, b]
    for col in range(k):  # inv = G^-1 column by column: L y = e, L^T x = y
        for a in range(col):
            inv[a, col] = 0.0
        for a in range(col, k):
            acc = 1.0 if a == col else 0.0
            for c in range(col, a):
                acc -= gram[a, c] * inv[c, col]
            inv[a, col] = acc * gram[a, a]
        for a in range(k - 1, -1, -1):
            acc = inv[a, col]
            for c in range(a + 1, k):
                acc -= gram[c, a] * inv[c, col]
            inv[a, col] = acc * gram[a, a]
    trace = 0.0
    best = -1.0  # normal: the column of I - dual A_J^T with the largest diagonal (c c^T is that projector)
    pick = 0
    for a in range(k):
        trace += inv[a, a]
    for r in range(n):
        diag = 1.0
        for a in range(k):
            acc = 0.0
            for b in range(k):
                acc += aj[r, b] * inv[b, a]
            dual[r, a] = acc
            diag -= acc * aj[r, a]
        if diag > best:
            best = diag
            pick = r
    for r in range(n):
        normal[r] = 1.0 if r == pick else 0.0
    for _ in range(2):  # project e_pick off span a_J, then the result again (rounding)
        for a in range(k):
            acc = 0.0
            for r in range(n):
                acc += aj[r, a] * normal[r]
            for r in range(n):
                normal[r] -= dual[r, a] * acc
        norm = 0.0
        for r in range(n):
            norm += normal[r] * normal[r]
        inv_norm = 1.0 / math.sqrt(norm)
        for r in range(n):
            normal[r] *= inv_norm
    return trace


@njit(cache=True, nogil=True)
def _subset(t, cols, jac, u0, index, work, s, rows):
    """Row s of the per-subset tables for the cables `index`: normal, dual basis, the weights lambda = lam0 +
    sigma lam1 of both sides, the normal's rates; returns (reach, drift): phi = reach - sigma drift; tnorm -1
    when the subset is degenerate."""
    aj, gram, inv, dots, on, v0, z0, z1, gm = work
    idx, tnorms, duals, normals, lam0, lam1, gcs, gcns, rspecs, tgs, cgs = rows
    n, m = cols.shape
    k = index.shape[0]
    d = jac.shape[1] // m
    q = t.w_gen.shape[1]
    dual = duals[s]
    normal = normals[s]
    idx[s] = index
    trace = _dual_basis(cols, index, aj, gram, inv, dual, normal)
    if trace < 0.0:
        tnorms[s] = -1.0
        return 0.0, 0.0
    tnorms[s] = math.sqrt(1.0 + trace)
    for i in range(m):
        acc = 0.0
        for r in range(n):
            acc += normal[r] * cols[r, i]
        dots[i] = acc
        on[i] = -1
    for a in range(k):
        on[index[a]] = a
    reach = 0.0
    for i in range(m):
        if on[i] < 0:
            reach += t.f_half[i] * abs(dots[i])
    for g in range(q):
        acc = 0.0
        for r in range(n):
            acc += normal[r] * t.w_gen[r, g]
        cgs[s, g] = acc
        reach -= abs(acc)
    drift = 0.0
    for r in range(n):
        drift += normal[r] * u0[r]
    # beta = beta0 - sigma beta1: z0 = B^T v0 (v0 = sum_{off J} s_i f_half_i a_i - sum_q t_q g_q), z1 = B^T u0
    for r in range(n):
        acc = 0.0
        for i in range(m):
            if on[i] < 0:
                acc += (t.f_half[i] if dots[i] >= 0.0 else -t.f_half[i]) * cols[r, i]
        for g in range(q):
            acc -= (1.0 if cgs[s, g] >= 0.0 else -1.0) * t.w_gen[r, g]
        v0[r] = acc
    for a in range(k):
        acc0 = 0.0
        acc1 = 0.0
        for r in range(n):
            acc0 += dual[r, a] * v0[r]
            acc1 += dual[r, a] * u0[r]
        z0[a] = acc0
        z1[a] = acc1
    for g in range(q):
        acc = cgs[s, g] ** 2
        for a in range(k):
            acc2 = 0.0
            for r in range(n):
                acc2 += dual[r, a] * t.w_gen[r, g]
            acc += acc2 * acc2
        tgs[s, g] = math.sqrt(acc)
    for i in range(m):
        if on[i] < 0:
            lam0[s, i] = t.f_half[i] if dots[i] >= 0.0 else -t.f_half[i]
            lam1[s, i] = -t.f_mid[i]
        else:
            lam0[s, i] = -z0[on[i]]
            lam1[s, i] = -t.f_mid[i] + z1[on[i]]
        for e in range(d):  # the normal's rates at p: gc_i = Da_i^T c
            acc = 0.0
            for r in range(n):
                acc += jac[r, d * i + e] * normal[r]
            gcs[s, i, e] = acc
    for a in range(k):
        acc = 0.0
        for e in range(d):
            acc += gcs[s, index[a], e] ** 2
        gcns[s, a] = math.sqrt(acc)
    for e in range(d):
        for f in range(d):
            acc = 0.0
            for a in range(k):
                acc += gcs[s, index[a], e] * gcs[s, index[a], f]
            gm[e, f] = acc
    rspecs[s] = _spectral(gm, d)
    return reach, drift


@njit(cache=True, nogil=True)
def certified_radius(t, position, margin, fallback, cap, remainder, scratch):
    """Radius (m) of an open ball around `position` free of infeasible points (`bounds` not included), at most
    `cap`; 0 when margin <= 0.

    margin: the capacity margin at position (N); fallback: a radius already certified for the whole margin
    (`margin.ball_radius`), which every facet may keep; remainder = 1 (the tests scale it to show it is needed).
    First every subset's slack and first-order radius phi / |c^T Dw|; then the sides in the order of that radius
    (the nearest facets first bring the answer down early, so most of the others pass one test at it).
    """
    query, rows, sides = scratch
    cols, lengths, jac, u0, index, aj, gram, inv, dots, on, v0, z0, z1, alam, tda, gcn, gb, gm, yq = query
    idx, tnorms, duals, normals, lam0, lam1, gcs, gcns, rspecs, tgs, cgs = rows
    phis, gws, estimates = sides
    work = (aj, gram, inv, dots, on, v0, z0, z1, gm)
    if not margin > 0.0:
        return 0.0
    n, m = cols.shape
    d = position.shape[0]
    k = n - 1
    shortest = unit_columns(t, position, cols, lengths)
    if shortest < MIN_CABLE:
        return 0.0
    column_jacobians(t, position, lengths, jac)
    for r in range(n):
        acc = t.w_mid[r]
        for i in range(m):
            acc += cols[r, i] * t.f_mid[i]
        u0[r] = acc
    cheap = max(fallback, lipschitz_radius(t, margin, lengths))
    cur = min(cap, CABLE_FRACTION * shortest)
    if cheap >= cur:
        return cur
    for a in range(k):
        index[a] = a
    count = 0
    while True:  # pass 1: every subset, in lexicographic order
        reach, drift = _subset(t, cols, jac, u0, index, work, count // 2, rows)
        s = count // 2
        for side in range(2):
            sigma = 1.0 if side == 0 else -1.0
            phi = reach - sigma * drift
            phis[count + side] = phi
            if tnorms[s] < 0.0 or not phi > 0.0:
                return cheap  # a degenerate subset or a non-positive slack keeps the fallback only
            acc2 = 0.0
            for e in range(d):
                acc = 0.0
                for i in range(m):
                    acc += (lam0[s, i] + sigma * lam1[s, i]) * gcs[s, i, e]
                acc2 += acc * acc
            gws[count + side] = math.sqrt(acc2)
            estimates[count + side] = phi / gws[count + side] if acc2 > 0.0 else np.inf
        count += 2
        a = k - 1
        while a >= 0 and index[a] == m - k + a:
            a -= 1
        if a < 0:
            break
        index[a] += 1
        for b in range(a + 1, k):
            index[b] = index[b - 1] + 1
    order = np.argsort(estimates[:count])
    owner = -1  # the subset whose dual rates gb holds
    for o in range(count):  # pass 2: the sides by their first-order radius
        row = order[o]
        s = row // 2
        sigma = 1.0 if row % 2 == 0 else -1.0
        phi = phis[row]
        for i in range(m):
            alam[i] = abs(lam0[s, i] + sigma * lam1[s, i])
        for a in range(k):
            tda[a] = np.inf
        tnorm = tnorms[s]
        if _bound_at(t, cur, phi, gws[row], tnorm, idx[s], tda, gcns[s], rspecs[s], np.inf, alam, tgs[s], cgs[s],
                     lengths, remainder):
            continue  # this side's radius is at least cur, even with the coarse rates of the dual basis
        if owner != s:  # the dual basis' rates: gb_i,a = Da_i^T b_a
            owner = s
            dual = duals[s]
            for i in range(m):
                for e in range(d):
                    for a in range(k):
                        acc = 0.0
                        for r in range(n):
                            acc += jac[r, d * i + e] * dual[r, a]
                        gb[i, a, e] = acc
        for a in range(k):  # ||T Da_j||: rows c^T Da_j and b_b^T Da_j
            j = idx[s, a]
            for e in range(d):
                for f in range(d):
                    acc = gcs[s, j, e] * gcs[s, j, f]
                    for b in range(k):
                        acc += gb[j, b, e] * gb[j, b, f]
                    gm[e, f] = acc
            tda[a] = _spectral(gm, d)
        for e in range(d):  # ||B^T Dw||: rows sum_i lambda_i b_a^T Da_i
            for a in range(k):
                acc2 = 0.0
                for i in range(m):
                    acc2 += (lam0[s, i] + sigma * lam1[s, i]) * gb[i, a, e]
                yq[a, e] = acc2
        for e in range(d):
            for f in range(d):
                acc = 0.0
                for a in range(k):
                    acc += yq[a, e] * yq[a, f]
                gm[e, f] = acc
        tby = _spectral(gm, d)
        r_side = _facet_radius(t, cur, phi, gws[row], tnorm, idx[s], tda, gcns[s], rspecs[s], tby, alam, tgs[s],
                               cgs[s], lengths, remainder)
        cur = min(cur, max(cheap, r_side))
        if cur <= cheap:
            return cheap
    return cur
