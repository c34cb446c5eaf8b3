"""Closed-form ray casting through the boundary polynomials.

Along a ray u(t) = u0 + t d every boundary polynomial becomes a univariate
polynomial of degree <= 3 in t.  After one Taylor shift of the coefficients
to the ray origin u0, its coefficient of t^j is sum over |beta| = j of
q_beta d^beta: 20 products per surface and ray.  Roots come in closed form
(linear, quadratic, Cardano/trigonometric cubic, one Newton polish), and the
first boundary crossing is the first root after which the sign-based closure
test differs from the status at the origin.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .closure import is_closure
from .monomials import monomial_values
from .ordering import insert_sorted

#: A leading coefficient below this fraction of the largest one is dropped
#: (its root lies far outside any workspace in scaled units).
DEGREE_DROP_TOL = 1e-13

#: Intervals between roots shorter than this (scaled units) carry no status: a double root
#: split by rounding gives two roots about sqrt(eps) apart, and the sign between them is noise.
ROOT_MERGE_TOL = 1e-7


@njit(cache=True, nogil=True)
def taylor_shift(coeffs, shift, u0, out):
    """Coefficients of p(u0 + w) in w, for every polynomial (row) of `coeffs`.

    `shift` is the basis' `monomials.ShiftPairs`: pair k adds factor * u0^gamma * c_alpha to the
    coefficient of w^beta.
    """
    alpha, beta, gamma, factor = shift  # fields as locals: no reference counting in the loop
    dim = u0.shape[0]
    out[:, :] = 0.0
    for k in range(alpha.shape[0]):
        w = factor[k]
        for j in range(dim):
            for _ in range(gamma[k, j]):
                w *= u0[j]
        if w == 0.0:
            continue
        a = alpha[k]
        b = beta[k]
        for s in range(coeffs.shape[0]):
            out[s, b] += w * coeffs[s, a]


@njit(cache=True, nogil=True)
def columns_of(shifted, out):
    """out (nmono x nsurf) = shifted (nsurf x nmono) transposed: the layout `ray_coefficients` reads, where
    every monomial's coefficients of all surfaces are one contiguous row."""
    for s in range(shifted.shape[0]):
        for k in range(shifted.shape[1]):
            out[k, s] = shifted[s, k]


@njit(cache=True, nogil=True)
def shifted_columns(coeffs, shift, u0):
    """The surfaces `coeffs` Taylor-shifted to u0 (`taylor_shift`), in the layout `ray_coefficients` reads."""
    shifted = np.empty(coeffs.shape)
    taylor_shift(coeffs, shift, u0, shifted)
    columns = np.empty((coeffs.shape[1], coeffs.shape[0]))
    columns_of(shifted, columns)
    return columns


#: Up to this many surfaces `ray_coefficients` sums surface by surface, unrolled (`_few_cubic_rays`): the
#: vector loops over the surfaces pay a fixed cost per monomial (about 7 ns, 150 ns a ray of the spatial
#: cubic basis), twice what unrolled sums of 7 to 9 surfaces take; from about 20 surfaces on they are faster.
FEW_SURFACES = 16


@njit(cache=True, nogil=True, inline="always")
def _few_cubic_rays(columns, mono, out):
    """`ray_coefficients`' sums for the spatial cubic basis (monomials of degree j at 1, 3, 6, 10 places
    from `degree_start[j]` = 0, 1, 4, 10), surface by surface: the same sums in the same order."""
    m0, m1, m2, m3 = mono[0], mono[1], mono[2], mono[3]
    m4, m5, m6, m7, m8, m9 = mono[4], mono[5], mono[6], mono[7], mono[8], mono[9]
    for s in range(columns.shape[1]):
        out[0, s] = 0.0 + columns[0, s] * m0
        out[1, s] = 0.0 + columns[1, s] * m1 + columns[2, s] * m2 + columns[3, s] * m3
        out[2, s] = (0.0 + columns[4, s] * m4 + columns[5, s] * m5 + columns[6, s] * m6 + columns[7, s] * m7
                     + columns[8, s] * m8 + columns[9, s] * m9)
        acc = 0.0
        for k in range(10, 20):
            acc += columns[k, s] * mono[k]
        out[3, s] = acc


@njit(cache=True, nogil=True, inline="always")
def ray_coefficients(columns, tree, degree_start, direction, mono, out):
    """out[j, s]: coefficient of t^j of polynomial s along the ray with this direction.

    `columns` are the Taylor-shifted coefficients with one row per monomial (`columns_of`), `tree`
    the basis' monomial tree (see `monomials.monomial_tree`), `mono` scratch.  The basis is graded
    (`monomials.degree_starts`), so each coefficient is a sum over one contiguous range of
    monomials; it is accumulated in monomial order with the surfaces innermost and contiguous (in
    `columns` and in `out`), so the sums of all surfaces advance together, in vector registers; a
    few surfaces of the spatial cubic basis are summed one by one instead (`FEW_SURFACES`).
    """
    monomial_values(tree, direction, mono)
    nsurf = columns.shape[1]
    if nsurf <= FEW_SURFACES and degree_start[4] == 20:  # the spatial cubic basis
        _few_cubic_rays(columns, mono, out)
        return
    for j in range(4):
        row = out[j]
        for s in range(nsurf):
            row[s] = 0.0
        for k in range(degree_start[j], degree_start[j + 1]):
            w = mono[k]
            coeffs = columns[k]
            for s in range(nsurf):
                row[s] += coeffs[s] * w


@njit(cache=True, nogil=True)
def _polish(c0, c1, c2, c3, t):
    for _ in range(2):
        f = ((c3 * t + c2) * t + c1) * t + c0
        g = (3.0 * c3 * t + 2.0 * c2) * t + c1
        if g == 0.0:
            break
        step = f / g
        t -= step
        if abs(step) <= 1e-16 * (1.0 + abs(t)):
            break
    return t


@njit(cache=True, nogil=True)
def _quadratic_roots(c0, c1, c2, out, at):
    """Real roots of c0 + c1 t + c2 t^2 (c2 != 0) into out[at:], without cancellation; returns their count."""
    disc = c1 * c1 - 4.0 * c2 * c0
    if disc < 0.0:
        return 0
    sq = math.sqrt(disc)
    qq = -0.5 * (c1 + sq) if c1 >= 0.0 else -0.5 * (c1 - sq)
    if qq == 0.0:
        out[at] = 0.0
        return 1
    out[at] = qq / c2
    out[at + 1] = c0 / qq
    return 2


@njit(cache=True, nogil=True)
def _ahead(t, scale):
    """A root that may lie ahead on a ray (t > 0 up to rounding): only such roots are worth polishing."""
    return t > -1e-9 * (1.0 + scale)


@njit(cache=True, nogil=True)
def _with_deflated(c0, c1, c2, c3, r, out):
    """One real root r of the cubic (polished), then the real roots of the quadratic left after
    dividing it out, polished too: returns the count in out[:3].

    The division runs from the constant term when r is the largest root in magnitude (|r|^3 >=
    |c0 / c3|, the cube of the roots' geometric mean) and from the leading term otherwise, the
    stable order in each case.  So the small roots of a nearly quadratic cubic (tiny c3: one huge
    root near -c2 / c3) come from a well-conditioned quadratic, not from the cubic formula's
    cancellation of huge terms.
    """
    r = _polish(c0, c1, c2, c3, r)
    out[0] = r
    if r == 0.0:
        q2, q1, q0 = c3, c2, c1
    elif abs(r) ** 3 * abs(c3) >= abs(c0):
        q0 = -c0 / r
        q1 = (q0 - c1) / r
        q2 = c3
    else:
        q2 = c3
        q1 = c2 + c3 * r
        q0 = c1 + q1 * r
    n = 1 + _quadratic_roots(q0, q1, q2, out, 1)
    scale = abs(c2 / c3)
    for k in range(1, n):
        if _ahead(out[k], scale):
            out[k] = _polish(c0, c1, c2, c3, out[k])
    return n


@njit(cache=True, nogil=True)
def real_roots(c0, c1, c2, c3, out):
    """Real roots of c0 + c1 t + c2 t^2 + c3 t^3 into out[:3]; returns their count.

    A cubic gives one root by Cardano's or the trigonometric formula (the largest in magnitude
    when there are three) and the others from the quadratic left after dividing it out.
    """
    big = max(abs(c0), abs(c1), abs(c2), abs(c3))
    if big == 0.0:
        return 0
    tol = DEGREE_DROP_TOL * big
    if abs(c3) > tol:
        a = c2 / c3
        b = c1 / c3
        c = c0 / c3
        p = b - a * a / 3.0
        q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
        shift = -a / 3.0
        disc = 0.25 * q * q + p * p * p / 27.0
        if disc > 0.0:
            sq = math.sqrt(disc)
            w = -0.5 * q - sq if q > 0.0 else -0.5 * q + sq
            uu = np.cbrt(w)
            y = uu - p / (3.0 * uu) if uu != 0.0 else 0.0
            return _with_deflated(c0, c1, c2, c3, y + shift, out)
        if p == 0.0:
            return _with_deflated(c0, c1, c2, c3, shift, out)
        rad = math.sqrt(-p / 3.0)
        arg = -q / (2.0 * rad * rad * rad)
        if arg > 1.0:
            arg = 1.0
        elif arg < -1.0:
            arg = -1.0
        phi = math.acos(arg) / 3.0
        largest = 0.0
        for k in range(3):
            t = 2.0 * rad * math.cos(phi - 2.0 * math.pi * k / 3.0) + shift
            if abs(t) > abs(largest):
                largest = t
        return _with_deflated(c0, c1, c2, c3, largest, out)
    if abs(c2) > tol:
        return _quadratic_roots(c0, c1, c2, out, 0)
    if abs(c1) > tol:
        out[0] = -c0 / c1
        return 1
    return 0


#: Slots of a closure-status cache (`status_cache`; a power of two) and the probes of one look-up.
STATUS_CACHE_SLOTS = 1024
STATUS_CACHE_PROBES = 16

#: Surfaces whose positive signs fit one int64 key (bit 63 stays clear: -1 marks an empty slot).
STATUS_CACHE_SURFACES = 62


@njit(cache=True, nogil=True)
def status_cache():
    """An empty closure-status cache (keys, status) for one set of closure tables.

    The closure status at a point is a function of the signs of the surfaces there alone; when no
    surface is exactly zero, the set of positive ones is the key, so the many points of a cast or
    a scan that lie in the same cell of the surfaces' arrangement need the closure test once.
    """
    return np.full(STATUS_CACHE_SLOTS, -1, dtype=np.int64), np.zeros(STATUS_CACHE_SLOTS, dtype=np.bool_)


@njit(cache=True, nogil=True, inline="always")
def status_at(ray, t, surface_index, sign, values, cache=None):
    """Closure status at parameter t along a ray with univariate coefficients `ray`.

    With a `status_cache` (valid for these closure tables only) the same answer, the closure test
    run once per sign pattern.
    """
    nsurf = ray.shape[1]
    key = 0
    keyed = nsurf <= STATUS_CACHE_SURFACES
    for s in range(nsurf):
        v = ((ray[3, s] * t + ray[2, s]) * t + ray[1, s]) * t + ray[0, s]
        values[s] = v
        if v > 0.0:
            key |= 1 << s
        elif not v < 0.0:
            keyed = False  # a zero (or NaN) value is "on the plane": not a sign pattern
    if cache is None or not keyed:
        return is_closure(values, surface_index, sign)
    keys, status = cache
    slot = (key ^ (key >> 10) ^ (key >> 20) ^ (key >> 30) ^ (key >> 40) ^ (key >> 50)) & (STATUS_CACHE_SLOTS - 1)
    for _ in range(STATUS_CACHE_PROBES):
        if keys[slot] == key:
            return status[slot]
        if keys[slot] == -1:
            keys[slot] = key
            status[slot] = is_closure(values, surface_index, sign)
            return status[slot]
        slot = (slot + 1) & (STATUS_CACHE_SLOTS - 1)
    return is_closure(values, surface_index, sign)


#: Bernstein coefficients closer to zero than this many rounding units of the polynomial's
#: size prove nothing (their sign may be rounding).
BERNSTEIN_MARGIN = 8.0 * 2.0 ** -52


@njit(cache=True, nogil=True)
def root_free(c0, c1, c2, c3, limit):
    """True when c0 + c1 t + c2 t^2 + c3 t^3 provably has no root in [0, limit].

    On [0, limit] the cubic is a convex combination of its four Bernstein coefficients, so it
    keeps the sign of c0 when all of them share it.  Never weaker than bounding each term at
    its worst, and ten flops instead of a root solve for most surfaces of a ray.
    """
    a1 = c1 * limit
    a2 = c2 * limit * limit
    a3 = c3 * limit * limit * limit
    margin = BERNSTEIN_MARGIN * (abs(c0) + abs(a1) + abs(a2) + abs(a3))
    b1 = c0 + a1 / 3.0
    b2 = c0 + (2.0 * a1 + a2) / 3.0
    b3 = c0 + a1 + a2 + a3
    if c0 > margin:
        return b1 > margin and b2 > margin and b3 > margin
    if c0 < -margin:
        return b1 < -margin and b2 < -margin and b3 < -margin
    return False


@njit(cache=True, nogil=True)
def ray_scratch(nsurfaces, nmono):
    """Work arrays of `ray_coefficients` and `first_crossing` for one caster: (ray, mono, roots, owner, values)."""
    return (np.empty((4, nsurfaces)), np.empty(nmono), np.empty(3 * nsurfaces + 3),
            np.empty(3 * nsurfaces + 3, dtype=np.int64), np.empty(nsurfaces))


@njit(cache=True, nogil=True, inline="always")
def first_crossing(ray, surface_index, sign, status0, roots, owner, values, limit, cache=None):
    """First t in (0, limit) where the closure status leaves `status0`, and the surface whose root it is.

    Returns (inf, -1) when the status does not change before `limit` (np.inf: anywhere on the
    ray).  A finite limit lets surfaces be skipped without solving them when a sign bound
    shows the cubic has no root in [0, limit] (`root_free`), and the status after a root
    is then sampled before the limit, where the skipped surfaces keep their sign.  Scratch:
    `roots` (float) and `owner` (int) hold 3 * nsurfaces + 3 values (the last three
    are per-surface scratch), `values` nsurfaces.  `surface_index`, `sign`: the closure tables
    over the surfaces (`surfaces.BoundarySurfaces`); `cache`: an optional `status_cache` for them.
    """
    nsurfaces = ray.shape[1]
    count = 0
    base = roots.shape[0] - 3
    tmp = roots[base:]
    bounded = limit < np.inf
    for s in range(nsurfaces):
        if bounded and root_free(ray[0, s], ray[1, s], ray[2, s], ray[3, s], limit):
            continue  # no root of this surface before the limit
        k = real_roots(ray[0, s], ray[1, s], ray[2, s], ray[3, s], tmp)
        for i in range(k):
            if tmp[i] > 0.0:
                insert_sorted(roots, owner, count, tmp[i], s)
                count += 1
    for k in range(count):
        t = roots[k]
        if t >= limit:
            break
        nxt = roots[k + 1] if k + 1 < count else t + 1.0 + t
        if nxt - t <= ROOT_MERGE_TOL:
            continue
        # any point between two roots has the status of the interval: one near t keeps away from
        # the huge spurious roots of a nearly vanishing leading coefficient (status noise there)
        # and, with a limit, before it (a skipped surface may change sign beyond)
        step = min(0.5 * (nxt - t), 0.5 * (1.0 + t))
        if bounded:
            step = min(step, 0.5 * (limit - t))
        if status_at(ray, t + step, surface_index, sign, values, cache) != status0:
            return t, owner[k]
    return np.inf, -1
