"""Identified polynomials reproduce directly computed minors (1e-9 relative)."""

import itertools

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.patterns import MotionPattern
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix
from cdpr_workspace.core.structure import basis_minor_tables, minor_subsets, minors_at_points, no_basis_tables

from references import BUNDLED, CONFIG, structure_matrix_metres

ORIENTATIONS = [(0, 0, 0), (0.05, -0.03, 0.1), (-0.1, 0.08, -0.2)]
VARIANTS = [(1.0, 0.0), (1.0, 1000.0), (50.0 / 4.0, 0.0), (0.5 / 4.0, -3.0)]  # scale, offset


def _robots():
    for name in BUNDLED + ["../test/data/robots/r7.yaml"]:
        yield name, load_robot(CONFIG / name)


def _direct_minors(robot, rotation, point):
    mat = structure_matrix_metres(robot, rotation, point)
    n = robot.pattern.dof
    return np.array([np.linalg.det(mat[:, list(c)]) for c in itertools.combinations(range(robot.num_cables), n)])


@pytest.mark.parametrize("scale, offset", VARIANTS)
@pytest.mark.parametrize("name, robot", list(_robots()))
def test_polynomials_match_direct_minors(name, robot, scale, offset):
    robot = robot.transformed(scale, np.full(robot.dim, offset))
    rng = np.random.default_rng(7)
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    for rpy in ORIENTATIONS:
        rot = rpy_to_matrix(0, 0, rpy[2]) if robot.pattern.planar else rpy_to_matrix(*rpy)
        model = build_model(robot, rot, subdivisions=0, planar_rays=8)
        points = rng.uniform(lo - 0.2 * (hi - lo), hi + 0.2 * (hi - lo), size=(25, robot.dim))
        poly = model.minor_values(points)
        if robot.pattern is MotionPattern.R2T3:
            # projected pattern: compare with the scaled structure kernel evaluated directly
            direct = np.empty_like(poly)
            # one LU per minor here (no shared basis), so this is a different computation
            no_basis = no_basis_tables()
            minors_at_points(model.polys.cs, model.polys.bs, model.polys.projection, 3, 5,
                             np.ascontiguousarray(model.to_scaled(points)), model.polys.subsets, no_basis, direct)
        else:
            s, rho = robot.frame_scale, robot.moment_scale
            nf = robot.dim
            nm = robot.pattern.dof - nf
            direct = np.array([_direct_minors(robot, rot, p) for p in points]) / (s ** nf * (s * rho) ** nm)
        err = np.max(np.abs(poly - direct)) / np.max(np.abs(direct))
        assert err < 1e-9, (name, scale, offset, rpy, err)


def test_ipanema_full_minors_vanish_identically():
    """The 6 x 6 minors of IPAnema 1 (Table I) vanish everywhere: why it is 2R3T."""
    robot = load_robot(CONFIG / "ipanema1.yaml")
    rng = np.random.default_rng(3)
    for _ in range(5):
        p = rng.uniform([0.5, 0.5, 0.5], [3.5, 2.5, 1.5])
        mat = structure_matrix_metres(robot, rpy_to_matrix(0.1, 0.2, 0.3), p)
        assert np.linalg.matrix_rank(mat, tol=1e-9 * np.abs(mat).max()) == 5


@pytest.mark.parametrize("n, m", [(2, 3), (3, 4), (3, 5), (5, 7), (6, 7), (6, 8)])
def test_shared_basis_minors_equal_one_lu_per_minor(n, m):
    from cdpr_workspace.core.structure import minors_via_basis

    rng = np.random.default_rng(n * 10 + m)
    subsets = minor_subsets(m, n)
    for trial in range(20):
        a = rng.normal(size=(n, m))
        if trial == 0:
            a[:, 1] = a[:, 0]  # singular basis block: must fall back, still right
        direct = np.array([np.linalg.det(a[:, list(s)]) for s in subsets])
        out = np.empty(len(subsets))
        minors_via_basis(a, *basis_minor_tables(m, n), subsets, np.empty((n, n)), np.empty((n, m - n)),
                         np.empty((n, n)), out)
        assert np.allclose(out, direct, rtol=1e-10, atol=1e-12 * np.abs(direct).max())
