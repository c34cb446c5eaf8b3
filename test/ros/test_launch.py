"""launch/cdpr_workspace.launch.py, read without launch_ros (not on PyPI).

The launch file is run with stand-ins for `launch`, `launch.actions`, `launch.conditions`, `launch.substitutions`
and `launch_ros.actions` that record every call. What is checked: the file parses and runs, its package,
executable and node name are the package's (package.xml, setup.py's console script, the node), the default params
file is the installed config/node_params.yaml, and the remapped topic is one the node subscribes to. What is not
checked here: that ros2 launch starts the node (needs launch_ros).
"""

import ast
import importlib.util
import re
import sys
import types
import xml.etree.ElementTree as ET

import pytest

from cdpr_workspace.ros import node as node_module

from references import ROOT

LAUNCH = ROOT / "launch" / "cdpr_workspace.launch.py"


class Recorded:
    """Any launch class: remembers its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stand_ins(monkeypatch, share):
    made = {}
    for module, names in {"launch": ["LaunchDescription"], "launch.actions": ["DeclareLaunchArgument"],
                          "launch.conditions": ["IfCondition", "UnlessCondition"],
                          "launch.substitutions": ["LaunchConfiguration"],
                          "launch_ros": [], "launch_ros.actions": ["Node", "LifecycleNode"]}.items():
        mod = types.ModuleType(module)
        for name in names:
            cls = type(name, (Recorded,), {})
            setattr(mod, name, cls)
            made[name] = cls
        monkeypatch.setitem(sys.modules, module, mod)
    ament = types.ModuleType("ament_index_python.packages")
    ament.get_package_share_directory = lambda package: share[package]
    monkeypatch.setitem(sys.modules, "ament_index_python.packages", ament)
    return made


@pytest.fixture()
def description(monkeypatch, tmp_path):
    _stand_ins(monkeypatch, {"cdpr_workspace": str(tmp_path / "share")})
    spec = importlib.util.spec_from_file_location("cdpr_workspace_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description(), tmp_path / "share"


def test_launch_file_parses():
    ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def test_names_match_the_package(description):
    desc, share = description
    entities = desc.args[0]
    nodes = [e for e in entities if type(e).__name__ in ("Node", "LifecycleNode")]
    assert {type(n).__name__ for n in nodes} == {"Node", "LifecycleNode"}
    package = ET.parse(ROOT / "package.xml").getroot().findtext("name")
    scripts = re.findall(r'"([\w-]+) = cdpr_workspace\.ros\.node:main"', (ROOT / "setup.py").read_text())
    for n in nodes:
        kw = n.kwargs
        assert kw["package"] == package == "cdpr_workspace"
        assert [kw["executable"]] == scripts
        assert kw["name"] == node_module.NODE_NAME
        (source, target), = kw["remappings"]
        assert source == "platform_pose"  # the node's subscription
        assert type(target).__name__ == "LaunchConfiguration" and target.args == ("pose_topic",)
        params_file, overrides = kw["parameters"]
        assert params_file.args == ("params_file",) and set(overrides) == {"use_sim_time"}
    lifecycle = next(n for n in nodes if type(n).__name__ == "LifecycleNode")
    assert lifecycle.kwargs["arguments"] == ["--lifecycle"]
    arguments = {e.args[0]: e.kwargs["default_value"] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    assert arguments["params_file"] == str(share / "config" / "node_params.yaml")
    assert (ROOT / "config" / "node_params.yaml").is_file()  # installed there by setup.py's data_files
    assert "launch/*.launch.py" in (ROOT / "setup.py").read_text()
    assert set(arguments) == {"params_file", "pose_topic", "namespace", "use_sim_time", "lifecycle"}
