"""Signed translational distance from a position to the workspace boundary.

The distance is measured to the true closure boundary (the zero sets of the
boundary polynomials where the closure status changes), not to the
triangulated hull, and from the query point itself, so points the
star-shaped hull cannot see are handled too.  Phases, one module each:

1. `scan`: rays from the query point towards the hull centre and the nearest
   seed points, then in a fixed scan (closed-form roots, first change of the
   closure status), each only looking for a hit closer than the best so far
   -- every hit is a boundary point, so the best is an upper bound;
2. `project`: Gauss-Newton foot points on the faces near the best hit (each from
   its own best hit), on edges and corners between distinct surfaces, then on
   nodal curves of factored minors; a foot point counts when the ray towards it
   meets the boundary exactly there (a verified local minimum);
3. `search`: when none is verified, a shrinking pattern search on the sphere;
4. `certify`: a certified lower bound on the distance from polynomial bounds over cones
   of directions, and rays along the cones where it falls short (a closer hit found so
   replaces the best).

Inside, the published distance is the certified lower bound and the verified boundary
point gives the upper one; outside, the verified point gives the distance (the true one is
no farther) and the certificate the other bound.
Positive inside, negative outside.  All in scaled units inside the kernel;
the tables come as named tuples (`tables`).
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numpy as np
from numba import njit

from ..closure import PINCH_TOL, is_closure, min_cable_length
from ..dispatch import entry_point
from ..model import check_position
from ..rays import columns_of, taylor_shift
from ..sphere import circle_directions, octahedron_sphere
from .certify import GAP_TARGET, certify
from .project import faces_edges_corners, nodal_curves
from .scan import scan
from .search import pattern_search
from .tables import Caster, DistanceTables, Projector, distance_tables, make_scratch, named_tables

__all__ = ["Caster", "DistanceResult", "DistanceTables", "Projector", "distance_kernel", "distance_tables",
           "signed_distance"]

#: Octahedron level of the first ray scan (18 directions).
SCAN_LEVEL = 1
#: Rays of the first scan for planar robots.
SCAN_RAYS_PLANAR = 36


#: Radius (scaled units) up to which the certificate looks when no boundary was found in any
#: direction: the distance is then reported as at least this much, never as infinite.
UNBOUNDED_CERTIFICATE = 10.0


class DistanceResult(NamedTuple):
    """Signed distance (m) and its other bound, inside flag, nearest boundary point (m) and unit
    direction to it.

    `distance` never exceeds the true signed distance to the closure boundary: inside it is a
    certified lower bound, outside minus the distance to `nearest`, a verified boundary point.
    `distance_upper` is the other bound: inside the distance to `nearest`, outside minus a
    certified lower bound.  A named tuple: built once per query at control rate, it must cost
    next to nothing.
    """

    distance: float
    inside: bool
    nearest: np.ndarray
    direction: np.ndarray
    found: bool  # False when no boundary was reached in any direction (empty or unbounded workspace)
    distance_upper: float


@njit(cache=True, nogil=True)
def distance_kernel(packed_tables, scan_dirs, position, out, stats):
    """Core of `signed_distance`, from a position in metres to everything in metres.

    `packed_tables`: `WorkspaceModel.query_tables` (see `tables.pack_tables`).
    Returns (signed distance, signed upper bound, inside, code): code 0 found, 1 no boundary in
    any direction (distance_upper +-inf), 2 position not finite.  out[0] = nearest boundary
    point, out[1] = unit direction to it.  stats (int64[5]) counts scan rays (and certificate
    axis rays), projections, projection rays, pattern-search rays and the certificate's units of
    work (cones, cells, flip sets and search nodes: `certify.certify`).
    """
    tables = named_tables(packed_tables)
    dim = position.shape[0]
    u = np.empty(dim)
    for j in range(dim):
        if not math.isfinite(position[j]):
            return np.nan, np.nan, False, 2
        u[j] = (position[j] - tables.frame_center[j]) / tables.frame_scale
    lower, t, inside = scaled_distance(tables, scan_dirs, u, out[1], stats)
    scale = tables.frame_scale
    if not math.isfinite(t):
        out[0] = position
        out[1] = 0.0
        return (lower * scale if inside else -np.inf), (np.inf if inside else -lower * scale), inside, 1
    dist = t * scale
    for j in range(dim):
        out[0, j] = position[j] + dist * out[1, j]
    if inside:
        return lower * scale, dist, inside, 0
    return -dist, -lower * scale, inside, 0


@njit(cache=True, nogil=True)
def scaled_distance(tables, scan_dirs, u, out_dir, stats):
    """(certified lower bound, verified distance t, inside) in scaled units at scaled u; the
    direction to the verified boundary point into out_dir."""
    dim = u.shape[0]
    caster, proj = make_scratch(tables, dim)
    shifted = caster.shifted
    taylor_shift(tables.coeffs, tables.shift, u, shifted)
    columns_of(shifted, caster.columns)
    nsurf = shifted.shape[0]
    values = np.empty(nsurf)
    for s in range(nsurf):
        values[s] = shifted[s, 0]
    inside = is_closure(values, tables.surface_index, tables.side_sign)
    pinch = min_cable_length(tables.zero_length, u)
    if inside and pinch <= PINCH_TOL:
        # a cable of zero length exerts no force: the pose is on the boundary, not inside
        out_dir[:] = 0.0
        return 0.0, 0.0, False
    best_dir = np.zeros(dim)
    own_t = np.full(nsurf, np.inf)
    own_dir = np.empty((nsurf, dim))
    best = scan(caster, tables.seeds, scan_dirs, u, inside, best_dir, own_t, own_dir, stats)
    tol = GAP_TARGET / tables.frame_scale
    subsets = (tables.subset_surface, tables.subset_sign, tables.pinch_radius, tables.zero_length, u)
    factors = (tables.atom_coeffs, tables.surface_atoms, tables.shift, u)
    if not math.isfinite(best[0]):
        lower = certify(caster, proj, subsets, factors, tables.tensor_weights, tables.quadratic_vars, values,
                        (UNBOUNDED_CERTIFICATE, -1), best_dir, inside, tol, stats)[0]
        out_dir[:] = 0.0
        return (min(lower, pinch) if inside else lower), np.inf, inside
    start = best_dir * best[0]
    best_t, best_s, verified, faces = faces_edges_corners(caster, proj, inside, start, best, best_dir, own_t, own_dir,
                                                          stats)
    if not verified:
        best_t, best_s, verified = nodal_curves(caster, proj, (tables.derivative_index, tables.derivative_factor),
                                                inside, start, faces, (best_t, best_s), best_dir, stats)
    if not verified:
        best_t, best_s = pattern_search(caster, proj.trial, inside, (best_t, best_s), best_dir, stats)
    lower, best_t, best_s = certify(caster, proj, subsets, factors, tables.tensor_weights, tables.quadratic_vars,
                                    values, (best_t, best_s), best_dir, inside, tol, stats)
    out_dir[:] = best_dir
    return (min(lower, pinch) if inside else lower), best_t, inside


#: Directions of the first ray scan, by dimension.
SCAN_DIRECTIONS = {2: circle_directions(SCAN_RAYS_PLANAR), 3: octahedron_sphere(SCAN_LEVEL).directions}


#: Per model, what `signed_distance` passes besides the query (`_prepared`); kept out of the
#: model itself, which a worker process pickles (an entry point lives in one process).
_PREPARED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _prepared(model) -> tuple:
    """(entry point of `distance_kernel`, tables, scan directions, dimension) of a model: the entry
    point (`dispatch.entry_point`) for its tables and the arrays `signed_distance` makes for each
    query (a new writable position, out and stats), resolved once per model."""
    entry = _PREPARED.get(model)
    if entry is None:
        dim = model.robot.dim
        tables, dirs = model.query_tables, SCAN_DIRECTIONS[dim]
        kernel = entry_point(distance_kernel, tables, dirs, np.zeros(dim), np.empty((2, dim)),
                             np.zeros(5, dtype=np.int64))
        entry = _PREPARED[model] = (kernel, tables, dirs, dim)
    return entry


def signed_distance(model, position, stats=None) -> DistanceResult:
    """Signed distance (m) from `position` (m) to the workspace boundary at the model's orientation,
    with its certified other bound (see `DistanceResult`).

    `stats` (optional int64[5]) accumulates the work done (see `distance_kernel`).  The
    arrays of the model come as one prepared tuple (`WorkspaceModel.query_tables`), so a
    query costs one call of the compiled kernel (its entry point, no type dispatch) and
    three small arrays besides the kernel itself.
    """
    kernel, tables, dirs, dim = _prepared(model)
    pos = np.array(position, dtype=np.float64)  # a new writable array, the type of the entry point
    if pos.shape != (dim,):
        pos = np.array(check_position(model.robot, position))  # reshapes, or names what is wrong
    out = np.empty((2, dim))
    if stats is None:
        dist, upper, inside, code = kernel(tables, dirs, pos, out, np.zeros(5, dtype=np.int64))
    else:  # the caller's counters, of any type: through the dispatcher
        dist, upper, inside, code = distance_kernel(tables, dirs, pos, out, stats)
    if code == 2:
        check_position(model.robot, pos)  # raises the error that names the bad coordinate
    return DistanceResult(dist, inside, out[0], out[1], code == 0, upper)
