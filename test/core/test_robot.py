"""Robot files: bundled ones load, bad ones give clear errors naming the field."""

import math

import pytest
import yaml

from cdpr_workspace.core.errors import RobotFileError
from cdpr_workspace.core.patterns import MotionPattern
from cdpr_workspace.core.robot import load_robot, robot_from_dict

from references import BUNDLED, CONFIG


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_robots_load(name):
    robot = load_robot(CONFIG / name)
    assert robot.num_cables >= robot.pattern.min_cables


def test_ipanema1_is_table_one_and_2r3t():
    robot = load_robot(CONFIG / "ipanema1.yaml")
    assert robot.pattern is MotionPattern.R2T3
    assert robot.anchors.tolist()[2] == [4.0, 3.0, 0.0]
    assert robot.platform.tolist()[0] == [-0.125, 0.0, 0.0]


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
