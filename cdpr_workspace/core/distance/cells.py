"""A certified radius from the closure status over cells (a cone of directions x a shell of distances).

The radii of `certify` say how far each surface keeps its sign; the closure tables then keep a
row while one term of each sign does.  That misses the order in which terms change sign: on a
redundant robot a minor's zero set crosses the interior where another term of the row has
already changed sign (the status holds there), and outside, near an edge, two surfaces must
change sign in turn.  Here a cell (a cone of axis e and tan of half-angle tau, distances
[t0, t1]) gets, for every surface, the sign it certainly has over the whole cell, or none; the
status is certain over the cell when every row of the tables has a certainly positive and a
certainly negative term (inside), or some row has all its terms certainly of one strict sign
(outside), or when the subsets of `union` settle it (outside also within the balls of `pinch`
around the zero-length points, where no sign test can), or (inside, m = n + 2) when one fixed
kernel vector is certainly positive over the cell (`kernel_certain`).  The rows hold for any
redundancy, also where minors vanish identically; the subsets settle cells near a curve where
n - 1 columns lose rank (every term of their row vanishes there, the status does not change);
the kernel vector settles cells where Gale vectors tie and every subset fails.

Sign over a cell.  A point of the cell is s (e + v), |v| <= tau, s in [t0 / sqrt(1 + tau^2), t1],
and p(s (e + v)) = p(0) + sum_k s^k (h_k(e) + grad h_k(e) . v + R_k) (`cones.cone_terms`,
`cones.remainders`), so p lies within tau max |G(s)| + b2 s1^2 + b3 s1^3 of the cubic
p(0) + sum_k h_k(e) s^k, G(s) = sum_k s^k grad_t h_k(e) the tangential gradient along the axis;
the ranges over the interval of that cubic and of both components of G are exact (ends and
critical points).  G vanishes at the foot point of a surface on the axis, so the bound is of
second order in tau there.
A surface whose sign-keeping radius (`certify`) reaches t1 keeps its sign without that.

Walk.  Each cone walks its shells outwards from the radius its parent cone reached: a cell
that is certain is passed and the next is twice as thick; when one is not, bisection finds how
far the status stays certain (to a quarter of the tolerance), and the cone is split there (its
children start where it stopped) after a ray is cast along its axis (a closer hit replaces the
best).  The bound is the smallest radius reached over the leaves.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..closure import row_sides
from .cones import (
    axis_jet,
    cone_axis,
    cone_terms,
    first_cover,
    push_children,
    remainders,
    stack_size,
    tangents,
)
from .scan import cast

#: The bisection of a cone's certain radius stops at shells this thin (times the tolerance), or
#: BRACKET times the cone's width there (its children start there and get nearer).
MIN_SHELL = 0.25
BRACKET = 0.25
#: Subdivision levels of the cells' cones at most (two more than `cones.MAX_DEPTH`: cones of 0.03 degree),
#: taken outside a robot without plane factors (`certify`): measured on turned spatial8, nine left 44 of its
#: 130 farthest outside points up to 2.4 mm short, eleven none; elsewhere MAX_DEPTH (with the flip sets
#: after them, deeper cells spent the budget elsewhere: 0.8 -> 17 mm at a point of suspended8 turned).
CELL_DEPTH = 11
CELL_STACK = stack_size(CELL_DEPTH)


@njit(cache=True, nogil=True)
def cubic_range(c0, c1, c2, c3, s0, s1):
    """(min, max) of c0 + c1 s + c2 s^2 + c3 s^3 over [s0, s1]: at the ends and critical points."""
    v0 = c0 + s0 * (c1 + s0 * (c2 + s0 * c3))
    v1 = c0 + s1 * (c1 + s1 * (c2 + s1 * c3))
    lo = min(v0, v1)
    hi = max(v0, v1)
    a = 3.0 * c3
    b = 2.0 * c2
    if a != 0.0:
        disc = b * b - 4.0 * a * c1
        if disc >= 0.0:
            sq = math.sqrt(disc)
            q = -0.5 * (b + (sq if b >= 0.0 else -sq))  # roots q / a and c1 / q, without cancellation
            for i in range(2):
                if i == 0:
                    r = q / a
                elif q != 0.0:
                    r = c1 / q
                else:
                    continue
                if s0 < r < s1:
                    v = c0 + r * (c1 + r * (c2 + r * c3))
                    lo = min(lo, v)
                    hi = max(hi, v)
    elif b != 0.0:
        r = -c1 / b
        if s0 < r < s1:
            v = c0 + r * (c1 + r * (c2 + r * c3))
            lo = min(lo, v)
            hi = max(hi, v)
    return lo, hi


@njit(cache=True, nogil=True)
def _combination_sign(values, terms, rem, tau, s0, s1, wa, a, wb, b):
    """The sign wa p_a + wb p_b certainly has over the cell, 0 when it may vanish there."""
    ta = terms[a]
    tb = terms[b]
    q1, q2, q3 = wa * ta[0, 0] + wb * tb[0, 0], wa * ta[1, 0] + wb * tb[1, 0], wa * ta[2, 0] + wb * tb[2, 0]
    u1, u2, u3 = wa * ta[0, 1] + wb * tb[0, 1], wa * ta[1, 1] + wb * tb[1, 1], wa * ta[2, 1] + wb * tb[2, 1]
    w1, w2, w3 = wa * ta[0, 2] + wb * tb[0, 2], wa * ta[1, 2] + wb * tb[1, 2], wa * ta[2, 2] + wb * tb[2, 2]
    lo, hi = cubic_range(wa * values[a] + wb * values[b], q1, q2, q3, s0, s1)
    # the tangential part G(s) . v, |v| <= tau: each component of G over the interval exactly
    lo1, hi1 = cubic_range(0.0, u1, u2, u3, s0, s1)
    lo2, hi2 = cubic_range(0.0, w1, w2, w3, s0, s1)
    g1 = max(-lo1, hi1)
    g2 = max(-lo2, hi2)
    r2 = abs(wa) * rem[a, 0] + abs(wb) * rem[b, 0]
    r3 = abs(wa) * rem[a, 1] + abs(wb) * rem[b, 1]
    err = tau * math.sqrt(g1 * g1 + g2 * g2) + r2 * s1 * s1 + r3 * s1 * s1 * s1
    return 1.0 if lo - err > 0.0 else (-1.0 if hi + err < 0.0 else 0.0)


@njit(cache=True, nogil=True)
def _cell_signs(values, radii, terms, rem, tau, s0, s1, signs):
    """signs[s] = the sign surface s certainly has over the cell, 0 when it may vanish there."""
    for s in range(values.shape[0]):
        c0 = values[s]
        if radii[s] >= s1:
            signs[s] = 1.0 if c0 > 0.0 else (-1.0 if c0 < 0.0 else 0.0)
        else:
            signs[s] = _combination_sign(values, terms, rem, tau, s0, s1, 1.0, s, 0.0, s)


@njit(cache=True, nogil=True)
def _axis_value(values, terms, s, x):
    """Surface s at distance x along the cone's axis."""
    return values[s] + x * (terms[s, 0, 0] + x * (terms[s, 1, 0] + x * terms[s, 2, 0]))


@njit(cache=True, nogil=True)
def _kernel_term(subset_surface, subset_sign, omit, i):
    """(sign, surface) of component i of the kernel vector x^(omit) of the cables other than `omit`
    (the Cramer vector of that subset, `union.subset_tables`; m = n + 2, subset m - 1 - omit)."""
    m = subset_surface.shape[0]
    pos = i if i < omit else i - 1
    return subset_sign[m - 1 - omit, pos], subset_surface[m - 1 - omit, pos]


@njit(cache=True, nogil=True)
def kernel_certain(values, terms, rem, tau, s0, s1, subset_surface, subset_sign, angles):
    """Inside, for m = n + 2: whether one fixed kernel vector lam_a x^(a) + lam_b x^(b) (two Cramer
    vectors, `_kernel_term`) is certainly positive over the cell, which proves closure there even
    where Gale vectors coincide (ties, where every subset fails).  The pair (a, b) is the one
    whose shared minor is largest at the middle of the cell, lam the bisector of the Gale
    vectors' angular range there.  `angles`: scratch, one per subset."""
    m = subset_surface.shape[0]
    if m == 0 or subset_surface.shape[1] != m - 1:
        return False
    mid = 0.5 * (s0 + s1)
    big = -1.0
    pa = 0
    pb = 1
    for a in range(m):
        for b in range(a + 1, m):
            v = abs(_axis_value(values, terms, _kernel_term(subset_surface, subset_sign, a, b)[1], mid))
            if v > big:
                big, pa, pb = v, a, b
    for i in range(m):
        xa = 0.0
        xb = 0.0
        if i != pa:
            w, s = _kernel_term(subset_surface, subset_sign, pa, i)
            xa = w * _axis_value(values, terms, s, mid)
        if i != pb:
            w, s = _kernel_term(subset_surface, subset_sign, pb, i)
            xb = w * _axis_value(values, terms, s, mid)
        angles[i] = math.atan2(xb, xa)
    # the largest circular gap between the angles; the occupied range is its complement
    gap = -1.0
    start = 0.0
    for i in range(m):
        nearest = 2.0 * math.pi
        for j in range(m):
            d = (angles[j] - angles[i]) % (2.0 * math.pi)
            if j != i and d < nearest:
                nearest = d
        if nearest > gap:
            gap = nearest
            start = angles[i] + nearest  # the range starts after the gap
    if gap <= math.pi:
        return False  # no open half-plane at the middle
    lam = start + 0.5 * (2.0 * math.pi - gap)
    la = math.cos(lam)
    lb = math.sin(lam)
    for i in range(m):
        wa, sa = (0.0, 0) if i == pa else _kernel_term(subset_surface, subset_sign, pa, i)
        wb, sb = (0.0, 0) if i == pb else _kernel_term(subset_surface, subset_sign, pb, i)
        if _combination_sign(values, terms, rem, tau, s0, s1, la * wa, sa, lb * wb, sb) <= 0.0:
            return False
    return True


@njit(cache=True, nogil=True)
def _cell_certain(caster, subsets, values, radii, terms, rem, tau, s0, t1, inside, signs, angles, apex, stats):
    """Whether the closure status is certain over the cell of the current cone, s in [s0, t1]: by
    the rows of the closure tables, or by the (n + 1)-cable subsets (`union`).

    The closure set is the union of the subsets' ones, and a subset is in closure when its one
    row, its Cramer values, has one strict sign: the row test with inside and outside exchanged
    (one subset certainly in closure settles inside; every subset certainly out settles outside,
    `subsets_out`, which also takes the balls of `pinch` around the zero-length points).
    """
    stats[4] += 1
    _cell_signs(values, radii, terms, rem, tau, s0, t1, signs)
    if status_certain(signs, caster.surface_index, caster.side_sign, inside):
        return True
    if subsets[0].shape[0] == 0:
        return False
    if inside:
        return (status_certain(signs, subsets[0], subsets[1], False)
                or kernel_certain(values, terms, rem, tau, s0, t1, subsets[0], subsets[1], angles))
    return subsets_out(signs, subsets[0], subsets[1], subsets[2], apex, tau, s0, t1)


@njit(cache=True, nogil=True)
def subsets_out(signs, subset_surface, subset_sign, pinch, apex, tau, s0, s1):
    """Outside: whether every subset is certainly out of closure over the cell (the cone of tan of
    half-angle tau, s in [s0, s1]): it has a value certainly of each sign, or the cell lies within
    one of its balls around the zero-length points (pinch[i, k], `pinch.pinch_radii`).  apex: per
    point c_i, its distance along the cone's axis from the query point and across it; a point
    s (e + v) of the cell is within sqrt((s - along)^2 + (s tau + across)^2) of c_i, largest at an
    end of [s0, s1]."""
    along, across = apex
    for k in range(subset_surface.shape[0]):
        pos, neg = row_sides(signs, subset_surface, subset_sign, k)
        if pos and neg:
            continue
        held = False
        for i in range(pinch.shape[0]):
            rho = pinch[i, k]
            if rho > 0.0:
                near = (s0 - along[i]) ** 2 + (s0 * tau + across[i]) ** 2
                far = (s1 - along[i]) ** 2 + (s1 * tau + across[i]) ** 2
                if max(near, far) < rho * rho:
                    held = True
                    break
        if not held:
            return False
    return True


@njit(cache=True, nogil=True)
def status_certain(signs, surface_index, side_sign, inside):
    """Whether surface signs (+-1, or 0 for unknown) settle the closure status: inside, every row has a
    certain term of each sign; outside, some row has all its terms certainly of one strict sign."""
    for j in range(surface_index.shape[0]):
        pos = False
        neg = False
        unknown = False
        terms = False
        for c in range(surface_index.shape[1]):
            if side_sign[j, c] == 0.0:
                continue  # an identically zero minor: never on either side
            terms = True
            v = side_sign[j, c] * signs[surface_index[j, c]]
            if v > 0.0:
                pos = True
            elif v < 0.0:
                neg = True
            else:
                unknown = True
        if not terms:
            continue
        if inside and not (pos and neg):
            return False
        if not inside and not unknown and pos != neg:
            return True
    return inside


@njit(cache=True, nogil=True)
def cell_radius(caster, proj, subsets, norms, radii, values, start, best, best_dir, inside, tol, stats, budget, depth):
    """Radius up to which the closure status certainly holds over every cone of an adaptive
    cover (see the module docstring), at most the best hit t; returns (radius, t, surface,
    budget left).  subsets: (subset_surface, subset_sign) of `union.subset_tables`, the balls of
    `pinch.pinch_radii`, the zero-length points c_i and the query point (scaled); radii: the
    surfaces' sign-keeping radii; start: a radius already certified in every direction; budget:
    cells at most; depth: subdivision levels of the cones (at most CELL_DEPTH)."""
    shifted = caster.shifted
    nsurf, nmono = shifted.shape
    dim = best_dir.shape[0]
    best_t, best_s = best
    de1 = np.empty(nmono)
    de2 = np.empty(nmono)
    e = np.empty(dim)
    e1 = np.zeros(dim)
    e2 = np.zeros(dim)
    terms = np.zeros((nsurf, 3, 3))
    rem = np.zeros((nsurf, 2))
    signs = np.empty(nsurf)
    angles = np.empty(subsets[0].shape[0])
    zero_length, u = subsets[3], subsets[4]
    along = np.empty(zero_length.shape[0])
    across = np.empty(zero_length.shape[0])
    apex = (along, across)
    stack = np.empty((CELL_STACK, 4, 3))
    n = first_cover(dim, stack)
    stack[:n, 3, 1] = start  # the radius each cone is certified to already
    stack[:n, 3, 2] = max(start, tol)  # and the thickness of its first shell
    radius = best_t
    while n > 0:
        n -= 1
        cone = stack[n].copy()
        t = cone[3, 1]
        if t >= best_t - tol or budget <= 0:
            radius = min(radius, t)
            continue
        tau = cone_axis(cone, dim, e)
        tangents(e, e1, e2)
        axis_jet(caster.tree, e, e1, e2, proj.mono, proj.dmono, de1, de2)
        for s in range(nsurf):
            cone_terms(shifted, s, caster.degree_start, proj.mono, de1, de2, terms[s])
            rem[s, 0], rem[s, 1] = remainders(norms[s], tau)
        for i in range(zero_length.shape[0]):
            a = 0.0
            for j in range(dim):
                a += (zero_length[i, j] - u[j]) * e[j]
            q = 0.0
            for j in range(dim):
                q += (zero_length[i, j] - u[j] - a * e[j]) ** 2
            along[i] = a
            across[i] = math.sqrt(q)
        shrink = 1.0 / math.sqrt(1.0 + tau * tau)
        h = cone[3, 2]
        t1 = t
        while t < best_t - tol and budget > 0:
            t1 = min(t + h, best_t - tol)
            budget -= 1
            if _cell_certain(caster, subsets, values, radii, terms, rem, tau, t * shrink, t1, inside, signs, angles,
                             apex, stats):
                t = t1
                h *= 2.0
                continue
            # how far the status stays certain: bisection, to a fraction of the cone's width at t
            while t1 - t > max(MIN_SHELL * tol, BRACKET * tau * t) and budget > 0:
                mid = 0.5 * (t + t1)
                budget -= 1
                if _cell_certain(caster, subsets, values, radii, terms, rem, tau, t * shrink, mid, inside, signs,
                                 angles, apex, stats):
                    t = mid
                else:
                    t1 = mid
            break
        if t >= best_t - tol or budget <= 0:
            radius = min(radius, t)
            continue
        hit_t, hit = cast(caster, e, inside, best_t)  # a closer boundary along the axis?
        stats[0] += 1
        if hit_t < best_t:
            best_t, best_s = hit_t, hit
            best_dir[:] = e
        if cone[3, 0] >= depth or n + 4 > CELL_STACK:
            radius = min(radius, t)
        else:
            first = n
            n = push_children(stack, n, cone, dim)
            stack[first:n, 3, 1] = t
            stack[first:n, 3, 2] = max(2.0 * (t1 - t), tol)  # the children's first shell
    return min(radius, best_t), best_t, best_s, budget
