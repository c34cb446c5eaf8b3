"""Boundary polynomials: the maximal minors as polynomials in the position.

For a fixed orientation every maximal minor of the non-normalized structure
matrix is a polynomial in the (scaled) position u of degree <= 3 (see
`MotionPattern.degree`).  Its coefficients follow from evaluating all minors
at a fixed stencil of sample positions and one linear solve shared by all
minors (paper Sec. III), done here as a product with the precomputed inverse
of the stencil's Vandermonde matrix.
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np
from numba import njit

from .dispatch import entry_point
from .frozen import as_read_only, freeze_fields, frozen_of_read_only, read_only, restore_frozen
from .monomials import (
    degree_starts,
    derivative_tables,
    monomial_exponents,
    monomial_tree,
    monomial_values,
    monomials_at,
    shift_tables,
)
from .patterns import MotionPattern
from .structure import (
    PATTERN_CODE,
    MinorTables,
    _orient,
    _project,
    basis_tables_for,
    first_basis,
    minor_subsets_for,
    minors_at_points,
)

#: Stencil step in scaled units (1 = half the anchors' extent): the paper's
#: +-1, +-2 m for a robot about 4 m wide.
STENCIL_STEP = 0.5

#: A minor whose values at every stencil point are this small relative to the
#: Hadamard bound (product of column norms) vanishes identically (for example
#: four cables through one platform point, or a rank-deficient orientation).
STRUCTURAL_ZERO_TOL = 1e-10

_PAPER_STENCIL_3D = [
    (0, 0, 0), (1, 0, 0), (-1, 0, 0), (2, 0, 0), (0, 1, 0), (0, -1, 0), (0, 2, 0),
    (0, 0, 1), (0, 0, -1), (0, 0, 2), (1, 1, 0), (-1, -1, 0), (1, -1, 0),
    (1, 0, 1), (-1, 0, -1), (1, 0, -1), (0, 1, 1), (0, -1, -1), (0, 1, -1), (1, 1, 1),
]
_PAPER_STENCIL_2D = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1)]


@dataclass(frozen=True, eq=False)
class PolynomialBasis:
    """Monomials of one (dimension, degree) and the stencil that identifies them."""

    dim: int
    degree: int
    exponents: np.ndarray      # (nmono, 3) int64, z exponent 0 for planar
    stencil: np.ndarray        # (nmono, dim) scaled sample positions
    vandermonde_inv: np.ndarray  # (nmono, nmono)
    shift: tuple               # Taylor-shift tables (see `rays.shift_tables`)
    degree_start: np.ndarray   # monomials of degree j are degree_start[j]:degree_start[j + 1]
    tree: np.ndarray           # (nmono, 2) parent monomial and variable (see `monomial_tree`)
    derivative: tuple          # (index, factor) tables of d/du_j (see `derivative_tables`)

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen

    @property
    def size(self) -> int:
        return self.exponents.shape[0]


@functools.lru_cache(maxsize=None)
def basis_for(pattern: MotionPattern) -> PolynomialBasis:
    """The polynomial basis and identification stencil of a motion pattern."""
    dim, degree = pattern.position_dim, pattern.degree
    exps = monomial_exponents(dim, degree)
    if degree == 3:
        stencil = np.array(_PAPER_STENCIL_3D, dtype=float)
    elif degree == 2:
        stencil = np.array(_PAPER_STENCIL_2D, dtype=float)
    else:
        stencil = np.vstack([np.zeros(dim), np.eye(dim)])
    stencil = stencil * STENCIL_STEP
    tree = monomial_tree(exps)
    vander = monomials_at(tree, stencil)
    return PolynomialBasis(dim, degree, exps, np.ascontiguousarray(stencil),
                           np.ascontiguousarray(np.linalg.inv(vander)), shift_tables(exps), degree_starts(exps), tree,
                           derivative_tables(exps))


@njit(cache=True, nogil=True)
def identify_kernel(cs, bs, projection, code, dof, stencil, subsets, tables, first, vinv_t, out, zero):
    """Coefficients out (nminors x nmono) = (V^-1 H)^T with H the minors at the stencil.

    `tables`, `first`: see `structure.minors_at_points`; `vinv_t` is (V^-1)^T (stencil points x
    monomials): each coefficient is summed over the stencil points in order, with the monomials
    innermost so that all of a minor's sums advance together.
    zero[s] marks minors that vanish identically (their coefficients are set to exactly 0).
    """
    ns = stencil.shape[0]
    nminors = subsets.shape[0]
    values = np.empty((nminors, ns))
    largest_column = minors_at_points(cs, bs, projection, code, dof, stencil, subsets, tables, first, values)
    nmono = vinv_t.shape[1]
    acc = np.empty(nmono)  # a minor's sums, apart from `out` (which the compiler cannot prove unaliased)
    for s in range(nminors):
        for a in range(nmono):
            acc[a] = 0.0
        for k in range(ns):
            v = values[s, k]
            row = vinv_t[k]
            for a in range(nmono):
                acc[a] += row[a] * v
        for a in range(nmono):
            out[s, a] = acc[a]
    # identically zero minors: every sample value is negligible against the Hadamard bound
    # (product of column norms, which are O(1) in the scaled frame)
    bound = largest_column ** dof
    for s in range(nminors):
        big = 0.0
        for k in range(ns):
            big = max(big, abs(values[s, k]))
        zero[s] = big <= STRUCTURAL_ZERO_TOL * bound
        if zero[s]:
            for a in range(nmono):
                out[s, a] = 0.0


@njit(cache=True, nogil=True)
def evaluate_polynomials(coeffs, tree, points, out):
    """out[p, s] = value of polynomial s at scaled point p."""
    nmono = tree.shape[0]
    mono = np.empty(nmono)
    for p in range(points.shape[0]):
        monomial_values(tree, points[p], mono)
        for s in range(coeffs.shape[0]):
            acc = 0.0
            for a in range(nmono):
                acc += coeffs[s, a] * mono[a]
            out[p, s] = acc


@dataclass(frozen=True, eq=False)
class BoundaryPolynomials:
    """All maximal minors at one orientation, as polynomials in the scaled position."""

    pattern: MotionPattern
    basis: PolynomialBasis
    subsets: np.ndarray        # (nminors, n) cable indices of each minor
    coeffs: np.ndarray         # (nminors, nmono); structural zeros set to exactly 0
    structural_zero: np.ndarray  # (nminors,) bool
    cs: np.ndarray
    bs: np.ndarray
    projection: np.ndarray

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen

    @property
    def rank_deficient(self) -> bool:
        """True when every minor vanishes identically (no pose can be wrench-closure)."""
        return bool(np.all(self.structural_zero))


class IdentifyTables(NamedTuple):
    """What `identify_at` reads that depends on the robot only: built once per robot (`identify_tables`)."""

    anchors: np.ndarray       # (m, d)
    platform: np.ndarray      # (m, d)
    center: np.ndarray        # (d,) origin of the scaled frame
    scale: float              # frame scale s
    rho: float                # moment scale
    complement: np.ndarray    # 6 x 5 twist complement (2R3T), else 0 x 0
    code: int                 # `structure.PATTERN_CODE`
    dof: int
    stencil: np.ndarray
    subsets: np.ndarray
    minors: MinorTables
    first_basis: int          # see `structure.first_basis`
    vandermonde_inv_t: np.ndarray  # (V^-1)^T, stencil points x monomials


@njit(cache=True, nogil=True)
def identify_at(tables, rot):
    """The arrays of `identify`'s result at rotation `rot` (3 x 3), new and read-only: (the coefficients,
    the structural zeros, cs, bs, projection (zero but for 2R3T)).  Made here, not passed in: a call then converts two arguments instead of seven, and Numba's
    allocations are cheaper than NumPy's."""
    m, d = tables.anchors.shape
    nminors = tables.subsets.shape[0]
    cs = np.empty((m, d))
    bs = np.empty((m, d))
    projection = np.zeros((5, 6))
    coeffs = np.empty((nminors, tables.vandermonde_inv_t.shape[1]))
    zero = np.empty(nminors, dtype=np.bool_)
    _orient(tables.anchors, tables.platform, rot, tables.center, tables.scale, tables.rho, cs, bs)
    if tables.complement.shape[0] == 6:
        _project(rot, tables.complement, projection)
    identify_kernel(cs, bs, projection, tables.code, tables.dof, tables.stencil, tables.subsets, tables.minors,
                    tables.first_basis, tables.vandermonde_inv_t, coeffs, zero)
    return as_read_only(coeffs), as_read_only(zero), as_read_only(cs), as_read_only(bs), as_read_only(projection)


_TABLES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()

#: The twist complement of the patterns that have none (all but 2R3T).
NO_COMPLEMENT = np.zeros((0, 0))
NO_COMPLEMENT.setflags(write=False)


def identify_tables(robot) -> tuple[IdentifyTables, PolynomialBasis, np.ndarray, Callable[..., tuple]]:
    """(kernel tables, basis, minor subsets, entry point of `identify_at` for them) of a robot, built
    on its first identification and kept as long as the robot lives: an orientation change then
    does no Python work but the call (`dispatch.entry_point`: the arguments `identify` passes
    always have the types it was resolved for)."""
    entry = _TABLES.get(robot)
    if entry is None:
        pattern = robot.pattern
        basis = basis_for(pattern)
        subsets = minor_subsets_for(robot.num_cables, pattern.dof)
        complement = robot.twist_complement if pattern is MotionPattern.R2T3 else NO_COMPLEMENT
        # read-only throughout, whichever process built the robot: one kernel signature, the warm-up's
        tables = read_only(IdentifyTables(robot.anchors, robot.platform, robot.frame_center, float(robot.frame_scale),
                                float(robot.moment_scale), complement, PATTERN_CODE[pattern], pattern.dof,
                                basis.stencil, subsets, basis_tables_for(robot.num_cables, pattern.dof),
                                first_basis(robot, basis.stencil), np.ascontiguousarray(basis.vandermonde_inv.T)))
        kernel = entry_point(identify_at, tables, np.eye(3))
        entry = _TABLES[robot] = (tables, basis, tables.subsets, kernel)  # read-only, as `identify` needs
    return entry


def identify(robot, rotation: np.ndarray) -> BoundaryPolynomials:
    """Identify the coefficients of every maximal minor at orientation `rotation` (3 x 3)."""
    tables, basis, subsets, kernel = identify_tables(robot)
    # a new writable C-ordered copy, the type the entry point takes (a read-only pose rotation too)
    rot = np.array(rotation, dtype=np.float64, order="C")
    if rot.shape != (3, 3):
        raise ValueError(f"rotation must be a 3 x 3 matrix, got shape {rot.shape}")
    coeffs, zero, cs, bs, projection = kernel(tables, rot)  # new and read-only, as the basis and subsets are
    return frozen_of_read_only(BoundaryPolynomials, pattern=robot.pattern, basis=basis, subsets=subsets,
                               coeffs=coeffs, structural_zero=zero, cs=cs, bs=bs, projection=projection)
