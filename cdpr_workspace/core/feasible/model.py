"""One orientation's wrench-feasible workspace: tables, centre and hull, built in one place.

Same shape as `core.model.WorkspaceModel` where callers need it (robot, rotation, hull,
valid, contains, signed distance), so the tracker, CLI and node switch kinds by name
(`core.workspaces`).  The hull measures are the closure hull's (`core.hull`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import PoseError
from ..hull import Hull, empty_hull, hull_directions, measure_planar, measure_spatial
from ..hull_volume import quadrature_volume
from ..model import (
    DEFAULT_PLANAR_RAYS,
    DEFAULT_SUBDIVISIONS,
    UNBOUNDED_RADIUS,
    check_position,
    check_rotation,
)
from ..robot import Robot
from .margin import margins_at
from .rays import hull_radii
from .tables import WrenchTables, build_tables

#: Grid points per axis of the automatic centre search (over the anchors' box, or `bounds`).
CENTER_GRID = {2: (21, 41), 3: (11, 21)}

#: What the margin means, for users of `margins`.
MARGIN_UNIT = "N"
MARGIN_SCALING = ("capacity margin: distance in wrench space from the worst required wrench to the boundary of the "
                  "available wrench set; moments divided by the platform radius rho (m) so that all components "
                  "are in N")


@dataclass(frozen=True, eq=False)  # identity: a model keys its per-process caches (weakly)
class FeasibleModel:
    """Everything needed to answer wrench-feasible queries at one orientation."""

    robot: Robot
    rotation: np.ndarray
    tables: WrenchTables
    hull: Hull
    kind: str = "feasible"
    #: Rays of the hull that ran out of evaluations (`rays.hull_radii`): radii that are lower bounds only.
    exhausted: np.ndarray | None = None

    @property
    def dim(self) -> int:
        return self.robot.dim

    @property
    def valid(self) -> bool:
        """False when the workspace is empty at this orientation (no safety margin exists)."""
        return self.hull.center_inside

    @property
    def moment_scale(self) -> float:
        """rho (m): moments are divided by it in the capacity margin."""
        return self.tables.rho

    def margins(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(capacity margin in N, feasible including `bounds`) of each position (metres)."""
        pts = np.ascontiguousarray(np.atleast_2d(np.asarray(points, dtype=float)))
        if pts.shape[1] != self.dim:
            raise PoseError(f"positions need {self.dim} coordinates for robot {self.robot.name!r}, got {pts.shape[1]}")
        margins = np.empty(pts.shape[0])
        inside = np.empty(pts.shape[0], dtype=np.bool_)
        margins_at(self.tables, pts, margins, inside)
        return margins, inside

    def contains(self, points) -> np.ndarray:
        """Wrench feasibility of each position (metres), inside `bounds` when given."""
        return self.margins(points)[1]

    @functools.cached_property
    def seed_points(self) -> np.ndarray:
        """Hull vertices that are boundary points (rays neither capped nor out of evaluations), one per row (m)."""
        if not self.hull.center_inside:
            return np.zeros((0, self.dim))
        cap = UNBOUNDED_RADIUS * self.robot.frame_scale * (1.0 - 1e-12)
        keep = self.hull.radii < cap
        if self.exhausted is not None:
            keep &= ~self.exhausted
        return np.ascontiguousarray(self.hull.vertices[keep])


def build_feasible_model(robot: Robot, rotation=None, center=None, subdivisions: int = DEFAULT_SUBDIVISIONS,
                         planar_rays: int = DEFAULT_PLANAR_RAYS) -> FeasibleModel:
    """Tables at `rotation` (3 x 3), the centre (given or automatic), and the hull cast from it."""
    rot = check_rotation(robot, rotation)
    tables = build_tables(robot, rot)
    directions, mesh, neighbours = hull_directions(robot.dim, subdivisions, planar_rays)
    triangles = mesh.triangles if mesh is not None else np.zeros((0, 2), dtype=np.int64)
    partial = FeasibleModel(robot, rot, tables, None)  # type: ignore[arg-type]
    if center is None:
        center_m = choose_center(partial)
        if center_m is None:
            hull = empty_hull(robot.frame_center, directions, triangles,
                              "no wrench-feasible position found in the search box: the wrench-feasible workspace is "
                              "empty or very small at this orientation (check `forces`, `platform.mass` and "
                              "`wrench_set`)")
            return FeasibleModel(robot, rot, tables, hull)
        how = "automatic centre"
    else:
        center_m, how = check_position(robot, center), "given centre"
        if not partial.contains(center_m)[0]:
            hull = empty_hull(center_m, directions, triangles,
                              f"the given centre {center_m.tolist()} is not wrench-feasible: no hull; omit the "
                              "centre to choose one automatically")
            return FeasibleModel(robot, rot, tables, hull)
    cap = UNBOUNDED_RADIUS * robot.frame_scale
    radii = np.empty(directions.shape[0])
    exhausted = np.zeros(directions.shape[0], dtype=np.bool_)
    hull_radii(tables, np.ascontiguousarray(center_m, dtype=float), directions, neighbours, cap,
               ray_resolution(directions), radii, exhausted, np.zeros(2, dtype=np.int64))
    bounded = bool(np.all(radii < cap))
    message = f"{how}; wrench-feasible hull, the part of the workspace star-shaped from the centre"
    if not bounded:
        message += f"; some rays never left the workspace and were capped at {cap:.3g} m"
    if exhausted.any():
        message += (f"; {int(exhausted.sum())} rays ran out of evaluations near a tangent boundary: their radii "
                    "are lower bounds there (the hull and its volume are too small), and their vertices are not used "
                    "as boundary points")
    if mesh is None:
        hull = measure_planar(center_m, directions, radii, bounded, message)
    else:
        volume = functools.partial(_quadrature_volume_m3, mesh, radii)  # a partial: the model pickles
        hull = measure_spatial(center_m, directions, radii, mesh, bounded, message, volume)
    return FeasibleModel(robot, rot, tables, hull, exhausted=exhausted)


def _quadrature_volume_m3(mesh, radii: np.ndarray) -> tuple[float, str]:
    """Volume (m^3) of a feasible hull from its radii (m), and what it is worth."""
    return quadrature_volume(mesh, radii), ("volume from the lambda^3 quadrature of the hull rays with Richardson "
                                            "extrapolation (not refined: no error estimate)")


def ray_resolution(directions: np.ndarray) -> float:
    """A tenth of the angular spacing of the hull's rays (rad): the relative step floor of `rays.first_exit`."""
    spacing = math.sqrt(4.0 * math.pi / directions.shape[0]) if directions.shape[1] == 3 else \
        2.0 * math.pi / directions.shape[0]
    return 0.1 * spacing


def search_box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The anchors' bounding box, clipped to `bounds` when given."""
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    if robot.bounds is not None:
        lo, hi = np.maximum(lo, robot.bounds[0]), np.minimum(hi, robot.bounds[1])
    return lo, hi


def choose_center(model: FeasibleModel):
    """The grid point of largest capacity margin (deepest in wrench space), or None when none is feasible.

    The margin is continuous and largest far from every limit, so its maximiser is well
    inside and sees most of the workspace.
    """
    robot = model.robot
    lo, hi = search_box(robot)
    if np.any(hi <= lo):
        return None
    for count in CENTER_GRID[robot.dim]:
        axes = [np.linspace(a, b, count)[1:-1] for a, b in zip(lo, hi)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, robot.dim)
        margins, inside = model.margins(grid)
        if np.any(inside):
            margins[~inside] = -np.inf
            return grid[int(np.argmax(margins))]
    return None
