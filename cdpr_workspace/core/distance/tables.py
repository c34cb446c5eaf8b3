"""The named arrays a distance query takes: one model's tables and one query's scratch.

Kernels take these NamedTuples instead of long positional lists, so two arrays of the same
type cannot be swapped silently.  `DistanceTables` is built once per model
(`WorkspaceModel.query_tables`, passed flat and named again in the kernel), the work arrays
(`Caster`, `Projector`) once per query.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..closure import side_tables
from ..monomials import ShiftPairs
from .union import subset_tables


class DistanceTables(NamedTuple):
    """One model's arrays for distance queries (scaled frame, see `structure`)."""

    coeffs: np.ndarray             # (nsurf, nmono) coefficients of the distinct boundary surfaces
    shift: ShiftPairs              # Taylor-shift pairs of the basis
    tree: np.ndarray               # (nmono, 2) monomial tree (`monomials.monomial_tree`)
    degree_start: np.ndarray       # (5,) first monomial of each degree (`monomials.degree_starts`)
    derivative_index: np.ndarray   # (3, nmono) d/du_j of monomial k is factor * monomial index
    derivative_factor: np.ndarray  # (3, nmono) (see `monomials.derivative_tables`)
    surface_index: np.ndarray      # closure tables over the surfaces (`surfaces.BoundarySurfaces`)
    side_sign: np.ndarray
    tensor_weights: np.ndarray     # (nmono,) 1 / multinomial(alpha): squared coefficients to tensor norms
    quadratic_vars: np.ndarray     # (nmono, 2) int64, the variables (i, j) of each quadratic monomial
    zero_length: np.ndarray        # (m, dim) where each cable has zero length (a_i - R b_i, scaled)
    subset_surface: np.ndarray     # (nsub, n + 1) int64 surfaces of each (n + 1)-cable subset (`union`)
    subset_sign: np.ndarray        # (nsub, n + 1) their signs in the subset's Cramer kernel vector
    seeds: np.ndarray              # (dim, n) known boundary points, the hull centre first
    frame_center: np.ndarray       # (dim,) metres
    frame_scale: float             # metres per scaled unit


def distance_tables(model) -> tuple:
    """The `DistanceTables` of a `WorkspaceModel` as a plain tuple (nested named tuples too).

    Numba types a plain tuple of arrays in its fast path; a named one costs about 2 us more
    per call, a seventh of a query.  The kernel names it again with `named_tables`.
    """
    basis, sf = model.polys.basis, model.surfaces
    exps = basis.exponents
    weights = np.array([math.prod(math.factorial(x) for x in e) / math.factorial(sum(e)) for e in exps.tolist()])
    quadratic = np.array([[j for j in range(3) for _ in range(e[j])] if sum(e) == 2 else [-1, -1]
                          for e in exps.tolist()], dtype=np.int64)
    robot = model.robot
    subsets = subset_tables(sf, *side_tables(robot.num_cables, robot.pattern.dof), robot.num_cables, robot.pattern.dof)
    tables = DistanceTables(sf.coeffs, basis.shift, basis.tree, basis.degree_start, basis.derivative[0],
                            basis.derivative[1], sf.index, sf.sign, weights, quadratic, model.polys.cs, *subsets,
                            model.seed_points, robot.frame_center, float(robot.frame_scale))
    return tuple(tuple(field) if isinstance(field, ShiftPairs) else field for field in tables)


@njit(cache=True, nogil=True)
def named_tables(flat):
    """The `DistanceTables` of a tuple made by `distance_tables`."""
    return DistanceTables(flat[0], ShiftPairs(*flat[1]), *flat[2:])


class Caster(NamedTuple):
    """What one cast from the query point needs (`scan.cast`): kept small, since every call of
    a kernel counts a reference of each member."""

    shifted: np.ndarray        # (nsurf, nmono) surface coefficients Taylor-shifted to the query point
    tree: np.ndarray
    degree_start: np.ndarray
    surface_index: np.ndarray
    side_sign: np.ndarray
    ray: np.ndarray            # (nsurf, 4) univariate coefficients along one ray
    mono: np.ndarray           # (nmono,) monomials of one direction
    roots: np.ndarray          # (3 nsurf + 3,) roots along a ray (`rays.first_crossing`)
    owner: np.ndarray          # (3 nsurf + 3,) int64, surface of each root
    values: np.ndarray         # (nsurf,) surface values (at the query point, then along rays)


class Projector(NamedTuple):
    """Work arrays of one Gauss-Newton projection (`project.project_direction`)."""

    mono: np.ndarray     # (nmono,) monomials at one point
    dmono: np.ndarray    # (nmono, dim) their partial derivatives (`monomials.monomial_jet`)
    point: np.ndarray    # (dim,) Gauss-Newton iterate
    grads: np.ndarray    # (3, dim) constraint gradients
    f: np.ndarray        # (3,) constraint values
    gram: np.ndarray     # (3, 3) Gram matrix of the gradients
    rhs: np.ndarray      # (3, 1) right-hand side, then the multipliers
    trial: np.ndarray    # (dim,) direction to the foot point, or a direction to try


@njit(cache=True, nogil=True)
def make_scratch(tables, dim):
    """(Caster, Projector) of one query: allocated once, reused by every phase."""
    nsurf, nmono = tables.coeffs.shape
    caster = Caster(np.empty((nsurf, nmono)), tables.tree, tables.degree_start, tables.surface_index,
                    tables.side_sign, np.empty((nsurf, 4)), np.empty(nmono), np.empty(3 * nsurf + 3),
                    np.empty(3 * nsurf + 3, dtype=np.int64), np.empty(nsurf))
    projector = Projector(np.empty(nmono), np.empty((nmono, dim)), np.empty(dim), np.empty((3, dim)), np.empty(3),
                          np.empty((3, 3)), np.empty((3, 1)), np.empty(dim))
    return caster, projector
