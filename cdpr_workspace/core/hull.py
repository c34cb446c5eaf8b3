"""Workspace hull: first boundary crossing along rays from a centre, and its measures.

Each direction of the subdivided octahedron (or of the unit circle for planar
robots) is cast from the centre m; its vertex moves to the first crossing of
the closure boundary (closed-form roots plus a closure check between
consecutive roots, see `rays`).  The result is the part of the workspace that
is star-shaped from m.

Volume: the polyhedron through the hull vertices (paper Eq. 32) is inscribed
and underestimates; the converged spatial volume refines it adaptively (see
`hull_volume`).  Planar areas integrate lambda^2 / 2 over the angle.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

from .frozen import freeze_fields, restore_frozen
from .rays import first_crossing, ray_coefficients, ray_scratch, shifted_columns, status_cache
from .sphere import circle_directions, octahedron_sphere

#: A ray first looks for its exit within this multiple of its neighbours' radii (see `hull_radii`).
NEIGHBOUR_SLACK = 1.1


@njit(cache=True, nogil=True)
def hull_radii(columns, tree, degree_start, directions, neighbours, surface_index, sign, radii):
    """Radius (scaled units) of the first closure exit along every direction from the origin of `columns`
    (the surfaces Taylor-shifted there, one row per monomial: `rays.columns_of`).

    neighbours[k] are two earlier rays next to ray k (-1: none).  Their radii bound where this
    exit is likely, so the ray first looks within NEIGHBOUR_SLACK times the larger, where
    most polynomials are shown root-free without being solved (see `rays.first_crossing`);
    only when nothing is found there is it solved to any range.  Same radii either way.
    """
    ray, mono, roots, owner, values = ray_scratch(columns.shape[1], tree.shape[0])
    cache = status_cache()
    for k in range(directions.shape[0]):
        ray_coefficients(columns, tree, degree_start, directions[k], mono, ray)
        limit = np.inf
        a = neighbours[k, 0]
        b = neighbours[k, 1]
        if a >= 0 and b >= 0:
            limit = NEIGHBOUR_SLACK * max(radii[a], radii[b])
        t = first_crossing(ray, surface_index, sign, True, roots, owner, values, limit, cache)[0]
        if t == np.inf and limit < np.inf:
            t = first_crossing(ray, surface_index, sign, True, roots, owner, values, np.inf, cache)[0]
        radii[k] = t


@dataclass(frozen=True, eq=False)
class Hull:
    """Triangulated (spatial) or polygonal (planar) hull around `center`, in metres."""

    center: np.ndarray
    center_inside: bool
    directions: np.ndarray
    radii: np.ndarray          # metres along each direction (0 when the centre is outside)
    vertices: np.ndarray       # center + radii * directions
    triangles: np.ndarray      # (T, 3) for spatial hulls, (V, 2) edges for planar ones
    measure: Callable[[], tuple[float, str]]  # (converged volume, a note on it), run once on first use
    volume_polyhedron: float   # inscribed polyhedron / polygon
    surface: float             # m^2 (perimeter in m for planar)
    bounded: bool              # False when some ray never left the workspace (radius capped)
    summary: str               # how the hull was made; `message` adds the note on the volume

    @functools.cached_property
    def _measured(self) -> tuple[float, str]:
        return self.measure()

    @property
    def volume(self) -> float:
        """Converged volume estimate (m^3, or m^2 area for planar).  Spatial hulls refine it on first
        use (see `hull_volume`), so a control loop that never asks pays nothing for it."""
        return self._measured[0]

    @property
    def volume_note(self) -> str:
        """What `volume` is worth (converged or not, and its estimated error); empty when exact."""
        return self._measured[1]

    @property
    def volume_converged(self) -> bool:
        return "NOT converged" not in self.volume_note

    @property
    def message(self) -> str:
        return f"{self.summary}; {self.volume_note}" if self.volume_note else self.summary

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen

    @property
    def planar(self) -> bool:
        return self.center.shape[0] == 2


@njit(cache=True, nogil=True)
def _cast_from(coeffs, shift, tree, degree_start, directions, neighbours, surface_index, sign, u0, radii):
    hull_radii(shifted_columns(coeffs, shift, u0), tree, degree_start, directions, neighbours, surface_index, sign,
               radii)


def cast_hull(surfaces, basis, u0: np.ndarray, directions: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """Scaled radius of the first exit along each direction from scaled centre u0.

    `surfaces` are the model's distinct boundary surfaces (see `surfaces`), `basis` their
    polynomial basis, `neighbours` two earlier rays next to each (see `hull_directions`).
    """
    radii = np.empty(directions.shape[0])
    _cast_from(surfaces.coeffs, basis.shift, basis.tree, basis.degree_start, directions, neighbours, surfaces.index,
               surfaces.sign, u0, radii)
    return radii


def hull_directions(dim: int, subdivisions: int, planar_rays: int):
    """(directions, mesh, neighbours) for a hull: octahedron level or circle (mesh None).

    neighbours[k]: two earlier rays next to ray k, -1 where there are none: the midpoint
    parents on the octahedron, the previous ray twice on the circle.
    """
    if dim == 2:
        return circle_directions(planar_rays), None, _circle_neighbours(planar_rays)
    mesh = octahedron_sphere(subdivisions)
    return mesh.directions, mesh, mesh.parents


@functools.lru_cache(maxsize=None)
def _circle_neighbours(count: int) -> np.ndarray:
    prev = np.arange(count, dtype=np.int64) - 1
    out = np.column_stack([prev, prev])
    out.setflags(write=False)
    return out


@njit(cache=True, nogil=True)
def _spatial_measures(center, directions, radii, tri, triple, vertices):
    """(polyhedron volume, surface) of a star-shaped hull; fills `vertices`.

    The unit triple products of the mesh come precomputed with it.
    """
    for i in range(directions.shape[0]):
        for j in range(3):
            vertices[i, j] = center[j] + radii[i] * directions[i, j]
    poly = 0.0
    surface = 0.0
    for t in range(tri.shape[0]):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        poly += radii[a] * radii[b] * radii[c] * triple[t]
        e1x = vertices[b, 0] - vertices[a, 0]
        e1y = vertices[b, 1] - vertices[a, 1]
        e1z = vertices[b, 2] - vertices[a, 2]
        e2x = vertices[c, 0] - vertices[a, 0]
        e2y = vertices[c, 1] - vertices[a, 1]
        e2z = vertices[c, 2] - vertices[a, 2]
        surface += math.sqrt((e1y * e2z - e1z * e2y) ** 2 + (e1z * e2x - e1x * e2z) ** 2 + (e1x * e2y - e1y * e2x) ** 2)
    return poly / 6.0, 0.5 * surface


def measure_spatial(center, directions, radii, mesh, bounded: bool, message: str, volume) -> Hull:
    """Polyhedron volume and surface of a star-shaped spatial hull; `volume()` gives its converged
    volume and a note on it (see `hull_volume`), when first asked for."""
    verts = np.empty((directions.shape[0], 3))
    volume_poly, surface = _spatial_measures(center, directions, radii, mesh.triangles, mesh.triple, verts)
    verts.setflags(write=False)  # new and read-only: the frozen Hull keeps it without a copy
    return Hull(center, True, directions, radii, verts, mesh.triangles, volume, volume_poly, surface, bounded,
                message)


def known(volume: float, note: str = ""):
    """A `Hull.measure` for a volume already known (a partial, so that a hull pickles)."""
    return functools.partial(_known, volume, note)


def _known(volume: float, note: str) -> tuple[float, str]:
    return volume, note


@njit(cache=True, nogil=True)
def _planar_measures(center, directions, radii, vertices):
    """(converged area, polygon area, perimeter) of a star-shaped boundary; fills `vertices`."""
    count = directions.shape[0]
    dtheta = 2.0 * math.pi / count
    poly = 0.0
    fine = 0.0
    coarse = 0.0
    perimeter = 0.0
    for i in range(count):
        vertices[i, 0] = center[0] + radii[i] * directions[i, 0]
        vertices[i, 1] = center[1] + radii[i] * directions[i, 1]
    for i in range(count):
        j = i + 1 if i + 1 < count else 0
        poly += radii[i] * radii[j]
        fine += radii[i] ** 2 + radii[j] ** 2
        perimeter += math.hypot(vertices[j, 0] - vertices[i, 0], vertices[j, 1] - vertices[i, 1])
        if i % 2 == 0:
            k = i + 2 if i + 2 < count else 0
            coarse += radii[i] ** 2 + radii[k] ** 2
    poly *= 0.5 * math.sin(dtheta)
    fine *= 0.25 * dtheta
    coarse *= 0.5 * dtheta
    area = (4.0 * fine - coarse) / 3.0 if count % 2 == 0 else fine
    return area, poly, perimeter


def measure_planar(center, directions, radii, bounded: bool, message: str) -> Hull:
    """Area (converged and polygonal) and perimeter of a star-shaped planar boundary.

    The converged area is the trapezoidal rule of lambda^2 / 2 over the angle, Richardson-
    extrapolated with every second ray.
    """
    count = directions.shape[0]
    verts = np.empty((count, 2))
    area, area_poly, perimeter = _planar_measures(center, directions, radii, verts)
    edges = _circle_edges(count)
    return Hull(center, True, directions, radii, verts, edges, known(area), area_poly, perimeter, bounded, message)


@functools.lru_cache(maxsize=None)
def _circle_edges(count: int) -> np.ndarray:
    edges = np.column_stack([np.arange(count), np.roll(np.arange(count), -1)]).astype(np.int64)
    edges.setflags(write=False)
    return edges


def empty_hull(center, directions, triangles, message: str) -> Hull:
    """The hull reported when the centre is outside the workspace: zero measures, said so."""
    radii = np.zeros(directions.shape[0])
    verts = center + 0.0 * directions
    return Hull(center, False, directions, radii, verts, triangles, known(0.0), 0.0, 0.0, True, message)


def triangle_corners(hull: Hull) -> np.ndarray:
    """(T, 3, 3) triangle corners in metres, outward winding; planar boundaries as a fan at z = 0."""
    if hull.planar:
        c = np.append(hull.center, 0.0)
        v = np.column_stack([hull.vertices, np.zeros(len(hull.vertices))])
        nxt = np.roll(np.arange(len(v)), -1)
        return np.stack([np.broadcast_to(c, v.shape), v, v[nxt]], axis=1)
    return hull.vertices[hull.triangles]
