"""Robot files: bundled ones load, bad ones give clear errors naming the field."""

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml

from cdpr_workspace.core.errors import RobotFileError
from cdpr_workspace.core.patterns import MotionPattern
from cdpr_workspace.core.robot import load_robot, robot_from_dict
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import BUNDLED, CONFIG, structure_matrix_metres

ALL_ROBOTS = BUNDLED + ["suspended8.yaml", "../test/data/robots/r7.yaml"]


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_robots_load(name):
    robot = load_robot(CONFIG / name)
    assert robot.num_cables >= robot.pattern.min_cables


def test_ipanema1_is_table_one_and_2r3t():
    robot = load_robot(CONFIG / "ipanema1.yaml")
    assert robot.pattern is MotionPattern.R2T3
    assert robot.anchors.tolist()[2] == [4.0, 3.0, 0.0]
    assert robot.platform.tolist()[0] == [-0.125, 0.0, 0.0]


def test_ipanema_full_structure_matrix_has_rank_five():
    """The 6 x 6 minors of IPAnema 1 (Table I) vanish everywhere: why it is 2R3T."""
    robot = load_robot(CONFIG / "ipanema1.yaml")
    rng = np.random.default_rng(3)
    for _ in range(5):
        p = rng.uniform([0.5, 0.5, 0.5], [3.5, 2.5, 1.5])
        mat = structure_matrix_metres(robot, rpy_to_matrix(0.1, 0.2, 0.3), p)
        assert np.linalg.matrix_rank(mat, tol=1e-9 * np.abs(mat).max()) == 5


def _ipanema_dict():
    return yaml.safe_load((CONFIG / "ipanema1.yaml").read_text())


def test_pattern_is_inferred_and_said():
    data = _ipanema_dict()
    del data["motion_pattern"]
    robot = robot_from_dict(data)
    assert robot.pattern is MotionPattern.R2T3 and robot.pattern_inferred
    assert "inferred 2R3T" in robot.notes[0]


def test_unrealisable_pattern_names_cause_and_fix():
    data = _ipanema_dict()
    data["motion_pattern"] = "3R3T"
    with pytest.raises(RobotFileError, match=r"one line.*rank 5.*motion_pattern: 2R3T"):
        robot_from_dict(data)


def _planar(**over):
    data = yaml.safe_load((CONFIG / "planar4.yaml").read_text())
    data.update(over)
    return data


@pytest.mark.parametrize("mutate, pattern", [
    (lambda d: d.pop("name"), r"`name`"),
    (lambda d: d.pop("cables"), r"`cables`"),
    (lambda d: d["cables"][1].__setitem__("a", [1.0, 2.0, 3.0, 4.0]), r"cables\[1\]\.a"),
    (lambda d: d["cables"][2].__setitem__("b", [math.nan, 0.0]), r"cables\[2\]\.b.*finite"),
    (lambda d: d["cables"].pop(), r"at least 4 cables"),
    (lambda d: d["cables"].append(dict(d["cables"][0])), r"identical"),
    (lambda d: d["cables"][0].__setitem__("b", [0.1, 0.2, 0.3]), r"same length"),
    (lambda d: d.__setitem__("motion_pattern", "4R4T"), r"unknown motion pattern"),
    (lambda d: d.__setitem__("motion_pattern", "3T"), r"planar|spatial"),
    (lambda d: d["cables"][0].__setitem__("a", "zero"), r"cables\[0\]\.a"),
    (lambda d: d.__setitem__("extra", 1), r"unknown field"),
])
def test_bad_robot_files(tmp_path, mutate, pattern):
    data = _planar()
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RobotFileError, match=pattern):
        load_robot(path)


def test_not_yaml_and_missing_file(tmp_path):
    path = tmp_path / "garbage.yaml"
    path.write_text("cables: [ {a: [0, 0}\n")
    with pytest.raises(RobotFileError, match="not valid YAML"):
        load_robot(path)
    with pytest.raises(RobotFileError, match="cannot read"):
        load_robot(tmp_path / "missing.yaml")


def test_coincident_platform_points_reject_1r2t():
    data = _planar()
    for cable in data["cables"]:
        cable["b"] = [0.0, 0.0]
    with pytest.raises(RobotFileError, match="motion_pattern: 2T"):
        robot_from_dict(data)
    data.pop("motion_pattern")
    assert robot_from_dict(data).pattern is MotionPattern.T2


def test_collinear_anchors_give_a_reported_empty_workspace():
    """All anchors on one line: a valid robot file, but no pose is wrench-closure, and we say so."""
    from cdpr_workspace.core.model import build_model

    data = {"name": "flat", "cables": [{"a": [float(i), 0.0], "b": [0.0, 0.0]} for i in range(4)]}
    robot = robot_from_dict(data)
    hull = build_model(robot).hull
    assert not hull.center_inside and hull.volume == 0.0 and "empty" in hull.message


def test_loading_a_robot_compiles_no_kernel():
    """Validation runs the structure kernel's Python source: no Numba dispatcher gains a signature
    (compiled or loaded from the cache) while robot files load, in a fresh process."""
    script = textwrap.dedent(f"""
        import importlib, pkgutil, sys
        from numba.core.registry import CPUDispatcher
        import cdpr_workspace.core as core

        modules = [importlib.import_module(i.name) for i in pkgutil.walk_packages(core.__path__, "cdpr_workspace.core.")]

        def signatures():
            return sum(len(o.signatures) for m in modules for o in vars(m).values() if isinstance(o, CPUDispatcher))

        from cdpr_workspace.core.model import build_model
        from cdpr_workspace.core.robot import load_robot
        before = signatures()
        robots = [load_robot(p) for p in {[str(CONFIG / n) for n in ALL_ROBOTS]!r}]
        after_load = signatures()
        build_model(robots[0], subdivisions=1)
        print(before, after_load, signatures())
        """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    before, after_load, after_build = map(int, proc.stdout.split())
    assert after_load == before == 0
    assert after_build > after_load  # the count sees kernels being compiled or loaded
