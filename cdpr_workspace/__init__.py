"""Real-time workspace of cable-driven parallel robots, for ROS 2.

Rooms, each importing only the ones before it:

- `core`     the numerical engine (no ROS): robot, polynomials, closure, hull, distance
- `runtime`  the node's ROS-free logic: defaults, pose tracking, kernel warm-up, bundled files
- `wire`     ROS formats without rclpy: marker CDR, distance message fields, pose unpacking, bag files
- `ros`      the rclpy node and the live bag commands (play, demo)
- `tools`    the `cdpr-workspace` command: volume, distance, render, export, sweep, offline replay
"""

__version__ = "0.1.0"
