"""`cdpr-workspace --workspace feasible`: volume, contains (capacity margin), distance, errors."""

import json

import numpy as np
import pytest
from feasible_references import lp_feasible

from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.tools.cli import main

from references import CONFIG


def _json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_contains_gives_the_margin_with_its_unit(capsys):
    robot = load_robot(CONFIG / "suspended8.yaml")
    for p in ([0.0, 0.0, 3.0], [6.0, 4.5, 5.5], [0.0, 0.0, 5.9]):
        out = _json(capsys, "contains", "--robot", str(CONFIG / "suspended8.yaml"), "--workspace", "feasible",
                    "--position", *map(str, p))
        assert out["workspace"] == "feasible" and out["capacity_margin_unit"] == "N"
        assert "rho" in out["capacity_margin_scaling"]
        assert out["inside"] == lp_feasible(robot, np.eye(3), np.array([p]))[0]
        assert (out["capacity_margin"] > 0) == out["inside"] or not 0 < p[2] < 5.875


def test_volume_and_distance_name_the_kind(capsys):
    out = _json(capsys, "volume", "--robot", str(CONFIG / "ipanema1_wirex8.yaml"), "--workspace", "feasible",
                "--center", "0", "0", "1", "--subdivisions", "2")
    assert out["workspace"] == "feasible" and out["center_inside"] and out["volume"] > 5.7314
    # the whole workspace too: 9.7773 m^3 by Monte Carlo with the LP-checked test (8 x 2^16 Sobol points, standard
    # error 0.0014 m^3; `feasible_references.monte_carlo_feasible_volume` over the box of the a_i - R b_i)
    assert out["volume_full"] == pytest.approx(9.7773, rel=0.005) and out["volume_full_error"] < 0.01
    assert out["star_fraction"] == out["volume"] / out["volume_full"]
    assert "certified feasible intervals" in out["volume_full_message"]
    closure = _json(capsys, "volume", "--robot", str(CONFIG / "ipanema1_wirex8.yaml"), "--subdivisions", "2")
    assert closure["workspace"] == "closure"
    out = _json(capsys, "distance", "--robot", str(CONFIG / "spatial8.yaml"), "--workspace", "feasible",
                "--position", "2", "1.5", "1.25")
    assert out["workspace"] == "feasible" and out["inside"] and 0 < out["distance"] <= out["distance_upper"]


def test_feasible_without_forces_is_a_clear_error(capsys):
    assert main(["volume", "--robot", str(CONFIG / "ipanema1.yaml"), "--workspace", "feasible"]) == 2
    err = capsys.readouterr().err
    assert "no `forces`" in err and "add `forces" in err


def test_export_sweep_and_render_take_the_kind(capsys, tmp_path):
    out = _json(capsys, "export", "--robot", str(CONFIG / "spatial8.yaml"), "--workspace", "feasible", "--format",
                "stl", "--subdivisions", "1", "--out", str(tmp_path / "hull.stl"))
    assert out["workspace"] == "feasible" and (tmp_path / "hull.stl").stat().st_size > 0
    out = _json(capsys, "sweep", "--robot", str(CONFIG / "spatial8.yaml"), "--workspace", "feasible", "--yaw-deg",
                "0", "10", "--steps", "2", "--subdivisions", "1")
    assert out["workspace"] == "feasible" and len(out["rows"]) == 2
    assert 0 < out["intersection_volume"] <= min(r["volume"] for r in out["rows"]) + 1e-9
    out = _json(capsys, "render", "--robot", str(CONFIG / "planar4.yaml"), "--workspace", "feasible", "--out",
                str(tmp_path / "f.png"))
    assert out["workspace"] == "feasible" and 0 < out["volumes"][0] <= 6.0  # clipped to the 3 m x 2 m frame
