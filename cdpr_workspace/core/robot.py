"""Robot model: load a YAML description, validate it, infer its motion pattern.

A robot file looks like::

    name: my_robot
    motion_pattern: 3R3T        # optional: 2T, 1R2T, 3T, 2R3T, 3R3T
    cables:
      - {a: [0.0, 0.0, 0.0], b: [-0.1, 0.0, 0.0]}   # frame anchor a, platform point b (m)
      ...                                          # optional per cable: f_min, f_max (N)
    forces: {min: 10.0, max: 1000.0}              # optional: cable force limits (N), wrench-feasible workspace
    platform: {mass: 10.0, center_of_mass: [0, 0, 0]}   # optional: kg; m, platform frame
    gravity: [0.0, 0.0, -9.81]                    # optional, m/s^2 (spatial default; planar: give it with a mass)
    wrench_set: {force: [[-10, 10], ...], moment: [[-1, 1], ...]}   # optional, N and N m, robot frame
    bounds: {min: [x, y, z], max: [x, y, z]}       # optional: clip the workspace to this box (m)

Every error names the field and what to change.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from .errors import RobotFileError
from .frozen import freeze_fields, read_only, restore_frozen
from .patterns import MotionPattern
from .rotation import quaternion_to_matrix
from .structure import structure_matrix_uncompiled

#: Relative tolerance for "these points coincide / lie on one line".
GEOMETRY_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Robot:
    """A validated cable robot: anchors a_i (frame), platform points b_i (platform frame)."""

    name: str
    pattern: MotionPattern
    anchors: np.ndarray
    platform: np.ndarray
    pattern_inferred: bool = False
    notes: tuple[str, ...] = field(default=())
    feasibility: "Feasibility | None" = None   # force limits and loads: the wrench-feasible workspace
    bounds: np.ndarray | None = None           # (2, dim) box [min; max] the workspace is clipped to (m)

    def __post_init__(self) -> None:
        freeze_fields(self)

    __setstate__ = restore_frozen

    @property
    def num_cables(self) -> int:
        return self.anchors.shape[0]

    @property
    def dim(self) -> int:
        return self.anchors.shape[1]

    @functools.cached_property
    def frame_center(self) -> np.ndarray:
        """Centre of the anchors' bounding box: origin of the scaled frame."""
        return read_only(0.5 * (self.anchors.min(axis=0) + self.anchors.max(axis=0)))

    @functools.cached_property
    def frame_scale(self) -> float:
        """Half the largest extent of the anchors' bounding box (m): unit of the scaled frame."""
        return 0.5 * float(np.max(self.anchors.max(axis=0) - self.anchors.min(axis=0)))

    @functools.cached_property
    def moment_scale(self) -> float:
        """Largest platform-point radius (m), used to scale the moment rows."""
        rho = float(np.max(np.linalg.norm(self.platform, axis=1)))
        return rho if rho > GEOMETRY_TOL * self.frame_scale else 1.0

    @functools.cached_property
    def platform_line(self) -> tuple[np.ndarray, np.ndarray]:
        """Point and unit direction of the line through all platform points (2R3T)."""
        point = self.platform[0]
        offsets = self.platform - point
        far = int(np.argmax(np.linalg.norm(offsets, axis=1)))
        direction = offsets[far] / np.linalg.norm(offsets[far])
        return read_only(point), read_only(direction)

    @functools.cached_property
    def twist_complement(self) -> np.ndarray:
        """6 x 5 orthonormal basis, in the platform frame, of the wrenches orthogonal to the
        uncontrollable twist "rotation about the platform line" (2R3T), moments scaled by
        `moment_scale`.  A rotation R turns it into blockdiag(R, R) times this basis."""
        point, direction = self.platform_line
        twist = np.concatenate([np.cross(point / self.moment_scale, direction), direction])
        q, _ = np.linalg.qr(np.column_stack([twist / np.linalg.norm(twist), np.eye(6)]))
        basis = np.ascontiguousarray(q[:, 1:6])
        basis.setflags(write=False)
        return basis

    def transformed(self, scale: float = 1.0, offset=None) -> "Robot":
        """The same robot scaled uniformly about the origin and then shifted (for studies and tests)."""
        shift = np.zeros(self.dim) if offset is None else np.asarray(offset, dtype=float)
        feas = None if self.feasibility is None else dataclasses.replace(
            self.feasibility, center_of_mass=self.feasibility.center_of_mass * scale)
        bounds = None if self.bounds is None else self.bounds * scale + shift
        return Robot(self.name, self.pattern, self.anchors * scale + shift, self.platform * scale,
                     self.pattern_inferred, self.notes, feas, bounds)


@dataclass(frozen=True)
class Feasibility:
    """Cable force limits and the wrenches the platform must withstand (wrench-feasible workspace).

    The required wrench set is W = {gravity wrench} + the box `wrench_force` x `wrench_moment`
    (robot frame, [min, max] per axis; planar robots have one moment interval, about z).
    """

    f_min: np.ndarray          # (m,) N
    f_max: np.ndarray          # (m,) N
    mass: float                # kg
    center_of_mass: np.ndarray  # (dim,) m, platform frame
    gravity: np.ndarray        # (dim,) m/s^2, robot frame
    wrench_force: np.ndarray   # (dim, 2) N
    wrench_moment: np.ndarray  # (3, 2) spatial or (1, 2) planar, N m


def load_robot(path: str | os.PathLike) -> Robot:
    """Read and validate a robot YAML file."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read robot file ({exc.strerror}); check `robot_file`") from None
    except UnicodeDecodeError:
        raise RobotFileError(f"{path}: not a UTF-8 text file; a robot file is YAML text") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RobotFileError(f"{path}: not valid YAML ({str(exc).splitlines()[0]}); fix the syntax") from None
    try:
        return robot_from_dict(data)
    except RobotFileError as exc:
        raise RobotFileError(f"{path}: {exc}") from None


def _vector(value: Any, where: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
        raise RobotFileError(f"{where} must be a list of 2 (planar) or 3 (spatial) numbers in metres, got {value!r}")
    out = []
    for item in value:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise RobotFileError(f"{where} must hold numbers, got {item!r}")
        if not math.isfinite(float(item)):
            raise RobotFileError(f"{where} holds {item!r}; every coordinate must be finite (metres)")
        out.append(float(item))
    return np.array(out)


def robot_from_dict(data: Any) -> Robot:
    """Validate a parsed robot description (see module docstring)."""
    if not isinstance(data, dict):
        raise RobotFileError("the file must be a mapping with `name` and `cables`")
    unknown = set(data) - TOP_LEVEL_FIELDS
    if unknown:
        raise RobotFileError(f"unknown field(s) {sorted(unknown)}; allowed: {', '.join(sorted(TOP_LEVEL_FIELDS))}")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise RobotFileError("`name` is missing or empty; give the robot a name")
    cables = data.get("cables")
    if not isinstance(cables, list) or not cables:
        raise RobotFileError("`cables` is missing; give a list of {a: [...], b: [...]} entries")
    anchors, platform = [], []
    for i, cable in enumerate(cables):
        where = f"cables[{i}]"
        if not isinstance(cable, dict) or "a" not in cable or "b" not in cable:
            raise RobotFileError(f"{where} must be a mapping with `a` (frame anchor) and `b` (platform point)")
        extra = set(cable) - {"a", "b", "f_min", "f_max"}
        if extra:
            raise RobotFileError(f"{where} has unknown field(s) {sorted(extra)}; allowed: a, b, f_min, f_max")
        anchors.append(_vector(cable["a"], f"{where}.a"))
        platform.append(_vector(cable["b"], f"{where}.b"))
    dims = {v.size for v in anchors + platform}
    if len(dims) != 1:
        raise RobotFileError("all `a` and `b` vectors must have the same length: 2 for planar, 3 for spatial robots")
    pattern = None
    if data.get("motion_pattern") is not None:
        try:
            pattern = MotionPattern.parse(data["motion_pattern"])
        except ValueError as exc:
            raise RobotFileError(f"`motion_pattern`: {exc}") from None
    dim = dims.pop()
    feasibility = feasibility_from_dict(data, cables, dim)
    bounds = bounds_from_dict(data.get("bounds"), dim)
    return make_robot(name.strip(), np.array(anchors), np.array(platform), pattern, feasibility, bounds)


TOP_LEVEL_FIELDS = {"name", "motion_pattern", "cables", "description", "forces", "platform", "gravity",
                    "wrench_set", "bounds"}


def _number(value: Any, where: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise RobotFileError(f"{where} must be a finite number ({unit}), got {value!r}")
    return float(value)


def _numbers(value: Any, count: int, where: str, unit: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise RobotFileError(f"{where} must be a list of {count} numbers ({unit}), got {value!r}")
    return np.array([_number(v, f"{where}[{k}]", unit) for k, v in enumerate(value)])


def _intervals(value: Any, count: int, where: str, unit: str) -> np.ndarray:
    """`count` [min, max] pairs with min <= max."""
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise RobotFileError(f"{where} must be a list of {count} [min, max] pairs ({unit}), got {value!r}")
    out = np.array([_numbers(v, 2, f"{where}[{k}]", unit) for k, v in enumerate(value)])
    for k, (lo, hi) in enumerate(out):
        if lo > hi:
            raise RobotFileError(f"{where}[{k}] is [{lo:g}, {hi:g}]: min > max; swap them")
    return out


def feasibility_from_dict(data: dict, cables: list, dim: int) -> Feasibility | None:
    """Force limits, platform load and wrench set of a robot file; None when it gives no `forces`."""
    forces = data.get("forces")
    per_cable = [c for c in cables if "f_min" in c or "f_max" in c]
    if forces is None:
        if per_cable:
            raise RobotFileError("a cable gives `f_min`/`f_max` but the file has no `forces: {min, max}`; add it "
                                 "(the limits of the other cables)")
        if data.get("wrench_set") is not None:
            raise RobotFileError("`wrench_set` needs cable force limits: add `forces: {min: ..., max: ...}` (N)")
        return None
    if not isinstance(forces, dict) or set(forces) != {"min", "max"}:
        raise RobotFileError(f"`forces` must be a mapping {{min: N, max: N}}, got {forces!r}")
    m = len(cables)
    f_min = np.full(m, _number(forces["min"], "forces.min", "N"))
    f_max = np.full(m, _number(forces["max"], "forces.max", "N"))
    for i, cable in enumerate(cables):
        if "f_min" in cable:
            f_min[i] = _number(cable["f_min"], f"cables[{i}].f_min", "N")
        if "f_max" in cable:
            f_max[i] = _number(cable["f_max"], f"cables[{i}].f_max", "N")
    for i in range(m):
        where = "forces" if not ("f_min" in cables[i] or "f_max" in cables[i]) else f"cables[{i}]"
        if f_min[i] < 0.0:
            raise RobotFileError(f"{where}: minimum force {f_min[i]:g} N is negative; cables only pull, give >= 0")
        if f_min[i] >= f_max[i]:
            raise RobotFileError(f"{where}: minimum force {f_min[i]:g} N >= maximum {f_max[i]:g} N; "
                                 "give min < max")
    mass, com = _platform_load(data.get("platform"), dim)
    gravity = data.get("gravity")
    if gravity is None:
        if dim == 2 and mass > 0.0:
            raise RobotFileError("planar robot with `platform.mass` > 0: give `gravity: [gx, gy]` (m/s^2, in the "
                                 "plane; [0, 0] for a horizontal robot)")
        gravity_vec = np.zeros(2) if dim == 2 else np.array([0.0, 0.0, -9.81])
    else:
        gravity_vec = _numbers(gravity, dim, "gravity", "m/s^2")
    force_box, moment_box = _wrench_set(data.get("wrench_set"), dim)
    return Feasibility(f_min, f_max, mass, com, gravity_vec, force_box, moment_box)


def _platform_load(value: Any, dim: int) -> tuple[float, np.ndarray]:
    if value is None:
        return 0.0, np.zeros(dim)
    if not isinstance(value, dict) or not set(value) <= {"mass", "center_of_mass"}:
        raise RobotFileError(f"`platform` must be a mapping {{mass: kg, center_of_mass: [m]}}, got {value!r}")
    mass = _number(value.get("mass", 0.0), "platform.mass", "kg")
    if mass < 0.0:
        raise RobotFileError(f"platform.mass is {mass:g} kg; give a mass >= 0")
    com = value.get("center_of_mass")
    return mass, (np.zeros(dim) if com is None else _numbers(com, dim, "platform.center_of_mass", "m"))


def _wrench_set(value: Any, dim: int) -> tuple[np.ndarray, np.ndarray]:
    moments = 1 if dim == 2 else 3
    if value is None:
        return np.zeros((dim, 2)), np.zeros((moments, 2))
    if not isinstance(value, dict) or not set(value) <= {"force", "moment"}:
        raise RobotFileError(f"`wrench_set` must be a mapping {{force: [[min, max], ...], moment: ...}}, "
                             f"got {value!r}")
    force = value.get("force")
    moment = value.get("moment")
    force_box = np.zeros((dim, 2)) if force is None else _intervals(force, dim, "wrench_set.force", "N")
    if moment is not None and dim == 2 and len(moment) == 2 and not isinstance(moment[0], (list, tuple)):
        moment = [moment]  # planar: one interval may be given bare
    moment_box = np.zeros((moments, 2)) if moment is None else _intervals(moment, moments, "wrench_set.moment",
                                                                          "N m")
    return force_box, moment_box


def bounds_from_dict(value: Any, dim: int) -> np.ndarray | None:
    """The `bounds` box as (2, dim) [min; max], or None."""
    if value is None:
        return None
    if not isinstance(value, dict) or set(value) != {"min", "max"}:
        raise RobotFileError(f"`bounds` must be a mapping {{min: [...], max: [...]}} (m), got {value!r}")
    lo = _numbers(value["min"], dim, "bounds.min", "m")
    hi = _numbers(value["max"], dim, "bounds.max", "m")
    for k in range(dim):
        if lo[k] >= hi[k]:
            raise RobotFileError(f"`bounds`: min[{k}] = {lo[k]:g} >= max[{k}] = {hi[k]:g} m; the box is inverted "
                                 "or flat, give min < max on every axis")
    return np.array([lo, hi])


def make_robot(name: str, anchors, platform, pattern: MotionPattern | None = None,
               feasibility: Feasibility | None = None, bounds=None) -> Robot:
    """Build a validated Robot from arrays; infers the pattern when `pattern` is None."""
    anchors = np.array(anchors, dtype=float)
    platform = np.array(platform, dtype=float)
    if anchors.ndim != 2 or anchors.shape != platform.shape or anchors.shape[1] not in (2, 3):
        raise RobotFileError("anchors and platform points must be m x 2 or m x 3 arrays of the same shape")
    if not (np.all(np.isfinite(anchors)) and np.all(np.isfinite(platform))):
        raise RobotFileError("cable coordinates must be finite")
    dim = anchors.shape[1]
    extent = float(np.max(anchors.max(axis=0) - anchors.min(axis=0)))
    if extent <= 0.0:
        raise RobotFileError("all frame anchors `a` coincide; spread them around the workspace")
    tol = GEOMETRY_TOL * extent
    m = anchors.shape[0]
    for i in range(m):
        for j in range(i):
            if np.linalg.norm(anchors[i] - anchors[j]) <= tol and np.linalg.norm(platform[i] - platform[j]) <= tol:
                raise RobotFileError(f"cables[{j}] and cables[{i}] are identical (same `a` and `b`); remove one")
    shape = _platform_shape(platform, tol)
    inferred = _infer_pattern(dim, shape)
    notes: list[str] = []
    if pattern is None:
        pattern = inferred
        notes.append(f"motion_pattern not given: inferred {pattern.value} from the platform points ({shape})")
        was_inferred = True
    else:
        was_inferred = False
        _check_pattern_fits(pattern, dim, shape, inferred)
    if m < pattern.min_cables:
        raise RobotFileError(
            f"`cables`: {pattern.value} needs at least {pattern.min_cables} cables for wrench closure "
            f"(n + 1 with n = {pattern.dof}), the file has {m}; add cables")
    if feasibility is not None and feasibility.f_min.shape != (m,):
        raise RobotFileError(f"force limits are given for {feasibility.f_min.shape[0]} cables but the robot has {m}")
    bounds = None if bounds is None else np.asarray(bounds, dtype=float).reshape(2, dim)
    robot = Robot(name, pattern, anchors, platform, was_inferred, tuple(notes), feasibility, bounds)
    _check_rank(robot, inferred)
    if pattern is MotionPattern.R2T3 and feasibility is not None:
        _check_line_load(robot)
    if pattern in (MotionPattern.T2, MotionPattern.T3) and feasibility is not None:
        _check_point_load(robot)
    return robot


def _check_point_load(robot: Robot) -> None:
    """2T/3T: all cables meet at one platform point, so the required wrenches must exert no moment about it."""
    feas = robot.feasibility
    assert feas is not None  # only robots with force limits get here
    point = robot.platform[0]
    tol = GEOMETRY_TOL * robot.frame_scale * 1e3
    if np.any(feas.wrench_moment != 0.0):
        raise RobotFileError(f"{robot.pattern.value} robot: `wrench_set.moment` must be zero: cables meeting at one "
                             "point exert no moment; remove it (or use a pattern with rotations)")
    if feas.mass > 0.0 and np.any(feas.gravity != 0.0) and np.linalg.norm(feas.center_of_mass - point) > tol:
        raise RobotFileError(f"{robot.pattern.value} robot: `platform.center_of_mass` must be the cables' common "
                             f"platform point {point.tolist()}, else gravity turns the platform; move it there")
    if np.any(feas.wrench_force != 0.0) and np.linalg.norm(point) > tol:
        raise RobotFileError(f"{robot.pattern.value} robot: `wrench_set.force` acts at the platform origin, which is "
                             "not the cables' common point; put the platform points at the origin")


def _check_line_load(robot: Robot) -> None:
    """2R3T: the cables exert no moment about the platform line, so neither may the required wrenches."""
    feas = robot.feasibility
    assert feas is not None  # only robots with force limits get here
    point, direction = robot.platform_line
    tol = GEOMETRY_TOL * robot.frame_scale * 1e3
    def off_line(x):
        rel = x - point
        return float(np.linalg.norm(rel - direction * (rel @ direction))) > tol
    if feas.mass > 0.0 and np.any(feas.gravity != 0.0) and off_line(feas.center_of_mass):
        raise RobotFileError(
            "2R3T robot: the centre of mass `platform.center_of_mass` is off the line of the platform points, so "
            "gravity turns the platform about that line, which no cable can resist; put it on the line "
            "(or model the robot as 3R3T with platform points off the line)")
    if np.any(feas.wrench_moment != 0.0):
        raise RobotFileError("2R3T robot: `wrench_set.moment` must be zero: the cables exert no moment about the "
                             "platform line; remove it (or model the robot as 3R3T)")
    if np.any(feas.wrench_force != 0.0) and off_line(np.zeros(3)):
        raise RobotFileError("2R3T robot: `wrench_set.force` acts at the platform origin, which is off the line of "
                             "the platform points, so it turns the platform about that line; remove it or put the "
                             "origin on the line")


def _platform_shape(platform: np.ndarray, tol: float) -> str:
    """'one point', 'one line' or 'spread' for the platform points."""
    centred = platform - platform.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False) if len(platform) > 1 else np.zeros(1)
    scale = max(tol, float(np.max(np.abs(platform))) * GEOMETRY_TOL)
    if sv[0] <= scale:
        return "one point"
    if sv.size < 2 or sv[1] <= scale * 10 + GEOMETRY_TOL * sv[0]:
        return "one line"
    return "spread"


def _infer_pattern(dim: int, shape: str) -> MotionPattern:
    if dim == 2:
        return MotionPattern.T2 if shape == "one point" else MotionPattern.R1T2
    if shape == "one point":
        return MotionPattern.T3
    return MotionPattern.R2T3 if shape == "one line" else MotionPattern.R3T3


def _check_pattern_fits(pattern: MotionPattern, dim: int, shape: str, inferred: MotionPattern) -> None:
    if pattern.position_dim != dim:
        kind = "planar (2-vectors)" if pattern.planar else "spatial (3-vectors)"
        raise RobotFileError(
            f"`motion_pattern` {pattern.value} is {kind} but the cables have {dim}-vectors; "
            f"use motion_pattern: {inferred.value} or change the vectors")
    if pattern in (MotionPattern.R3T3, MotionPattern.R1T2) and shape == "one point":
        raise RobotFileError(
            f"`motion_pattern` {pattern.value}: all platform points `b` coincide, so no cable can exert a moment "
            f"and the structure matrix is rank-deficient at every pose; use motion_pattern: {inferred.value}")
    if pattern is MotionPattern.R3T3 and shape == "one line":
        raise RobotFileError(
            "`motion_pattern` 3R3T: all platform points `b` lie on one line, so the rotation about that line is "
            "uncontrollable and the 6 x m structure matrix has rank 5 at every pose; use motion_pattern: 2R3T")
    if pattern is MotionPattern.R2T3 and shape != "one line":
        reason = "coincide" if shape == "one point" else "do not lie on one line"
        raise RobotFileError(
            f"`motion_pattern` 2R3T needs platform points `b` on one line, but they {reason}; "
            f"use motion_pattern: {inferred.value}")


def _check_rank(robot: Robot, inferred: MotionPattern) -> None:
    """Reject geometries whose structure matrix is rank-deficient at every pose.

    Runs the structure kernel's Python source: loading a robot file compiles no kernel.
    """
    rng = np.random.default_rng(12345)
    n = robot.pattern.dof
    best = 0
    for trial in range(4):
        rotation = np.eye(3) if trial == 0 else _random_rotation(rng)
        if robot.pattern.planar:
            yaw = 0.0 if trial == 0 else rng.uniform(-0.5, 0.5)
            rotation = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        for _ in range(4):
            mat = structure_matrix_uncompiled(robot, rotation, rng.uniform(-0.5, 0.5, size=robot.dim))
            sv = np.linalg.svd(mat, compute_uv=False)
            best = max(best, int(np.sum(sv > 1e-9 * sv[0])) if sv[0] > 0 else 0)
    if best < n:
        hint = f"use motion_pattern: {inferred.value}" if inferred is not robot.pattern else \
            "move the anchors or platform points apart (they are degenerate, for example all in one plane or line)"
        raise RobotFileError(
            f"`motion_pattern` {robot.pattern.value}: the structure matrix has rank {best} < {n} at every "
            f"sampled pose, so no pose is wrench-closure; {hint}")


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    return quaternion_to_matrix(*rng.normal(size=4))
