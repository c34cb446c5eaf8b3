"""The Illinois (modified regula falsi) method: the bracket steps shared by the feasible kind's root searches."""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True)
def illinois_point(lo, v_lo, hi, v_hi, tol):
    """Next point in the bracket (lo, hi); the midpoint when the secant leaves the bracket or the bracket is
    down to a few `tol`."""
    x = hi - v_hi * (hi - lo) / (v_hi - v_lo)
    if not (lo < x < hi) or hi - lo < 4.0 * tol:
        x = 0.5 * (lo + hi)
    return x


@njit(cache=True, nogil=True)
def closing_point(lo, v_lo, hi, v_hi, gap):
    """Next point in the bracket (lo, hi), wider than 2 gap: the secant point (the midpoint when it leaves the
    bracket), kept `gap` inside each end.  A secant that has found the root to within `gap` of one end then closes
    the bracket to `gap` with the next evaluation, where `illinois_point` creeps or bisects (as it does all the way
    when an end's value is exactly 0)."""
    x = hi - v_hi * (hi - lo) / (v_hi - v_lo)
    if not (lo <= x <= hi):
        x = 0.5 * (lo + hi)
    return min(max(x, lo + gap), hi - gap)


@njit(cache=True, nogil=True)
def illinois_update(x, v, keeps_low, lo, v_lo, hi, v_hi, side):
    """The bracket after evaluating v at x (`keeps_low`: x is on the low end's side); an end kept twice in a row
    has the other end's value halved (Illinois), so the secant cannot stall. Returns (lo, v_lo, hi, v_hi, side)."""
    if keeps_low:
        if side == 1:
            v_hi *= 0.5
        return x, v, hi, v_hi, 1
    if side == -1:
        v_lo *= 0.5
    return lo, v_lo, x, v, -1
