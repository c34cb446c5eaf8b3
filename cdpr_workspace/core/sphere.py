"""Ray directions: the subdivided octahedron (paper Sec. IV) and the unit circle."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .frozen import freeze_fields, restore_frozen


@dataclass(frozen=True, eq=False)
class SphereMesh:
    """Unit directions and outward-oriented triangles of a subdivided octahedron.

    Vertices of level k-1 are the first vertices of level k, so coarser levels
    are available from the same radii (used for the convergence estimate).
    """

    level: int
    directions: np.ndarray      # (V, 3) unit vectors
    triangles: np.ndarray       # (T, 3) vertex indices, counter-clockwise seen from outside
    coarse_triangles: np.ndarray  # (T/4, 3) triangles of level - 1 (same vertex numbering); empty at level 0
    solid_angle: np.ndarray     # (T,) of each triangle (radius-independent, so computed once)
    coarse_solid_angle: np.ndarray  # (T/4,) of each coarse triangle
    triple: np.ndarray          # (T,) (a x b) . c of each triangle's unit vertices (6 x its unit tetrahedron)
    parents: np.ndarray         # (V, 2) the two vertices each one is the midpoint of (-1 for the octahedron's)

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen


_OCTA_VERTICES = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
_OCTA_FACES = [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4), (1, 0, 5), (2, 1, 5), (3, 2, 5), (0, 3, 5)]


@functools.lru_cache(maxsize=None)
def octahedron_sphere(level: int) -> SphereMesh:
    """Octahedron subdivided `level` times, vertices projected onto the unit sphere (Eq. 27)."""
    if level < 0 or level > 8:
        raise ValueError(f"subdivisions must be between 0 and 8, got {level}")
    verts = [v for v in _OCTA_VERTICES]
    parents = [(-1, -1)] * len(verts)
    faces = list(_OCTA_FACES)
    coarse: list[tuple[int, int, int]] = []
    for _ in range(level):
        midpoint: dict[tuple[int, int], int] = {}

        def mid(i: int, j: int) -> int:
            key = (min(i, j), max(i, j))
            if key not in midpoint:
                v = verts[i] + verts[j]
                verts.append(v / np.linalg.norm(v))
                parents.append(key)
                midpoint[key] = len(verts) - 1
            return midpoint[key]

        coarse = faces
        new_faces = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
        faces = new_faces
    directions = np.ascontiguousarray(np.array(verts))
    tris = np.array(faces, dtype=np.int64)
    coarse_tris = np.array(coarse, dtype=np.int64).reshape(-1, 3)
    d = directions
    triple = np.einsum("ij,ij->i", np.cross(d[tris[:, 0]], d[tris[:, 1]]), d[tris[:, 2]])
    return SphereMesh(level, directions, tris, coarse_tris, solid_angles(d, tris), solid_angles(d, coarse_tris),
                      np.ascontiguousarray(triple), np.array(parents, dtype=np.int64))


@functools.lru_cache(maxsize=None)
def circle_directions(count: int) -> np.ndarray:
    """`count` unit vectors equally spaced on the circle, counter-clockwise from +x."""
    if count < 8:
        raise ValueError(f"a planar boundary needs at least 8 rays, got {count}")
    angles = 2.0 * np.pi * np.arange(count) / count
    out = np.ascontiguousarray(np.column_stack([np.cos(angles), np.sin(angles)]))
    out.setflags(write=False)
    return out


def solid_angles(directions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Solid angle of each spherical triangle (Van Oosterom and Strackee)."""
    a = directions[triangles[:, 0]]
    b = directions[triangles[:, 1]]
    c = directions[triangles[:, 2]]
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = 1.0 + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, c) + np.einsum("ij,ij->i", c, a)
    return 2.0 * np.arctan2(num, den)
