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
        cable = a - position - rb
        if robot.pattern.value == "2T" or robot.pattern.value == "3T":
            cols.append(cable)
        elif robot.pattern.value == "1R2T":
            cols.append(np.array([cable[0], cable[1], rb[0] * cable[1] - rb[1] * cable[0]]))
        else:  # 3R3T, and the full 6-row matrix of 2R3T
            cols.append(np.concatenate([cable, np.cross(rb, cable)]))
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


def near_reference_boundary(robot, rotation, point, dof: int, radius: float, rng=None) -> bool:
    """True when the independent closure test gives both answers within `radius` of `point`: the
    point is within `radius` of the reference's boundary, so a disagreement there is rounding."""
    rng = np.random.default_rng(0) if rng is None else rng
    dim = robot.dim
    dirs = np.vstack([np.eye(dim), -np.eye(dim), rng.normal(size=(8 * dim, dim))])
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    here = closure_reference(structure_matrix_metres(robot, rotation, point), dof)
    for f in (1.0, 0.5, 0.25):
        for d in dirs:
            if closure_reference(structure_matrix_metres(robot, rotation, point + f * radius * d), dof) != here:
                return True
    return False


def grid(lo, hi, count: int) -> np.ndarray:
    """Interior points of a regular count^dim grid over the box [lo, hi] (one point per row)."""
    axes = [np.linspace(low, high, count + 2)[1:-1] for low, high in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
