"""Start-up of the console script: bad parameters are one clear line, real-time scheduling, both executors."""

import math
import os
import pathlib
import subprocess
import sys
import time

import pytest

from references import CONFIG, ROOT

EXE = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
sys.path.insert(0, str(ROOT / "bench"))


@pytest.mark.parametrize("arg,text", [("control_rate_hz:=1e6", "parameter control_rate_hz"),
                                      ("subdivisions:=abc", "parameter subdivisions"),
                                      ("realtime_priority:=100", "parameter realtime_priority"),
                                      ("executor:=threads", "executor must be one of single_threaded, events")])
def test_bad_start_up_parameter_is_one_clear_line(arg, text):
    proc = subprocess.run([str(EXE), "--ros-args", "-p", arg], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and text in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_unknown_argument_is_refused():
    proc = subprocess.run([str(EXE), "--lifecycel"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "unknown argument" in proc.stderr and "--lifecycle" in proc.stderr


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root or CAP_SYS_NICE (CI runs as root)")
def test_realtime_priority_schedules_every_thread_fifo():
    proc = subprocess.Popen([str(EXE), "--ros-args", "-p", f"robot_file:={CONFIG / 'planar4.yaml'}",
                             "-p", "realtime_priority:=5"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        lines = []
        end = time.monotonic() + 120
        while time.monotonic() < end:
            line = proc.stdout.readline()
            lines.append(line)
            if "SCHED_FIFO" in line or not line:
                break
        assert any("SCHED_FIFO priority 5" in line for line in lines), "".join(lines)
        tids = [int(t) for t in os.listdir(f"/proc/{proc.pid}/task")]
        assert len(tids) > 1
        assert all(os.sched_getscheduler(t) == os.SCHED_FIFO and os.sched_getparam(t).sched_priority == 5
                   for t in tids)
    finally:
        proc.send_signal(2)
        proc.wait(timeout=10)
    assert proc.returncode == 0


def test_single_threaded_executor_serves_on_pose_too():
    from load import flood

    res = flood(seconds=1.0, rate_hz=1000.0, executor="single_threaded", publish_mode="on_pose")
    assert res["poses_sent"] > 500 and res["distance_messages"] > 0
    assert res["node_answers_total"] > 0 and math.isfinite(res["answer_age_ms_p50"])


def test_robot_file_default_is_resolved_only_when_used(monkeypatch):
    """A missing bundled robot (a broken install) does not matter when robot_file is given, and is one clear error
    when it is not."""
    import rclpy
    from rclpy.parameter import Parameter

    from cdpr_workspace.core.errors import RobotFileError
    from cdpr_workspace.ros import logic as logic_module
    from cdpr_workspace.ros import node as node_module

    def missing(name):
        raise FileNotFoundError(f"{name} not installed")

    monkeypatch.setattr(logic_module, "bundled_robot", missing)
    rclpy.init()
    try:
        node = node_module.WorkspaceNode(parameter_overrides=[Parameter("robot_file",
                                                                        value=str(CONFIG / "planar4.yaml"))])
        assert node.tracker.robot.name == "planar4"
        node.destroy_node()
        with pytest.raises(RobotFileError, match="robot_file is empty and the bundled ipanema1.yaml is not installed"):
            node_module.WorkspaceNode()
    finally:
        rclpy.shutdown()
