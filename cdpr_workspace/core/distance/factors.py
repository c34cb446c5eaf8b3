"""Linear factors of the boundary surfaces, for the certificate outside.

Where n - 2 cables (spatial) have their points c_i = a_i - R b_i on one plane and their platform
points R b_i on a parallel one (anchors on the floor, a flat platform face), those columns span
less than they should on the plane of the c_i, and every minor holding them has that plane as a
factor.  Crossing it flips all those minors together; the row test of `certify` read each flip
as a possible change of status, so outside it stopped at such planes however far the boundary
was (measured on r7: the bound stopped at the plane z = 0.05 m, 4 mm away, for a boundary 270 mm
away).

Here each surface is written as a constant times a product of factors ("atoms"): the planes
through `dim` of the points c_i that divide it (exactly, up to rounding of the coefficients),
and the quotient that is left (dropped when it is a constant).  A factor of even multiplicity
never changes sign and is left out.  Off the factors' zero sets, which factors changed sign
(the flip set) fixes every surface's sign, so the certificate outside bounds the distance to
each flip set the closure test accepts (`certify.flip_radius`).  Models without any linear
factor get empty tables.

The factoring is one Numba kernel (it runs in the recompute worker, which must not hold the GIL:
in Python it took 13 ms on IPAnema 1, in small pieces that each held the answering thread up).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: A plane divides a surface when the remainder is below this, relative to the largest coefficient.
DIVIDES_TOL = 1e-10
#: Two atoms are one when their unit-normalised coefficient rows differ by less than this (up to sign).
SAME_ATOM_TOL = 1e-9
#: Terms below this (relative to the largest) do not count for a polynomial's degree: each division leaves
#: rounding of about 1e-14 in them (a constant quotient so read keeps its sign for |u| < 400 scaled units).
NEGLIGIBLE = 1e-12
#: Points nearer than this to a line through two others (scaled units, cross product) span no plane.
DEGENERATE = 1e-9


@njit(cache=True, nogil=True)
def _same_up_to_sign(a, b, tol):
    """|a / max|a| -+ b / max|b|| < tol for one sign (rows of one length, neither zero)."""
    sa = np.max(np.abs(a))
    sb = np.max(np.abs(b))
    plus = 0.0
    minus = 0.0
    for k in range(a.shape[0]):
        plus = max(plus, abs(a[k] / sa - b[k] / sb))
        minus = max(minus, abs(a[k] / sa + b[k] / sb))
    return plus < tol or minus < tol


@njit(cache=True, nogil=True)
def _exponent_lookup(exponents):
    """(table, base): the monomial index of exponent e is table[sum_j e_j base^j] (-1: not in the basis)."""
    base = exponents.max() + 2
    nvars = exponents.shape[1]
    table = np.full(base ** nvars, -1, dtype=np.int64)
    for k in range(exponents.shape[0]):
        code = 0
        for j in range(nvars):
            code += exponents[k, j] * base ** j
        table[code] = k
    return table, base


@njit(cache=True, nogil=True)
def _code(exponents, k, base):
    code = 0
    for j in range(exponents.shape[1]):
        code += exponents[k, j] * base ** j
    return code


@njit(cache=True, nogil=True)
def _planes(points, nvars):
    """Rows (constant, then the unit normal over the first `dim` variables, padded to `nvars`) of the distinct
    planes (lines in the plane) through `dim` of the points."""
    m, dim = points.shape
    triples = m * (m - 1) * (m - 2) // 6 if dim == 3 else 0
    planes = np.zeros((triples + m * (m - 1) // 2, 1 + nvars))
    count = 0
    normal = np.zeros(dim)
    for i in range(m):
        for j in range(i + 1, m):
            for k in range(j + 1, m) if dim == 3 else range(j, j + 1):
                if dim == 3:
                    d1 = points[j] - points[i]
                    d2 = points[k] - points[i]
                    normal[0] = d1[1] * d2[2] - d1[2] * d2[1]
                    normal[1] = d1[2] * d2[0] - d1[0] * d2[2]
                    normal[2] = d1[0] * d2[1] - d1[1] * d2[0]
                else:  # k = j: the line through two points
                    normal[0] = points[i, 1] - points[j, 1]
                    normal[1] = points[j, 0] - points[i, 0]
                size = np.sqrt(np.sum(normal * normal))
                if size < DEGENERATE:
                    continue
                row = planes[count]
                row[0] = -np.sum(normal * points[i]) / size
                row[1:1 + dim] = normal / size
                known = False
                for q in range(count):
                    if (np.max(np.abs(row - planes[q])) < SAME_ATOM_TOL
                            or np.max(np.abs(row + planes[q])) < SAME_ATOM_TOL):
                        known = True
                        break
                if known:
                    row[:] = 0.0
                else:
                    count += 1
    return planes[:count]


@njit(cache=True, nogil=True)
def _divide(rest, plane, exponents, degree, lookup, base, quotient, work):
    """Whether the plane (row of `_planes`) divides `rest`; if so its quotient is left in `quotient`.

    Division by a linear form with the largest normal component n_j as pivot: each monomial holding
    x_j, from the highest degree and power of x_j down, is cancelled by a multiple of the plane, which
    moves it to monomials later in that order; what is left holds no x_j (up to negligible terms above
    `rest`'s degree) and is the remainder."""
    big = np.max(np.abs(rest))
    if big == 0.0:
        return False
    top = 0
    for k in range(rest.shape[0]):
        if abs(rest[k]) > NEGLIGIBLE * big:
            top = max(top, degree[k])
    if top == 0:
        return False
    nvars = exponents.shape[1]
    pivot = 0
    for j in range(nvars):
        if abs(plane[1 + j]) > abs(plane[1 + pivot]):
            pivot = j
    key = np.empty(rest.shape[0], dtype=np.int64)
    for k in range(rest.shape[0]):
        key[k] = -(degree[k] * (base + 1) + exponents[k, pivot])
    order = np.argsort(key)
    work[:] = rest
    quotient[:] = 0.0
    for k in order:
        if exponents[k, pivot] == 0 or work[k] == 0.0 or degree[k] > top:
            continue  # terms above the degree are negligible: left in the remainder, as the quotient's degree is top - 1
        c = work[k] / plane[1 + pivot]
        lower = _code(exponents, k, base) - base ** pivot
        q = lookup[lower]
        quotient[q] += c
        work[q] -= c * plane[0]
        for v in range(nvars):
            if v != pivot and plane[1 + v] != 0.0:
                work[lookup[lower + base ** v]] -= c * plane[1 + v]
        work[k] = 0.0
    return np.max(np.abs(work)) <= DIVIDES_TOL * big


@njit(cache=True, nogil=True)
def _atom_of(row, atoms, count):
    """Index of `row` among the first `count` atoms (up to scale and sign); appended when new."""
    for a in range(count[0]):
        if _same_up_to_sign(row, atoms[a], SAME_ATOM_TOL):
            return a
    atoms[count[0]] = row
    count[0] += 1
    return count[0] - 1


@njit(cache=True, nogil=True)
def _factor(coeffs, exponents, points):
    """(atoms, surface_atoms, natoms, width, factored) with room to spare (see `linear_factors`)."""
    nsurf, nmono = coeffs.shape
    nvars = exponents.shape[1]
    degree = exponents.sum(axis=1)
    lookup, base = _exponent_lookup(exponents)
    planes = _planes(points, nvars)
    plane_rows = np.zeros((planes.shape[0], nmono))  # each plane as a polynomial of the basis
    for p in range(planes.shape[0]):
        plane_rows[p, lookup[0]] = planes[p, 0]
        for j in range(nvars):
            plane_rows[p, lookup[base ** j]] = planes[p, 1 + j]
    atoms = np.zeros((planes.shape[0] + nsurf, nmono))
    count = np.zeros(1, dtype=np.int64)
    top = degree.max()
    table = np.full((nsurf, top + 1), -1, dtype=np.int64)
    found = np.empty(top + 1, dtype=np.int64)
    quotient = np.empty(nmono)
    work = np.empty(nmono)
    factored = False
    width = 0
    for s in range(nsurf):
        rest = coeffs[s].copy()
        nfound = 0
        divided = True
        while divided:
            divided = False
            for p in range(planes.shape[0]):
                if _divide(rest, planes[p], exponents, degree, lookup, base, quotient, work):
                    found[nfound] = _atom_of(plane_rows[p], atoms, count)
                    nfound += 1
                    rest[:] = quotient
                    divided = True
                    factored = True
                    break
        big = np.max(np.abs(rest))
        if big > 0.0:
            for k in range(nmono):
                if degree[k] > 0 and abs(rest[k]) > NEGLIGIBLE * big:
                    found[nfound] = _atom_of(rest, atoms, count)  # the quotient left, unless it is a constant
                    nfound += 1
                    break
        odd = 0
        for a in range(count[0]):  # the atoms of odd multiplicity, in increasing order
            times = 0
            for f in range(nfound):
                times += found[f] == a
            if times % 2 == 1:
                table[s, odd] = a
                odd += 1
        width = max(width, odd)
    return atoms, table, count[0], width, factored


def linear_factors(coeffs: np.ndarray, exponents: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(atoms (natoms, nmono) float64, surface_atoms (nsurf, k) int64, -1 padded): the factors of
    odd multiplicity of each surface (rows of `coeffs` in the basis of `exponents`) over the planes
    through the points c_i (`points`, scaled, one a row); both empty when no surface has one."""
    # fresh writable copies: one kernel signature whatever flags the model's arrays carry
    atoms, table, natoms, width, factored = _factor(np.array(coeffs, dtype=np.float64),
                                                    np.array(exponents, dtype=np.int64),
                                                    np.array(points, dtype=np.float64))
    if not factored:
        return np.zeros((0, coeffs.shape[1])), np.zeros((coeffs.shape[0], 0), dtype=np.int64)
    return np.ascontiguousarray(atoms[:natoms]), np.ascontiguousarray(table[:, :max(width, 1)])
