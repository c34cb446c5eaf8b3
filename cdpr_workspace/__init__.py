"""Real-time wrench-closure translational workspace of cable-driven parallel robots.

The numerical core (robot, structure, polynomials, closure, rays, hull,
distance, model) imports no ROS; `node` and the bag tools sit on top of it.
"""

__version__ = "0.1.0"
