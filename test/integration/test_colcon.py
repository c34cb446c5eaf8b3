"""Both packages built by colcon itself into a throw-away workspace; the node started from that install space.

The workspace is laid out as a ROS developer's: the repository checked out under src/cdpr_workspace, built with
the documented `colcon build --base-paths src/cdpr_workspace src/cdpr_workspace/msg_defs`. The ROS wheels live in
the venv, so the venv is the underlay (AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH), as /opt/ros/jazzy would be.
"""

import os
import pathlib
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from cdpr_workspace_msgs.msg import WorkspaceDistance
from geometry_msgs.msg import PoseStamped
from rclpy.qos import qos_profile_sensor_data

from cdpr_workspace.core.robot import load_robot

from references import CONFIG, ROOT, closure_reference, structure_matrix_metres

VENV = pathlib.Path(sys.prefix)
COLCON = VENV / "bin" / "colcon"


def _checkout(dest: pathlib.Path) -> None:
    """The repository's files as git sees them (tracked and new, not ignored): what a clone would hold."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    if not COLCON.exists():
        pytest.fail("colcon is not installed in the venv: run `make setup` (requirements-test.txt pins it)")
    ws = tmp_path_factory.mktemp("colcon_ws")
    _checkout(ws / "src" / "cdpr_workspace")
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    cmd = [str(COLCON), "build", "--base-paths", "src/cdpr_workspace", "src/cdpr_workspace/msg_defs",
           "--cmake-args", f"-DPython3_EXECUTABLE={VENV / 'bin' / 'python'}", "-DBUILD_TESTING=OFF"]
    proc = subprocess.run(cmd, cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    finished = [line.split()[2] for line in proc.stdout.splitlines() if line.startswith("Finished <<<")]
    assert sorted(finished) == ["cdpr_workspace", "cdpr_workspace_msgs"], proc.stdout[-2000:]
    return ws


def _sourced(ws, command: str) -> list[str]:
    """`command` run by sh after sourcing the install space, as a user does."""
    return ["sh", "-c", f". {ws / 'install' / 'setup.sh'} && exec {command}"]


def test_install_space_holds_both_packages_and_the_bundled_files(workspace):
    share = workspace / "install" / "cdpr_workspace" / "share" / "cdpr_workspace"
    assert (share / "config" / "ipanema1.yaml").is_file() and (share / "config" / "node_params.yaml").is_file()
    assert (share / "launch" / "cdpr_workspace.launch.py").is_file()
    assert (share / "bags" / "interior_slow" / "metadata.yaml").is_file()
    assert (workspace / "install" / "cdpr_workspace" / "lib" / "cdpr_workspace" / "cdpr-workspace-node").is_file()
    probe = (f"{VENV / 'bin' / 'python'} -c 'import cdpr_workspace, cdpr_workspace_msgs.msg as m;"
             "from cdpr_workspace.runtime.resources import bundled_robot, data_dir;"
             "print(cdpr_workspace.__file__); print(m.__file__); print(bundled_robot()); print(data_dir())'")
    out = subprocess.run(_sourced(workspace, probe),
                         capture_output=True, text=True, timeout=120, cwd="/")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split()
    install = str(workspace / "install")
    assert all(line.startswith(install) for line in lines), lines  # the install space, not the venv or the source


def test_node_from_the_install_space_answers(workspace):
    exe = workspace / "install" / "cdpr_workspace" / "lib" / "cdpr_workspace" / "cdpr-workspace-node"
    # no robot_file: the default robot must come from the install space through the ament index
    proc = subprocess.Popen(_sourced(workspace, f"{exe} --ros-args -p publish_mode:=on_pose"), cwd="/",
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    client = rclpy.create_node("colcon_test_client")
    got = []
    try:
        lines = []
        start = time.monotonic()
        while time.monotonic() - start < 120:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "ready" in line:
                break
        assert any("ready" in line for line in lines), "".join(lines)
        robot_line = next(line for line in lines if "robot file" in line)
        assert str(workspace / "install" / "cdpr_workspace" / "share" / "cdpr_workspace" / "config") in robot_line
        client.create_subscription(WorkspaceDistance, "workspace_distance", got.append, 10)
        pub = client.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
        msg = PoseStamped()
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.8, 1.5, 0.8
        msg.pose.orientation.w = 1.0
        end = time.monotonic() + 30
        while not got and time.monotonic() < end:  # best effort: publish until one answer arrives
            msg.header.stamp = client.get_clock().now().to_msg()
            pub.publish(msg)
            rclpy.spin_once(client, timeout_sec=0.05)
        assert got, "no workspace_distance answer from the node of the install space"
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
        client.destroy_node()
        rclpy.shutdown()
    robot = load_robot(CONFIG / "ipanema1.yaml")
    p = np.array([1.8, 1.5, 0.8])
    assert got[0].inside == closure_reference(structure_matrix_metres(robot, np.eye(3), p), 5)
    assert got[0].model_valid and got[0].distance > 0
