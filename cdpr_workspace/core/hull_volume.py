"""Volume of the star-shaped hull, refined adaptively until the rays justify it.

The volume of the part of the workspace star-shaped from the centre m is the
sum, over a partition of the sphere of directions into spherical triangles,
of the volume inside each triangle's cone.  Each cone is estimated by the
tetrahedron (m, three boundary points): exact where the boundary is flat
(slabs, planar faces seen at grazing angles, where lambda^3 quadrature runs
away), with an h^2 error where it is curved.  A triangle split at its edge
midpoints (three new rays) gives four finer cones; the gap between the parent
and its children estimates the error (Richardson, h^2) and corrects it.

Starting from the octahedron mesh (each level-k triangle is a child of a
level k-1 one), the triangles carrying the largest share of the estimated
error are split until the error is below `VOLUME_TOLERANCE` of the volume or
the ray budget is spent.  A discontinuous radius (a non-star-shaped workspace,
a ray grazing a boundary) is not an h^2 error: refinement shrinks it, and when
the estimate does not converge the extrapolation is dropped and the result
says so instead of reporting a number the rays cannot justify.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .boxes import box_exit
from .hull import NEIGHBOUR_SLACK
from .rays import first_crossing, ray_coefficients, ray_scratch, shifted_columns, status_cache
from .volume_full import seen_volume

#: Refinement stops when the estimated error of the plain sum of the finest cones is below this
#: fraction of the volume (the Richardson-corrected value reported is then much closer).
VOLUME_TOLERANCE = 2e-3

#: Refinement may add at most this many times the mesh's own rays, and never more than
#: MAX_REFINE_RAYS ...
REFINE_RAY_FACTOR = 16
MAX_REFINE_RAYS = 32768

#: ... and split a mesh triangle at most this many times.
REFINE_DEPTH = 8

#: A leaf's error is at least this fraction of its spread (see `_cone_estimates`).
SPREAD_WEIGHT = 0.25

#: Each round splits the largest-error triangles carrying this share of the estimated error.
MARK_SHARE = 0.9


@dataclass(frozen=True)
class HullVolume:
    """The refined volume of a star-shaped hull (scaled units) and how far it is justified."""

    volume: float       # Richardson-corrected when converged, else the plain sum of the finest cones
    error: float        # estimated error of `volume`
    converged: bool     # error <= VOLUME_TOLERANCE * volume
    extra_rays: int     # rays cast by the refinement
    lines: int = 0      # > 0: measured along this many parallel lines instead (`star_volume`)


@njit(cache=True, nogil=True)
def cast_rays(columns, tree, degree_start, directions, limits, surface_index, sign, lower, upper, radii):
    """First closure exit along each direction from the origin of `columns` (`hull.hull_radii`), looking within limits[k] first,
    capped where the ray leaves the box [lower, upper] (relative to the origin; +-inf: no box).

    A ray with no exit before its limit is solved to any range (same radius either way;
    see `rays.first_crossing`).
    """
    ray, mono, roots, owner, values = ray_scratch(columns.shape[1], tree.shape[0])
    cache = status_cache()
    origin = np.zeros(directions.shape[1])
    for k in range(directions.shape[0]):
        ray_coefficients(columns, tree, degree_start, directions[k], mono, ray)
        t = first_crossing(ray, surface_index, sign, True, roots, owner, values, limits[k], cache)[0]
        if t == np.inf and limits[k] < np.inf:
            t = first_crossing(ray, surface_index, sign, True, roots, owner, values, np.inf, cache)[0]
        radii[k] = min(t, box_exit(lower, upper, origin, directions[k]))


@njit(cache=True, nogil=True)
def _cone_estimates(directions, radii, tri, tetra, spread):
    """Per triangle: the tetrahedron (centre, three boundary points), and its spread.

    The spread is |lambda^3 quadrature - tetrahedron|: both estimate the same cone volume, and
    where one corner sees far (a ray slipping along a thin slab between corners that see near)
    they disagree, although the triangle's children may all agree with it: the corners alone
    cannot rule out a large hidden volume there.  Solid angles as in `sphere.solid_angles`.
    """
    for t in range(tri.shape[0]):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        ax, ay, az = directions[a, 0], directions[a, 1], directions[a, 2]
        bx, by, bz = directions[b, 0], directions[b, 1], directions[b, 2]
        cx, cy, cz = directions[c, 0], directions[c, 1], directions[c, 2]
        triple = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
        den = 1.0 + (ax * bx + ay * by + az * bz) + (bx * cx + by * cy + bz * cz) + (cx * ax + cy * ay + cz * az)
        omega = 2.0 * math.atan2(triple, den)
        ra, rb, rc = radii[a], radii[b], radii[c]
        tetra[t] = ra * rb * rc * triple / 6.0
        spread[t] = abs(omega * (ra ** 3 + rb ** 3 + rc ** 3) / 9.0 - tetra[t])


def _cones(directions, radii, tri) -> tuple[np.ndarray, np.ndarray]:
    tetra, spread = np.empty(tri.shape[0]), np.empty(tri.shape[0])
    _cone_estimates(directions, radii, np.ascontiguousarray(tri), tetra, spread)
    return tetra, spread


@njit(cache=True, nogil=True)
def _family_estimates(est, spread, child, share):
    """(fine sum, Richardson value) over the leaves; fills each leaf's error share.

    A family (a triangle and its four children) has gap = children - parent; by h^2 convergence
    gap / 3 is the error of the children's sum, and a leaf child's share is a quarter of it (its
    correction in the Richardson value and its error estimate).  A leaf without a parent
    (level-0 mesh) counts its whole tetrahedron as error.
    """
    n = est.shape[0]
    orphan = np.ones(n, dtype=np.bool_)
    correction = np.zeros(n)
    for p in range(n):
        c = child[p]
        if c < 0:
            continue
        gap = est[c] + est[c + 1] + est[c + 2] + est[c + 3] - est[p]
        for k in range(c, c + 4):
            correction[k] = gap / 12.0
            orphan[k] = False
    fine = 0.0
    value = 0.0
    for t in range(n):
        share[t] = 0.0
        if child[t] >= 0:
            continue
        fine += est[t]
        value += est[t] + correction[t]
        share[t] = abs(est[t]) if orphan[t] else max(abs(correction[t]), SPREAD_WEIGHT * spread[t])
    return fine, value


class _Tree:
    """Spherical triangles as a tree: the mesh's coarse level as roots, splits as children."""

    def __init__(self, mesh, radii):
        self.dirs = np.asarray(mesh.directions)
        self.radii = np.asarray(radii, dtype=float)
        fine, coarse = np.asarray(mesh.triangles), np.asarray(mesh.coarse_triangles)
        nc = coarse.shape[0]
        self.tri = np.vstack([coarse, fine])
        self.child = np.full(self.tri.shape[0], -1, dtype=np.int64)  # first of 4 consecutive children
        self.child[:nc] = nc + 4 * np.arange(nc)  # the mesh lists each coarse triangle's children together
        self.depth = np.zeros(self.tri.shape[0], dtype=np.int64)  # splits below the mesh level
        self.depth[:nc] = -1
        self.est, self.spread = _cones(self.dirs, self.radii, self.tri)
        self.edge_keys = np.zeros(0, dtype=np.int64)   # sorted (lo << 31) + hi of split edges
        self.edge_vertex = np.zeros(0, dtype=np.int64)  # the midpoint ray of each

    def estimates(self):
        """(fine sum, Richardson value, per-triangle error share) over the current leaves."""
        share = np.empty(self.est.size)
        fine, value = _family_estimates(self.est, self.spread, self.child, share)
        return fine, value, share

    def split(self, which: np.ndarray):
        """Split triangles `which` at their edge midpoints; returns the new rays' (directions, edge ends).

        The children's estimates follow in `add_rays`, once the new rays are cast.
        """
        tri = self.tri[which]
        ends = np.stack([tri, np.roll(tri, -1, axis=1)], axis=-1)  # (k, 3, 2): edges ab, bc, ca
        lo, hi = ends.min(axis=-1).ravel(), ends.max(axis=-1).ravel()
        keys = lo * (1 << 31) + hi
        uniq, inverse = np.unique(keys, return_inverse=True)
        pos = np.minimum(np.searchsorted(self.edge_keys, uniq), max(self.edge_keys.size - 1, 0))
        known = self.edge_keys[pos] == uniq if self.edge_keys.size else np.zeros(uniq.size, dtype=bool)
        vertex = np.empty(uniq.size, dtype=np.int64)
        vertex[known] = self.edge_vertex[pos[known]]
        fresh = ~known
        vertex[fresh] = self.dirs.shape[0] + np.arange(int(fresh.sum()))
        order = np.argsort(np.concatenate([self.edge_keys, uniq[fresh]]), kind="stable")
        self.edge_keys = np.concatenate([self.edge_keys, uniq[fresh]])[order]
        self.edge_vertex = np.concatenate([self.edge_vertex, vertex[fresh]])[order]
        new_ends = np.column_stack([uniq[fresh] >> 31, uniq[fresh] & ((1 << 31) - 1)])
        v = self.dirs[new_ends[:, 0]] + self.dirs[new_ends[:, 1]]
        new_dirs = v / np.linalg.norm(v, axis=1)[:, None]
        mid = vertex[inverse].reshape(-1, 3)
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        ab, bc, ca = mid[:, 0], mid[:, 1], mid[:, 2]
        children = np.stack([np.column_stack(t) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))],
                            axis=1).reshape(-1, 3)
        self.child[which] = self.tri.shape[0] + 4 * np.arange(len(which))
        self.tri = np.vstack([self.tri, children])
        self.child = np.concatenate([self.child, np.full(4 * len(which), -1, dtype=np.int64)])
        self.depth = np.concatenate([self.depth, np.repeat(self.depth[which] + 1, 4)])
        return np.ascontiguousarray(new_dirs), new_ends

    def add_rays(self, dirs, radii):
        """Append the cast rays of the last split and estimate its children."""
        self.dirs = np.vstack([self.dirs, dirs])
        self.radii = np.concatenate([self.radii, radii])
        new = self.tri[self.est.size:]
        tetra, spread = _cones(self.dirs, self.radii, new)
        self.est = np.concatenate([self.est, tetra])
        self.spread = np.concatenate([self.spread, spread])


def _result(fine: float, value: float, error: float, extra: int, tolerance: float) -> HullVolume:
    """Richardson value when the estimated error is within tolerance, else the plain sum and its error."""
    if error <= tolerance * abs(value):
        return HullVolume(value, error, True, extra)
    return HullVolume(fine, error + abs(value - fine), False, extra)


def mesh_volume(mesh, radii: np.ndarray, tolerance: float = VOLUME_TOLERANCE) -> HullVolume:
    """Volume of a hull with `radii` on the octahedron `mesh`, without casting more rays."""
    fine, value, share = _Tree(mesh, radii).estimates()
    return _result(fine, value, float(share.sum()), 0, tolerance)


def refined_volume(surfaces, basis, u0: np.ndarray, mesh, radii: np.ndarray,
                   tolerance: float = VOLUME_TOLERANCE, clip: tuple[np.ndarray, np.ndarray] | None = None) -> HullVolume:
    """Volume (scaled) of the hull with finite scaled `radii` on `mesh` from scaled centre u0, refined; its
    rays capped at the faces of the box `clip` (scaled) when given."""
    tree = _Tree(mesh, radii)
    lower, upper = (np.full(3, -np.inf), np.full(3, np.inf)) if clip is None else (clip[0] - u0, clip[1] - u0)
    columns = None
    budget = min(REFINE_RAY_FACTOR * mesh.directions.shape[0], MAX_REFINE_RAYS)
    extra = 0
    while True:
        fine, value, share = tree.estimates()
        error = float(share.sum())
        if error <= tolerance * abs(value) or extra >= budget:
            break
        open_ = np.nonzero((share > 0.0) & (tree.depth < REFINE_DEPTH))[0]
        if open_.size == 0:
            break
        order = open_[np.argsort(-share[open_], kind="stable")]
        count = int(np.searchsorted(np.cumsum(share[order]), MARK_SHARE * error)) + 1
        count = min(count, order.size, max(1, (budget - extra) // 3))
        new_dirs, ends = tree.split(order[:count])
        if columns is None:
            columns = shifted_columns(surfaces.coeffs, basis.shift, u0)
        new_radii = np.empty(new_dirs.shape[0])
        limits = NEIGHBOUR_SLACK * np.maximum(tree.radii[ends[:, 0]], tree.radii[ends[:, 1]])
        cast_rays(columns, basis.tree, basis.degree_start, new_dirs, limits, surfaces.index,
                  surfaces.sign, lower, upper, new_radii)
        if not np.all(np.isfinite(new_radii)):  # a refinement ray that never left: keep the plain sum
            return HullVolume(fine, np.inf, False, extra + new_dirs.shape[0])
        tree.add_rays(new_dirs, new_radii)
        extra += new_dirs.shape[0]
    return _result(fine, value, error, extra, tolerance)


def star_volume(surfaces, basis, u0: np.ndarray, mesh, radii: np.ndarray, box: tuple[np.ndarray, np.ndarray],
                tolerance: float = VOLUME_TOLERANCE, clip: tuple[np.ndarray, np.ndarray] | None = None) -> HullVolume:
    """Volume (scaled) of the part of the workspace star-shaped from u0: the refined cones, or, where they do
    not converge (a thin slab seen from inside, whose rim lies within a degree of the horizon), the exact
    closure intervals along parallel lines across `box` when every interval they meet is seen from u0.

    Otherwise the cones' plain sum, flagged not converged.  `clip` (scaled): the box the workspace is
    clipped to (the robot's `bounds`), already within `box`; the rays stop at its faces.
    """
    vol = refined_volume(surfaces, basis, u0, mesh, radii, tolerance, clip)
    if vol.converged:
        return vol
    seen = seen_volume(surfaces, basis, box, u0)
    if seen.all_seen and seen.error <= tolerance * seen.volume:
        return HullVolume(seen.volume, seen.error, True, vol.extra_rays, seen.lines)
    return vol


def quadrature_volume(mesh, radii: np.ndarray) -> float:
    """Volume of a hull with `radii` on `mesh` from the lambda^3 / 3 quadrature over the sphere (exact solid
    angles), Richardson-extrapolated against the coarser level whose rays are a subset of the same rays.

    For hulls whose rays cannot be refined (the wrench-feasible kind casts each ray by a certified march, not
    from polynomials): accurate for smooth radii, with no error estimate of its own.
    """
    r3 = np.asarray(radii, dtype=float) ** 3
    fine = float(np.dot(mesh.solid_angle, r3[mesh.triangles].sum(axis=1))) / 9.0
    if mesh.coarse_triangles.shape[0] == 0:
        return fine
    coarse = float(np.dot(mesh.coarse_solid_angle, r3[mesh.coarse_triangles].sum(axis=1))) / 9.0
    return (4.0 * fine - coarse) / 3.0


def volume_note(vol: HullVolume, level: int, unit: float) -> str:
    """What the volume is worth, for the hull message (`unit`: scaled volume -> m^3)."""
    rays = f" with {vol.extra_rays} refinement rays" if vol.extra_rays else ""
    if vol.lines:
        return (f"volume from exact closure intervals on {vol.lines} parallel lines, every interval seen from the "
                f"centre (estimated error {100 * vol.error / max(abs(vol.volume), 1e-300):.2g} %; the cones did "
                f"not converge{rays})")
    if vol.converged:
        return f"volume converged{rays} (estimated error {100 * vol.error / max(abs(vol.volume), 1e-300):.2g} %)"
    return (f"volume NOT converged at level {level}{rays}: plain sum of the finest cones, estimated error "
            f"{vol.error * unit:.3g} m^3; it is not extrapolated (a radius jumps: the workspace may not be "
            "star-shaped from the centre, or a ray grazes the boundary)")
