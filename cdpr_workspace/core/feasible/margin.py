"""Capacity margin: exact wrench feasibility by hyperplane shifting, and its Lipschitz certificates.

The available wrench set is the zonotope Z = {A^T f : f_min <= f <= f_max}.  Every facet of Z
is parallel to n - 1 independent cable columns a_J; its normal c_J is a null vector of A_J^T.
The required set W is a box (shifted by gravity), and -W lies in Z iff for every J

    sum_i |c.a_i| f_half_i - sum_q |c.g_q| - |c.(A^T f_mid + w_mid)|  >=  0     (c = c_J / |c_J|),

(g_q: the box's half-width generators).  The smallest left-hand side is the capacity margin M
(Guay et al. 2014): the distance (in the scaled wrench space, N) from the worst wrench of -W to
the boundary of Z when positive, a negative number when some wrench is out of reach.

Certificates.  With M* = min over all unit c of (h_Z(c) - h_-W(c)), M* = M where M > 0 and
M* <= M < 0 elsewhere, and M* changes by at most the Hausdorff distance between the zonotopes,
<= sum_i f_max_i stretch_i |u_i(p') - u_i(p)|.  So a point with margin M keeps its sign within
the ball (or segment) where that sum stays below |M| (`ball_radius`, `segment_step`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..linalg import swap_rows

#: A cable subset whose elimination meets a pivot below this spans no facet (columns are unit wrenches).
PIVOT_TOL = 1e-10
#: Gauss-Jordan pivots below this mean A^T has rank < n at the pose (no interior, margin 0).
BASIS_TOL = 1e-9
#: Shorter cables (m) make the pose singular: margin 0, no certificate.
MIN_CABLE = 1e-9


@njit(cache=True, nogil=True)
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
        if length < MIN_CABLE:
            length = MIN_CABLE
        ux /= length
        uy /= length
        uz /= length
        bx = t.rb[i, 0] / t.rho
        by = t.rb[i, 1] / t.rho
        bz = t.rb[i, 2] / t.rho
        mx = by * uz - bz * uy
        my = bz * ux - bx * uz
        mz = bx * uy - by * ux
        if t.code == 0:  # 2T
            cols[0, i] = ux
            cols[1, i] = uy
        elif t.code == 1:  # 1R2T
            cols[0, i] = ux
            cols[1, i] = uy
            cols[2, i] = mz
        elif t.code == 2:  # 3T
            cols[0, i] = ux
            cols[1, i] = uy
            cols[2, i] = uz
        elif t.code == 4:  # 3R3T
            cols[0, i] = ux
            cols[1, i] = uy
            cols[2, i] = uz
            cols[3, i] = mx
            cols[4, i] = my
            cols[5, i] = mz
        else:  # 2R3T: projected onto the complement of the platform-line twist
            for k in range(5):
                pr = t.projection[k]
                cols[k, i] = pr[0] * ux + pr[1] * uy + pr[2] * uz + pr[3] * mx + pr[4] * my + pr[5] * mz
    return shortest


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


@njit(cache=True, nogil=True)
def reduce_to_basis(cols, t, jordan, coord, gram):
    """Gauss-Jordan with complete pivoting on [A^T | I] (n x (m + n)): picks n basis cables B.

    Afterwards jordan[:, :m] = C = B^-1 A^T (unit column s at basis cable s), jordan[:, m] =
    B^-1 (A^T f_mid + w_mid), jordan[:, m+1:] = B^-1 g_q; coord[i] = the basis coordinate of
    cable i (-1 when it is not in the basis); gram = B^-1 B^-T.  False when A^T has rank < n.
    """
    n, m = cols.shape
    q = t.w_gen.shape[1]
    width = m + 1 + q
    for r in range(n):
        acc = t.w_mid[r]
        for i in range(m):
            jordan[r, i] = cols[r, i]
            acc += cols[r, i] * t.f_mid[i]
        jordan[r, m] = acc
        for g in range(q):
            jordan[r, m + 1 + g] = t.w_gen[r, g]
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
def margin_of_columns(t, cols, scratch):
    """Capacity margin (N) of the unit wrenches `cols` (n x m) against the required set.

    The facet normal of subset J is c = B^-T e with e orthogonal to the columns of C over J:
    e vanishes on the basis coordinates of J's basis cables, so it lives on the 1 + |J - B|
    others and is a null vector of a tiny system; then c.a_i = e.C_i and |c|^2 = e.G e.
    0 when A^T has rank < n (a flat available set has no interior).
    """
    jordan, coord, gram, work, perm, e, support, used, basis = scratch
    n, m = cols.shape
    q = t.w_gen.shape[1]
    if not reduce_to_basis(cols, t, jordan, coord, gram):
        return 0.0
    for i in range(m):
        if coord[i] >= 0:
            basis[coord[i]] = i
    best = np.inf
    k = t.subsets.shape[1]
    for s in range(t.subsets.shape[0]):
        for c in range(n):
            used[c] = False
        extra = 0
        for r in range(k):
            j = t.subsets[s, r]
            if coord[j] >= 0:
                used[coord[j]] = True
            else:
                perm[n - 1 - extra] = j  # the subset's cables outside the basis, kept at the end of perm
                extra += 1
        size = 0
        for c in range(n):
            if not used[c]:
                support[size] = c
                size += 1
        if extra == 0:
            e[0] = 1.0
        elif extra == 1:  # e orthogonal to one 2-vector
            j = perm[n - 1]
            e[0] = jordan[support[1], j]
            e[1] = -jordan[support[0], j]
            if abs(e[0]) + abs(e[1]) < PIVOT_TOL:
                continue
        elif extra == 2:  # e orthogonal to two 3-vectors: their cross product
            j1 = perm[n - 1]
            j2 = perm[n - 2]
            x0, x1, x2 = jordan[support[0], j1], jordan[support[1], j1], jordan[support[2], j1]
            y0, y1, y2 = jordan[support[0], j2], jordan[support[1], j2], jordan[support[2], j2]
            e[0] = x1 * y2 - x2 * y1
            e[1] = x2 * y0 - x0 * y2
            e[2] = x0 * y1 - x1 * y0
            if abs(e[0]) + abs(e[1]) + abs(e[2]) < PIVOT_TOL:
                continue
        else:
            for r in range(extra):
                j = perm[n - 1 - r]
                for c in range(size):
                    work[r, c] = jordan[support[c], j]
            if not null_vector(work, extra, size, perm, e):
                continue
        norm2 = 0.0
        for a in range(size):
            for b in range(size):
                norm2 += e[a] * e[b] * gram[support[a], support[b]]
        reach = 0.0
        for a in range(size):  # the basis cables off the subset: C_i is a unit vector there
            reach += abs(e[a]) * t.f_half[basis[support[a]]]
        for i in range(m):
            if coord[i] < 0:
                dot = 0.0
                for a in range(size):
                    dot += e[a] * jordan[support[a], i]
                reach += abs(dot) * t.f_half[i]
        for g in range(q):
            dot = 0.0
            for a in range(size):
                dot += e[a] * jordan[support[a], m + 1 + g]
            reach -= abs(dot)
        dot = 0.0
        for a in range(size):
            dot += e[a] * jordan[support[a], m]
        slack = (reach - abs(dot)) / math.sqrt(norm2)
        if slack < best:
            best = slack
    return best if best < np.inf else 0.0


@njit(cache=True, nogil=True)
def new_scratch(n, m, q):
    """(cols, lengths, inner) for `capacity_margin`; inner is the scratch of `margin_of_columns`:
    (jordan, coord, gram, work, perm, e, support, used, basis)."""
    inner = (np.empty((n, m + 1 + q + n)), np.empty(m, dtype=np.int64), np.empty((n, n)), np.empty((n, n)),
             np.empty(n, dtype=np.int64), np.empty(n), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.bool_),
             np.empty(n, dtype=np.int64))
    return np.empty((n, m)), np.empty(m), inner


@njit(cache=True, nogil=True)
def capacity_margin(t, p, scratch):
    """Capacity margin (N) at position p (m), ignoring `bounds`; 0 when a cable has zero length."""
    cols, lengths, inner = scratch
    if unit_columns(t, p, cols, lengths) < MIN_CABLE:
        return 0.0
    return margin_of_columns(t, cols, inner)


@njit(cache=True, nogil=True)
def box_margin(t, p):
    """Signed distance (m) from p to the faces of the `bounds` box: > 0 inside (inf without a box)."""
    best = np.inf
    for j in range(p.shape[0]):
        best = min(best, p[j] - t.lower[j], t.upper[j] - p[j])
    return best


@njit(cache=True, nogil=True)
def margins_at(t, points, margins, inside):
    """Capacity margin of each position (rows of points, m) and feasibility including `bounds`."""
    scratch = new_scratch(t.w_mid.shape[0], t.exits.shape[0], t.w_gen.shape[1])
    for k in range(points.shape[0]):
        margins[k] = capacity_margin(t, points[k], scratch)
        inside[k] = margins[k] > 0.0 and box_margin(t, points[k]) > 0.0


@njit(cache=True, nogil=True)
def _chord(p, q, e, r):
    """|u(p + r e) - u(p)| for the unit vector u(x) from x towards q."""
    d = p.shape[0]
    l0 = 0.0
    l1 = 0.0
    for j in range(d):
        l0 += (q[j] - p[j]) ** 2
        l1 += (q[j] - p[j] - r * e[j]) ** 2
    l0 = math.sqrt(l0)
    l1 = math.sqrt(l1)
    if l0 < MIN_CABLE or l1 < MIN_CABLE:
        return 2.0
    acc = 0.0
    for j in range(d):
        acc += ((q[j] - p[j]) / l0 - (q[j] - p[j] - r * e[j]) / l1) ** 2
    return math.sqrt(acc)


@njit(cache=True, nogil=True)
def segment_drift(t, p, e, r):
    """Bound (N) on how far the margin can move between p and p + r e (e unit): sum f_max stretch |du|."""
    acc = 0.0
    for i in range(t.exits.shape[0]):
        acc += t.f_max[i] * t.stretch[i] * _chord(p, t.exits[i], e, r)
    return acc


@njit(cache=True, nogil=True)
def segment_step(t, p, e, margin, lengths):
    """A length r > 0 such that the margin keeps the sign of `margin` on [p, p + r e].

    Each |u_i(p + s e) - u_i(p)| grows with s (the angle the segment subtends at the cable's
    exit grows), so checking the end of the segment certifies all of it.  `lengths` are the
    cable lengths at p (from `unit_columns`).
    """
    target = abs(margin)
    if target == 0.0:
        return 0.0
    rate = 0.0
    for i in range(t.exits.shape[0]):
        rate += t.f_max[i] * t.stretch[i] / max(lengths[i], MIN_CABLE)
    r = target / rate  # the first-order step; grow or shrink it while the exact drift allows
    for _ in range(8):
        drift = segment_drift(t, p, e, r)
        if drift < target:
            if drift > 0.9 * target:
                return r
            grown = r * min(4.0, 0.95 * target / max(drift, 1e-300))
            if segment_drift(t, p, e, grown) < target:
                r = grown
                continue
            return r
        r *= 0.95 * target / drift
    return r if segment_drift(t, p, e, r) < target else 0.0


@njit(cache=True, nogil=True)
def ball_drift(t, p, r, lengths):
    """Bound (N) on how far the margin can move within the ball of radius r around p."""
    acc = 0.0
    for i in range(t.exits.shape[0]):
        x = r / max(lengths[i], MIN_CABLE)
        chord = 2.0 if x >= 1.0 else math.sqrt(2.0 - 2.0 * math.sqrt(1.0 - x * x))
        acc += t.f_max[i] * t.stretch[i] * chord
    return acc


@njit(cache=True, nogil=True)
def ball_radius(t, p, margin, lengths):
    """Largest r (to 1e-3 relative, from below) with the margin keeping its sign in the ball B(p, r)."""
    target = abs(margin)
    if target == 0.0:
        return 0.0
    lo = 0.0
    hi = np.inf
    for i in range(lengths.shape[0]):
        hi = min(hi, lengths[i])
    if ball_drift(t, p, hi, lengths) < target:
        return hi  # then the chord bound saturates only beyond the nearest exit; stay below it
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if ball_drift(t, p, mid, lengths) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-3 * hi:
            break
    return lo
