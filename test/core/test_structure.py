"""The 2R3T projection: an orthonormal basis of the wrenches orthogonal to the uncontrollable twist."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.structure import oriented_columns

from references import CONFIG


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
