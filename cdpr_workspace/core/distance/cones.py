"""Cones of directions around a query point: the adaptive cover of the sphere (octahedron
triangles, or arcs in the plane) that the certificate subdivides, stacked as (4, 3) arrays:
rows 0-2 the triangle's corners (or [0, :2] the arc's angles), [3, 0] the depth, [3, 1:] free
for the caller."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..monomials import monomial_jet

#: Subdivision levels below the octahedron faces (or quadrant arcs): 2^-9 of a right angle,
#: cones of 0.1 degree, where the second-order bound is within 1e-6 of the radius.
MAX_DEPTH = 9


def stack_size(depth: int) -> int:
    """Stack depth of a subdivision down to `depth`: three siblings wait per level, plus the first cover."""
    return 8 + 3 * (depth + 1) + 4


#: The stack of a subdivision down to MAX_DEPTH.
STACK_SIZE = stack_size(MAX_DEPTH)


@njit(cache=True, nogil=True)
def axis_jet(tree, e, e1, e2, mono, dmono, de1, de2):
    """Monomials at e and their derivatives along the tangents e1, e2."""
    monomial_jet(tree, e, mono, dmono)
    for a in range(mono.shape[0]):
        x = 0.0
        y = 0.0
        for j in range(e.shape[0]):
            x += dmono[a, j] * e1[j]
            y += dmono[a, j] * e2[j]
        de1[a] = x
        de2[a] = y


@njit(cache=True, nogil=True)
def tangents(e, e1, e2):
    """Orthonormal e1, e2 perpendicular to unit e (e2 zero in the plane), e1 from the axis least along e."""
    if e.shape[0] == 3:
        e1[:] = 0.0
        e1[0 if abs(e[0]) < 0.6 else 1] = 1.0
    tangent_basis(e, e1, e2)


@njit(cache=True, nogil=True)
def tangent_basis(d, e1, e2):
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


@njit(cache=True, nogil=True)
def first_cover(dim, stack):
    """The first cones onto the stack: the 8 octahedron faces, or 4 quadrant arcs (as angles)."""
    if dim == 2:
        for k in range(4):
            stack[k, 0, 0] = 0.5 * math.pi * k
            stack[k, 0, 1] = 0.5 * math.pi * (k + 1)
            stack[k, 3, 0] = 0.0
        return 4
    n = 0
    for sx in (1.0, -1.0):
        for sy in (1.0, -1.0):
            for sz in (1.0, -1.0):
                stack[n, :3, :] = 0.0
                stack[n, 0, 0] = sx
                stack[n, 1, 1] = sy
                stack[n, 2, 2] = sz
                stack[n, 3, 0] = 0.0
                n += 1
    return n


@njit(cache=True, nogil=True)
def cone_axis(cone, dim, e):
    """Axis (into e) and tan of the half-angle of a stacked cone (triangle rows 0-2, or arc)."""
    if dim == 2:
        a, b = cone[0, 0], cone[0, 1]
        mid = 0.5 * (a + b)
        e[0] = math.cos(mid)
        e[1] = math.sin(mid)
        return math.tan(0.5 * (b - a))
    norm = 0.0
    for j in range(3):
        e[j] = cone[0, j] + cone[1, j] + cone[2, j]
        norm += e[j] * e[j]
    norm = math.sqrt(norm)
    cmin = 1.0
    for j in range(3):
        e[j] /= norm
    for i in range(3):
        cmin = min(cmin, cone[i, 0] * e[0] + cone[i, 1] * e[1] + cone[i, 2] * e[2])
    return math.sqrt(max(1.0 - cmin * cmin, 0.0)) / cmin


@njit(cache=True, nogil=True)
def push_children(stack, n, cone, dim):
    """Replace a cone by its 4 sub-triangles (midpoints on the sphere) or 2 half-arcs."""
    depth = cone[3, 0] + 1.0
    if dim == 2:
        a, b = cone[0, 0], cone[0, 1]
        mid = 0.5 * (a + b)
        for lo, hi in ((a, mid), (mid, b)):
            stack[n, 0, 0] = lo
            stack[n, 0, 1] = hi
            stack[n, 3, 0] = depth
            n += 1
        return n
    mids = np.empty((3, 3))
    for i in range(3):
        k = (i + 1) % 3
        norm = 0.0
        for j in range(3):
            mids[i, j] = cone[i, j] + cone[k, j]
            norm += mids[i, j] ** 2
        norm = math.sqrt(norm)
        for j in range(3):
            mids[i, j] /= norm
    # corners (v0, m01, m20), (m01, v1, m12), (m20, m12, v2), and the middle (m01, m12, m20)
    for c in range(4):
        for j in range(3):
            if c == 0:
                stack[n, 0, j], stack[n, 1, j], stack[n, 2, j] = cone[0, j], mids[0, j], mids[2, j]
            elif c == 1:
                stack[n, 0, j], stack[n, 1, j], stack[n, 2, j] = mids[0, j], cone[1, j], mids[1, j]
            elif c == 2:
                stack[n, 0, j], stack[n, 1, j], stack[n, 2, j] = mids[2, j], mids[1, j], cone[2, j]
            else:
                stack[n, 0, j], stack[n, 1, j], stack[n, 2, j] = mids[0, j], mids[1, j], mids[2, j]
        stack[n, 3, 0] = depth
        n += 1
    return n


@njit(cache=True, nogil=True)
def cone_terms(shifted, s, degree_start, mono, de1, de2, terms):
    """terms[k - 1] = (h_k(e), grad h_k(e) . e1, grad h_k(e) . e2), k = 1..3, of surface s: its
    homogeneous parts at the axis e and their derivatives along the tangents (`axis_jet`)."""
    for k in range(1, 4):
        q = 0.0
        g1 = 0.0
        g2 = 0.0
        for a in range(degree_start[k], degree_start[k + 1]):
            c = shifted[s, a]
            q += c * mono[a]
            g1 += c * de1[a]
            g2 += c * de2[a]
        terms[k - 1, 0] = q
        terms[k - 1, 1] = g1
        terms[k - 1, 2] = g2


@njit(cache=True, nogil=True)
def remainders(norms, tau):
    """(b2, b3): with |v| <= tau, h_k(e + v) = h_k(e) + grad h_k(e) . v + R_k, |R_2| <= b2,
    |R_3| <= b3 (norms: the surface's (|grad|, F_2, F_3) of `certify.surface_norms`)."""
    t2 = tau * tau
    return norms[1] * t2, norms[2] * (3.0 * t2 + t2 * tau)  # |h_2(v)|, |3 T(e, v, v) + h_3(v)|
