"""A/B of the feasible signed distance on the bench's points: record the answers of one checkout, compare two.

    PYTHONPATH=TREE .venv/bin/python bench/feasible_ab.py record FILE.npz   # run from outside the checkouts (cwd /)
    .venv/bin/python bench/feasible_ab.py compare OLD.npz NEW.npz

2000 points per robot (spatial8, suspended8) drawn as `bench/run.py` draws its distance points (seed 0: between
the hull centre and 1.3 times its vertices).  `compare` reports the status changes, every point where the
verified distance (to the boundary point found) grows by more than 1e-6 m, where the certified distance falls,
and whether everything is bit for bit the same.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

ROBOTS = ("spatial8", "suspended8")
POINTS = 2000


def record(path: str) -> None:
    from cdpr_workspace.core.feasible.distance import feasible_distance
    from cdpr_workspace.core.feasible.model import build_feasible_model
    from cdpr_workspace.core.robot import load_robot

    config = pathlib.Path(__file__).resolve().parents[1] / "config"
    out = {}
    for name in ROBOTS:
        robot = load_robot(config / f"{name}.yaml")
        model = build_feasible_model(robot)
        rng = np.random.default_rng(0)
        rng.uniform(robot.anchors.min(axis=0), robot.anchors.max(axis=0), size=(20000, 3))  # run.py's membership points
        hull = model.hull
        pts = np.array([hull.center + rng.uniform(0.1, 1.3) * (v - hull.center)
                        for v in hull.vertices[rng.integers(len(hull.vertices), size=POINTS)]])
        rows = [feasible_distance(model, p) for p in pts]
        out[f"{name}/points"] = pts
        for field in ("distance", "distance_upper", "inside", "found", "nearest", "direction"):
            out[f"{name}/{field}"] = np.array([getattr(r, field) for r in rows])
    np.savez(path, **out)


def compare(old_path: str, new_path: str) -> int:
    old, new = dict(np.load(old_path)), dict(np.load(new_path))
    same = all(np.array_equal(old[k], new[k]) for k in old)
    for name in ROBOTS:
        o_in, n_in = old[f"{name}/inside"], new[f"{name}/inside"]
        lo_o, up_o, lo_n, up_n = (d[f"{name}/{f}"] for d in (old, new) for f in ("distance", "distance_upper"))
        verified_o, verified_n = np.where(o_in, up_o, -lo_o), np.where(n_in, up_n, -lo_n)
        certified_o, certified_n = np.where(o_in, lo_o, -up_o), np.where(n_in, lo_n, -up_n)
        grow = verified_n - verified_o
        print(f"{name}: status changes {int((o_in != n_in).sum())}, verified distance shrinks at "
              f"{int((grow < -1e-6).sum())}, grows at {int((grow > 1e-6).sum())}, certified falls at "
              f"{int((certified_n < certified_o - 1e-12).sum())}, rises at {int((certified_n > certified_o + 1e-12).sum())}")
        for k in np.flatnonzero(grow > 1e-6):
            print(f"  point {k} {new[f'{name}/points'][k].tolist()}: verified {verified_o[k]:.7f} -> {verified_n[k]:.7f}")
    print("bit for bit the same" if same else "answers differ")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "record":
        record(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
