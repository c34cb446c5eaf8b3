"""Non-normalized structure matrix of a cable robot and its maximal minors.

Column i of the structure matrix is the wrench of a unit of cable length
vector l_i = a_i - r - R b_i:  [l_i ; (R b_i) x l_i]  (3R3T), with the rows of
the other motion patterns taken from it (force rows only for 2T/3T, the z
moment for 1R2T, a projection onto the 5-D complement of the uncontrollable
twist for 2R3T).  The core works in a *scaled frame*: positions
u = (r - c0) / s, force rows divided by s and moment rows by s * rho, which
multiplies every minor by one constant and keeps conditioning independent of
where the frame origin is or how big the robot is.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .linalg import back_substitute, eliminate, swap_rows
from .patterns import MotionPattern

PATTERN_CODE = {
    MotionPattern.T2: 0,
    MotionPattern.R1T2: 1,
    MotionPattern.T3: 2,
    MotionPattern.R2T3: 3,
    MotionPattern.R3T3: 4,
}


def minor_subsets(num_cables: int, dof: int) -> np.ndarray:
    """All sorted column subsets of size n (one row per maximal minor)."""
    return np.array(list(itertools.combinations(range(num_cables), dof)), dtype=np.int64)


@functools.lru_cache(maxsize=None)
def minor_subsets_for(num_cables: int, dof: int) -> np.ndarray:
    """Cached `minor_subsets` (read-only)."""
    out = minor_subsets(num_cables, dof)
    out.setflags(write=False)
    return out


@njit(cache=True, nogil=True, inline="always")
def wrench_rows(code, projection, bx, by, bz, vx, vy, vz, out, k):
    """out[:, k] = the wrench [v; b x v] of a cable vector v at scaled platform point b, reduced to the rows
    of the pattern (`PATTERN_CODE`; planar: z zero).  Linear in v: the structure matrix's columns, the unit
    wrenches of the feasible kind and their rates alike."""
    mx = by * vz - bz * vy
    my = bz * vx - bx * vz
    mz = bx * vy - by * vx
    if code == 0:  # 2T
        out[0, k] = vx
        out[1, k] = vy
    elif code == 1:  # 1R2T
        out[0, k] = vx
        out[1, k] = vy
        out[2, k] = mz
    elif code == 2 or code == 4:  # 3T, and 3R3T with its moments
        out[0, k] = vx
        out[1, k] = vy
        out[2, k] = vz
        if code == 4:
            out[3, k] = mx
            out[4, k] = my
            out[5, k] = mz
    else:  # 2R3T: projected onto the complement of the platform-line twist (5 orthonormal rows)
        for r in range(5):
            out[r, k] = (projection[r, 0] * vx + projection[r, 1] * vy + projection[r, 2] * vz
                         + projection[r, 3] * mx + projection[r, 4] * my + projection[r, 5] * mz)


@njit(cache=True, nogil=True, inline="always")
def fill_structure(cs, bs, projection, code, u, out):
    """Fill `out` (n x m) with the scaled structure matrix at scaled position u."""
    for i in range(cs.shape[0]):
        if code <= 1:  # planar
            wrench_rows(code, projection, bs[i, 0], bs[i, 1], 0.0, cs[i, 0] - u[0], cs[i, 1] - u[1], 0.0, out, i)
        else:
            wrench_rows(code, projection, bs[i, 0], bs[i, 1], bs[i, 2], cs[i, 0] - u[0], cs[i, 1] - u[1],
                        cs[i, 2] - u[2], out, i)


@njit(cache=True, nogil=True)
def det_inplace(a):
    """Determinant by Gaussian elimination with partial pivoting; destroys `a`."""
    return eliminate(a, a.shape[0], a[:, :0], 0)


@njit(cache=True, nogil=True)
def minors_of(mat, subsets, work, out):
    """All maximal minors of `mat` (n x m) for the column subsets, into `out`."""
    n = mat.shape[0]
    for s in range(subsets.shape[0]):
        for j in range(n):
            col = subsets[s, j]
            for i in range(n):
                work[i, j] = mat[i, col]
        out[s] = det_inplace(work)


@njit(cache=True, nogil=True)
def _orient(anchors, platform, rot, center, scale, rho, cs, bs):
    """cs_i = (a_i - R b_i - c0) / s and bs_i = R b_i / rho."""
    m, d = anchors.shape
    for i in range(m):
        for r in range(d):
            rb = 0.0
            for c in range(d):
                rb += rot[r, c] * platform[i, c]
            cs[i, r] = (anchors[i, r] - rb - center[r]) / scale
            bs[i, r] = rb / rho


@njit(cache=True, nogil=True)
def _project(rot, complement, projection):
    """projection (5 x 6) = the rows of blockdiag(R, R) @ complement, i.e. [(R B_f)^T, (R B_m)^T]."""
    for k in range(5):
        for r in range(3):
            f = 0.0
            mo = 0.0
            for c in range(3):
                f += rot[r, c] * complement[c, k]
                mo += rot[r, c] * complement[3 + c, k]
            projection[k, r] = f
            projection[k, 3 + r] = mo


def oriented_columns(robot, rotation: np.ndarray, compiled: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled per-cable data for one orientation: (cs, bs, projection).

    cs_i = (a_i - R b_i - c0) / s so that l_i / s = cs_i - u, bs_i = R b_i / rho,
    and for 2R3T the 5 x 6 projection onto the complement of the twist
    "rotation about the platform line" (it depends on R only, so the minors
    stay polynomials in r; the complement of the rotated twist is the rotated
    complement, blockdiag(R, R) being orthogonal).  `rotation` is 3 x 3; planar
    robots use its upper-left 2 x 2 block.  `compiled=False` runs the kernel's Python source instead.
    """
    d = robot.dim
    rot = np.array(np.asarray(rotation, dtype=float)[:d, :d])  # a writable copy: one kernel signature for any pose
    cs = np.empty((robot.num_cables, d))
    bs = np.empty((robot.num_cables, d))
    projection = np.zeros((5, 6))
    orient, project = (_orient, _project) if compiled else (_orient.py_func, _project.py_func)
    orient(robot.anchors, robot.platform, rot, robot.frame_center, robot.frame_scale, robot.moment_scale, cs, bs)
    if robot.pattern is MotionPattern.R2T3:
        project(rot, robot.twist_complement, projection)
    return cs, bs, projection


def structure_matrix_uncompiled(robot, rotation: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The scaled structure matrix at scaled position `u`, from the kernels' Python source.

    For one-off checks that must not compile the kernels, such as validating a robot file.
    """
    cs, bs, projection = oriented_columns(robot, rotation, compiled=False)
    out = np.empty((robot.pattern.dof, robot.num_cables))
    b, v = np.zeros((robot.num_cables, 3)), np.zeros((robot.num_cables, 3))  # planar: z zero
    b[:, :robot.dim], v[:, :robot.dim] = bs, cs - np.asarray(u, dtype=float)
    for i in range(robot.num_cables):  # `fill_structure`'s loop, on `wrench_rows`'s Python source
        wrench_rows.py_func(PATTERN_CODE[robot.pattern], projection, *b[i], *v[i], out, i)
    return out


class MinorTables(NamedTuple):
    """Every maximal minor of an n x m matrix (m - n <= 2) through one basis of n of its columns.

    Basis b is the column subset `subsets[b]`; with A_B those columns (sorted), A_N the others
    (sorted) and C = A_B^-1 A_N, the minor of subset s is det(A_B) * sign[b, s] * det(C[R, J]),
    J the k = ks[b, s] columns of s outside the basis (positions in N, `cols`), R the k basis
    positions not in s (`rows`).  Empty arrays when m - n > 2 (then every minor gets its own LU).
    """

    ks: np.ndarray        # (nbases, nminors) int64
    rows: np.ndarray      # (nbases, nminors, 2) int64
    cols: np.ndarray      # (nbases, nminors, 2) int64
    signs: np.ndarray     # (nbases, nminors) float64
    nonbasic: np.ndarray  # (nbases, m - n) int64, the columns outside basis b, sorted


def _parity(seq) -> int:
    """+1 or -1: the sign of the permutation that sorts `seq` (distinct values)."""
    inversions = sum(1 for i in range(len(seq)) for j in range(i + 1, len(seq)) if seq[i] > seq[j])
    return -1 if inversions % 2 else 1


def basis_minor_tables(num_cables: int, dof: int) -> MinorTables:
    """The `MinorTables` of every basis choice (every n-subset of the m columns).

    Relabel the basis columns 0..n-1 and the others n..m-1 (both in order): the columns of s
    become the sequence T, and A_S = A_B [I C][:, T].  Sorting T costs its parity, and for sorted
    T, det([I C][:, T]) = (-1)^(sum of (kept row - its place)) det(C[R, J]) (the kept unit rows
    moved to the top, in order).
    """
    if num_cables - dof > 2:
        empty = np.zeros((0, 0), dtype=np.int64)
        return MinorTables(empty, np.zeros((0, 0, 2), dtype=np.int64), np.zeros((0, 0, 2), dtype=np.int64),
                           np.zeros((0, 0)), empty)
    subsets = minor_subsets(num_cables, dof)
    nsub, extra = len(subsets), num_cables - dof
    ks = np.zeros((nsub, nsub), dtype=np.int64)
    rows = np.zeros((nsub, nsub, 2), dtype=np.int64)
    cols = np.zeros((nsub, nsub, 2), dtype=np.int64)
    signs = np.ones((nsub, nsub))
    nonbasic = np.zeros((nsub, extra), dtype=np.int64)
    for b, basis in enumerate(subsets.tolist()):
        others = [c for c in range(num_cables) if c not in basis]
        nonbasic[b] = others
        label = {c: i for i, c in enumerate(basis)} | {c: dof + j for j, c in enumerate(others)}
        for s, sub in enumerate(subsets.tolist()):
            seq = [label[c] for c in sub]
            kept = sorted(t for t in seq if t < dof)
            outside = sorted(t - dof for t in seq if t >= dof)
            missing = [r for r in range(dof) if r not in kept]
            k = len(outside)
            ks[b, s] = k
            rows[b, s, :k] = missing
            cols[b, s, :k] = outside
            signs[b, s] = _parity(seq) * (-1.0) ** sum(kr - i for i, kr in enumerate(kept))
    return MinorTables(ks, rows, cols, signs, nonbasic)


@functools.lru_cache(maxsize=None)
def basis_tables_for(num_cables: int, dof: int) -> MinorTables:
    """Cached `basis_minor_tables` (read-only)."""
    tables = basis_minor_tables(num_cables, dof)
    for arr in tables:
        arr.setflags(write=False)
    return tables


#: A basis block whose determinant is below this fraction of its Hadamard bound (product of its
#: column norms) is too ill-conditioned to give the other minors from its solve.
BASIS_CONDITION_TOL = 1e-6


@njit(cache=True, nogil=True)
def _pivot_basis(mat, subsets, lu):
    """Index (into `subsets`) of the n columns that Gaussian elimination with complete pivoting
    picks from `mat` (n x m): a well-conditioned basis whenever `mat` has full rank.  `lu` (n x m)
    is scratch."""
    n, m = mat.shape
    for i in range(n):
        for j in range(m):
            lu[i, j] = mat[i, j]
    chosen = np.zeros(m, dtype=np.bool_)
    for k in range(n):
        best = -1.0
        pr = k
        pc = 0
        for j in range(m):
            if chosen[j]:
                continue
            for i in range(k, n):
                v = abs(lu[i, j])
                if v > best:
                    best = v
                    pr = i
                    pc = j
        chosen[pc] = True
        swap_rows(lu, k, pr, 0, m)
        if best == 0.0:
            continue
        for i in range(k + 1, n):
            f = lu[i, pc] / lu[k, pc]
            for j in range(m):
                lu[i, j] -= f * lu[k, j]
    for b in range(subsets.shape[0]):
        hit = True
        for j in range(n):
            if not chosen[subsets[b, j]]:
                hit = False
                break
        if hit:
            return b
    return 0


@njit(cache=True, nogil=True, inline="always")
def _minors_from_basis(mat, tables, subsets, b, lu, rhs, out):
    """All maximal minors of `mat` through basis `subsets[b]`; False (out untouched) when that
    basis block is ill-conditioned (see `BASIS_CONDITION_TOL`)."""
    n = mat.shape[0]
    extra = tables.nonbasic.shape[1]
    for j in range(n):
        col = subsets[b, j]
        for i in range(n):
            lu[i, j] = mat[i, col]
    for j in range(extra):
        col = tables.nonbasic[b, j]
        for i in range(n):
            rhs[i, j] = mat[i, col]
    bound = 1.0
    for j in range(n):
        norm = 0.0
        for i in range(n):
            norm += lu[i, j] * lu[i, j]
        bound *= math.sqrt(norm)
    det = eliminate(lu, n, rhs, extra)
    if not (abs(det) > BASIS_CONDITION_TOL * bound):
        return False
    back_substitute(lu, n, rhs, extra)  # rhs <- C = A_B^-1 A_N
    ks, rows, cols, signs = tables.ks, tables.rows, tables.cols, tables.signs
    for s in range(ks.shape[1]):
        k = ks[b, s]
        if k == 0:
            out[s] = det
        elif k == 1:
            out[s] = signs[b, s] * det * rhs[rows[b, s, 0], cols[b, s, 0]]
        else:
            out[s] = signs[b, s] * det * (rhs[rows[b, s, 0], cols[b, s, 0]] * rhs[rows[b, s, 1], cols[b, s, 1]]
                                          - rhs[rows[b, s, 0], cols[b, s, 1]] * rhs[rows[b, s, 1], cols[b, s, 0]])
    return True


@njit(cache=True, nogil=True)
def _minors_pivoted(mat, tables, subsets, first, lu, rhs, work, out):
    """The minors when the basis tried first is ill-conditioned: through the basis that complete
    pivoting picks, or, when that one is too (a nearly rank-deficient matrix), one LU per minor.
    Returns the index of the basis used, -1 for one LU per minor."""
    b = _pivot_basis(mat, subsets, lu)
    if b != first and _minors_from_basis(mat, tables, subsets, b, lu, rhs, out):
        return b
    minors_of(mat, subsets, work, out)
    return -1


@njit(cache=True, nogil=True)
def minors_via_basis(mat, tables, subsets, first, lu, rhs, work, out):
    """All maximal minors of `mat` (n x m, m - n <= 2) from one solve with a basis of n columns (one
    matrix; `minors_at_points` runs the same steps for many matrices at once).

    Basis `first` (an index into `subsets`) is tried first, then `_minors_pivoted`.  `lu` is n x m scratch, `rhs`
    n x (m - n), `work` n x n.  Returns the index of the basis used, -1 for one LU per minor.
    """
    if _minors_from_basis(mat, tables, subsets, first, lu, rhs, out):
        return first
    return _minors_pivoted(mat, tables, subsets, first, lu, rhs, work, out)


@njit(cache=True, nogil=True)
def minors_at_points(cs, bs, projection, code, dof, points, subsets, tables, first, out):
    """Minors at many scaled positions: out[s, p] for subset s and point p.

    `tables`: the `MinorTables` of the matrix size (empty ones: every minor by its own LU), `first`
    the basis tried first (see `first_basis`).  With tables, the solve through basis `first` runs for
    every point at once (`_basis_solves`); a point where that basis is ill-conditioned takes
    `_minors_pivoted`.  Returns the largest column norm met (the scale of the Hadamard bound of every
    minor).
    """
    m = cs.shape[0]
    npts = points.shape[0]
    if tables.ks.shape[0] == 0:
        mat = np.empty((dof, m))
        work = np.empty((dof, dof))
        single = np.empty(subsets.shape[0])
        largest = 0.0
        for p in range(npts):
            fill_structure(cs, bs, projection, code, points[p], mat)
            for j in range(m):
                norm = 0.0
                for i in range(dof):
                    norm += mat[i, j] * mat[i, j]
                largest = max(largest, norm)
            minors_of(mat, subsets, work, single)
            for s in range(subsets.shape[0]):
                out[s, p] = single[s]
        return math.sqrt(largest)
    cols = np.empty((dof, m, npts))  # the basis columns then the others, of every point (point innermost)
    scratch = np.empty((3, npts))  # determinant, Hadamard bound of the basis block, row factors
    largest = _gather_columns(cs, bs, projection, code, points, subsets[first], tables.nonbasic[first], cols,
                              scratch[1])
    _basis_solves(cols, dof, scratch[0], scratch[2])
    _minors_of_solves(cols, tables, first, scratch[0], out)
    for p in range(npts):
        if not (abs(scratch[0, p]) > BASIS_CONDITION_TOL * scratch[1, p]):  # as `_minors_from_basis` decides
            mat = np.empty((dof, m))  # allocated only where needed: most calls have no such point
            work = np.empty((dof, dof))
            lu = np.empty((dof, m))
            rhs = np.empty((dof, max(m - dof, 1)))
            single = np.empty(subsets.shape[0])
            fill_structure(cs, bs, projection, code, points[p], mat)
            _minors_pivoted(mat, tables, subsets, first, lu, rhs, work, single)
            for s in range(subsets.shape[0]):
                out[s, p] = single[s]
    return largest


@njit(cache=True, nogil=True)
def _gather_columns(cs, bs, projection, code, points, basis, nonbasic, cols, bound):
    """cols[:, :, p] = the structure matrix at point p, columns `basis` then `nonbasic`; bound[p] = the
    product of the basis columns' norms (`_minors_from_basis`'s).  Returns the largest column norm.

    The cables are put in that order once, so each point's matrix is filled in place."""
    n = basis.shape[0]
    m = cs.shape[0]
    extra = nonbasic.shape[0]
    order = np.empty(m, dtype=np.int64)
    order[:n] = basis
    order[n:] = nonbasic[:extra]
    cs_in = np.empty_like(cs)
    bs_in = np.empty_like(bs)
    for j in range(m):
        for r in range(cs.shape[1]):
            cs_in[j, r] = cs[order[j], r]
            bs_in[j, r] = bs[order[j], r]
    largest = 0.0
    for p in range(points.shape[0]):
        at = cols[:, :, p]
        fill_structure(cs_in, bs_in, projection, code, points[p], at)
        prod = 1.0
        for j in range(m):
            norm = 0.0  # summed over the rows in order, as `_minors_from_basis` sums it
            for i in range(n):
                norm += at[i, j] * at[i, j]
            largest = max(largest, norm)
            if j < n:
                prod *= math.sqrt(norm)
        bound[p] = prod
    return math.sqrt(largest)


@njit(cache=True, nogil=True)
def _basis_solves(cols, n, det, factor):
    """For every point p: `linalg.eliminate` of the basis block cols[:, :n, p] with the other columns
    as right-hand sides, then `linalg.back_substitute`: the same operations on each point's numbers,
    run with the point innermost so that every point's step goes at once.  det[p] is the block's
    determinant, 0.0 at a zero pivot (that point's columns are then garbage: `minors_at_points`
    recomputes it).  `factor` (points) is scratch."""
    ncols = cols.shape[1]
    npts = cols.shape[2]
    for p in range(npts):
        det[p] = 1.0
    for k in range(n):
        for p in range(npts):
            pr = k
            best = abs(cols[k, k, p])
            for i in range(k + 1, n):
                v = abs(cols[i, k, p])
                if v > best:
                    best = v
                    pr = i
            if best == 0.0:
                det[p] = 0.0
                cols[k, k, p] = 1.0  # any nonzero pivot: this point is recomputed anyway
                continue
            if pr != k:
                for j in range(k, ncols):
                    t = cols[k, j, p]
                    cols[k, j, p] = cols[pr, j, p]
                    cols[pr, j, p] = t
                det[p] = -det[p]
            det[p] *= cols[k, k, p]
        pivot = cols[k, k]
        for i in range(k + 1, n):
            row = cols[i]
            for p in range(npts):
                factor[p] = row[k, p] / pivot[p]
            for j in range(k + 1, ncols):
                upper = cols[k, j]
                lower = row[j]
                for p in range(npts):
                    lower[p] -= factor[p] * upper[p]
    for j in range(n, ncols):
        for i in range(n - 1, -1, -1):
            acc = cols[i, j]
            for c in range(i + 1, n):
                a = cols[i, c]
                x = cols[c, j]
                for p in range(npts):
                    acc[p] -= a[p] * x[p]
            diag = cols[i, i]
            for p in range(npts):
                acc[p] = acc[p] / diag[p]


@njit(cache=True, nogil=True)
def _minors_of_solves(cols, tables, b, det, out):
    """out[s, p] = minor s at point p from the solves of `_basis_solves` through basis b
    (`_minors_from_basis`'s formulas: C = cols[:, n:, p])."""
    n = cols.shape[0]
    npts = cols.shape[2]
    ks, rows, cc, signs = tables.ks, tables.rows, tables.cols, tables.signs
    for s in range(ks.shape[1]):
        k = ks[b, s]
        dest = out[s]
        if k == 0:
            for p in range(npts):
                dest[p] = det[p]
        elif k == 1:
            sign = signs[b, s]
            x = cols[rows[b, s, 0], n + cc[b, s, 0]]
            for p in range(npts):
                dest[p] = sign * det[p] * x[p]
        else:
            sign = signs[b, s]
            x00 = cols[rows[b, s, 0], n + cc[b, s, 0]]
            x11 = cols[rows[b, s, 1], n + cc[b, s, 1]]
            x01 = cols[rows[b, s, 0], n + cc[b, s, 1]]
            x10 = cols[rows[b, s, 1], n + cc[b, s, 0]]
            for p in range(npts):
                dest[p] = sign * det[p] * (x00[p] * x11[p] - x01[p] * x10[p])


def first_basis(robot, stencil: np.ndarray) -> int:
    """The basis (index into the minor subsets) to try first at every stencil point: the first n
    columns when they are well-conditioned at every point of `stencil` at the home orientation,
    else the basis whose worst conditioning there is best (IPAnema 1: its first five columns are
    nearly dependent at a quarter of the stencil).  Other orientations fall back as needed."""
    n, m = robot.pattern.dof, robot.num_cables
    if m - n > 2:
        return 0
    cs, bs, projection = oriented_columns(robot, np.eye(3))
    mats = np.empty((stencil.shape[0], n, m))
    for p in range(stencil.shape[0]):
        fill_structure(cs, bs, projection, PATTERN_CODE[robot.pattern], np.ascontiguousarray(stencil[p]), mats[p])
    worst = []
    for sub in minor_subsets_for(m, n):
        block = mats[:, :, sub]
        with np.errstate(invalid="ignore", divide="ignore"):  # a zero column: no basis (ratio 0)
            ratio = np.abs(np.linalg.det(block)) / np.prod(np.linalg.norm(block, axis=1), axis=1)
        worst.append(float(np.where(np.isfinite(ratio), ratio, 0.0).min()))
    return 0 if worst[0] > BASIS_CONDITION_TOL else int(np.argmax(worst))
