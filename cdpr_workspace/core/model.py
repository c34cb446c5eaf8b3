"""One orientation's workspace model: coefficients, centre and hull, built in one place.

`build_model` is the single entry point the CLI, the node and the bag tools
use; the result is immutable, so "recompute on orientation change" is one
swap of a reference.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit

from .boxes import in_box
from .closure import clear_slack, closure_of_values, side_tables
from .errors import PoseError
from .frozen import freeze_fields, frozen_of_read_only, read_only, restore_frozen
from .hull import Hull, cast_hull, empty_hull, hull_directions, measure_planar, measure_spatial
from .hull_volume import mesh_volume, star_volume, volume_note
from .polynomials import BoundaryPolynomials, evaluate_polynomials, identify
from .robot import Robot
from .rotation import planar_yaw
from .surfaces import BoundarySurfaces, distinct_surfaces
from .volume_full import closure_box, scan_lines

DEFAULT_SUBDIVISIONS = 4
DEFAULT_PLANAR_RAYS = 360

#: A hull centre must have every minor at least this large (relative to its coefficients).
CENTER_MARGIN = 1e-6

#: Passes of the automatic centre search, tried in turn until one meets the workspace: lines
#: parallel to z (y planar) only, then more lines parallel to every axis.
CENTER_PASSES = ((144, False), (2584, True))
#: Centre candidates tested per batch.
CENTER_BATCH = 32

#: Hull vertices kept as distance seeds: octahedron level 4 (spatial, the default hull), and planar.
SEED_VERTICES = 1026
SEED_VERTICES_PLANAR = 90

#: Rays that never leave the workspace are capped at this radius (scaled units).  The workspace
#: lies inside the box of the c_i, so such a ray is a failure of the root finder, and said so.
UNBOUNDED_RADIUS = 10.0


@dataclass(frozen=True, eq=False)
class WorkspaceModel:
    """Everything needed to answer queries at one orientation."""

    robot: Robot
    rotation: np.ndarray
    polys: BoundaryPolynomials
    surfaces: BoundarySurfaces
    hull: Hull

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen

    @property
    def dim(self) -> int:
        return self.robot.dim

    @property
    def shift(self) -> tuple:
        """Taylor-shift tables of the polynomial basis."""
        return self.polys.basis.shift

    @property
    def valid(self) -> bool:
        """False when the workspace is empty at this orientation (no safety margin exists)."""
        return self.hull.center_inside

    @functools.cached_property
    def seed_points(self) -> np.ndarray:
        """Hull centre then up to `SEED_VERTICES` hull vertices, scaled, one point per column
        (dim x n, so the nearest-point search runs over contiguous rows); no columns when there
        is no hull.  Seeds of the distance queries, whose cost must not grow with the hull's
        subdivisions: spatial hulls give their first vertices (the octahedron levels are
        nested, so these are the vertices of a coarser level), planar ones every k-th vertex;
        vertices of rays capped at `UNBOUNDED_RADIUS` are no boundary points and are left out.
        """
        if self.hull is None or not self.hull.center_inside:
            return np.zeros((self.dim, 0))
        verts, radii = self.hull.vertices, self.hull.radii
        keep = slice(SEED_VERTICES) if self.dim == 3 else slice(None, None, -(-len(verts) // SEED_VERTICES_PLANAR))
        verts, radii = verts[keep], radii[keep]
        verts = verts[radii < UNBOUNDED_RADIUS * self.robot.frame_scale * (1.0 - 1e-12)]  # capped: no boundary
        pts = np.vstack([self.hull.center, verts])
        return np.ascontiguousarray(self.to_scaled(pts).T)

    @functools.cached_property
    def query_tables(self) -> tuple:
        """The tables of the distance queries (`distance.DistanceTables`, packed: `distance.tables.pack_tables`),
        built once."""
        from .distance.tables import distance_tables  # the distance package imports this module

        return distance_tables(self)

    def to_scaled(self, points) -> np.ndarray:
        """Metres -> scaled frame."""
        pts = np.asarray(points, dtype=float)
        return (pts - self.robot.frame_center) / self.robot.frame_scale

    def _scaled_values(self, points, coeffs) -> tuple[np.ndarray, np.ndarray]:
        """(scaled points, values of the polynomials `coeffs`) for positions in metres."""
        pts = np.ascontiguousarray(np.atleast_2d(self.to_scaled(points)))
        values = np.empty((pts.shape[0], coeffs.shape[0]))
        evaluate_polynomials(coeffs, self.polys.basis.tree, pts, values)
        return pts, values

    def minor_values(self, points) -> np.ndarray:
        """Boundary polynomial values (npts x nminors) at positions in metres."""
        return self._scaled_values(points, self.polys.coeffs)[1]

    def contains(self, points) -> np.ndarray:
        """Wrench closure of each position (metres), from the signs of the surfaces."""
        pts, values = self._scaled_values(points, self.surfaces.coeffs)
        out = np.empty(values.shape[0], dtype=np.bool_)
        closure_of_values(values, self.surfaces.index, self.surfaces.sign, out)
        clear_slack(self.polys.cs, pts, out)  # a zero-length cable exerts no force
        return out


def check_position(robot: Robot, position) -> np.ndarray:
    """A finite position of the robot's dimension, as an array (metres)."""
    pos = np.asarray(position, dtype=float).reshape(-1)
    if pos.size != robot.dim:
        raise PoseError(f"position needs {robot.dim} coordinates for robot {robot.name!r}, got {pos.size}")
    if not np.all(np.isfinite(pos)):
        raise PoseError(f"position {pos.tolist()} is not finite; send finite x, y{', z' if robot.dim == 3 else ''}")
    return pos


def check_rotation(robot: Robot, rotation) -> np.ndarray:
    """The orientation as a finite 3 x 3 matrix (identity for None); tilts of a planar robot rejected."""
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
        raise PoseError("orientation must be a finite 3 x 3 rotation matrix")
    if robot.pattern.planar:
        planar_yaw(rot)  # rejects tilted orientations with a clear message
    return rot


def build_model(robot: Robot, rotation=None, center=None, subdivisions: int = DEFAULT_SUBDIVISIONS,
                planar_rays: int = DEFAULT_PLANAR_RAYS) -> WorkspaceModel:
    """Identify the boundary polynomials at `rotation` (3 x 3), pick the centre, cast the hull."""
    rot = check_rotation(robot, rotation)
    polys = identify(robot, rot)
    surfaces = distinct_surfaces(polys.coeffs, *side_tables(robot.num_cables, robot.pattern.dof))
    directions, mesh, _ = hull_directions(robot.dim, subdivisions, planar_rays)
    triangles = mesh.triangles if mesh is not None else np.zeros((0, 2), dtype=np.int64)
    rot = read_only(rot)
    partial = frozen_of_read_only(WorkspaceModel, robot=robot, rotation=rot, polys=polys, surfaces=surfaces,
                                  hull=None)  # every array read-only
    c0 = robot.frame_center
    if polys.rank_deficient:
        given = c0 if center is None else check_position(robot, center)
        hull = empty_hull(given, directions, triangles,
                          "structure matrix is rank-deficient at this orientation: the workspace is empty")
        return _with_hull(partial, hull)
    if center is None:
        chosen, where = choose_center(partial)
        if chosen is None:
            hull = empty_hull(c0, directions, triangles,
                              f"no wrench-closure position found on {where}: the workspace is empty or too thin "
                              "for the lines at this orientation")
            return _with_hull(partial, hull)
        center_m, how = chosen, "automatic centre"
    else:
        center_m, how = check_position(robot, center), "given centre"
        if not partial.contains(center_m)[0]:
            hull = empty_hull(center_m, directions, triangles,
                              f"the given centre {center_m.tolist()} is outside the workspace: no hull; "
                              "omit the centre to choose one automatically")
            return _with_hull(partial, hull)
    hull = hull_at(partial, center_m, how, subdivisions, planar_rays)
    return _with_hull(partial, hull)


def hull_at(model: WorkspaceModel, center_m: np.ndarray, how: str = "given centre",
            subdivisions: int = DEFAULT_SUBDIVISIONS, planar_rays: int = DEFAULT_PLANAR_RAYS) -> Hull:
    """Cast and measure the hull from a centre known to be inside (coefficients already identified)."""
    robot, polys = model.robot, model.polys
    directions, mesh, neighbours = hull_directions(robot.dim, subdivisions, planar_rays)
    u0 = np.ascontiguousarray(model.to_scaled(center_m))
    radii_scaled = cast_hull(model.surfaces, polys.basis, u0, directions, neighbours)
    finite = np.isfinite(radii_scaled)
    bounded = bool(np.all(finite))
    s = robot.frame_scale
    radii = np.where(finite, radii_scaled, UNBOUNDED_RADIUS) * s  # finite radii are boundary points: never capped
    radii.setflags(write=False)  # new and read-only: the frozen Hull keeps it without a copy
    message = f"{how}; hull is the part of the workspace star-shaped from the centre"
    if not bounded:
        message += f"; some rays never left the workspace and were capped at {UNBOUNDED_RADIUS * s:.3g} m"
    if mesh is None:
        return measure_planar(center_m, directions, radii, bounded, message)
    volume = functools.partial(hull_volume, model.surfaces, polys.basis, u0, mesh, radii_scaled, s, bounded,
                               subdivisions, closure_box(polys.cs))  # a partial, not a closure: a model must pickle (worker process)
    return measure_spatial(center_m, directions, radii, mesh, bounded, message, volume)


def hull_volume(surfaces, basis, u0, mesh, radii_scaled, scale, bounded, subdivisions, box,
                clip=None) -> tuple[float, str]:
    """Converged volume (m^3) of a spatial hull and a note on it; run on first use of `Hull.volume`.
    `clip` (scaled): the box the workspace is clipped to (`clipped`)."""
    if bounded:
        vol = star_volume(surfaces, basis, u0, mesh, radii_scaled, box, clip=clip)
    else:
        vol = mesh_volume(mesh, np.where(np.isfinite(radii_scaled), radii_scaled, UNBOUNDED_RADIUS))
    return vol.volume * scale ** 3, volume_note(vol, subdivisions, scale ** 3)


def _with_hull(model: WorkspaceModel, hull: Hull) -> WorkspaceModel:
    """`model` with `hull` (whose arrays, a frozen `Hull`'s, are read-only: nothing to freeze)."""
    return frozen_of_read_only(WorkspaceModel, robot=model.robot, rotation=model.rotation, polys=model.polys,
                               surfaces=model.surfaces, hull=hull)


def scan_box(model: WorkspaceModel, bounds: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The box (scaled) of the points c_i, which holds the whole workspace, clipped to `bounds` (metres) when
    given; None when the two do not overlap."""
    lo, hi = closure_box(model.polys.cs)
    if bounds is None:
        return lo, hi
    robot = model.robot
    blo, bhi = ((v - robot.frame_center) / robot.frame_scale for v in bounds)
    lo, hi = np.maximum(lo, blo), np.minimum(hi, bhi)
    return (lo, hi) if np.all(hi > lo) else None


@njit(cache=True, nogil=True)
def clear_inside(coeffs, tree, index, sign, cs, points, ok):
    """ok[p]: scaled point p is inside (`WorkspaceModel.contains`, from the surfaces `coeffs`) and clear of
    every surface: each one's value there is above CENTER_MARGIN times its largest coefficient (the
    surfaces are the nonzero minors up to a factor: the same relative margins).  One evaluation of the
    surfaces serves both tests."""
    nsurf = coeffs.shape[0]
    values = np.empty((points.shape[0], nsurf))
    evaluate_polynomials(coeffs, tree, points, values)
    scale = np.empty(nsurf)
    for s in range(nsurf):
        scale[s] = 0.0
        for a in range(coeffs.shape[1]):
            scale[s] = max(scale[s], abs(coeffs[s, a]))
    closure_of_values(values, index, sign, ok)  # the test of `WorkspaceModel.contains`, on the same values
    clear_slack(cs, points, ok)
    for p in range(points.shape[0]):
        for s in range(nsurf):
            if not (scale[s] > 0.0 and abs(values[p, s]) / scale[s] > CENTER_MARGIN):
                ok[p] = False
                break


def choose_center(model: WorkspaceModel, bounds: np.ndarray | None = None) -> tuple[np.ndarray | None, str]:
    """A point well inside the workspace, away from every boundary surface, and where it was sought.

    The workspace lies inside the convex hull of the points c_i = a_i - R b_i (see
    `volume_full`), so lines across their bounding box see all of it, however thin across the
    lines: the exact closure intervals along them give the workspace's centroid and,
    as candidates, the midpoints of each line's longest interval.  The centroid is taken when
    it is inside, else the candidate nearest to it.  A candidate on (or within rounding of)
    the zero set of a surface is skipped: its closure status would be decided by rounding
    noise.  Returns (None, where it looked) when no line meets the workspace, else (centre, "").
    With `bounds` (2 x dim, metres) only the part of the workspace inside that box is looked at.
    """
    box = scan_box(model, bounds)
    for lines, every_axis in CENTER_PASSES:
        if box is None:
            break
        axes = range(model.dim) if every_axis else [model.dim - 1]
        scans = [scan_lines(model, axis, lines, box) for axis in axes]
        points = np.vstack([scan.interval_midpoints() for scan in scans])
        if points.shape[0] == 0:
            continue
        centroid = next(c for c in (scan.centroid() for scan in scans) if c is not None)
        points = points[np.argsort(np.linalg.norm(points - centroid, axis=1), kind="stable")]
        cand = model.robot.frame_center + model.robot.frame_scale * np.vstack([centroid, points])
        scaled = np.ascontiguousarray(model.to_scaled(cand))
        ok = np.empty(cand.shape[0], dtype=np.bool_)
        sf, basis = model.surfaces, model.polys.basis
        for start in range(0, cand.shape[0], CENTER_BATCH):  # nearest first: usually the first batch decides
            stop = start + CENTER_BATCH
            clear_inside(sf.coeffs, basis.tree, sf.index, sf.sign, model.polys.cs, scaled[start:stop], ok[start:stop])
            if bounds is not None:
                ok[start:stop] &= in_box(cand[start:stop], bounds)
            if np.any(ok[start:stop]):
                return cand[start + int(np.argmax(ok[start:stop]))], ""
    lo, hi = (v * model.robot.frame_scale + model.robot.frame_center for v in closure_box(model.polys.cs))
    return None, (f"lines parallel to every axis through the box {np.round(lo, 3).tolist()} to "
                  f"{np.round(hi, 3).tolist()} m around the points a_i - R b_i, which holds the whole workspace")
