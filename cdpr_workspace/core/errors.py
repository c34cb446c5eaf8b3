"""Errors raised by the core, each naming the offending field and a fix."""


class CdprError(Exception):
    """Base of every error this package raises on purpose."""


class RobotFileError(CdprError):
    """A robot description is malformed or cannot realise its motion pattern."""


class PoseError(CdprError):
    """A position or orientation is not usable (NaN, zero quaternion, wrong size)."""
