"""Whole-workspace measure from exact closure intervals along parallel lines.

The hull only sees the part of the workspace that is star-shaped from its
centre.  The whole wrench-closure set is measured here instead: along a line
parallel to a coordinate axis every boundary surface is a cubic in the line
parameter, so its roots come in closed form and the closure status between
consecutive roots (sign test at one point) gives the exact closure intervals
of that line.  Their lengths are integrated across a rank-1 Fibonacci lattice
of lines (the workspace lies strictly inside the convex hull of the points
c_i = a_i - R b_i, because the force rows c_i - r must span positively, so the
bounding box of the c_i holds all of it).  Half the gap between the even- and
the odd-numbered lines is the error estimate.  Works in the scaled frame.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from .monomials import ShiftPairs
from .rays import (
    ROOT_MERGE_TOL,
    columns_of,
    first_crossing,
    ray_coefficients,
    ray_scratch,
    real_roots,
    root_free,
    shifted_columns,
    status_at,
    status_cache,
    taylor_shift,
)

#: Lines across the box: a Fibonacci number (spatial lattice), and planar lines.
DEFAULT_LINES = 4181
DEFAULT_LINES_PLANAR = 1024

#: A closure interval's end counts as seen from a hull's centre when the centre's ray toward it
#: leaves the workspace no earlier than this (relative) before it: the two are roots of the same
#: surface found along different lines, equal up to rounding.
SEEN_TOL = 1e-7

#: Above this relative error estimate (half the gap between the even- and the odd-numbered
#: lines) the measure is reported as not converged.
FULL_TOLERANCE = 5e-3


class LineTables(NamedTuple):
    """Arrays the line kernels read: surfaces, the shift pairs of one line axis, closure tables.

    coeffs (nsurf, nmono) surface coefficients; shift: the Taylor-shift pairs whose lower
    monomial is a power of the line's axis, with `beta` holding that power (so the shift gives
    the coefficient of t^power along the line); surface_index, sign: closure tables over the surfaces.
    """

    coeffs: np.ndarray
    shift: ShiftPairs
    surface_index: np.ndarray
    sign: np.ndarray


def line_tables(surfaces, basis, axis: int) -> LineTables:
    """The tables of lines parallel to coordinate `axis` (0, 1 or 2)."""
    return LineTables(surfaces.coeffs, _axis_pairs(basis, axis), surfaces.index, surfaces.sign)


_AXIS_PAIRS: dict = {}


def _axis_pairs(basis, axis: int) -> ShiftPairs:
    """Shift pairs (alpha, beta) with beta = axis^power, with the power as `beta`; built once per basis."""
    key = (id(basis), axis)
    if key not in _AXIS_PAIRS:
        pa, pb, pg, pf = basis.shift
        beta = basis.exponents[pb]
        keep = np.all(np.delete(beta, axis, axis=1) == 0, axis=1)
        pairs = ShiftPairs(np.ascontiguousarray(pa[keep]), np.ascontiguousarray(beta[keep, axis]),
                           np.ascontiguousarray(pg[keep]), np.ascontiguousarray(pf[keep]))
        for arr in pairs:
            arr.setflags(write=False)
        _AXIS_PAIRS[key] = (basis, pairs)  # the basis is kept so its id stays unique
    return _AXIS_PAIRS[key][1]


@njit(cache=True, nogil=True)
def line_roots(tables, origin, length, cubics, ray, roots):
    """Sorted roots in (0, length) of every surface along the segment origin + t e_axis, after a 0.

    Fills `cubics` (nsurf x 4) with the line's cubics, `ray` (4 x nsurf) with the same in the layout
    of `rays.status_at`, and roots[:count] (`roots` is 3 nsurf + 4 long, its last three values
    scratch); returns count.  A cubic whose Bernstein bound shows no root in [0, length] (`rays.root_free`:
    about 40 % of them on lines across the box) is not solved.
    """
    taylor_shift(tables.coeffs, tables.shift, origin, cubics)
    columns_of(cubics, ray)
    roots[0] = 0.0
    count = 1
    tmp = roots[roots.shape[0] - 3:]
    for s in range(cubics.shape[0]):
        if root_free(cubics[s, 0], cubics[s, 1], cubics[s, 2], cubics[s, 3], length):
            continue
        k = real_roots(cubics[s, 0], cubics[s, 1], cubics[s, 2], cubics[s, 3], tmp)
        for i in range(k):
            t = tmp[i]
            if 0.0 < t < length:
                j = count  # insertion keeps roots[:count] sorted
                while roots[j - 1] > t:
                    roots[j] = roots[j - 1]
                    j -= 1
                roots[j] = t
                count += 1
    return count


@njit(cache=True, nogil=True)
def next_run(tables, ray, roots, count, length, start, values, cache, run):
    """The next closure interval (run[0], run[1]) of a line whose roots were found by `line_roots`,
    from root number `start` on; returns the root number to continue from (count when done).

    Consecutive closure pieces merge into one interval (a root where the status does not change), and
    a piece shorter than ROOT_MERGE_TOL (two surfaces' equal roots, or a double root split by rounding)
    carries no status and separates nothing.  run[0] = run[1] = -1 when no interval is left.
    `cache`: a `rays.status_cache` for these closure tables.
    """
    run[0] = -1.0
    run[1] = -1.0
    for k in range(start, count):
        t0 = roots[k]
        t1 = roots[k + 1] if k + 1 < count else length
        if t1 - t0 <= ROOT_MERGE_TOL:
            continue
        inside = status_at(ray, 0.5 * (t0 + t1), tables.surface_index, tables.sign, values, cache)
        if inside:
            if run[0] < 0.0:
                run[0] = t0
            run[1] = t1
        elif run[0] >= 0.0:
            return k + 1
    return count


@njit(cache=True, nogil=True)
def line_intervals(tables, origin, length, cubics, ray, roots, values, cache, out):
    """Closure intervals of the segment origin + t e_axis, t in (0, length).

    `cubics` (nsurf x 4), `ray` (4 x nsurf), `roots` (3 nsurf + 4) and `values` (nsurf) are scratch, `cache` a
    `rays.status_cache` for these closure tables.  Fills
    out[0] = total closure length, out[1] = integral of t over it, out[2], out[3] = start
    and end of the longest closure interval (both 0 when there is none).
    """
    count = line_roots(tables, origin, length, cubics, ray, roots)
    run = np.empty(2)
    total = 0.0
    moment = 0.0
    out[2] = 0.0
    out[3] = 0.0
    k = 0
    while k < count:
        k = next_run(tables, ray, roots, count, length, k, values, cache, run)
        if run[0] < 0.0:
            break
        total += run[1] - run[0]
        moment += 0.5 * (run[1] * run[1] - run[0] * run[0])
        if run[1] - run[0] > out[3] - out[2]:
            out[2] = run[0]
            out[3] = run[1]
    out[0] = total
    out[1] = moment


@njit(cache=True, nogil=True)
def scan_lines_kernel(tables, origins, length, out):
    """line_intervals of the segments origins[i] + t e_axis, t in (0, length), into out[i]."""
    nsurf = tables.coeffs.shape[0]
    cubics = np.empty((nsurf, 4))
    ray = np.empty((4, nsurf))
    roots = np.empty(3 * nsurf + 4)
    values = np.empty(nsurf)
    cache = status_cache()
    for line in range(origins.shape[0]):
        line_intervals(tables, origins[line], length, cubics, ray, roots, values, cache, out[line])


class Sight(NamedTuple):
    """What casting from a hull's centre needs: the surfaces Taylor-shifted to the centre u0 and
    the closure tables (`rays.first_crossing`)."""

    u0: np.ndarray
    columns: np.ndarray  # (nmono x nsurf) the surfaces Taylor-shifted to u0 (`rays.columns_of`)
    tree: np.ndarray
    degree_start: np.ndarray
    surface_index: np.ndarray
    sign: np.ndarray


@njit(cache=True, nogil=True)
def _seen(sight, q, e, ray, mono, roots, owner, values, cache):
    """True when the segment from the centre to q lies in the workspace (up to SEEN_TOL before q)."""
    d = 0.0
    for j in range(q.shape[0]):
        e[j] = q[j] - sight.u0[j]
        d += e[j] * e[j]
    d = math.sqrt(d)
    if d == 0.0:
        return True
    for j in range(q.shape[0]):
        e[j] /= d
    ray_coefficients(sight.columns, sight.tree, sight.degree_start, e, mono, ray)
    t = first_crossing(ray, sight.surface_index, sight.sign, True, roots, owner, values, d * (1.0 + SEEN_TOL),
                       cache)[0]
    return t >= d * (1.0 - SEEN_TOL)


@njit(cache=True, nogil=True)
def seen_lines_kernel(tables, sight, origins, axis, length, out):
    """Per line i: out[i, 0] its closure length, out[i, 1] 1.0 when both ends and the middle of every
    closure interval on it are seen from the centre (else 0.0)."""
    nsurf = tables.coeffs.shape[0]
    cubics = np.empty((nsurf, 4))
    line = np.empty((4, nsurf))
    line_roots_ = np.empty(3 * nsurf + 4)
    line_values = np.empty(nsurf)
    ray, mono, roots, owner, values = ray_scratch(sight.columns.shape[1], sight.tree.shape[0])
    run = np.empty(2)
    cache = status_cache()  # the lines and the casts share the closure tables
    q = np.empty(origins.shape[1])
    e = np.empty(origins.shape[1])
    for i in range(origins.shape[0]):
        count = line_roots(tables, origins[i], length, cubics, line, line_roots_)
        total = 0.0
        seen = True
        k = 0
        while k < count and seen:
            k = next_run(tables, line, line_roots_, count, length, k, line_values, cache, run)
            if run[0] < 0.0:
                break
            total += run[1] - run[0]
            for t in (run[0], 0.5 * (run[0] + run[1]), run[1]):
                for j in range(q.shape[0]):
                    q[j] = origins[i, j]
                q[axis] += t
                if not _seen(sight, q, e, ray, mono, roots, owner, values, cache):
                    seen = False
                    break
        out[i, 0] = total
        out[i, 1] = 1.0 if seen else 0.0


@functools.lru_cache(maxsize=None)
def fibonacci_lattice(count: int) -> np.ndarray:
    """(N, 2) rank-1 Fibonacci lattice in the unit square, N the largest Fibonacci number <= count.

    Every point has its own x and its own y, so a wall parallel to an axis is met at N distinct
    offsets (its error does not add up along the wall as on a square grid).
    """
    a, b = 1, 2
    while a + b <= count:
        a, b = b, a + b
    n, g = b, a
    i = np.arange(n)
    pts = np.column_stack([(i + 0.5) / n, ((i * g) % n + 0.5) / n])
    pts.setflags(write=False)
    return pts


@dataclass(frozen=True)
class LineScan:
    """The closure intervals of parallel lines across the box of the c_i (scaled frame)."""

    axis: int
    lo: np.ndarray
    hi: np.ndarray
    origins: np.ndarray    # (nlines, dim) start of each line on the box face
    result: np.ndarray     # (nlines, 4): length, moment, longest interval start and end

    @property
    def cell(self) -> float:
        """Cross-section area (length in 2-D) that one line stands for."""
        return float(np.prod(np.delete(self.hi - self.lo, self.axis)) / self.origins.shape[0])

    def measure(self) -> float:
        """Measure of the closure set (scaled units)."""
        return float(self.result[:, 0].sum() * self.cell)

    def centroid(self) -> np.ndarray | None:
        """Centroid of the closure set, None when no line meets it."""
        length = self.result[:, 0]
        if not np.any(length > 0.0):
            return None
        c = (self.origins * length[:, None]).sum(axis=0) / length.sum()
        c[self.axis] = self.lo[self.axis] + self.result[:, 1].sum() / length.sum()
        return c

    def interval_midpoints(self) -> np.ndarray:
        """Midpoint of the longest closure interval of each line that has one, longest first."""
        res = self.result
        have = res[:, 3] > res[:, 2]
        order = np.argsort(-(res[have, 3] - res[have, 2]), kind="stable")
        pts = self.origins[have][order].copy()
        pts[:, self.axis] = self.lo[self.axis] + 0.5 * (res[have, 2] + res[have, 3])[order]
        return pts


def closure_box(cs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box (scaled) of the cables' zero-length points c_i: the workspace lies inside."""
    lo, hi = cs.min(axis=0), cs.max(axis=0)
    pad = 1e-9 * max(1.0, float(np.max(hi - lo)))
    return lo - pad, hi + pad


def line_origins(lo: np.ndarray, hi: np.ndarray, axis: int, lines: int) -> np.ndarray:
    """Starts, on the box face normal to `axis`, of about `lines` lines parallel to it across the box
    (a Fibonacci lattice in space, evenly spaced in the plane)."""
    dim = lo.shape[0]
    others = [j for j in range(dim) if j != axis]
    if dim == 3:
        unit = fibonacci_lattice(int(lines))
    else:
        unit = ((np.arange(int(lines)) + 0.5) / int(lines))[:, None]
    origins = np.empty((unit.shape[0], dim))
    origins[:, axis] = lo[axis]
    origins[:, others] = lo[others] + unit * (hi[others] - lo[others])
    return origins


def scan_lines(model, axis: int, lines: int, box: tuple[np.ndarray, np.ndarray] | None = None) -> LineScan:
    """Closure intervals along about `lines` lines parallel to `axis` across the box of the c_i (or `box`,
    scaled: the lines measure only what lies in it)."""
    lo, hi = closure_box(model.polys.cs) if box is None else box
    origins = line_origins(lo, hi, axis, lines)
    out = np.empty((origins.shape[0], 4))
    tables = line_tables(model.surfaces, model.polys.basis, axis)
    scan_lines_kernel(tables, origins, float(hi[axis] - lo[axis]), out)
    return LineScan(axis, lo, hi, origins, out)


@dataclass(frozen=True)
class SeenVolume:
    """The star-shaped part's measure along parallel lines, where the lines show it is the whole set."""

    volume: float      # scaled units
    error: float       # half the gap between the even- and odd-numbered lines (scaled)
    all_seen: bool     # every closure interval's ends and middle are seen from the centre
    lines: int


def seen_volume(surfaces, basis, box: tuple[np.ndarray, np.ndarray], u0: np.ndarray,
                lines: int | None = None) -> SeenVolume:
    """Measure (scaled) of the closure set along lines parallel to the last axis across `box`, and whether
    every closure interval met is seen from the centre u0 (its ends and middle).

    When they all are, the part of the workspace star-shaped from u0 and the whole set agree on every line,
    so this measure is the hull's volume as well; it converges for thin or elongated sets, where cones from
    the centre do not.
    """
    lo, hi = box
    dim = lo.shape[0]
    axis = dim - 1
    origins = line_origins(lo, hi, axis, int(lines or (DEFAULT_LINES if dim == 3 else DEFAULT_LINES_PLANAR)))
    sight = Sight(np.ascontiguousarray(u0, dtype=float), shifted_columns(surfaces.coeffs, basis.shift, u0), basis.tree,
                  basis.degree_start, surfaces.index, surfaces.sign)
    out = np.empty((origins.shape[0], 2))
    seen_lines_kernel(line_tables(surfaces, basis, axis), sight, origins, axis, float(hi[axis] - lo[axis]), out)
    cell_area = float(np.prod(np.delete(hi - lo, axis)))
    length = out[:, 0]
    error = lattice_error(length, cell_area)
    return SeenVolume(float(length.mean()) * cell_area, error, bool(np.all(out[:, 1] > 0.0)), origins.shape[0])


@dataclass(frozen=True)
class FullVolume:
    """Measure of the whole wrench-closure set (m^3; m^2 for planar robots)."""

    volume: float
    error: float       # half the gap between the even- and odd-numbered lines' measures (m^3 or m^2)
    converged: bool    # error within FULL_TOLERANCE of the volume
    lines: int
    message: str


def full_volume(model, lines: int | None = None, box: tuple[np.ndarray, np.ndarray] | None = None) -> FullVolume:
    """Whole-workspace measure of `model` along lines parallel to z (y for planar robots), within `box`
    (scaled) when given."""
    dim = model.dim
    lines = int(lines or (DEFAULT_LINES if dim == 3 else DEFAULT_LINES_PLANAR))
    if lines < 8:
        raise ValueError(f"the whole-workspace measure needs at least 8 lines, got {lines}")
    if model.polys.rank_deficient:
        return FullVolume(0.0, 0.0, True, 0, "structure matrix is rank-deficient: the workspace is empty")
    scan = scan_lines(model, dim - 1, lines, box)
    s = model.robot.frame_scale ** dim
    volume = scan.measure() * s
    area = float(np.prod(np.delete(scan.hi - scan.lo, scan.axis))) * s
    error = lattice_error(scan.result[:, 0], area)
    converged, note = convergence(volume, error)
    count = scan.result.shape[0]
    return FullVolume(volume, error, converged, count, f"whole workspace from exact closure intervals on {count} lines"
                      + note)


def lattice_error(length: np.ndarray, area: float) -> float:
    """The error estimate of a lattice of lines: half the gap between the measures of the even- and of the
    odd-numbered lines alone (`length`: what each line measured; `area`: the cross-section they cover)."""
    return 0.5 * abs(float(length[0::2].mean()) - float(length[1::2].mean())) * area


def convergence(volume: float, error: float) -> tuple[bool, str]:
    """(error within FULL_TOLERANCE of the volume, the note to add to the message when it is not)."""
    if error <= FULL_TOLERANCE * volume or volume == 0.0:
        return True, ""
    return False, (f"; NOT converged: the even and odd lines differ by {2 * error:.3g}, an estimated error of "
                   f"{100 * error / volume:.2g} %")


def star_fraction(volume: float, full: FullVolume) -> float:
    """volume / volume_full: the share of the workspace a hull sees from its centre (0 when empty)."""
    return float(volume / full.volume) if full.volume > 0.0 else 0.0
