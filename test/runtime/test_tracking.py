"""WorkspaceTracker: pose validation, reject counts by reason, recompute decision, robot swap."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_workspace.core.errors import PoseError
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.workspaces import build_workspace_model
from cdpr_workspace.runtime import defaults
from cdpr_workspace.runtime.tracking import WorkspaceTracker

from references import CONFIG, closure_reference, structure_matrix_metres

IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _yaw(angle):
    return (0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2))


@pytest.fixture(scope="module")
def spatial():
    return load_robot(CONFIG / "ipanema1.yaml")


@pytest.fixture(scope="module")
def planar():
    return load_robot(CONFIG / "planar4.yaml")


def test_valid_pose_is_normalised_and_accepted(spatial):
    tracker = WorkspaceTracker(spatial)
    q = Rotation.from_euler("xyz", (0.1, -0.2, 0.3)).as_quat()
    pose = tracker.validate(5.0, (1.8, 1.5, 0.8), tuple(3.0 * q))
    assert np.allclose(pose.rotation, Rotation.from_quat(q).as_matrix(), atol=1e-14)
    assert pose.stamp == 5.0 and pose.position.tolist() == [1.8, 1.5, 0.8]
    assert tracker.last_stamp == 5.0 and tracker.rejects.total == 0


@pytest.mark.parametrize("stamp, position, quaternion, reason", [
    (math.nan, (1.0, 1.0, 1.0), IDENTITY, "non_finite"),
    (1.0, (1.0, math.inf, 1.0), IDENTITY, "non_finite"),
    (1.0, (1.0, 1.0, 1.0), (0.0, math.nan, 0.0, 1.0), "non_finite"),
    (1.0, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0, 0.0), "zero_quaternion"),
    (1.0, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0, 1e-12), "zero_quaternion"),
])
def test_rejects_are_counted_by_reason(spatial, stamp, position, quaternion, reason):
    tracker = WorkspaceTracker(spatial)
    with pytest.raises(PoseError):
        tracker.validate(stamp, position, quaternion)
    counts = vars(tracker.rejects)
    assert counts[reason] == 1 and tracker.rejects.total == 1, counts
    assert tracker.last_stamp == -math.inf  # a rejected pose moves nothing


def test_out_of_order_stamps_are_dropped_equal_ones_kept(spatial):
    tracker = WorkspaceTracker(spatial)
    tracker.validate(10.0, (1.8, 1.5, 0.8), IDENTITY)
    tracker.validate(10.0, (1.8, 1.5, 0.8), IDENTITY)  # the same stamp again is not older
    with pytest.raises(PoseError, match="older than the last accepted"):
        tracker.validate(9.999, (1.8, 1.5, 0.8), IDENTITY)
    assert tracker.rejects.out_of_order == 1 and tracker.rejects.total == 1
    assert tracker.last_stamp == 10.0


def test_planar_robot_takes_z_turns_and_drops_tilts(planar):
    tracker = WorkspaceTracker(planar)
    pose = tracker.validate(1.0, (1.5, 1.0, 7.0), _yaw(0.2))
    assert pose.position.tolist() == [1.5, 1.0]  # z is not a coordinate of a planar robot
    with pytest.raises(PoseError, match="rotation about z"):
        tracker.validate(2.0, (1.5, 1.0, 0.0), (math.sin(0.05), 0.0, 0.0, math.cos(0.05)))
    assert tracker.rejects.not_planar == 1 and tracker.rejects.total == 1


def test_recompute_decision_follows_the_tolerance(spatial):
    tol = defaults.ORIENTATION_TOLERANCE_RAD
    tracker = WorkspaceTracker(spatial)
    assert tracker.needs_recompute(np.eye(3))  # no model yet
    tracker.recompute(np.eye(3))
    assert tracker.generation == 1 and tracker.recomputations == 1
    for angle, expected in ((0.0, False), (0.5 * tol, False), (0.99 * tol, False), (1.01 * tol, True), (0.1, True)):
        assert tracker.needs_recompute(Rotation.from_euler("z", angle).as_matrix()) == expected, angle
    # about any axis, not only z
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    assert not tracker.needs_recompute(Rotation.from_rotvec(0.9 * tol * axis).as_matrix())
    assert tracker.needs_recompute(Rotation.from_rotvec(1.1 * tol * axis).as_matrix())


def test_answers_recompute_only_when_the_orientation_moved(spatial):
    tracker = WorkspaceTracker(spatial)
    p = (1.8, 1.5, 0.8)
    generations = []
    for stamp, q in enumerate([IDENTITY, _yaw(2e-4), _yaw(0.05), _yaw(0.0502), IDENTITY]):
        answer = tracker.answer(tracker.validate(float(stamp), p, q))
        generations.append(answer.generation)
        inside = closure_reference(structure_matrix_metres(spatial, tracker.model.rotation, np.array(p)), 5)
        assert answer.result.inside == inside and answer.model_valid
    assert generations == [1, 1, 2, 2, 3]
    assert tracker.recomputations == 3


def test_replace_robot_is_atomic(spatial, planar):
    """The node builds the new robot's model first (in its on-set callback) and only then swaps it in."""
    tracker = WorkspaceTracker(spatial)
    tilted = Rotation.from_euler("x", 0.05).as_matrix()
    tracker.recompute(tilted)
    model, generation = tracker.model, tracker.generation
    # the planar robot cannot take the current (tilted) orientation: the build fails, nothing is swapped
    with pytest.raises(PoseError, match="only turns about z"):
        tracker.replace(planar, build_workspace_model(tracker.workspace, planar, tilted), None, tracker.subdivisions)
    assert tracker.robot is spatial and tracker.model is model and tracker.generation == generation
    # a swap that succeeds keeps the orientation and moves on by one generation
    spatial8 = load_robot(CONFIG / "spatial8.yaml")
    tracker.replace(spatial8, build_workspace_model(tracker.workspace, spatial8, tilted), None, tracker.subdivisions)
    assert tracker.robot is spatial8 and tracker.model.robot is spatial8
    assert np.array_equal(tracker.model.rotation, tilted) and tracker.generation == generation + 1
    assert not tracker.needs_recompute(tilted)
