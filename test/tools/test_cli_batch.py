"""`contains` / `distance --positions FILE.csv` and the volume keys of `volume --json`."""

import json

import numpy as np
import pytest
from volume_refs import NOT_STAR

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.tools.cli import main

from references import CONFIG, ROOT, closure_reference, structure_matrix_metres

R7 = str(ROOT / "test/data/robots/r7.yaml")


class Run:
    def __init__(self, code, out, err):
        self.returncode, self.stdout, self.stderr = code, out, err


@pytest.fixture()
def run(capsys):
    """The CLI's `main` in this process (a subprocess would reload every kernel), with its output."""
    def call(*args, ok=True):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse errors
            code = exc.code
        out = capsys.readouterr()
        if ok:
            assert code == 0, out.err
        return Run(code, out.out, out.err)
    return call


@pytest.fixture()
def positions(tmp_path):
    rng = np.random.default_rng(4)
    pts = np.vstack([[2.0, 1.5, 1.0], rng.uniform([0, 0, 0], [4, 3, 2], size=(11, 3))])
    path = tmp_path / "trajectory.csv"
    lines = [",".join(f"{v:.6f}" for v in p) for p in pts]
    path.write_text("\n".join(lines[:5]) + "\n\n" + "\n".join(lines[5:]) + "\n")  # a blank line is skipped
    return path, np.round(pts, 6)


def test_contains_batch_agrees_with_lp_in_file_order(run, positions):
    path, pts = positions
    out = json.loads(run("contains", "--robot", R7, "--positions", str(path), "--json").stdout)
    robot = load_robot(R7)
    ref = [closure_reference(structure_matrix_metres(robot, np.eye(3), p), 6) for p in pts]
    assert out["inside"] == ref and any(ref) and not all(ref)


def test_distance_batch_lists_in_file_order(run, positions):
    path, pts = positions
    out = json.loads(run("distance", "--robot", R7, "--positions", str(path), "--json").stdout)
    n = len(pts)
    assert all(len(out[k]) == n for k in ("distance", "distance_upper", "inside", "nearest"))
    robot = load_robot(R7)
    for p, d, inside, nearest in zip(pts, out["distance"], out["inside"], out["nearest"]):
        assert inside == closure_reference(structure_matrix_metres(robot, np.eye(3), p), 6)
        assert (d > 0) == inside and len(nearest) == 3
        assert abs(np.linalg.norm(np.array(nearest) - p) - abs(d)) < 1e-6  # the nearest point is that far
    single = json.loads(run("distance", "--robot", R7, "--position", *map(str, pts[3]), "--json").stdout)
    assert single["distance"] == pytest.approx(out["distance"][3], abs=1e-12)


@pytest.mark.parametrize("text, line", [("2,1.5,1\n1,2\n", 2), ("2,1.5,1\n\n2,1.5,x\n", 3), ("nan,1,1\n", 1)])
def test_bad_line_is_named(run, tmp_path, text, line):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    proc = run("contains", "--robot", R7, "--positions", str(path), ok=False)
    assert proc.returncode == 2 and f"line {line}:" in proc.stderr and "comma-separated" in proc.stderr


def test_position_and_positions_are_exclusive(run, tmp_path):
    proc = run("contains", "--robot", R7, "--position", "1", "1", "1", "--positions", "x.csv", ok=False)
    assert proc.returncode == 2 and "not allowed with" in proc.stderr


def test_volume_json_reports_the_whole_workspace(run):
    out = json.loads(run("volume", "--robot", str(CONFIG / "ipanema1.yaml"), "--json").stdout)
    assert out["volume_full"] > 0 and out["star_fraction"] == pytest.approx(out["volume"] / out["volume_full"])
    assert abs(out["star_fraction"] - 1.0) < 0.005  # star-shaped from its centre (see test_volume_centres)
    assert "volume converged" in out["message"] and out["notes"] == []


def test_volume_json_notes_an_unconverged_volume(run, tmp_path):
    """A workspace not star-shaped from its centre, at 2 subdivisions: the cones cannot converge and the
    lines decline (some interval is hidden from the centre), so the plain sum comes with a note."""
    rows = "\n".join(f"  - {{a: {list(r[:3])}, b: {list(r[3:])}}}" for r in NOT_STAR.tolist())
    robot = tmp_path / "not_star8.yaml"
    robot.write_text(f"name: not_star8\nmotion_pattern: 3R3T\ncables:\n{rows}\n")
    out = json.loads(run("volume", "--robot", str(robot), "--subdivisions", "2", "--json").stdout)
    model = build_model(load_robot(robot), subdivisions=2)
    assert out["volume"] == pytest.approx(model.hull.volume)
    assert not model.hull.volume_converged
    assert any("NOT converged" in n for n in out["notes"]), out["notes"]
    assert out["star_fraction"] < 0.9  # and the whole set is larger, as the note warns
