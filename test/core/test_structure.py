"""Structure matrix minors (the shared-basis shortcut against one determinant per minor) and the 2R3T
projection (an orthonormal basis of the wrenches orthogonal to the uncontrollable twist)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.structure import (
    basis_minor_tables,
    minor_subsets,
    minors_via_basis,
    oriented_columns,
)

from references import CONFIG


@pytest.mark.parametrize("n, m", [(2, 3), (3, 4), (3, 5), (5, 7), (6, 7), (6, 8)])
def test_shared_basis_minors_equal_one_lu_per_minor(n, m):
    rng = np.random.default_rng(n * 10 + m)
    subsets = minor_subsets(m, n)
    for trial in range(20):
        a = rng.normal(size=(n, m))
        if trial == 0:
            a[:, 1] = a[:, 0]  # singular basis block: must fall back, still right
        direct = np.array([np.linalg.det(a[:, list(s)]) for s in subsets])
        out = np.empty(len(subsets))
        minors_via_basis(a, *basis_minor_tables(m, n), subsets, np.empty((n, n)), np.empty((n, m - n)),
                         np.empty((n, n)), out)
        assert np.allclose(out, direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max())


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
