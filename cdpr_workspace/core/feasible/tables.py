"""Per-orientation arrays of the wrench-feasible workspace, built once and passed to every kernel.

Wrenches are scaled like the structure matrix of the closure code: moments are divided by
the platform radius rho (`Robot.moment_scale`), so forces and moments are both in N and the
capacity margin (see `margin`) is a distance in that wrench space, in N.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from ..errors import RobotFileError
from ..patterns import MotionPattern
from ..robot import Robot
from ..structure import PATTERN_CODE, oriented_columns


class WrenchTables(NamedTuple):
    """Everything a feasibility kernel needs at one orientation (metres, N)."""

    exits: np.ndarray       # (m, d) a_i - R b_i: the cable vector is exits_i - position
    rb: np.ndarray          # (m, 3) R b_i / rho (zero third column for planar robots): the scaled moment arms
    rho: float              # moment scale (m)
    code: int               # motion pattern (structure.PATTERN_CODE)
    projection: np.ndarray  # (5, 6) onto the complement of the platform-line twist (2R3T only)
    f_mid: np.ndarray       # (m,) N
    f_half: np.ndarray      # (m,) N
    f_max: np.ndarray       # (m,) N
    stretch: np.ndarray     # (m,) sqrt(1 + (|b_i| / rho)^2): |d a_i| <= stretch_i |d u_i|
    w_mid: np.ndarray       # (n,) centre of the required wrench set, scaled
    w_gen: np.ndarray       # (n, q) half-width generators of the required wrench box, scaled
    supports: np.ndarray    # (2^n, n) every set of basis coordinates (first k entries; by size k, then lexicographic)
    support_start: np.ndarray  # (n + 2,) the sets of size k are rows support_start[k]:support_start[k + 1]
    helds: np.ndarray       # (rows, m - n) the sets of at most min(n - 1, m - n) non-basis slots, then the other slots
    held_start: np.ndarray  # the sets of size h are rows held_start[h]:held_start[h + 1]
    lower: np.ndarray       # (d,) `bounds` box (-inf without one)
    upper: np.ndarray       # (d,) (+inf without one)


def required_wrench(robot: Robot, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre (6,), generators (6, q)) of the required wrench set W, full spatial form, in N and N m.

    Planar robots use rows (fx, fy, 0, 0, 0, mz).  W = gravity wrench + the `wrench_set` box.
    """
    feas = robot.feasibility
    assert feas is not None  # only robots with force limits get here
    d = robot.dim
    rot = np.asarray(rotation, dtype=float)
    mid = np.zeros(6)
    gens = []
    weight = np.zeros(3)
    weight[:d] = feas.mass * feas.gravity
    com = np.zeros(3)
    com[:d] = rot[:d, :d] @ feas.center_of_mass
    mid[:3] = weight
    mid[3:] = np.cross(com, weight)
    for k in range(d):
        lo, hi = feas.wrench_force[k]
        mid[k] += 0.5 * (lo + hi)
        if hi > lo:
            g = np.zeros(6)
            g[k] = 0.5 * (hi - lo)
            gens.append(g)
    axes = [5] if d == 2 else [3, 4, 5]
    for row, (lo, hi) in zip(axes, feas.wrench_moment):
        mid[row] += 0.5 * (lo + hi)
        if hi > lo:
            g = np.zeros(6)
            g[row] = 0.5 * (hi - lo)
            gens.append(g)
    return mid, (np.array(gens).T if gens else np.zeros((6, 0)))


def _reduce(robot: Robot, wrench: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """Full scaled 6-rows -> the n rows of the motion pattern (columns of `wrench`)."""
    code = PATTERN_CODE[robot.pattern]
    if code == 0 or code == 2:
        return wrench[:robot.dim]
    if code == 1:
        return wrench[[0, 1, 5]]
    if code == 3:
        return projection @ wrench
    return wrench


def _sets_by_size(count: int, largest: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, starts): each subset of range(count) with at most `largest` elements, then the other elements,
    ascending; by size k (rows starts[k]:starts[k + 1]), then lexicographic.

    A facet's cable subset J of n - 1 cables is, given the basis B of the elimination, a set of h <= n - 1
    non-basis cables (J - B) and the n - 1 - h basis cables of B less a set of h + 1 basis coordinates; so the
    C(m, n - 1) subsets are enumerated as pairs of these sets (`margin.margin_of_columns`), whatever B is.
    """
    rows: list[list[int]] = []
    starts = []
    for k in range(largest + 1):
        starts.append(len(rows))
        for chosen in itertools.combinations(range(count), k):
            rows.append(list(chosen) + [i for i in range(count) if i not in chosen])
    starts.append(len(rows))
    return np.array(rows, dtype=np.int64).reshape(len(rows), count), np.array(starts, dtype=np.int64)


def build_tables(robot: Robot, rotation: np.ndarray) -> WrenchTables:
    """The kernels' arrays at `rotation`; the robot must give `forces`."""
    feas = robot.feasibility
    if feas is None:
        raise RobotFileError(f"robot {robot.name!r} has no `forces`: the wrench-feasible workspace needs cable force "
                             "limits; add `forces: {min: N, max: N}` to the robot file (or use the closure workspace)")
    d = robot.dim
    rot = np.asarray(rotation, dtype=float)
    rb = np.zeros((robot.num_cables, 3))
    rb[:, :d] = robot.platform @ rot[:d, :d].T
    exits = np.ascontiguousarray(robot.anchors - rb[:, :d])
    rho = robot.moment_scale
    _, _, projection = oriented_columns(robot, rot)
    mid, gens = required_wrench(robot, rot)
    scale = np.array([1.0, 1.0, 1.0, 1.0 / rho, 1.0 / rho, 1.0 / rho])
    w_mid = _reduce(robot, (mid * scale)[:, None], projection)[:, 0]
    w_gen = _reduce(robot, gens * scale[:, None], projection)
    n = robot.pattern.dof
    m = robot.num_cables
    supports, support_start = _sets_by_size(n, n)
    helds, held_start = _sets_by_size(m - n, min(n - 1, m - n))
    moment_rows = robot.pattern in (MotionPattern.R1T2, MotionPattern.R2T3, MotionPattern.R3T3)
    radius = np.linalg.norm(robot.platform, axis=1) / rho if moment_rows else np.zeros(robot.num_cables)
    lower = np.full(d, -np.inf) if robot.bounds is None else robot.bounds[0].copy()
    upper = np.full(d, np.inf) if robot.bounds is None else robot.bounds[1].copy()
    return WrenchTables(exits, np.ascontiguousarray(rb / rho), float(rho), PATTERN_CODE[robot.pattern],
                        np.ascontiguousarray(projection), 0.5 * (feas.f_min + feas.f_max),
                        0.5 * (feas.f_max - feas.f_min), feas.f_max.copy(), np.sqrt(1.0 + radius ** 2),
                        np.ascontiguousarray(w_mid), np.ascontiguousarray(w_gen), supports, support_start, helds, held_start,
                        lower, upper)
