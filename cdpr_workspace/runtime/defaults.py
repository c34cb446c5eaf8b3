"""Defaults shared by the node, the bag tools and the CLI: one place for each value."""

from __future__ import annotations

from ..core.model import DEFAULT_PLANAR_RAYS, DEFAULT_SUBDIVISIONS

#: Recompute the model when the orientation moved more than this (rad).
ORIENTATION_TOLERANCE_RAD = 1e-3
#: An answer to a pose older than this (s) is flagged stale.
POSE_TIMEOUT_S = 0.1
#: A pose stamp or clock going back by more than this (s) restarts the out-of-order guard.
JUMP_BACK_S = 1.0
#: Frame of the anchors and of every output.
FRAME_ID = "world"
#: Hull mesh colour and opacity.
MESH_RGB = (0.2, 0.6, 1.0)
MESH_ALPHA = 0.4
#: Topics.
POSE_TOPIC = "/platform_pose"
DISTANCE_TOPIC = "/workspace_distance"
HULL_TOPIC = "/workspace_hull"
#: The robot the node and the demo use when none is given.
ROBOT_FILE = "ipanema1.yaml"
#: The pose bag the demo plays.
DEMO_BAG = "interior_slow"

__all__ = ["DEFAULT_PLANAR_RAYS", "DEFAULT_SUBDIVISIONS", "ORIENTATION_TOLERANCE_RAD", "POSE_TIMEOUT_S", "JUMP_BACK_S",
           "FRAME_ID", "MESH_RGB", "MESH_ALPHA", "POSE_TOPIC", "DISTANCE_TOPIC", "HULL_TOPIC", "ROBOT_FILE", "DEMO_BAG"]
