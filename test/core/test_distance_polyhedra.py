"""The certified distance to a polyhedron (`distance.polyhedra`) against references written here.

Reference distance: the nearest point of {w : N w <= b} is the projection of the origin onto the
affine set of some linearly independent active constraints (at most the dimension), and that
projection is feasible; so the distance is the smallest norm over the feasible projections of
every such subset, enumerated.  Reference emptiness: scipy's linear program.
"""

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog

from cdpr_workspace.core.distance.polyhedra import polyhedron_distance


def _reference_distance(normals, offsets) -> float:
    """Distance from the origin to {w : normals w <= offsets} by enumeration (inf if no feasible
    projection: an empty polyhedron)."""
    k, dim = normals.shape
    if np.all(offsets >= 0.0):
        return 0.0
    best = np.inf
    for size in range(1, dim + 1):
        for rows in itertools.combinations(range(k), size):
            a, b = normals[list(rows)], offsets[list(rows)]
            gram = a @ a.T
            if abs(np.linalg.det(gram)) < 1e-12 * np.prod(np.diag(gram)):
                continue
            w = a.T @ np.linalg.solve(gram, b)  # the least-norm point of {a w = b}
            if np.all(normals @ w <= offsets + 1e-10 * (1.0 + np.abs(offsets))):
                best = min(best, float(np.linalg.norm(w)))
    return best


def _random_polyhedra(seed, count):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        dim = int(rng.choice([2, 3]))
        k = int(rng.integers(1, 12))
        normals = rng.normal(size=(k, dim))
        offsets = rng.normal(size=k) * rng.uniform(0.1, 2.0)
        yield normals, offsets


def test_never_above_the_distance_and_tight():
    """On 1500 random polyhedra: the bound is at most the reference distance (the rule) and within
    1e-7 of it relative, 1e-10 absolute (what the certificate gains); the direction points at the nearest point.
    Distances up to 10 (a robot's reach in scaled units): farther vertices of nearly parallel
    planes are too ill-conditioned for the enumeration's own rounding."""
    checked = 0
    for normals, offsets in _random_polyhedra(1, 1500):
        ref = _reference_distance(normals, offsets)
        if not ref <= 10.0:
            continue
        toward = np.zeros(normals.shape[1])
        got = polyhedron_distance(normals, offsets, normals.shape[0], toward)
        assert got <= ref * (1.0 + 1e-9) + 1e-15, (got, ref)
        assert got >= ref * (1.0 - 1e-7) - 1e-10, (got, ref)  # less the slack of the offsets
        if ref > 0.0:
            nearest = got * toward
            assert np.all(normals @ nearest <= offsets + 1e-6), (normals @ nearest - offsets)
            checked += 1
    assert checked > 500


def test_an_empty_polyhedron_is_certified_far():
    """Polyhedra that the linear program finds empty get a bound beyond any robot's reach, and the
    nonempty ones a finite bound."""
    empty = 0
    for normals, offsets in _random_polyhedra(2, 1500):
        dim = normals.shape[1]
        lp = linprog(np.zeros(dim), A_ub=normals, b_ub=offsets, bounds=[(None, None)] * dim)
        got = polyhedron_distance(normals, offsets, normals.shape[0], np.zeros(dim))
        if lp.status == 2:
            empty += 1
            assert got > 1e6, got
        else:
            assert lp.status == 0 and got < 1e6
    assert empty > 300


@pytest.mark.parametrize("offset", [1e-13, 1e-9, 1e-6])
def test_a_thin_slab_is_not_called_empty(offset):
    """Two opposite half-spaces leaving a slab of width `offset` at distance 1: the bound stays at
    most 1 (a slab thinner than the rounding is kept, not dropped)."""
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    offsets = np.array([-1.0, 1.0 + offset, 5.0])
    got = polyhedron_distance(normals, offsets, 3, np.zeros(3))
    assert 1.0 - 1e-9 <= got <= 1.0
