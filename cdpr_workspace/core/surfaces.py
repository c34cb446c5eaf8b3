"""Distinct boundary surfaces: the minors up to a constant factor.

Symmetric geometries make many maximal minors equal up to a constant (IPAnema 1
at any orientation: 21 minors, 3 identically zero, 9 distinct).  Rays, hulls
and distances need the roots of each distinct polynomial once; the closure test
needs only the sign of each minor, which is the sign of its surface times the
sign of the factor.  So the closure tables are rewritten to refer to surfaces,
and a minor that vanishes identically gets sign 0 (it is never strictly on one
side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .frozen import as_read_only, freeze_fields, frozen_of_read_only, restore_frozen

#: Two minors are one surface when their unit-normalised coefficient rows differ by less
#: than this (up to sign): far below the identification error of a genuinely different minor.
SAME_SURFACE_TOL = 1e-10


@dataclass(frozen=True, eq=False)
class BoundarySurfaces:
    """Coefficients of the distinct surfaces and the closure tables over them."""

    coeffs: np.ndarray    # (nsurf, nmono)
    index: np.ndarray     # like `closure.side_tables` minor_index, referring to surfaces (0 for zero minors)
    sign: np.ndarray      # side sign times the sign of the minor's factor; 0 for zero minors
    of_minor: np.ndarray  # surface of each minor, -1 where the minor vanishes identically

    # A minor that vanishes identically has no surface (of_minor -1) but its closure-table entry
    # refers to surface 0 with sign 0: it is never strictly on one side, and kernels index without a branch.

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen

    @property
    def count(self) -> int:
        return self.coeffs.shape[0]


@njit(cache=True, nogil=True)
def group_minors(unit, norms, reps, of_minor, factor_sign):
    """Group the unit-normalised minors (rows of `unit`) into surfaces, first come first: fills
    of_minor (-1 for a zero minor) and factor_sign, the representatives into reps; returns their count."""
    count = 0
    for s in range(unit.shape[0]):
        of_minor[s] = -1
        factor_sign[s] = 0.0
        if norms[s] == 0.0:
            continue
        for k in range(count):
            r = reps[k]
            plus = 0.0
            minus = 0.0
            for a in range(unit.shape[1]):
                plus = max(plus, abs(unit[s, a] - unit[r, a]))
                minus = max(minus, abs(unit[s, a] + unit[r, a]))
            if plus < SAME_SURFACE_TOL or minus < SAME_SURFACE_TOL:
                of_minor[s] = k
                factor_sign[s] = 1.0 if plus < SAME_SURFACE_TOL else -1.0
                break
        if of_minor[s] < 0:
            of_minor[s] = count
            factor_sign[s] = 1.0
            reps[count] = s
            count += 1
    return count


@njit(cache=True, nogil=True)
def surface_arrays(coeffs, minor_index, sign):
    """The arrays of `distinct_surfaces`'s result (new, read-only: coeffs, index, sign, of_minor), in one call.

    The unit rows only decide the grouping (differences against SAME_SURFACE_TOL): the surfaces'
    coefficients are copies of their first minor's."""
    nminors, nmono = coeffs.shape
    norms = np.empty(nminors)
    unit = np.empty((nminors, nmono))
    for s in range(nminors):
        acc = 0.0
        for a in range(nmono):
            acc += coeffs[s, a] * coeffs[s, a]
        norms[s] = math.sqrt(acc)
        divisor = norms[s] if norms[s] > 0.0 else 1.0
        for a in range(nmono):
            unit[s, a] = coeffs[s, a] / divisor
    reps = np.zeros(nminors, dtype=np.int64)
    of_minor = np.empty(nminors, dtype=np.int64)
    factor_sign = np.empty(nminors)
    count = group_minors(unit, norms, reps, of_minor, factor_sign)
    # every minor vanishes: keep one zero surface (reps[0] = 0) so the tables stay well formed
    surfaces = np.empty((max(count, 1), nmono))
    for k in range(surfaces.shape[0]):
        for a in range(nmono):
            surfaces[k, a] = coeffs[reps[k], a]
    index = np.empty(minor_index.shape, dtype=np.int64)
    signs = np.empty(sign.shape)
    for j in range(minor_index.shape[0]):
        for c in range(minor_index.shape[1]):
            minor = minor_index[j, c]
            index[j, c] = max(of_minor[minor], 0)
            signs[j, c] = sign[j, c] * factor_sign[minor]
    return as_read_only(surfaces), as_read_only(index), as_read_only(signs), as_read_only(of_minor)


def distinct_surfaces(coeffs: np.ndarray, minor_index: np.ndarray, sign: np.ndarray) -> BoundarySurfaces:
    """Group the minors (rows of `coeffs`) into surfaces and rewrite the closure tables."""
    surfaces, index, signs, of_minor = surface_arrays(coeffs, minor_index, sign)  # new and read-only
    return frozen_of_read_only(BoundarySurfaces, coeffs=surfaces, index=index, sign=signs, of_minor=of_minor)
