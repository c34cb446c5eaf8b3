"""The volume service over real DDS: whole-workspace volume, star fraction, workspace kind."""

import pytest
import rclpy
from cdpr_workspace_msgs.srv import GetWorkspaceVolume
from rclpy.parameter import Parameter
from volume_refs import monte_carlo_volume

from cdpr_workspace.ros.node import WorkspaceNode

from references import ROOT
from rosutil import Harness

R7 = ROOT / "test/data/robots/r7.yaml"


@pytest.fixture()
def harness():
    rclpy.init()
    h = Harness(WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=str(R7))]))
    yield h
    h.close()
    rclpy.shutdown()


def _call(h, req):
    cli = h.client.create_client(GetWorkspaceVolume, "get_workspace_volume")
    assert cli.wait_for_service(timeout_sec=5.0)
    fut = cli.call_async(req)
    assert h.wait_for(fut.done)
    return fut.result()


def test_volume_full_and_star_fraction(harness):
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_NODE
    res = _call(harness, req)
    assert res.success and res.workspace == GetWorkspaceVolume.Request.WORKSPACE_CLOSURE
    mc, se = monte_carlo_volume(harness.node.tracker.model)
    assert abs(res.volume_full - mc) < 0.005 * mc + 2 * se, (res.volume_full, mc, se)
    assert abs(res.volume - mc) < 0.005 * mc + 2 * se, (res.volume, mc, se)  # r7 is star-shaped from its centre
    assert res.star_fraction == pytest.approx(res.volume / res.volume_full, rel=1e-12)
    assert "volume converged" in res.message


def test_feasible_workspace_of_a_robot_without_forces_is_refused_with_a_reason(harness):
    req = GetWorkspaceVolume.Request()
    req.orientation.w = 1.0
    req.workspace = GetWorkspaceVolume.Request.WORKSPACE_FEASIBLE
    res = _call(harness, req)
    assert not res.success and "forces" in res.message, res.message
