"""Independent references shared by the tests, written without the package's polynomials."""

from __future__ import annotations

import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"
BUNDLED = ["ipanema1.yaml", "planar4.yaml", "spatial8.yaml"]


def structure_matrix_metres(robot, rotation, position) -> np.ndarray:
    """Direct, unscaled, non-normalized structure matrix written independently of the package."""
    d = robot.dim
    rot = np.asarray(rotation)[:d, :d]
    cols = []
    for a, b in zip(robot.anchors, robot.platform):
        rb = rot @ b
        l = a - position - rb
        if robot.pattern.value == "2T" or robot.pattern.value == "3T":
            cols.append(l)
        elif robot.pattern.value == "1R2T":
            cols.append(np.array([l[0], l[1], rb[0] * l[1] - rb[1] * l[0]]))
        else:  # 3R3T, and the full 6-row matrix of 2R3T
            cols.append(np.concatenate([l, np.cross(rb, l)]))
    return np.array(cols).T


def closure_reference(matrix: np.ndarray, dof: int) -> bool:
    """Independent wrench-closure test: rank n and a strictly positive kernel vector (LP)."""
    from scipy.optimize import linprog

    sv = np.linalg.svd(matrix, compute_uv=False)
    if sv[0] == 0 or np.sum(sv > 1e-10 * sv[0]) < dof:
        return False
    m = matrix.shape[1]
    if matrix.shape[0] == dof and m == dof + 1:
        _, _, vt = np.linalg.svd(matrix)
        k = vt[-1]
        return bool(np.all(k > 0) or np.all(k < 0))
    res = linprog(np.zeros(m), A_eq=matrix, b_eq=np.zeros(matrix.shape[0]), bounds=[(1.0, None)] * m,
                  method="highs")
    return bool(res.status == 0)
