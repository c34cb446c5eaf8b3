"""The wrench-closure workspace clipped to the robot's `bounds` box (floor, walls, ceiling).

The closure engine (`model`, `distance`) measures the closure set W itself; a robot file
with `bounds` asks for W n B, B the box.  This layer gives that set the interface of a
model (hull, `contains`, `valid`) and its signed distance:

- inside W n B the distance to its complement is min(d_W, d_B) exactly, so the lower and
  upper bounds are those of W each capped by the distance to the nearest face;
- outside, dist(p, W n B) is at least the larger of dist(p, W) and dist(p, B) (the other
  bound), and at most the distance to a verified point of W n B: W's verified nearest
  boundary point when it lies in B, p clamped to B when that lies in W, or the nearest hull
  vertex (each is c + min(r_W, r_B) e from a centre c inside both).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .boxes import box_distance, exits_from, in_box
from .distance import DistanceResult, signed_distance
from .errors import CdprError
from .hull import Hull, cast_hull, empty_hull, hull_directions, measure_planar, measure_spatial
from .model import (
    DEFAULT_PLANAR_RAYS,
    DEFAULT_SUBDIVISIONS,
    UNBOUNDED_RADIUS,
    WorkspaceModel,
    build_model,
    choose_center,
    hull_at,
    hull_volume,
    scan_box,
)
from .volume_full import FullVolume, full_volume


def bounds_of(robot) -> np.ndarray:
    """The robot's `bounds` box (2 x dim, metres); a CdprError when it has none."""
    if robot.bounds is None:
        raise CdprError(f"robot {robot.name!r} has no `bounds`: nothing to clip (use build_model)")
    return robot.bounds


@dataclass(frozen=True)
class ClippedModel:
    """A closure model and the hull of its workspace clipped to the robot's `bounds`."""

    base: WorkspaceModel
    hull: Hull
    kind = "closure"

    @property
    def robot(self):
        return self.base.robot

    @property
    def rotation(self) -> np.ndarray:
        return self.base.rotation

    @property
    def dim(self) -> int:
        return self.base.dim

    @property
    def box(self) -> np.ndarray:
        """The `bounds` box (2 x dim, metres)."""
        return bounds_of(self.base.robot)

    @property
    def valid(self) -> bool:
        """False when the clipped workspace is empty at this orientation."""
        return self.hull.center_inside

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Wrench closure inside the box, for each row of points (metres)."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        return self.base.contains(pts) & in_box(pts, self.box)


def build_clipped_model(robot, rotation=None, center=None, subdivisions: int = DEFAULT_SUBDIVISIONS,
                        planar_rays: int = DEFAULT_PLANAR_RAYS) -> ClippedModel:
    """The closure workspace of a robot with `bounds`, clipped to them (see the module docstring)."""
    box = bounds_of(robot)
    if center is not None:
        center = np.asarray(center, dtype=float)
        if not in_box(center, box)[0]:
            raise CdprError(f"the given centre {center.tolist()} is outside the robot's bounds "
                            f"{box[0].tolist()} to {box[1].tolist()} m; give one inside, or omit it")
    base = build_model(robot, rotation, center=center, subdivisions=subdivisions, planar_rays=planar_rays)
    if not base.valid:  # empty at this orientation, or the given centre is outside W: the base hull says which
        return ClippedModel(base, base.hull)
    how = "given centre"
    if center is None:
        center, how = base.hull.center, "automatic centre"
        if not in_box(center, box)[0]:
            center, _ = choose_center(base, box)
            how = "automatic centre inside the bounds"
        if center is None:
            return ClippedModel(base, _empty(base.hull, f"no wrench-closure position inside the bounds "
                                                        f"{box[0].tolist()} to {box[1].tolist()} m: the clipped "
                                                        "workspace is empty"))
    return ClippedModel(base, clipped_hull(base, center, how, subdivisions, planar_rays))


def _empty(hull: Hull, summary: str) -> Hull:
    """An empty hull (no centre inside) saying why."""
    return empty_hull(hull.center, hull.directions, hull.triangles, summary)


def clipped_hull(base: WorkspaceModel, center: np.ndarray, how: str, subdivisions: int = DEFAULT_SUBDIVISIONS,
                 planar_rays: int = DEFAULT_PLANAR_RAYS) -> Hull:
    """The hull of W n B from a centre inside both: each closure radius capped at the box's face."""
    robot = base.robot
    center = np.array(center, dtype=float)  # a fresh array: the kernels' signatures take writable ones
    same = base.hull.center_inside and np.array_equal(center, base.hull.center)
    full = base.hull if same else hull_at(base, center, how, subdivisions, planar_rays)
    box = bounds_of(robot)
    exits = exits_from(center, full.directions, box)
    radii = np.minimum(full.radii, exits)
    capped = full.radii >= UNBOUNDED_RADIUS * robot.frame_scale * (1.0 - 1e-12)
    bounded = bool(np.all(~capped | (exits <= full.radii)))
    message = f"{full.summary}, clipped to the bounds {box[0].tolist()} to {box[1].tolist()} m"
    directions, mesh, _ = hull_directions(robot.dim, subdivisions, planar_rays)
    if mesh is None:
        return measure_planar(center, directions, radii, bounded, message)
    s = robot.frame_scale
    lines_box = scan_box(base, box)
    clip = tuple((v - robot.frame_center) / s for v in box)
    volume = functools.partial(hull_volume, base.surfaces, base.polys.basis, base.to_scaled(center), mesh,
                               radii / s, s, bounded, subdivisions, lines_box, clip)
    return measure_spatial(center, directions, radii, mesh, bounded, message, volume)


def clipped_full_volume(model: ClippedModel, lines: int | None = None) -> FullVolume:
    """The whole clipped workspace's measure: the lines of `volume_full` across the box clipped to the bounds."""
    lines_box = scan_box(model.base, model.box)
    if lines_box is None:
        return FullVolume(0.0, 0.0, True, 0, "the bounds do not meet the box around the points a_i - R b_i: empty")
    full = full_volume(model.base, lines, lines_box)
    return FullVolume(full.volume, full.error, full.converged, full.lines, full.message + ", clipped to the bounds")


def clipped_distance(model: ClippedModel, position, stats=None) -> DistanceResult:
    """Signed distance to the boundary of W n B with both bounds (see the module docstring)."""
    p = np.asarray(position, dtype=float)
    r = signed_distance(model.base, p, stats)
    d_box, face = box_distance(p, model.box)
    if r.inside and d_box > 0.0:
        lower = min(r.distance, d_box)
        upper = min(r.distance_upper, d_box)
        nearest = face if d_box <= r.distance_upper else r.nearest
        return DistanceResult(lower, True, nearest, _unit(nearest - p), True, upper)
    to_w = 0.0 if r.inside else -r.distance_upper  # certified: no closure point nearer
    lower = max(to_w, max(-d_box, 0.0))
    candidates = []
    if not r.inside and r.found and np.all(r.nearest >= model.box[0]) and np.all(r.nearest <= model.box[1]):
        candidates.append(r.nearest)
    if d_box <= 0.0 and model.base.contains(face)[0]:
        candidates.append(face)
    if not candidates and model.valid:  # the rays from the centre, and the hull's vertices
        candidates.extend(_seen_from_center(model, q) for q in (p, face, r.nearest))
        candidates.extend(model.hull.vertices)
    if not candidates:
        return DistanceResult(-np.inf, False, p.copy(), np.zeros_like(p), False, -lower)
    pts = np.asarray(candidates)
    gaps = np.linalg.norm(pts - p, axis=1)
    k = int(np.argmin(gaps))
    return DistanceResult(-float(gaps[k]), False, pts[k], _unit(pts[k] - p), True, -lower)


def _seen_from_center(model: ClippedModel, target: np.ndarray) -> np.ndarray:
    """The point of W n B where the ray from the hull's centre towards `target` first leaves it (a point of
    its closure: the segment before it lies in both)."""
    base, center = model.base, model.hull.center
    e = _unit(target - center)
    if not np.any(e):
        return center.copy()
    u0 = np.ascontiguousarray(base.to_scaled(center))
    r_w = cast_hull(base.surfaces, base.polys.basis, u0, np.ascontiguousarray(e[None, :]),
                    np.full((1, 2), -1, dtype=np.int64))[0] * base.robot.frame_scale
    reach = min(r_w, float(exits_from(center, e[None, :], model.box)[0]))
    return center + reach * e


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.zeros_like(v)
