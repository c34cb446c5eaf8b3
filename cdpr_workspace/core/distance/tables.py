"""The named arrays a distance query takes: one model's tables and one query's scratch.

Kernels take these NamedTuples instead of long positional lists, so two arrays of the same
type cannot be swapped silently.  `DistanceTables` is built once per model
(`WorkspaceModel.query_tables`, passed packed into two buffers and named again in the kernel),
the work arrays (`Caster`, `Projector`) once per query.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..closure import side_tables
from ..frozen import read_only
from ..monomials import ShiftPairs
from .factors import linear_factors
from .pinch import pinch_radii
from .union import subset_cables, subset_tables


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
    pinch_radius: np.ndarray       # (m, nsub) balls around the zero-length points free of each subset's closure (`pinch`)
    atom_coeffs: np.ndarray        # (natoms, nmono) the surfaces' factors (`factors.linear_factors`)
    surface_atoms: np.ndarray      # (nsurf, k) int64 the atoms of odd multiplicity of each surface, -1 padded
    seeds: np.ndarray              # (dim, n) known boundary points, the hull centre first
    frame_center: np.ndarray       # (dim,) metres
    frame_scale: float             # metres per scaled unit


def distance_tables(model) -> tuple:
    """The `DistanceTables` of a `WorkspaceModel`, packed (`pack_tables`); the kernel names them
    again with `named_tables`."""
    basis, sf = model.polys.basis, model.surfaces
    exps = basis.exponents
    weights = np.array([math.prod(math.factorial(x) for x in e) / math.factorial(sum(e)) for e in exps.tolist()])
    quadratic = np.array([[j for j in range(3) for _ in range(e[j])] if sum(e) == 2 else [-1, -1]
                          for e in exps.tolist()], dtype=np.int64)
    robot = model.robot
    subsets = subset_tables(sf, *side_tables(robot.num_cables, robot.pattern.dof), robot.num_cables, robot.pattern.dof)
    factors = linear_factors(sf.coeffs, exps, model.polys.cs)
    # the balls of `pinch` serve the cells outside, which run on redundant and planar robots only (`certify`)
    if robot.num_cables > robot.pattern.dof + 1 or robot.dim == 2:
        pinch = pinch_radii(np.array(sf.coeffs, dtype=np.float64), basis.shift, basis.tree, basis.degree_start,
                            weights, quadratic, np.array(model.polys.cs, dtype=np.float64), *subsets,
                            subset_cables(robot.num_cables, robot.pattern.dof)[:subsets[0].shape[0]])
    else:
        pinch = np.zeros((robot.num_cables, subsets[0].shape[0]))
    return pack_tables(DistanceTables(sf.coeffs, basis.shift, basis.tree, basis.degree_start, basis.derivative[0],
                                      basis.derivative[1], sf.index, sf.sign, weights, quadratic, model.polys.cs,
                                      *subsets, pinch, *factors, model.seed_points, robot.frame_center,
                                      float(robot.frame_scale)))


#: (dtype, ndim) of each packed array, in the order `named_tables` reads them.
PACKED = ((np.float64, 2), (np.int64, 1), (np.int64, 1), (np.int64, 2), (np.float64, 1), (np.int64, 2), (np.int64, 1),
          (np.int64, 2), (np.float64, 2), (np.int64, 2), (np.float64, 2), (np.float64, 1), (np.int64, 2),
          (np.float64, 2), (np.int64, 2), (np.float64, 2), (np.float64, 2), (np.float64, 2), (np.int64, 2),
          (np.float64, 2), (np.float64, 1))


def pack_tables(tables: DistanceTables) -> tuple:
    """(floats, ints, layout, frame_scale): the arrays of `tables` in field order (the shift
    pairs' four in their place) copied into one read-only buffer per dtype, float64 or int64;
    layout[k] = (offset in its buffer, rows, columns) of the k-th (columns 1 for a vector).

    Each array a kernel call receives costs its unboxing (about 35 ns): three arrays instead
    of twenty-two.  `named_tables` rebuilds the named arrays as views, in the same order.
    """
    arrays = [tables.coeffs, *tables.shift, *tables[2:-1]]
    parts: dict = {np.dtype(np.float64): [], np.dtype(np.int64): []}
    used = dict.fromkeys(parts, 0)
    layout = np.empty((len(arrays), 3), dtype=np.int64)
    for k, (array, (dtype, ndim)) in enumerate(zip(arrays, PACKED, strict=True)):
        if array.dtype != dtype or array.ndim != ndim:
            raise TypeError(f"distance table {k} is a {array.ndim}-d {array.dtype} array, not {ndim}-d {np.dtype(dtype)}")
        layout[k] = used[array.dtype], array.shape[0], array.shape[1] if array.ndim == 2 else 1
        used[array.dtype] += array.size
        parts[array.dtype].append(array.reshape(-1))
    floats, ints = (read_only(np.concatenate(chunks) if chunks else np.zeros(0, dtype)) for dtype, chunks in parts.items())
    return floats, ints, read_only(layout), float(tables.frame_scale)


@njit(cache=True, nogil=True)
def _vector(buffer, layout, k):
    start = layout[k, 0]
    return buffer[start:start + layout[k, 1]]


@njit(cache=True, nogil=True)
def _matrix(buffer, layout, k):
    start, rows, cols = layout[k, 0], layout[k, 1], layout[k, 2]
    return buffer[start:start + rows * cols].reshape((rows, cols))


@njit(cache=True, nogil=True)
def named_tables(packed):
    """The `DistanceTables` of a tuple made by `pack_tables`: views of its buffers."""
    f, i, lay, scale = packed
    return DistanceTables(_matrix(f, lay, 0),
                          ShiftPairs(_vector(i, lay, 1), _vector(i, lay, 2), _matrix(i, lay, 3), _vector(f, lay, 4)),
                          _matrix(i, lay, 5), _vector(i, lay, 6), _matrix(i, lay, 7), _matrix(f, lay, 8),
                          _matrix(i, lay, 9), _matrix(f, lay, 10), _vector(f, lay, 11), _matrix(i, lay, 12),
                          _matrix(f, lay, 13), _matrix(i, lay, 14), _matrix(f, lay, 15), _matrix(f, lay, 16),
                          _matrix(f, lay, 17), _matrix(i, lay, 18), _matrix(f, lay, 19), _vector(f, lay, 20), scale)


class Caster(NamedTuple):
    """What one cast from the query point needs (`scan.cast`): kept small, since every call of
    a kernel counts a reference of each member."""

    shifted: np.ndarray        # (nsurf, nmono) surface coefficients Taylor-shifted to the query point
    columns: np.ndarray        # (nmono, nsurf) the same, one row per monomial (`rays.columns_of`)
    tree: np.ndarray
    degree_start: np.ndarray
    surface_index: np.ndarray
    side_sign: np.ndarray
    ray: np.ndarray            # (4, nsurf) univariate coefficients along one ray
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
    caster = Caster(np.empty((nsurf, nmono)), np.empty((nmono, nsurf)), tables.tree, tables.degree_start,
                    tables.surface_index, tables.side_sign, np.empty((4, nsurf)), np.empty(nmono),
                    np.empty(3 * nsurf + 3), np.empty(3 * nsurf + 3, dtype=np.int64), np.empty(nsurf))
    projector = Projector(np.empty(nmono), np.empty((nmono, dim)), np.empty(dim), np.empty((3, dim)), np.empty(3),
                          np.empty((3, 3)), np.empty((3, 1)), np.empty(dim))
    return caster, projector
