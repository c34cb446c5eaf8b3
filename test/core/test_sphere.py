"""Octahedron ray directions (paper Sec. IV) and circle directions, checked from first principles."""

import itertools
import math

import numpy as np
import pytest

from cdpr_workspace.core.sphere import circle_directions, octahedron_sphere

LEVELS = range(0, 6)


@pytest.mark.parametrize("level", LEVELS)
def test_counts_follow_the_subdivision(level):
    mesh = octahedron_sphere(level)
    faces = 8 * 4 ** level
    assert mesh.triangles.shape == (faces, 3) and mesh.solid_angle.shape == (faces,)
    assert mesh.directions.shape == (faces // 2 + 2, 3)  # Euler: V - E + F = 2 with E = 3F/2
    assert mesh.coarse_triangles.shape == ((faces // 4 if level else 0), 3)
    edges = {tuple(sorted(e)) for t in mesh.triangles for e in itertools.combinations(t, 2)}
    assert len(edges) == 3 * faces // 2  # closed surface: every edge shared by exactly two faces


@pytest.mark.parametrize("level", LEVELS)
def test_directions_are_distinct_unit_vectors(level):
    d = octahedron_sphere(level).directions
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)
    gaps = np.linalg.norm(d[:, None] - d[None], axis=2) + 3 * np.eye(len(d))
    assert gaps.min() > 0.5 * math.pi / 2 ** (level + 1)  # no two rays coincide


@pytest.mark.parametrize("level", LEVELS)
def test_triangles_wind_outwards(level):
    mesh = octahedron_sphere(level)
    a, b, c = (mesh.directions[mesh.triangles[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    assert np.all(np.einsum("ij,ij->i", normal, a + b + c) > 0)
    assert np.allclose(mesh.triple, np.einsum("ij,ij->i", np.cross(a, b), c), rtol=1e-14)
    assert np.all(mesh.triple > 0)


@pytest.mark.parametrize("level", LEVELS)
def test_solid_angles_cover_the_sphere(level):
    mesh = octahedron_sphere(level)
    assert mesh.solid_angle.sum() == pytest.approx(4 * math.pi, rel=1e-12)
    assert np.all(mesh.solid_angle > 0)
    if level:
        assert mesh.coarse_solid_angle.sum() == pytest.approx(4 * math.pi, rel=1e-12)


def test_solid_angle_of_one_octant_face_is_an_eighth():
    # level 0: each face is an octant, by symmetry 4 pi / 8, whatever formula is used
    assert np.allclose(octahedron_sphere(0).solid_angle, math.pi / 2, rtol=1e-14)


def test_solid_angles_match_monte_carlo():
    # independent of the formula: the fraction of random directions falling in each coarse face
    mesh = octahedron_sphere(1)
    rng = np.random.default_rng(27)
    u = rng.normal(size=(400_000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    d, tris = mesh.directions, mesh.triangles
    # a direction is in a spherical triangle when it is on the inner side of its three great circles
    inside = np.ones((len(u), len(tris)), bool)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        inside &= u @ np.cross(d[tris[:, i]], d[tris[:, j]]).T >= 0
    assert np.all(inside.sum(axis=1) >= 1)
    fraction = inside.mean(axis=0) * 4 * math.pi
    assert np.allclose(fraction, mesh.solid_angle, atol=0.01)


@pytest.mark.parametrize("level", range(1, 6))
def test_levels_are_nested(level):
    fine, coarse = octahedron_sphere(level), octahedron_sphere(level - 1)
    n = len(coarse.directions)
    assert np.array_equal(fine.directions[:n], coarse.directions)
    assert np.array_equal(fine.coarse_triangles, coarse.triangles)
    assert np.array_equal(fine.coarse_solid_angle, coarse.solid_angle)
    assert np.array_equal(fine.parents[:n], coarse.parents)


@pytest.mark.parametrize("level", range(0, 6))
def test_parents_are_the_normalised_midpoints(level):
    mesh = octahedron_sphere(level)
    d, parents = mesh.directions, mesh.parents
    assert np.all(parents[:6] == -1) and np.all(parents[6:] >= 0)
    a, b = d[parents[6:, 0]], d[parents[6:, 1]]
    mid = (a + b) / np.linalg.norm(a + b, axis=1)[:, None]
    assert np.allclose(d[6:], mid, atol=1e-15)
    assert np.all(parents[6:].max(axis=1) < np.arange(6, len(d)))  # a parent comes before its child
    # each child lies on an edge of the coarser mesh
    if level:
        coarse_edges = {tuple(sorted(e)) for t in mesh.coarse_triangles for e in itertools.combinations(t, 2)}
        first_new = len(octahedron_sphere(level - 1).directions)
        assert {tuple(p) for p in parents[first_new:]} == coarse_edges


def test_meshes_are_read_only_and_levels_bounded():
    mesh = octahedron_sphere(2)
    with pytest.raises(ValueError):
        mesh.directions[0, 0] = 2.0
    with pytest.raises(ValueError, match="between 0 and 8"):
        octahedron_sphere(9)


@pytest.mark.parametrize("count", [8, 16, 360])
def test_circle_directions(count):
    d = circle_directions(count)
    angles = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-15)
    assert angles[0] == 0.0 and np.allclose(np.diff(angles), 2 * math.pi / count, atol=1e-13)  # counter-clockwise
    with pytest.raises(ValueError, match="at least 8"):
        circle_directions(4)
