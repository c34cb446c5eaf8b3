"""Figures of the feasible distance certificate: verified / certified distance inside, per bundled robot.

    .venv/bin/python bench/certificate_ratios.py [--points N] [--seed S]

For N random interior points (the robot's search box, kept when the model calls them feasible) it
prints the median and p90 of distance_upper / distance, the fraction with distance >= distance_upper
- 1 mm, the times of `feasible_distance` (p50, p99, us), and the median ratio and that fraction again for the
points within NEAR of the boundary.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cdpr_workspace.core.feasible.distance import feasible_distance
from cdpr_workspace.core.feasible.model import build_feasible_model, search_box
from cdpr_workspace.core.robot import load_robot

CONFIG = Path(__file__).resolve().parents[1] / "config"
ROBOTS = ("spatial8", "ipanema1_wirex8", "planar4", "suspended8")
#: Points whose verified distance is below this (m) are also counted apart: where a controller needs its margin.
NEAR = 0.02


def figures(name: str, points: int, seed: int) -> dict:
    robot = load_robot(CONFIG / f"{name}.yaml")
    model = build_feasible_model(robot, subdivisions=3)
    lo, hi = search_box(robot)
    rng = np.random.default_rng(seed)
    cand = rng.uniform(lo, hi, size=(40 * points, robot.dim))
    pts = cand[model.contains(cand)][:points]
    feasible_distance(model, pts[0])
    ratios, close, times, near = [], [], [], []
    for p in pts:
        t0 = time.perf_counter()
        res = feasible_distance(model, p)
        times.append(time.perf_counter() - t0)
        ratios.append(res.distance_upper / res.distance if res.distance > 0 else np.inf)
        close.append(res.distance >= res.distance_upper - 1e-3)
        near.append(res.distance_upper < NEAR)
    ratios, close, near = np.array(ratios), np.array(close), np.array(near)
    return {"robot": name, "points": len(pts), "median": float(np.median(ratios)),
            "near": int(near.sum()), "near_median": float(np.median(ratios[near])) if near.any() else np.nan,
            "near_within_1mm": float(np.mean(close[near])) if near.any() else np.nan,
            "p90": float(np.percentile(ratios, 90)), "within_1mm": float(np.mean(close)),
            "us_p50": 1e6 * float(np.median(times)), "us_p99": 1e6 * float(np.percentile(times, 99))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    for name in ROBOTS:
        f = figures(name, args.points, args.seed)
        print(f"{f['robot']:16s} n={f['points']:4d}  verified/certified median {f['median']:.3f}  p90 {f['p90']:.3f}"
              f"  certified >= verified - 1 mm: {f['within_1mm']:.3f}  time p50 {f['us_p50']:.0f} us"
              f"  p99 {f['us_p99']:.0f} us\n{'':16s} nearer than {NEAR * 1e3:.0f} mm: n={f['near']}  median "
              f"{f['near_median']:.3f}  within 1 mm: {f['near_within_1mm']:.3f}")


if __name__ == "__main__":
    main()
