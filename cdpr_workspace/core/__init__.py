"""The numerical core: robot model, boundary polynomials, closure test, hull, volume, distance.

Imports no ROS (tested).  The public API is what most users need; the modules
below hold the rest.  Data flows one way: robot -> structure -> polynomials ->
surfaces/closure -> rays -> hull -> model -> distance.
"""

from .distance import DistanceResult, signed_distance
from .errors import CdprError, PoseError, RobotFileError
from .hull import Hull
from .model import WorkspaceModel, build_model, check_position
from .patterns import MotionPattern
from .robot import Robot, load_robot, make_robot, robot_from_dict
from .rotation import quaternion_to_matrix, rpy_to_matrix

__all__ = ["CdprError", "DistanceResult", "Hull", "MotionPattern", "PoseError", "Robot", "RobotFileError",
           "WorkspaceModel", "build_model", "check_position", "load_robot", "make_robot", "quaternion_to_matrix",
           "robot_from_dict", "rpy_to_matrix", "signed_distance"]
