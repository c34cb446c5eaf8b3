"""The command line, pictures and mesh files, checked with independent readers."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot

from references import CONFIG

CLI = [sys.executable, "-m", "cdpr_workspace.tools.cli"]


def run(*args, ok=True):
    proc = subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=300)
    if ok:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_volume_json_has_the_promised_keys():
    out = json.loads(run("volume", "--robot", str(CONFIG / "ipanema1.yaml"), "--json").stdout)
    for key in ("volume", "volume_polyhedron", "surface", "center", "center_inside", "motion_pattern", "vertices",
                "triangles"):
        assert key in out
    assert out["motion_pattern"] == "2R3T" and out["vertices"] == 1026 and out["triangles"] == 2048
    assert out["volume"] == pytest.approx(build_model(load_robot(CONFIG / "ipanema1.yaml")).hull.volume)


def test_distance_and_contains_planar_and_spatial():
    out = json.loads(run("distance", "--robot", str(CONFIG / "planar4.yaml"), "--position", "1.5", "1.0",
                         "--rpy", "0", "0", "0.1", "--json").stdout)
    assert out["inside"] and out["distance"] > 0 and len(out["nearest"]) == 2
    out = json.loads(run("contains", "--robot", str(CONFIG / "spatial8.yaml"), "--position", "9", "9", "9",
                         "--quaternion", "0", "0", "0", "2", "--json").stdout)
    assert out == {"robot": "spatial8", "workspace": "closure", "position": [9.0, 9.0, 9.0], "inside": False}


@pytest.mark.parametrize("args, text", [
    (["contains", "--robot", "missing.yaml", "--position", "0", "0", "0"], "cannot read"),
    (["distance", "--robot", str(CONFIG / "spatial8.yaml"), "--position", "1", "2"], "needs 3 coordinates"),
    (["volume", "--robot", str(CONFIG / "spatial8.yaml"), "--quaternion", "0", "0", "0", "0"], "zero length"),
    (["volume", "--robot", str(CONFIG / "planar4.yaml"), "--rpy", "0.2", "0", "0"], "only turns about z"),
])
def test_errors_are_one_line_without_traceback(args, text):
    proc = run(*args, ok=False)
    assert proc.returncode == 2
    assert text in proc.stderr and "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("fmt", ["stl", "ply", "obj"])
def test_exported_mesh_is_watertight_outward_and_has_our_volume(tmp_path, fmt):
    import trimesh

    path = tmp_path / f"hull.{fmt}"
    info = json.loads(run("export", "--robot", str(CONFIG / "spatial8.yaml"), "--format", fmt, "--out", str(path),
                          "--json").stdout)
    mesh = trimesh.load(str(path), force="mesh", process=True)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # positive signed volume: normals point outwards
    assert mesh.volume == pytest.approx(info["volume_polyhedron"], rel=1e-6)
    assert len(mesh.faces) == info["triangles"] == 2048


def test_render_png(tmp_path):
    from PIL import Image

    path = tmp_path / "hull.png"
    run("render", "--robot", str(CONFIG / "ipanema1.yaml"), "--rpy", "0", "0", "0", "--rpy", "0", "0", "0.1",
        "--out", str(path))
    img = np.asarray(Image.open(path).convert("RGB")).astype(float)
    assert img.shape[1] > 1.5 * img.shape[0]  # two panels side by side
    blue = (img[..., 2] > img[..., 0] + 40).mean()
    assert blue > 0.03  # the shaded hull is there
    path = tmp_path / "planar.png"
    run("render", "--robot", str(CONFIG / "planar4.yaml"), "--out", str(path))
    assert (np.asarray(Image.open(path).convert("RGB"))[..., 2].astype(float) > 200).mean() > 0.1


def test_sweep_table_plot_and_intersection(tmp_path):
    plot, csv = tmp_path / "sweep.png", tmp_path / "sweep.csv"
    out = json.loads(run("sweep", "--robot", str(CONFIG / "planar4.yaml"), "--yaw-deg", "-10", "10", "--steps", "3",
                         "--plot", str(plot), "--csv", str(csv), "--json").stdout)
    vols = [r["volume"] for r in out["rows"]]
    assert len(vols) == 3 and vols[0] == pytest.approx(vols[2], rel=1e-6) and vols[1] > vols[0]
    assert 0 < out["intersection_volume"] <= min(vols) + 1e-9
    assert plot.stat().st_size > 10_000 and len(csv.read_text().splitlines()) == 4
    # independent check of the intersection: grid points inside all three orientations
    from cdpr_workspace.core.rotation import rpy_to_matrix

    robot = load_robot(CONFIG / "planar4.yaml")
    models = [build_model(robot, rpy_to_matrix(0, 0, np.radians(y))) for y in (-10, 0, 10)]
    xs, ys = np.meshgrid(np.linspace(-0.5, 3.5, 400), np.linspace(-0.5, 2.5, 300), indexing="ij")
    pts = np.column_stack([xs.ravel(), ys.ravel()])
    inside = np.logical_and.reduce([m.contains(pts) for m in models])
    inside &= np.all((pts > robot.bounds[0]) & (pts < robot.bounds[1]), axis=1)  # clipped to the frame
    grid_area = inside.mean() * 4.0 * 3.0
    assert out["intersection_volume"] == pytest.approx(grid_area, rel=0.02)
