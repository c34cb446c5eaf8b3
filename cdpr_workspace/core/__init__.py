"""The numerical core: robot model, boundary polynomials, closure test, hull, volume, distance.

Imports no ROS (tested).  The public API is what most users need; the modules
below hold the rest.  Data flows one way: robot -> structure -> polynomials ->
surfaces/closure -> rays -> hull -> model -> distance.
"""

from ._cache import configure_cache

KERNEL_CACHE = configure_cache()  # before any kernel module is imported

from .distance import DistanceResult, signed_distance  # noqa: E402
from .errors import CdprError, PoseError, RobotFileError  # noqa: E402
from .hull import Hull  # noqa: E402
from .model import WorkspaceModel, build_model, check_position  # noqa: E402
from .patterns import MotionPattern  # noqa: E402
from .robot import Robot, load_robot, make_robot, robot_from_dict  # noqa: E402
from .rotation import quaternion_to_matrix, rpy_to_matrix  # noqa: E402

__all__ = ["CdprError", "DistanceResult", "Hull", "MotionPattern", "PoseError", "Robot", "RobotFileError",
           "WorkspaceModel", "build_model", "check_position", "load_robot", "make_robot", "quaternion_to_matrix",
           "robot_from_dict", "rpy_to_matrix", "signed_distance"]
