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

import numpy as np
from numba import njit

from .linalg import back_substitute, eliminate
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


@njit(cache=True, nogil=True)
def fill_structure(cs, bs, projection, code, u, out):
    """Fill `out` (n x m) with the scaled structure matrix at scaled position u."""
    m = cs.shape[0]
    for i in range(m):
        if code == 0:  # 2T
            out[0, i] = cs[i, 0] - u[0]
            out[1, i] = cs[i, 1] - u[1]
        elif code == 1:  # 1R2T
            lx = cs[i, 0] - u[0]
            ly = cs[i, 1] - u[1]
            out[0, i] = lx
            out[1, i] = ly
            out[2, i] = bs[i, 0] * ly - bs[i, 1] * lx
        else:
            lx = cs[i, 0] - u[0]
            ly = cs[i, 1] - u[1]
            lz = cs[i, 2] - u[2]
            if code == 2:  # 3T
                out[0, i] = lx
                out[1, i] = ly
                out[2, i] = lz
            else:
                mx = bs[i, 1] * lz - bs[i, 2] * ly
                my = bs[i, 2] * lx - bs[i, 0] * lz
                mz = bs[i, 0] * ly - bs[i, 1] * lx
                if code == 4:  # 3R3T
                    out[0, i] = lx
                    out[1, i] = ly
                    out[2, i] = lz
                    out[3, i] = mx
                    out[4, i] = my
                    out[5, i] = mz
                else:  # 2R3T: 5 rows, projected
                    for k in range(5):
                        out[k, i] = (projection[k, 0] * lx + projection[k, 1] * ly
                                     + projection[k, 2] * lz + projection[k, 3] * mx
                                     + projection[k, 4] * my + projection[k, 5] * mz)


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
def minors_at_points(cs, bs, projection, code, dof, points, subsets, tables, out):
    """Minors at many scaled positions: out[p, s] for point p and subset s.

    `tables` = (ks, rows, cols, signs) from `basis_minor_tables`, or arrays of
    length 0 to compute every minor by its own LU.  Returns the largest column
    norm met (the scale of the Hadamard bound of every minor).
    """
    m = cs.shape[0]
    mat = np.empty((dof, m))
    work = np.empty((dof, dof))
    lu = np.empty((dof, dof))
    rhs = np.empty((dof, max(m - dof, 1)))
    ks, rows, cols, signs = tables
    largest = 0.0
    for p in range(points.shape[0]):
        fill_structure(cs, bs, projection, code, points[p], mat)
        for j in range(m):
            norm = 0.0
            for i in range(dof):
                norm += mat[i, j] * mat[i, j]
            largest = max(largest, norm)
        if ks.shape[0] > 0:
            minors_via_basis(mat, ks, rows, cols, signs, subsets, lu, rhs, work, out[p])
        else:
            minors_of(mat, subsets, work, out[p])
    return math.sqrt(largest)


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


def oriented_columns(robot, rotation: np.ndarray, compiled: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled per-cable data for one orientation: (cs, bs, projection).

    cs_i = (a_i - R b_i - c0) / s so that l_i / s = cs_i - u, bs_i = R b_i / rho,
    and for 2R3T the 5 x 6 projection onto the complement of the twist
    "rotation about the platform line" (it depends on R only, so the minors
    stay polynomials in r).  `rotation` is 3 x 3; planar robots use its
    upper-left 2 x 2 block.  `compiled=False` runs the kernel's Python source instead.
    """
    d = robot.dim
    rot = np.ascontiguousarray(np.asarray(rotation, dtype=float)[:d, :d])
    rho = robot.moment_scale
    cs = np.empty((robot.num_cables, d))
    bs = np.empty((robot.num_cables, d))
    orient = _orient if compiled else _orient.py_func
    orient(robot.anchors, robot.platform, rot, robot.frame_center, robot.frame_scale, rho, cs, bs)
    projection = np.zeros((5, 6))
    if robot.pattern is MotionPattern.R2T3:
        # the complement of the rotated twist is the rotated complement (blockdiag(R, R) is orthogonal)
        basis = robot.twist_complement
        projection[:, :3] = (rot @ basis[:3]).T
        projection[:, 3:] = (rot @ basis[3:]).T
    return cs, bs, projection


def structure_matrix_uncompiled(robot, rotation: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The scaled structure matrix at scaled position `u`, from the kernels' Python source.

    For one-off checks that must not compile the kernels, such as validating a robot file.
    """
    cs, bs, projection = oriented_columns(robot, rotation, compiled=False)
    out = np.empty((robot.pattern.dof, robot.num_cables))
    fill_structure.py_func(cs, bs, projection, PATTERN_CODE[robot.pattern], np.asarray(u, dtype=float), out)
    return out


def no_basis_tables():
    """Empty tables: every minor gets its own LU."""
    return (np.zeros(0, dtype=np.int64), np.zeros((0, 2), dtype=np.int64), np.zeros((0, 2), dtype=np.int64),
            np.zeros(0))


def basis_minor_tables(num_cables: int, dof: int):
    """Tables expressing every maximal minor through one basis of the first n columns.

    With A = [A1 A2] and C = A1^-1 A2, the minor of the sorted subset S equals
    det(A1) * sign * det(C[R, J]), where J are the columns of S beyond n
    (k = |J| <= 2 here), R the rows of the first n columns *not* in S.
    Returns (k, rows, cols, sign) arrays; empty ones when m - n > 2 (then every
    minor gets its own LU).
    """
    if num_cables - dof > 2:
        return no_basis_tables()
    subsets = minor_subsets(num_cables, dof)
    ks = np.zeros(len(subsets), dtype=np.int64)
    rows = np.zeros((len(subsets), 2), dtype=np.int64)
    cols = np.zeros((len(subsets), 2), dtype=np.int64)
    signs = np.ones(len(subsets))
    for s, sub in enumerate(subsets):
        kept = [c for c in sub if c < dof]
        extra = [c - dof for c in sub if c >= dof]
        missing = [r for r in range(dof) if r not in kept]
        k = len(extra)
        ks[s] = k
        rows[s, :k] = missing
        cols[s, :k] = extra
        # det([e_kept, C_extra]): move the kept rows to the top, in order
        signs[s] = (-1.0) ** sum(kr - i for i, kr in enumerate(kept))
    return ks, rows, cols, signs


@functools.lru_cache(maxsize=None)
def basis_tables_for(num_cables: int, dof: int):
    """Cached `basis_minor_tables`."""
    return basis_minor_tables(num_cables, dof)


@njit(cache=True, nogil=True)
def minors_via_basis(mat, ks, rows, cols, signs, subsets, lu, rhs, work, out):
    """All maximal minors of `mat` (n x m, m - n <= 2) from one LU of its first n columns.

    Falls back to one LU per minor when that basis is (nearly) singular.
    Returns True when the basis path was used.
    """
    n, m = mat.shape
    extra = m - n
    for i in range(n):
        for j in range(n):
            lu[i, j] = mat[i, j]
        for j in range(extra):
            rhs[i, j] = mat[i, n + j]
    # Hadamard bound of the basis block, to judge its conditioning
    bound = 1.0
    for j in range(n):
        norm = 0.0
        for i in range(n):
            norm += lu[i, j] * lu[i, j]
        bound *= math.sqrt(norm)
    det = eliminate(lu, n, rhs, extra)
    if not (abs(det) > 1e-6 * bound):
        minors_of(mat, subsets, work, out)
        return False
    back_substitute(lu, n, rhs, extra)  # rhs <- C = A1^-1 A2
    for s in range(ks.shape[0]):
        k = ks[s]
        if k == 0:
            out[s] = det
        elif k == 1:
            out[s] = signs[s] * det * rhs[rows[s, 0], cols[s, 0]]
        else:
            out[s] = signs[s] * det * (rhs[rows[s, 0], cols[s, 0]] * rhs[rows[s, 1], cols[s, 1]]
                                       - rhs[rows[s, 0], cols[s, 1]] * rhs[rows[s, 1], cols[s, 0]])
    return True
