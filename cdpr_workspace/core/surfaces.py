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

from dataclasses import dataclass

import numpy as np

from .frozen import freeze_fields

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

    @property
    def count(self) -> int:
        return self.coeffs.shape[0]


def distinct_surfaces(coeffs: np.ndarray, minor_index: np.ndarray, sign: np.ndarray) -> BoundarySurfaces:
    """Group the minors (rows of `coeffs`) into surfaces and rewrite the closure tables."""
    norms = np.linalg.norm(coeffs, axis=1)
    unit = coeffs / np.where(norms > 0.0, norms, 1.0)[:, None]
    # same[s, r] (+1 or -1): minor s is minor r times a positive or negative factor; all pairs at once
    plus = np.max(np.abs(unit[:, None, :] - unit[None, :, :]), axis=2) < SAME_SURFACE_TOL
    minus = np.max(np.abs(unit[:, None, :] + unit[None, :, :]), axis=2) < SAME_SURFACE_TOL
    reps: list[int] = []
    of_minor = np.full(coeffs.shape[0], -1, dtype=np.int64)
    factor_sign = np.zeros(coeffs.shape[0])
    for s in range(coeffs.shape[0]):
        if norms[s] == 0.0:
            continue
        for k, r in enumerate(reps):
            if plus[s, r] or minus[s, r]:
                of_minor[s], factor_sign[s] = k, 1.0 if plus[s, r] else -1.0
                break
        else:
            of_minor[s], factor_sign[s] = len(reps), 1.0
            reps.append(s)
    if not reps:  # every minor vanishes: keep one zero surface so the tables stay well formed
        reps = [0]
    index = np.ascontiguousarray(np.maximum(of_minor[minor_index], 0))
    new_sign = np.ascontiguousarray(sign * factor_sign[minor_index])
    return BoundarySurfaces(np.ascontiguousarray(coeffs[reps]), index, new_sign, of_minor)
