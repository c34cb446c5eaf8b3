"""A/B harness: record every answer of the engine on fixed points, compare two versions.

    .venv/bin/python bench/ab.py record FILE.npz    # answers of the checked-out code
    .venv/bin/python bench/ab.py compare FILE.npz   # same answers now? (bit for bit or 1e-12)

For each bundled robot, the bench's r7 (`test/data/robots/r7.yaml`) and two orientations:
2000 random positions in the anchors' box (seeded), their membership, signed distance and its
other bound, nearest point and direction, and the hull's radii, volume, polyhedron volume and
surface.  The code comes from the installed package, or from PYTHONPATH (an older checkout:
`PYTHONPATH=OLD .venv/bin/python bench/ab.py record old.npz`); the robots from this checkout.
Used to check that a refactoring changes no answer.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
ROBOTS = ["ipanema1.yaml", "planar4.yaml", "spatial8.yaml", "suspended8.yaml", "ipanema1_wirex8.yaml",
          "../test/data/robots/r7.yaml"]
POINTS = 2000


def _api():
    """(load_robot, build_model, signed_distance, rpy_to_matrix) of whichever layout is checked out."""
    try:
        from cdpr_workspace.core import build_model, load_robot, rpy_to_matrix, signed_distance
    except ImportError:  # the flat layout before the restructure
        from cdpr_workspace.distance import signed_distance
        from cdpr_workspace.model import build_model
        from cdpr_workspace.robot import load_robot
        from cdpr_workspace.rotation import rpy_to_matrix
    return load_robot, build_model, signed_distance, rpy_to_matrix


def answers() -> dict[str, np.ndarray]:
    load_robot, build_model, signed_distance, rpy_to_matrix = _api()
    out: dict[str, np.ndarray] = {}
    for name in ROBOTS:
        robot = load_robot(ROOT / "config" / name)
        rng = np.random.default_rng(20261215)
        lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
        pts = lo + (hi - lo) * rng.uniform(-0.1, 1.1, size=(POINTS, robot.dim))
        for tag, rpy in (("identity", (0.0, 0.0, 0.0)), ("turned", (0.0, 0.0, 0.08) if robot.dim == 2
                                                           else (0.05, -0.04, 0.08))):
            model = build_model(robot, rpy_to_matrix(*rpy))
            key = f"{pathlib.Path(name).stem}/{tag}"
            out[key + "/inside"] = model.contains(pts).astype(float)
            rows = [signed_distance(model, p) for p in pts]
            out[key + "/distance"] = np.array([r.distance for r in rows])
            out[key + "/nearest"] = np.array([r.nearest for r in rows])
            out[key + "/direction"] = np.array([r.direction for r in rows])
            if hasattr(rows[0], "distance_upper"):  # the certified bound, since it exists
                out[key + "/distance_upper"] = np.array([r.distance_upper for r in rows])
            hull = model.hull
            out[key + "/radii"] = hull.radii
            out[key + "/measures"] = np.array([hull.volume, hull.volume_polyhedron, hull.surface])
            out[key + "/center"] = hull.center
    return out


def compare(path: str) -> int:
    ref = dict(np.load(path))
    now = answers()
    worst = 0.0
    bad = []
    for key, old in ref.items():
        new = now.get(key)
        if new is None or new.shape != old.shape:
            bad.append(f"{key}: missing or shape {None if new is None else new.shape} != {old.shape}")
            continue
        same_inf = (old == new) | (np.isnan(old) & np.isnan(new))
        with np.errstate(invalid="ignore"):
            diff = np.where(same_inf, 0.0, np.abs(new - old))
        err = float(np.max(diff)) if diff.size else 0.0
        worst = max(worst, err)
        if err > 1e-12:
            bad.append(f"{key}: max difference {err:.3g}")
    bitwise = sum(bool(np.array_equal(ref[k], now[k], equal_nan=True)) for k in ref if k in now)
    print(f"{len(ref)} arrays compared, {bitwise} bit for bit, worst difference {worst:.3g}")
    for line in bad:
        print("  DIFFERS " + line)
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("record", "compare"):
        print(__doc__)
        return 2
    if argv[0] == "record":
        import cdpr_workspace

        np.savez_compressed(argv[1], **answers())
        print(f"recorded {argv[1]} with the code of {pathlib.Path(cdpr_workspace.__file__).parent}")
        return 0
    return compare(argv[1])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
