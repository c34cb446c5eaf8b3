"""Workspace hull: first boundary crossing along rays from a centre, and its measures.

Each direction of the subdivided octahedron (or of the unit circle for planar
robots) is cast from the centre m; its vertex moves to the first crossing of
the closure boundary (closed-form roots plus a closure check between
consecutive roots, see `rays`).  The result is the part of the workspace that
is star-shaped from m.

Volume: the polyhedron through the hull vertices (paper Eq. 32) is inscribed
and underestimates.  Since the exact boundary radius lambda is known along
every ray, the converged estimate integrates lambda^3 / 3 over the sphere
(spherical triangles, exact solid angles) and removes the leading h^2 error by
Richardson extrapolation with the coarser level whose vertices are a subset of
the same rays (no extra ray casting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .rays import first_crossing, ray_coefficients, taylor_shift
from .sphere import circle_directions, octahedron_sphere, solid_angles


@njit(cache=True)
def hull_radii(shifted, exps, tdeg, directions, minor_index, sign, radii, owners):
    """Radius (scaled units) of the first closure exit along every direction from the origin of `shifted`."""
    nminors = shifted.shape[0]
    ray = np.empty((nminors, 4))
    mono = np.empty(exps.shape[0])
    roots = np.empty(3 * nminors + 3)
    owner = np.empty(3 * nminors + 3, dtype=np.int64)
    values = np.empty(nminors)
    for k in range(directions.shape[0]):
        ray_coefficients(shifted, exps, tdeg, directions[k], mono, ray)
        t, who = first_crossing(ray, minor_index, sign, True, roots, owner, values)
        radii[k] = t
        owners[k] = who


@dataclass(frozen=True)
class Hull:
    """Triangulated (spatial) or polygonal (planar) hull around `center`, in metres."""

    center: np.ndarray
    center_inside: bool
    directions: np.ndarray
    radii: np.ndarray          # metres along each direction (0 when the centre is outside)
    vertices: np.ndarray       # center + radii * directions
    triangles: np.ndarray      # (T, 3) for spatial hulls, (V, 2) edges for planar ones
    volume: float              # converged estimate (m^3, or m^2 area for planar)
    volume_polyhedron: float   # inscribed polyhedron / polygon
    surface: float             # m^2 (perimeter in m for planar)
    bounded: bool              # False when some ray never left the workspace (radius capped)
    message: str

    @property
    def planar(self) -> bool:
        return self.center.shape[0] == 2


def cast_hull(polys, shift_tables, exps, tdeg, minor_index, sign, u0: np.ndarray, directions: np.ndarray):
    """Scaled radii and owning minors of the first exit along each direction from scaled centre u0."""
    shifted = np.empty_like(polys.coeffs)
    taylor_shift(polys.coeffs, *shift_tables, u0, shifted)
    radii = np.empty(directions.shape[0])
    owners = np.empty(directions.shape[0], dtype=np.int64)
    hull_radii(shifted, exps, tdeg, directions, minor_index, sign, radii, owners)
    return radii, owners


def hull_directions(dim: int, subdivisions: int, planar_rays: int):
    """Directions and mesh for a hull: octahedron level or circle."""
    if dim == 2:
        return circle_directions(planar_rays), None
    mesh = octahedron_sphere(subdivisions)
    return mesh.directions, mesh


def measure_spatial(center, directions, radii, mesh, bounded: bool, message: str) -> Hull:
    """Volume (converged and polyhedral) and surface of a star-shaped spatial hull."""
    tri = mesh.triangles
    verts = center + radii[:, None] * directions
    ra, rb, rc = radii[tri[:, 0]], radii[tri[:, 1]], radii[tri[:, 2]]
    da, db, dc = directions[tri[:, 0]], directions[tri[:, 1]], directions[tri[:, 2]]
    triple = np.einsum("ij,ij->i", np.cross(da, db), dc)
    volume_poly = float(np.sum(ra * rb * rc * triple) / 6.0)
    fine = _sphere_quadrature(directions, radii, tri)
    if mesh.coarse_triangles.shape[0]:
        coarse = _sphere_quadrature(directions, radii, mesh.coarse_triangles)
        volume = (4.0 * fine - coarse) / 3.0
    else:
        volume = fine
    edge1 = verts[tri[:, 1]] - verts[tri[:, 0]]
    edge2 = verts[tri[:, 2]] - verts[tri[:, 0]]
    surface = float(0.5 * np.sum(np.linalg.norm(np.cross(edge1, edge2), axis=1)))
    return Hull(center, True, directions, radii, verts, tri, float(volume), volume_poly, surface, bounded, message)


def _sphere_quadrature(directions, radii, triangles) -> float:
    omega = solid_angles(directions, triangles)
    cubes = radii ** 3
    return float(np.sum(omega * (cubes[triangles[:, 0]] + cubes[triangles[:, 1]] + cubes[triangles[:, 2]])) / 9.0)


def measure_planar(center, directions, radii, bounded: bool, message: str) -> Hull:
    """Area (converged and polygonal) and perimeter of a star-shaped planar boundary."""
    count = directions.shape[0]
    dtheta = 2.0 * math.pi / count
    nxt = np.roll(np.arange(count), -1)
    verts = center + radii[:, None] * directions
    area_poly = float(0.5 * math.sin(dtheta) * np.sum(radii * radii[nxt]))
    fine = 0.25 * dtheta * float(np.sum(radii ** 2 + radii[nxt] ** 2))
    if count % 2 == 0:
        even = radii[0::2]
        coarse = 0.25 * 2 * dtheta * float(np.sum(even ** 2 + np.roll(even, -1) ** 2))
        area = (4.0 * fine - coarse) / 3.0
    else:
        area = fine
    perimeter = float(np.sum(np.linalg.norm(verts[nxt] - verts, axis=1)))
    edges = np.column_stack([np.arange(count), nxt]).astype(np.int64)
    return Hull(center, True, directions, radii, verts, edges, area, area_poly, perimeter, bounded, message)


def empty_hull(center, directions, triangles, message: str) -> Hull:
    """The hull reported when the centre is outside the workspace: zero measures, said so."""
    radii = np.zeros(directions.shape[0])
    verts = center + 0.0 * directions
    return Hull(center, False, directions, radii, verts, triangles, 0.0, 0.0, 0.0, True, message)
