"""REP-103 orientation conventions, checked against scipy's independent implementation."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_workspace.core.errors import PoseError
from cdpr_workspace.core.rotation import (
    normalized_quaternion,
    planar_yaw,
    quaternion_to_matrix,
    rotation_angle_between,
    rpy_to_matrix,
)

RNG = np.random.default_rng(103)
ANGLES = [tuple(a) for a in RNG.uniform(-math.pi, math.pi, size=(25, 3))] + [(0.0, 0.0, 0.0), (0.0, math.pi / 2, 0.0)]


@pytest.mark.parametrize("rpy", ANGLES)
def test_rpy_is_fixed_axes_x_then_y_then_z(rpy):
    # scipy: lower-case "xyz" is extrinsic (fixed axes) x, then y, then z, i.e. R = Rz Ry Rx
    expected = Rotation.from_euler("xyz", rpy).as_matrix()
    assert np.allclose(rpy_to_matrix(*rpy), expected, atol=1e-14)


def test_rpy_is_not_the_intrinsic_convention():
    # the test above can fail: the intrinsic reading of the same angles is a different rotation
    rpy = (0.3, -0.5, 0.9)
    assert not np.allclose(rpy_to_matrix(*rpy), Rotation.from_euler("XYZ", rpy).as_matrix(), atol=1e-3)


@pytest.mark.parametrize("rpy", ANGLES)
def test_quaternion_is_scalar_last(rpy):
    x, y, z, w = Rotation.from_euler("xyz", rpy).as_quat()  # scipy's default order is (x, y, z, w)
    assert np.allclose(quaternion_to_matrix(x, y, z, w), rpy_to_matrix(*rpy), atol=1e-14)
    assert np.allclose(quaternion_to_matrix(-x, -y, -z, -w), rpy_to_matrix(*rpy), atol=1e-14)  # q and -q


def test_single_axis_turns_follow_the_right_hand_rule():
    # a quarter turn about +z takes +x to +y; about +x takes +y to +z; about +y takes +z to +x
    s = math.sqrt(0.5)
    assert np.allclose(quaternion_to_matrix(0, 0, s, s) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    assert np.allclose(quaternion_to_matrix(s, 0, 0, s) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    assert np.allclose(quaternion_to_matrix(0, s, 0, s) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    assert np.allclose(rpy_to_matrix(0, 0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_non_unit_quaternions_are_normalised_and_bad_ones_named():
    q = Rotation.from_euler("xyz", (0.1, 0.2, 0.3)).as_quat()
    assert np.allclose(quaternion_to_matrix(*(7.5 * q)), Rotation.from_quat(q).as_matrix(), atol=1e-14)
    assert np.allclose(normalized_quaternion(0, 0, 0, 3.0), (0, 0, 0, 1))
    with pytest.raises(PoseError, match="zero length"):
        quaternion_to_matrix(0.0, 0.0, 0.0, 0.0)
    with pytest.raises(PoseError, match="non-finite"):
        quaternion_to_matrix(math.nan, 0.0, 0.0, 1.0)
    with pytest.raises(PoseError, match="pitch"):
        rpy_to_matrix(0.0, math.inf, 0.0)


@pytest.mark.parametrize("angle", [0.0, 1e-4, 0.3, 2.0, math.pi - 1e-3])
def test_angle_between_is_the_relative_rotation_angle(angle):
    axis = RNG.normal(size=3)
    axis /= np.linalg.norm(axis)
    base = Rotation.random(random_state=5)
    other = Rotation.from_rotvec(angle * axis) * base
    got = rotation_angle_between(base.as_matrix(), other.as_matrix())
    assert got == pytest.approx((base.inv() * other).magnitude(), abs=1e-7)
    assert got == pytest.approx(angle, abs=1e-7)


def test_planar_yaw_reads_z_turns_and_refuses_tilts():
    for yaw in (-3.0, -0.4, 0.0, 1.2, 3.1):
        assert planar_yaw(Rotation.from_euler("z", yaw).as_matrix()) == pytest.approx(yaw, abs=1e-14)
    with pytest.raises(PoseError, match="only turns about z"):
        planar_yaw(Rotation.from_euler("x", 0.01).as_matrix())
