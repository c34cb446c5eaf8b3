"""Structure matrix minors (one solve with the first or a pivoted basis of columns, against one determinant
per minor) and the 2R3T projection (an orthonormal basis of the wrenches orthogonal to the uncontrollable twist)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_workspace.core.patterns import MotionPattern
from cdpr_workspace.core.polynomials import basis_for
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.structure import (
    PATTERN_CODE,
    _minors_from_basis,
    basis_minor_tables,
    basis_tables_for,
    first_basis,
    minor_subsets,
    minors_at_points,
    minors_via_basis,
    oriented_columns,
    structure_matrix_uncompiled,
)

from references import CONFIG


def _direct(a, subsets):
    return np.array([np.linalg.det(a[:, list(s)]) for s in subsets])


def _via_basis(a, subsets, first=0):
    n, m = a.shape
    out = np.empty(len(subsets))
    used = minors_via_basis(a, basis_minor_tables(m, n), subsets, first, np.empty((n, m)), np.empty((n, m - n)),
                            np.empty((n, n)), out)
    return out, used


@pytest.mark.parametrize("n, m", [(2, 3), (3, 4), (3, 5), (5, 7), (6, 7), (6, 8)])
def test_shared_basis_minors_equal_one_lu_per_minor(n, m):
    rng = np.random.default_rng(n * 10 + m)
    subsets = minor_subsets(m, n)
    for trial in range(20):
        a = rng.normal(size=(n, m))
        if trial == 0:
            a[:, 1] = a[:, 0]  # singular first block: another basis of columns gives the minors
        direct = _direct(a, subsets)
        out, used = _via_basis(a, subsets)
        assert (used > 0) if trial == 0 else (used == 0)
        assert np.allclose(out, direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max())


@pytest.mark.parametrize("n, m", [(2, 3), (3, 4), (3, 5), (5, 7), (6, 7), (6, 8)])
def test_every_basis_choice_gives_every_minor(n, m):
    """The sign and index tables of each of the C(m, n) bases, against one determinant per minor."""
    rng = np.random.default_rng(100 + n * 10 + m)
    subsets = minor_subsets(m, n)
    tables = basis_minor_tables(m, n)
    a = rng.normal(size=(n, m))
    direct = _direct(a, subsets)
    for b in range(len(subsets)):
        out = np.full(len(subsets), np.nan)
        assert _minors_from_basis(a, tables, subsets, b, np.empty((n, m)), np.empty((n, m - n)), out)
        assert np.allclose(out, direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max()), b


def test_rank_deficient_matrix_falls_back_to_one_lu_per_minor():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 4)) @ rng.normal(size=(4, 7))  # rank 4: every 5 x 5 minor vanishes
    out, used = _via_basis(a, minor_subsets(7, 5))
    assert used == -1 and np.all(np.abs(out) < 1e-12 * np.abs(a).max() ** 5)


def test_seed_robot_stencil_takes_the_pivoted_basis_and_matches_determinants():
    """IPAnema 1's first five columns are ill-conditioned at some stencil points: the minors there come
    from the basis complete pivoting picks, and still equal one determinant per 5 x 5 block.  The basis
    chosen once for the robot is well-conditioned at every stencil point (no pivoting per call)."""
    robot = load_robot(CONFIG / "ipanema1.yaml")
    subsets = minor_subsets(robot.num_cables, 5)
    stencil = basis_for(robot.pattern).stencil
    chosen = first_basis(robot, stencil)
    used, used_chosen = [], []
    for u in stencil:
        a = structure_matrix_uncompiled(robot, np.eye(3), u)
        direct = _direct(a, subsets)
        for first, log in ((0, used), (chosen, used_chosen)):
            out, b = _via_basis(a, subsets, first)
            log.append(b)
            assert np.allclose(out, direct, rtol=1e-9, atol=1e-11 * np.abs(direct).max()), (u, first)
    assert any(b > 0 for b in used) and all(b >= 0 for b in used), used
    assert chosen > 0 and all(b == chosen for b in used_chosen), used_chosen
    assert first_basis(load_robot(CONFIG / "../test/data/robots/r7.yaml"), basis_for(MotionPattern.R3T3).stencil) == 0


@pytest.mark.parametrize("name, first", [("ipanema1.yaml", 0), ("ipanema1.yaml", None), ("spatial8.yaml", 0),
                                         ("../test/data/robots/r7.yaml", 0)])
def test_minors_at_many_points_equal_one_determinant_per_block(name, first):
    """The solves of every point at once: IPAnema 1 with its first five columns as basis takes the pivoted
    path at the points where they are nearly dependent, and every point's minors still equal determinants."""
    robot = load_robot(CONFIG / name)
    n, m = robot.pattern.dof, robot.num_cables
    subsets = minor_subsets(m, n)
    rng = np.random.default_rng(7)
    points = np.vstack([basis_for(robot.pattern).stencil, rng.uniform(-1.0, 1.0, size=(11, 3))])
    first = first_basis(robot, points) if first is None else first
    rot = np.eye(3)
    cs, bs, projection = oriented_columns(robot, rot)
    out = np.full((len(subsets), len(points)), np.nan)
    largest = minors_at_points(cs, bs, projection, PATTERN_CODE[robot.pattern], n, points, subsets,
                               basis_tables_for(m, n), first, out)
    columns = 0.0
    for p, u in enumerate(points):
        a = structure_matrix_uncompiled(robot, rot, u)
        columns = max(columns, np.linalg.norm(a, axis=0).max())
        direct = _direct(a, subsets)
        assert np.allclose(out[:, p], direct, rtol=1e-9, atol=1e-11 * np.abs(direct).max()), (p, first)
    assert largest == pytest.approx(columns, rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_projection_annihilates_the_rotated_twist(seed):
    robot = load_robot(CONFIG / "ipanema1.yaml")
    rot = Rotation.random(random_state=seed).as_matrix()
    _, _, projection = oriented_columns(robot, rot)
    # the twist "rotation about the platform line", written from the platform points directly
    b0, b1 = rot @ robot.platform[0], rot @ robot.platform[-1]
    e = (b1 - b0) / np.linalg.norm(b1 - b0)
    twist = np.concatenate([np.cross(b0 / robot.moment_scale, e), e])
    assert np.allclose(projection @ twist, 0.0, atol=1e-12)
    assert np.allclose(projection @ projection.T, np.eye(5), atol=1e-12)
