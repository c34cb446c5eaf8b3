"""Balls around the zero-length points c_i = a_i - R b_i free of each subset's closure set, for the cells outside.

At c_i cable i has zero length: its column vanishes, and with it every minor that holds it.  An
(n + 1)-cable subset S holding i (`union`) has n of its n + 1 Cramer values among those, so near
c_i the sign tests of `cells` see n values near zero and cannot settle S however fine the cells
(measured on spatial8 turned by rpy (0.05, -0.04, 0.08): at each of the far outside points whose
bound fell short, the cells stalled within 35 mm of c_1 or c_7).  Upright, those minors factor
into planes through c_i (`factors`); turned, nothing factors.

Per point c_i and subset S, a radius (scaled units, at most PINCH_REACH) of a ball around c_i in
which S is certainly out of closure:

- S holds i.  Its value without column i keeps one sign sigma within its trust-region radius
  (`certify.quadratic_radius`).  The n others vanish at c_i (exactly: the column is zero; their
  computed constants are rounding of that zero, and are dropped) and S is in closure only where
  all n + 1 share one strict sign.  The directions around c_i are covered by cones (`cones`,
  subdivided up to PINCH_DEPTH); in a cone of axis e and tan of half-angle tau, a vanishing value
  P_j taken with the sign that differs from sigma satisfies, at s (e + v), |v| <= tau,
  P_j >= s (a_1 + a_2 s + a_3 s^2), a_k = sign h_k(e) - tau |g_k| - R_k as in the cone bound of
  `certify.cone_radius` (g_k the tangential gradient of h_k at e, R_1 = 0; its cubic without the
  constant, divided by s), so it is positive for 0 < s below the first root,
  and points of the cone nearer than that have such s (a_1 must exceed RISE_TOL times the gradient:
  arbitrarily near c_i the linear parts decide, beyond the rounding of the coefficients).  The
  radius of S is the smallest over the
  cones of the largest over its vanishing values; 0 when some cone of the deepest level has none
  (S's closure set may then reach c_i: turned spatial8 has closure points 0.1 mm from four of its
  c_i).  At c_i itself n values are zero, not of one strict sign.
- S does not hold i: the largest over pairs of its values of opposite signs at c_i of the smaller
  of their trust-region radii.

A cell of `cells` within one of these balls has S out of closure.  Computed once per model.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..rays import taylor_shift
from .certify import _first_root, quadratic_radius, surface_norms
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

#: Largest radius sought around each c_i (scaled units): far enough that the cells settle the rest
#: (measured on turned spatial8: 0.1 lets every far point reach its verified distance).
PINCH_REACH = 0.1
#: Subdivision levels of the cones around c_i: at 9, every subset of the c_i that the measurement
#: needs gets the whole reach (at 6, none does: the first-order margin is 0.3 % of the gradients).
PINCH_DEPTH = 9
PINCH_STACK = stack_size(PINCH_DEPTH)
#: A value of the subset vanishes at c_i when its constant is below this, relative to its largest
#: coefficient there (rounding is ~1e-14); otherwise the subset gets no ball (safe).
VANISH_TOL = 1e-9
#: Each radius is lowered by this (relative) for the rounding of its roots.
PINCH_MARGIN = 1e-9
#: A vanishing value rises in a cone only with a slope above this times its gradient: the sign near c_i
#: is then its linear part's whatever the rounding of the coefficients (~1e-13).  Measured on suspended8:
#: a slope near zero gave a ball of 4e-11 m around c_6 holding closure points of its subset.
RISE_TOL = 1e-6
#: Radii below this (scaled) are no use to the cells and are dropped.
PINCH_FLOOR = 1e-6


@njit(cache=True, nogil=True)
def _rise_radius(terms, sign, b2, b3, tau, limit, tmp):
    """Radius (at most limit) within which sign * P stays positive on the cone, P vanishing at its
    apex (terms: `cones.cone_terms`; b2, b3: `cones.remainders`); 0 when its slope may not be.
    The tangential part sum_k s^k grad h_k(e) . v, |v| <= tau, is at least -tau sum_k s^k |g_k|,
    g_k = (grad h_k(e) . e1, grad h_k(e) . e2)."""
    a1 = sign * terms[0, 0] - tau * math.sqrt(terms[0, 1] ** 2 + terms[0, 2] ** 2)
    if not a1 > RISE_TOL * math.sqrt(terms[0, 0] ** 2 + terms[0, 1] ** 2 + terms[0, 2] ** 2):
        return 0.0  # a slope at the rounding level of the gradient proves nothing
    a2 = sign * terms[1, 0] - tau * math.sqrt(terms[1, 1] ** 2 + terms[1, 2] ** 2) - b2
    a3 = sign * terms[2, 0] - tau * math.sqrt(terms[2, 1] ** 2 + terms[2, 2] ** 2) - b3
    return _first_root(a1, a2, a3, 0.0, limit, tmp)


@njit(cache=True, nogil=True)
def _surrounds_origin(shifted, surf, sign, keep, flip, dim):
    """Whether the origin is inside the convex hull of the gradients at the apex of the values of the
    subset row other than `keep`, each times flip * its sign; if not, some direction l has every
    flip * sign * grad . l <= 0 and each cone holding it fails at every depth (`_rise_radius`).  A
    filter for speed only: the cones decide the radius either way."""
    count = surf.shape[0]
    grads = np.zeros((count, 3))
    for p in range(count):
        for j in range(dim):
            grads[p, j] = flip * sign[p] * shifted[surf[p], 1 + j]
    facets = False
    for a in range(count):
        for b in range(a + 1, count):
            for c in range(b + 1, count) if dim == 3 else range(b, b + 1):
                if a == keep or b == keep or c == keep:
                    continue
                if dim == 3:
                    d1 = grads[b] - grads[a]
                    d2 = grads[c] - grads[a]
                    normal = np.array([d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2],
                                       d1[0] * d2[1] - d1[1] * d2[0]])
                else:
                    normal = np.array([grads[a, 1] - grads[b, 1], grads[b, 0] - grads[a, 0], 0.0])
                size = np.sqrt(np.sum(normal * normal))
                if size == 0.0:
                    continue
                above = False
                below = False
                for q in range(count):
                    if q != keep:
                        side = np.sum(normal * (grads[q] - grads[a])) / size
                        above = above or side > 1e-12
                        below = below or side < -1e-12
                if above and below:
                    continue  # not a face of the hull
                if not (above or below):
                    return False  # a flat hull: the origin is not inside
                outward = -1.0 if above else 1.0
                if not outward * np.sum(normal * grads[a]) / size > 0.0:
                    return False  # the origin is on or beyond this face
                facets = True
    return facets


@njit(cache=True, nogil=True)
def _vanishing_reach(shifted, norms, tree, degree_start, quadratic_vars, surf, sign, keep, dim):
    """The radius of a subset holding the cable at the apex (the origin of shifted; see the module
    docstring): surf, sign its row of the subset tables, keep the position of its value without
    that cable's column."""
    nmono = shifted.shape[1]
    c0 = sign[keep] * shifted[surf[keep], 0]
    if c0 == 0.0:
        return 0.0
    sigma = 1.0 if c0 > 0.0 else -1.0
    hess = np.empty((dim, dim))
    toward = np.empty(dim)
    rho = quadratic_radius(shifted, surf[keep], quadratic_vars, degree_start, norms[surf[keep]], PINCH_REACH, hess,
                             toward)
    for p in range(surf.shape[0]):
        if p != keep:
            big = np.max(np.abs(shifted[surf[p]]))
            if abs(shifted[surf[p], 0]) > VANISH_TOL * big:
                return 0.0  # not the exact zero it should be: no ball
    if not _surrounds_origin(shifted, surf, sign, keep, -sigma, dim):
        return 0.0  # a cone holding a direction with no rising value fails at any depth: skip the cones
    mono = np.empty(nmono)
    dmono = np.empty((nmono, dim))
    de1 = np.empty(nmono)
    de2 = np.empty(nmono)
    terms = np.empty((3, 3))
    tmp = np.empty(3)
    e = np.empty(dim)
    e1 = np.zeros(dim)
    e2 = np.zeros(dim)
    size = PINCH_STACK
    stack = np.empty((size, 4, 3))
    n = first_cover(dim, stack)
    while n > 0 and rho > 0.0:
        n -= 1
        cone = stack[n].copy()
        tau = cone_axis(cone, dim, e)
        tangents(e, e1, e2)
        axis_jet(tree, e, e1, e2, mono, dmono, de1, de2)
        best = 0.0
        for p in range(surf.shape[0]):
            if p == keep or best >= rho:
                continue
            s = surf[p]
            cone_terms(shifted, s, degree_start, mono, de1, de2, terms)
            b2, b3 = remainders(norms[s], tau)
            best = max(best, _rise_radius(terms, -sigma * sign[p], b2, b3, tau, rho, tmp))
        if best >= rho:
            continue
        if cone[3, 0] >= PINCH_DEPTH or n + 4 > size:
            rho = best
        else:
            n = push_children(stack, n, cone, dim)
    return rho


@njit(cache=True, nogil=True)
def _pair_reach(shifted, norms, degree_start, quadratic_vars, surf, sign, dim):
    """The radius of a subset not holding the cable at the apex: the largest over its pairs of values of
    opposite signs there of the smaller of their trust-region radii (both keep their signs within it)."""
    hess = np.empty((dim, dim))
    toward = np.empty(dim)
    radii = np.empty(surf.shape[0])
    for p in range(surf.shape[0]):
        radii[p] = quadratic_radius(shifted, surf[p], quadratic_vars, degree_start, norms[surf[p]], PINCH_REACH, hess,
                                    toward)
    best = 0.0
    for a in range(surf.shape[0]):
        for b in range(surf.shape[0]):
            if sign[a] * shifted[surf[a], 0] > 0.0 and sign[b] * shifted[surf[b], 0] < 0.0:
                best = max(best, min(radii[a], radii[b]))
    return best


@njit(cache=True, nogil=True)
def pinch_radii(coeffs, shift, tree, degree_start, weights, quadratic_vars, zero_length, subset_surface, subset_sign,
                subset_cables):
    """(m, nsub): per zero-length point c_i (rows of zero_length, scaled) and (n + 1)-cable subset (the
    tables of `union.subset_tables`, subset_cables[k, p] the cable whose column value p of subset k
    omits), the radius of the ball around c_i in which that subset is certainly out of closure
    (module docstring); coeffs: the surfaces, weights and quadratic_vars as in `DistanceTables`."""
    m, dim = zero_length.shape
    nsub = subset_surface.shape[0]
    out = np.zeros((m, nsub))
    shifted = np.empty(coeffs.shape)
    norms = np.empty((coeffs.shape[0], 3))
    apex = np.empty(dim)
    for i in range(m):
        apex[:] = zero_length[i]
        taylor_shift(coeffs, shift, apex, shifted)
        surface_norms(shifted, degree_start, weights, norms)
        for k in range(nsub):
            keep = -1
            for p in range(subset_cables.shape[1]):
                if subset_cables[k, p] == i:
                    keep = p
            if keep >= 0:
                r = _vanishing_reach(shifted, norms, tree, degree_start, quadratic_vars, subset_surface[k],
                                     subset_sign[k], keep, dim)
            else:
                r = _pair_reach(shifted, norms, degree_start, quadratic_vars, subset_surface[k], subset_sign[k], dim)
            out[i, k] = r * (1.0 - PINCH_MARGIN) if r > PINCH_FLOOR else 0.0
    return out
