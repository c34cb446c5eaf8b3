"""config/node_params.yaml: every parameter with its default, and it works with --ros-args --params-file."""

import pathlib
import subprocess
import sys

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

from cdpr_workspace.ros.node import NODE_NAME, WorkspaceNode

from references import CONFIG

PARAMS = CONFIG / "node_params.yaml"


def _file_values(path=PARAMS) -> dict:
    doc = yaml.safe_load(path.read_text())
    assert list(doc) == [NODE_NAME] and list(doc[NODE_NAME]) == ["ros__parameters"]
    return doc[NODE_NAME]["ros__parameters"]


RCLPY_OWN = {"use_sim_time", "start_type_description_service"}  # declared by every rclpy node


def _declared(node) -> dict:
    names = [n for n in node._parameters if n not in RCLPY_OWN]
    return {n: node.get_parameter(n).value for n in names}


def _plain(v):
    return [float(x) for x in v] if not isinstance(v, (str, bool, int, float)) else v


def test_file_lists_every_parameter_with_the_default_a_bare_node_declares():
    rclpy.init()
    try:
        node = WorkspaceNode()  # no overrides at all: the defaults as declared
        declared = {k: _plain(v) for k, v in _declared(node).items()}
        node.destroy_node()
    finally:
        rclpy.shutdown()
    assert _file_values() == declared


def test_params_file_is_read_by_the_node(tmp_path):
    values = _file_values()
    values.update(control_rate_hz=250.0, mesh_alpha=0.7, publish_mode="on_pose", pose_queue_depth=50,
                  robot_file=str(CONFIG / "spatial8.yaml"), mesh_rgb=[1.0, 0.0, 0.0])
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({NODE_NAME: {"ros__parameters": values}}))
    rclpy.init(args=["cdpr-workspace-node", "--ros-args", "--params-file", str(path)])
    try:
        node = WorkspaceNode()
        got = {k: _plain(v) for k, v in _declared(node).items()}
        assert node.tracker.robot.name == "spatial8"
        assert node.pose_sub.qos_profile.depth == 50
        node.destroy_node()
    finally:
        rclpy.shutdown()
    assert got == values


def test_params_file_with_a_bad_value_is_one_clear_line(tmp_path):
    values = _file_values()
    values["publish_mode"] = "sometimes"
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({NODE_NAME: {"ros__parameters": values}}))
    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    proc = subprocess.run([str(exe), "--ros-args", "--params-file", str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "publish_mode must be one of timer, on_pose" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("name,value", [("pose_queue_depth", 5), ("executor", "single_threaded")])
def test_start_up_parameters_are_read_only(name, value):
    rclpy.init()
    try:
        node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(CONFIG / "planar4.yaml"))])
        before = node.get_parameter(name).value
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and "read-only" in result.reason
        assert node.get_parameter(name).value == before
        node.destroy_node()
    finally:
        rclpy.shutdown()
