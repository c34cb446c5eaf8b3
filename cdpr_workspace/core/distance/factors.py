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
"""

from __future__ import annotations

import itertools

import numpy as np

#: A plane divides a surface when the remainder is below this, relative to the largest coefficient.
DIVIDES_TOL = 1e-10
#: Two atoms are one when their unit-normalised coefficient rows differ by less than this (up to sign).
SAME_ATOM_TOL = 1e-9


def _planes(points: np.ndarray, nvars: int) -> list[np.ndarray]:
    """Coefficient rows (constant, then linear in the first `dim` variables, padded to `nvars`) of the
    distinct planes (lines in the plane) through `dim` of the points, unit normals."""
    dim = points.shape[1]
    planes: list[np.ndarray] = []
    for subset in itertools.combinations(range(points.shape[0]), dim):
        p = points[list(subset)]
        if dim == 3:
            normal = np.cross(p[1] - p[0], p[2] - p[0])
        else:
            d = p[1] - p[0]
            normal = np.array([-d[1], d[0]])
        size = np.linalg.norm(normal)
        if size < 1e-9:
            continue
        normal = normal / size
        row = np.zeros(1 + nvars)
        row[0] = -normal @ p[0]
        row[1:1 + dim] = normal
        if not any(np.max(np.abs(row - q)) < SAME_ATOM_TOL or np.max(np.abs(row + q)) < SAME_ATOM_TOL for q in planes):
            planes.append(row)
    return planes


def _times_plane(exponents: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Matrix M with M q = plane * q for coefficient vectors q of degree below the basis' top."""
    lookup = {tuple(e): k for k, e in enumerate(exponents.tolist())}
    nvars = exponents.shape[1]
    top = int(exponents.sum(axis=1).max())
    mat = np.zeros((exponents.shape[0], exponents.shape[0]))
    for k, e in enumerate(exponents.tolist()):
        if sum(e) >= top:
            continue
        mat[k, k] += plane[0]
        for j in range(nvars):
            if plane[1 + j] != 0.0:
                up = list(e)
                up[j] += 1
                mat[lookup[tuple(up)], k] += plane[1 + j]
    return mat


def _divide(rest: np.ndarray, mat: np.ndarray, degree: np.ndarray) -> np.ndarray | None:
    """The quotient of `rest` by the plane of `mat` (`_times_plane`), or None if it does not divide."""
    big = np.max(np.abs(rest))
    if big == 0.0:
        return None
    top = int(degree[np.abs(rest) > 1e-14 * big].max())
    if top == 0:
        return None
    cols = degree < top
    q, *_ = np.linalg.lstsq(mat[:, cols], rest, rcond=None)
    quotient = np.zeros_like(rest)
    quotient[cols] = q
    return quotient if np.max(np.abs(mat @ quotient - rest)) <= DIVIDES_TOL * big else None


def linear_factors(coeffs: np.ndarray, exponents: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(atoms (natoms, nmono) float64, surface_atoms (nsurf, k) int64, -1 padded): the factors of
    odd multiplicity of each surface (rows of `coeffs` in the basis of `exponents`) over the planes
    through the points c_i (`points`, scaled, one a row); both empty when no surface has one."""
    degree = exponents.sum(axis=1)
    planes = [(plane, _times_plane(exponents, plane)) for plane in _planes(points, exponents.shape[1])]
    atoms: list[np.ndarray] = []

    def atom_of(row: np.ndarray) -> int:
        unit = row / np.max(np.abs(row))
        for k, a in enumerate(atoms):
            other = a / np.max(np.abs(a))
            if np.max(np.abs(unit - other)) < SAME_ATOM_TOL or np.max(np.abs(unit + other)) < SAME_ATOM_TOL:
                return k
        atoms.append(row.copy())
        return len(atoms) - 1

    per_surface, factored = [], False
    for row in coeffs:
        rest, found = np.array(row, dtype=float), []
        divided = True
        while divided:
            divided = False
            for plane, mat in planes:
                quotient = _divide(rest, mat, degree)
                if quotient is not None:
                    found.append(atom_of(mat[:, 0]))  # the plane itself: plane * 1
                    rest, divided, factored = quotient, True, True
                    break
        big = np.max(np.abs(rest))
        if big > 0.0 and np.any(np.abs(rest[degree > 0]) > 1e-14 * big):
            found.append(atom_of(rest))  # the quotient left, unless it is a constant
        per_surface.append(sorted(a for a in set(found) if found.count(a) % 2 == 1))
    nmono = coeffs.shape[1]
    if not factored:
        return np.zeros((0, nmono)), np.zeros((coeffs.shape[0], 0), dtype=np.int64)
    width = max(len(a) for a in per_surface)
    table = np.full((coeffs.shape[0], max(width, 1)), -1, dtype=np.int64)
    for s, found_atoms in enumerate(per_surface):
        table[s, :len(found_atoms)] = found_atoms
    return np.ascontiguousarray(np.array(atoms)), table
