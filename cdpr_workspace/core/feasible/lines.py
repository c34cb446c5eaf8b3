"""Whole wrench-feasible workspace (`volume_full`): certified feasible intervals along parallel lines.

The hull sees only the part of the workspace star-shaped from its centre; this measures all of
it, as `core.volume_full` does for wrench closure, on the same lattice of lines (parallel to z,
y for planar robots) with the same error estimate (even- against odd-numbered lines).

Along each line nothing is stepped over blindly.  Every evaluated point carries certified
intervals forwards and backwards over which the capacity margin provably keeps its sign
(`margin.ray_length` when positive, `margin.negative_ray_length` when negative).  A piece of
the line between two evaluated points is settled when their intervals meet; otherwise it is
split at a new point: Illinois' secant point (kept GAP / 2 inside the gap) when the ends' signs
differ, else a point whose interval may meet both ends' (the reach interpolated linearly
between them) or the middle of the gap.  Two kinds of gap are accepted uncertified:
- between ends of opposite signs, once shorter than GAP (1e-6 m): the root is put in its middle;
- between ends of the same sign, once shorter than THIN times the lines' spacing (5e-5 m on
  spatial8) while neither end's interval is as long as the gap (near a root or a tangency, where
  the certified lengths shrink with the margin): a region of the other sign thinner than the gap
  lying wholly inside it would be missed.
The accepted gaps' lengths are added up over the lines and reported (m^3) as the bound of what
that can cost; above FULL_TOLERANCE of the volume the measure is not converged.  A line that
runs out of evaluations (MAX_EVALUATIONS) or of stack leaves its open gaps unclassified: the
volume then counts only certified length (a lower bound) and says how much is unclassified.

The box the lines cross: where p lies beyond every c_i = a_i - R b_i along a coordinate axis
(say above them all), every cable pulls the other way (down), so the cable forces cannot give
the wrench -w of a required w unless w's force pushes that way (w_z > 0); if some required
wrench has w_z <= 0, nothing beyond the c_i on that side is feasible.  That side of the c_i's
box holds the workspace; the others are bounded by `bounds`, or else by the hull's cap
(`model.UNBOUNDED_RADIUS` frame scales from the frame centre), and the message then says the
measure stops there.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model import UNBOUNDED_RADIUS
from ..volume_full import (
    DEFAULT_LINES,
    DEFAULT_LINES_PLANAR,
    FULL_TOLERANCE,
    FullVolume,
    convergence,
    lattice_error,
    line_origins,
)
from .illinois import illinois_point, illinois_update
from .margin import negative_ray_length, new_scratch, ray_length, ray_margin

#: Gaps between points of opposite signs shorter than this (m) are accepted: roots are located to it.
GAP = 1e-6
#: Gaps between points of the same sign are accepted below this share of the lines' spacing (module docstring).
THIN = 0.001
#: Margin evaluations one line may spend; beyond, its open gaps stay unclassified.
MAX_EVALUATIONS = 2000
#: Pieces waiting to be settled on one line (the split stack).
STACK = 256


@njit(cache=True, nogil=True)
def _probe(t, origin, axis, s, e, point, scratch):
    """(margin, s + certified length forwards, s - certified length backwards) at origin + s e_axis."""
    for j in range(origin.shape[0]):
        point[j] = origin[j]
    point[axis] += s
    m = ray_margin(t, point, e, scratch)
    if m > 0.0:
        return m, s + ray_length(t, scratch, 1.0), s - ray_length(t, scratch, -1.0)
    if m < 0.0:
        return m, s + negative_ray_length(t, scratch, 1.0), s - negative_ray_length(t, scratch, -1.0)
    return m, s, s  # singular pose or exactly on the boundary: no certificate


@njit(cache=True, nogil=True)
def _join_point(a, ca, b, cb):
    """Where to evaluate in the gap (ca, cb) of a piece whose ends have the same sign: with the certified
    reach interpolated linearly between the ends, the middle of the points whose interval would meet both
    ends' intervals; the middle of the gap when there is none (a long gap, or a tangency between)."""
    ra = ca - a
    rb = b - cb
    k = (rb - ra) / (b - a)
    x_hi = (ca + ra - a * k) / (1.0 - k) if k < 1.0 else cb  # x - reach(x) = ca
    x_lo = (cb - ra + a * k) / (1.0 + k) if k > -1.0 else ca  # x + reach(x) = cb
    if x_lo <= x_hi:
        return 0.5 * (x_lo + x_hi)
    return 0.5 * (ca + cb)


@njit(cache=True, nogil=True, inline="always")
def _put(stack, k, a, ma, ca, b, mb, cb, side):
    stack[k, 0] = a
    stack[k, 1] = ma
    stack[k, 2] = ca
    stack[k, 3] = b
    stack[k, 4] = mb
    stack[k, 5] = cb
    stack[k, 6] = side


@njit(cache=True, nogil=True)
def line_measure(t, origin, axis, length, thin, scratch, point, e, stack, out):
    """Feasible length of the segment origin + s e_axis, s in [0, length], into out:
    out[0] feasible length (certified, plus accepted gaps on their side of a root), out[1] unclassified
    length (evaluations or stack ran out), out[2] evaluations, out[3] total length of accepted gaps.

    stack (STACK x 7): pieces (a, m_a, end of a's certified interval, b, m_b, start of b's, Illinois side).
    """
    for j in range(e.shape[0]):
        e[j] = 0.0
    e[axis] = 1.0
    feasible = 0.0
    unknown = 0.0
    gaps = 0.0
    m0, f0, _ = _probe(t, origin, axis, 0.0, e, point, scratch)
    m1, _, b1 = _probe(t, origin, axis, length, e, point, scratch)
    evaluations = 2
    _put(stack, 0, 0.0, m0, f0, length, m1, b1, 0)
    top = 1
    while top > 0:
        top -= 1
        a, ma, ca, b, mb, cb, side = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3], stack[top, 4], \
            stack[top, 5], stack[top, 6]
        pa = ma > 0.0
        pb = mb > 0.0
        ca = min(ca, b)
        cb = max(cb, a)
        gap = cb - ca
        if gap <= GAP or (pa == pb and gap <= thin and max(ca - a, b - cb) < gap):
            if gap > 0.0:
                gaps += gap
            if pa == pb:
                if pa:
                    feasible += b - a
            else:  # the sign changes where the two certified intervals meet (or in the short gap)
                root = 0.5 * (ca + cb)
                feasible += root - a if pa else b - root
            continue
        if evaluations >= MAX_EVALUATIONS or top + 2 > stack.shape[0]:
            unknown += gap
            if pa:
                feasible += ca - a
            if pb:
                feasible += b - cb
            continue
        if pa != pb:  # at least GAP / 2 inside the gap: a root that close to an end is then bracketed at once
            x = min(max(illinois_point(a, ma, b, mb, GAP), ca + 0.5 * GAP), cb - 0.5 * GAP)
        else:
            x = _join_point(a, ca, b, cb)
            if not ca < x < cb:
                x = 0.5 * (ca + cb)
        mx, fx, bx = _probe(t, origin, axis, x, e, point, scratch)
        evaluations += 1
        keeps_low = (mx > 0.0) == pa
        ma_left, mb_right, side_left, side_right = ma, mb, 0, 0
        if pa != pb:  # the bracket goes on with the Illinois step (its kept end's value halved when kept twice)
            _, v_lo, _, v_hi, nside = illinois_update(x, mx, keeps_low, a, ma, b, mb, int(side))
            if keeps_low:
                mb_right, side_right = v_hi, nside
            else:
                ma_left, side_left = v_lo, nside
        # the child with the shorter gap goes on top: it is settled next, so the stack stays shallow
        left_on_top = 1 if bx - ca <= cb - fx else 0
        _put(stack, top + left_on_top, a, ma_left, ca, x, mx, bx, side_left)
        _put(stack, top + 1 - left_on_top, x, mx, fx, b, mb_right, cb, side_right)
        top += 2
    out[0] = feasible
    out[1] = unknown
    out[2] = evaluations
    out[3] = gaps
    return m0 > 0.0, m1 > 0.0


@njit(cache=True, nogil=True)
def feasible_lines_kernel(t, origins, axis, length, thin, out):
    """`line_measure` of the segments origins[i] + s e_axis, s in [0, length], into out[i, :4];
    out[i, 4], out[i, 5]: 1.0 when the line is feasible at its start, at its end."""
    scratch = new_scratch(t)
    d = origins.shape[1]
    point = np.empty(d)
    e = np.empty(d)
    stack = np.empty((STACK, 7))
    for i in range(origins.shape[0]):
        start, end = line_measure(t, origins[i], axis, length, thin, scratch, point, e, stack, out[i])
        out[i, 4] = 1.0 if start else 0.0
        out[i, 5] = 1.0 if end else 0.0


def line_box(model) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(lo, hi, open sides) of the box (metres) that holds the wrench-feasible workspace (module docstring);
    the open sides (e.g. "z-") are those only the hull's cap bounds."""
    robot, t = model.robot, model.tables
    feas = robot.feasibility
    d = robot.dim
    force = feas.mass * feas.gravity[:, None] + feas.wrench_force  # (d, 2): range of each required force component
    cs = np.asarray(t.exits)
    pad = 1e-9 * max(1.0, float(np.max(cs.max(axis=0) - cs.min(axis=0))))
    lo = np.where(force[:, 1] >= 0.0, cs.min(axis=0) - pad, -np.inf)
    hi = np.where(force[:, 0] <= 0.0, cs.max(axis=0) + pad, np.inf)
    lo, hi = np.maximum(lo, t.lower), np.minimum(hi, t.upper)
    cap = UNBOUNDED_RADIUS * robot.frame_scale
    names = "xyz"[:d]
    sides = [f"{names[k]}-" for k in range(d) if lo[k] == -np.inf] + [f"{names[k]}+" for k in range(d)
                                                                       if hi[k] == np.inf]
    lo = np.where(lo == -np.inf, robot.frame_center - cap, lo)
    hi = np.where(hi == np.inf, robot.frame_center + cap, hi)
    return lo, hi, sides


def feasible_full_volume(model, lines: int | None = None) -> FullVolume:
    """Measure (m^3; m^2 planar) of the whole wrench-feasible set of a `FeasibleModel`, along about `lines`
    lines parallel to z (y for planar robots)."""
    dim = model.dim
    lines = int(lines or (DEFAULT_LINES if dim == 3 else DEFAULT_LINES_PLANAR))
    if lines < 8:
        raise ValueError(f"the whole-workspace measure needs at least 8 lines, got {lines}")
    lo, hi, sides = line_box(model)
    if np.any(hi <= lo):
        return FullVolume(0.0, 0.0, True, 0, "the wrench-feasible workspace is empty: the bounds do not meet the "
                                             "box that holds it (around the points a_i - R b_i)")
    axis = dim - 1
    origins = line_origins(lo, hi, axis, lines)
    out = np.empty((origins.shape[0], 6))
    area = float(np.prod(np.delete(hi - lo, axis)))
    count = origins.shape[0]
    thin = max(GAP, THIN * (area / count) ** (1.0 / (dim - 1)))
    feasible_lines_kernel(model.tables, origins, axis, float(hi[axis] - lo[axis]), thin, out)
    volume = float(out[:, 0].mean()) * area
    error = lattice_error(out[:, 0], area)
    unknown = float(out[:, 1].mean()) * area
    gaps = float(out[:, 3].mean()) * area
    converged, note = convergence(volume, error)
    what = "m^3" if dim == 3 else "m^2"
    message = (f"whole wrench-feasible workspace from certified feasible intervals on {count} lines "
               f"({float(out[:, 2].mean()):.0f} margin evaluations a line; left uncertified: roots within {GAP:g} m "
               f"and gaps under {thin:.2g} m near the boundary, {gaps:.2g} {what} in all)")
    if volume == 0.0 and unknown == 0.0:
        message = (f"the wrench-feasible workspace is empty at this orientation: no feasible position on {count} "
                   f"lines across the box {np.round(lo, 3).tolist()} to {np.round(hi, 3).tolist()} m that holds "
                   "it (it may only hold regions thinner than the lines' spacing)")
    message += note
    if gaps > FULL_TOLERANCE * volume and volume > 0.0:
        converged = False
        message += f"; NOT converged: the uncertified gaps ({gaps:.3g} {what}) exceed {100 * FULL_TOLERANCE:g} %"
    if unknown > 0.0:
        converged = False
        lines_out = int(np.count_nonzero(out[:, 1] > 0.0))
        message += (f"; NOT converged: {lines_out} lines ran out of evaluations, {unknown:.3g} {what} unclassified "
                    f"(the volume is a lower bound, at most {volume + unknown:.6g} {what})")
    if sides:
        axis_name = "xyz"[axis]
        reached = (f"{axis_name}-" in sides and np.any(out[:, 4] > 0.0)) or \
                  (f"{axis_name}+" in sides and np.any(out[:, 5] > 0.0))
        lateral = any(side[0] != axis_name for side in sides)
        message += (f"; the sides {', '.join(sides)} are bounded neither by the points a_i - R b_i nor by `bounds`: "
                    f"measured within {np.round(lo, 3).tolist()} to {np.round(hi, 3).tolist()} m only")
        if reached or lateral:
            converged = False
            message += (" and the workspace reaches that box (a lower bound)" if reached else
                        " (a lower bound: whether the workspace goes further sideways is not checked)")
    return FullVolume(volume, error, converged, count, message)
