"""Identified polynomials reproduce directly computed minors (1e-9 relative)."""

import itertools

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.patterns import MotionPattern
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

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
        s, rho = robot.frame_scale, robot.moment_scale
        if robot.pattern is MotionPattern.R2T3:
            _check_projected_minors(robot, rot, points, poly, s, rho, (name, scale, offset, rpy))
            continue
        nf = robot.dim
        nm = robot.pattern.dof - nf
        direct = np.array([_direct_minors(robot, rot, p) for p in points]) / (s ** nf * (s * rho) ** nm)
        err = np.max(np.abs(poly - direct)) / np.max(np.abs(direct))
        assert err < 1e-9, (name, scale, offset, rpy, err)


def _check_projected_minors(robot, rotation, points, poly, s, rho, where):
    """2R3T: the columns of the full 6-row matrix span a 5-D subspace fixed by the orientation, and
    a projected 5 x 5 minor is, up to one constant factor of that orientation, the 5-volume of its six
    columns: the product of the singular values of the 6 x 5 block A_S (force rows / s, moment rows / (s rho))."""
    scaling = np.array([1 / s] * 3 + [1 / (s * rho)] * 3)[:, None]
    volumes = []
    for p in points:
        mat = scaling * structure_matrix_metres(robot, rotation, p)
        assert np.linalg.matrix_rank(mat, tol=1e-9 * np.abs(mat).max()) == 5, where
        volumes.append([np.prod(np.linalg.svd(mat[:, list(c)], compute_uv=False))
                        for c in itertools.combinations(range(robot.num_cables), 5)])
    volumes = np.array(volumes)
    vanishing = volumes < 1e-9 * volumes.max()
    assert np.all(np.abs(poly[vanishing]) < 1e-9 * np.abs(poly).max()), where  # the same minors vanish
    ratio = np.abs(poly[~vanishing]) / volumes[~vanishing]
    assert ratio.max() / ratio.min() - 1 < 1e-8, (where, ratio.min(), ratio.max())


def test_every_form_of_the_rotation_gets_the_same_coefficients():
    """identify calls its kernel's entry point without type checks (`core.dispatch`): a Fortran-ordered,
    read-only or nested-list rotation must reach it as the C-ordered writable copy it was resolved for."""
    from cdpr_workspace.core.polynomials import identify

    robot = load_robot(CONFIG / "ipanema1.yaml")
    rot = rpy_to_matrix(0.05, -0.04, 0.08)
    ref = identify(robot, rot)
    frozen = rot.copy()
    frozen.setflags(write=False)
    for r in (np.asfortranarray(rot), frozen, rot.tolist()):
        got = identify(robot, r)
        assert np.array_equal(got.coeffs, ref.coeffs) and np.array_equal(got.structural_zero, ref.structural_zero)
        assert np.array_equal(got.projection, ref.projection) and np.array_equal(got.cs, ref.cs)
    assert not np.array_equal(ref.coeffs, identify(robot, rot.T).coeffs)  # the layout is not lost on the way
    with pytest.raises(ValueError, match="3 x 3"):
        identify(robot, np.eye(2))
