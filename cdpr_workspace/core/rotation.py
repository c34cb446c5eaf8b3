"""Orientation helpers: roll-pitch-yaw and quaternions to rotation matrices (REP-103)."""

from __future__ import annotations

import math

import numpy as np

from .errors import PoseError


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation about fixed x (roll), then y (pitch), then z (yaw): R = Rz Ry Rx."""
    for name, value in (("roll", roll), ("pitch", pitch), ("yaw", yaw)):
        if not math.isfinite(value):
            raise PoseError(f"orientation {name} is {value}; give a finite angle in radians")
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def normalized_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float, float]:
    """Return the unit quaternion (x, y, z, w); reject NaN and (near) zero norm."""
    values = (x, y, z, w)
    if not all(math.isfinite(v) for v in values):
        raise PoseError(f"orientation quaternion {values} has a non-finite component; send finite x, y, z, w")
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < 1e-9:
        raise PoseError("orientation quaternion has zero length; send a unit quaternion (identity is x=y=z=0, w=1)")
    return x / norm, y / norm, z / norm, w / norm


def quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w), normalised first."""
    x, y, z, w = normalized_quaternion(x, y, z, w)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rotation_angle_between(r1: np.ndarray, r2: np.ndarray) -> float:
    """Angle (rad) of the relative rotation r1^T r2; used for the recompute tolerance."""
    c = (np.trace(np.asarray(r1).T @ np.asarray(r2)) - 1.0) / 2.0
    return math.acos(min(1.0, max(-1.0, c)))


def planar_yaw(rotation: np.ndarray) -> float:
    """Yaw of a rotation about z; reject rotations that tilt the plane."""
    m = np.asarray(rotation, dtype=float)
    if abs(m[2, 2] - 1.0) > 1e-6:
        raise PoseError("a planar robot only turns about z: give roll = pitch = 0 (or a quaternion about z)")
    return math.atan2(m[1, 0], m[0, 0])
