"""Before/after figures of the core speed cases: two checkouts timed alternately, in one session.

    .venv/bin/python bench/alternate.py BASE_TREE NEW_TREE [--rounds 6] [--feasible] [--json FILE]

A checkout is a folder holding `cdpr_workspace/` (for the base: `git worktree add /tmp/base <commit>`;
its kernels compile once into its own cache).  Each round runs each checkout in a fresh process
(base first, then new), which times the keys `coeff_us_2r3t_m7`, `coeff_us_3r3t_m7`,
`hull_ms_3r3t_m8_k4` and `recompute_ms` as `bench/run.py` does (through the public functions, the
median of one run of calls), and `certified_distance_us_p50_r7` / `_p99_r7` as it does too (one call
per point on the same 2000 points, their percentiles); the figure of a key is its smallest value over
the rounds, so both checkouts meet the same load on a shared machine.  With `--feasible` the keys are
the wrench-feasible ones of `bench/run.py --quick` instead (`FEASIBLE_KEYS`, spatial8, the same calls
and points).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

KEYS = ("coeff_us_2r3t_m7", "coeff_us_3r3t_m7", "hull_ms_3r3t_m8_k4", "recompute_ms", "certified_distance_us_p50_r7",
        "certified_distance_us_p99_r7")
FEASIBLE_KEYS = ("wfw_hull_ms_m8_k4", "wfw_recompute_ms", "wfw_distance_us_p50", "wfw_distance_us_p99")


def feasible_run(tree: pathlib.Path) -> dict:
    """The figures of `FEASIBLE_KEYS` as `bench/run.py --quick` times them (its spatial8 points, seed 0)."""
    import numpy as np

    from cdpr_workspace.core.feasible.distance import feasible_distance
    from cdpr_workspace.core.feasible.model import build_feasible_model
    from cdpr_workspace.core.robot import load_robot
    from cdpr_workspace.core.rotation import rpy_to_matrix

    robot = load_robot(tree / "config" / "spatial8.yaml")
    model = build_feasible_model(robot)
    rng = np.random.default_rng(0)
    rng.uniform(robot.anchors.min(axis=0), robot.anchors.max(axis=0), size=(20000, 3))  # run.py's membership points
    res = {}
    center = model.hull.center
    times = []
    for k in range(8):
        start = time.perf_counter()
        build_feasible_model(robot, center=center, subdivisions=4)
        times.append(time.perf_counter() - start)
    res["wfw_hull_ms_m8_k4"] = float(statistics.median(times[2:])) * 1e3
    times = distance_times(feasible_distance, model, rng, 200)
    res.update({f"wfw_distance_us_p{q}": float(np.percentile(times, q) * 1e6) for q in (50, 99)})
    rots = [rpy_to_matrix(0.0, 0.0, 0.001 * k) for k in range(20)]
    times = []
    for k in range(8):
        start = time.perf_counter()
        build_feasible_model(robot, rots[k % 20])
        times.append(time.perf_counter() - start)
    res["wfw_recompute_ms"] = float(statistics.median(times[2:])) * 1e3
    return res


def distance_times(distance, model, rng, count: int) -> list:
    """Seconds of `distance(model, p)` at `count` points between the hull centre and 1.3 times its vertices
    (bench/run.py's points), after one warm call."""
    hull = model.hull
    points = [hull.center + rng.uniform(0.1, 1.3) * (v - hull.center)
              for v in hull.vertices[rng.integers(len(hull.vertices), size=count)]]
    distance(model, points[0])
    times = []
    for p in points:
        start = time.perf_counter()
        distance(model, p)
        times.append(time.perf_counter() - start)
    return times


def one_run(tree: pathlib.Path, feasible: bool = False) -> dict:
    """The figures of `KEYS` (or `FEASIBLE_KEYS`), timed with the code of `tree` (imported from PYTHONPATH)."""
    import numpy as np

    import cdpr_workspace
    from cdpr_workspace.core.distance import signed_distance
    from cdpr_workspace.core.model import build_model, hull_at
    from cdpr_workspace.core.polynomials import identify
    from cdpr_workspace.core.robot import load_robot
    from cdpr_workspace.core.rotation import rpy_to_matrix

    if not pathlib.Path(cdpr_workspace.__file__).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"imported {cdpr_workspace.__file__}, not the code of {tree}")
    if feasible:
        return feasible_run(tree)

    def median(fn, repeat: int, warm: int = 3) -> float:
        for _ in range(warm):
            fn()
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
        return float(statistics.median(times))

    r7 = load_robot(tree / "test" / "data" / "robots" / "r7.yaml")
    ipanema = load_robot(tree / "config" / "ipanema1.yaml")
    spatial8 = build_model(load_robot(tree / "config" / "spatial8.yaml"))
    eye = np.eye(3)
    rots = [rpy_to_matrix(0.0, 0.0, 0.001 * k) for k in range(20)]
    turn = iter(range(10 ** 9))
    # the distance points of bench/run.py (its r7 model, seed 0, 2000 points)
    times = distance_times(signed_distance, build_model(r7), np.random.default_rng(0), 2000)
    distance = {f"certified_distance_us_p{q}_r7": float(np.percentile(times, q) * 1e6) for q in (50, 99)}
    return {**distance, "coeff_us_2r3t_m7": median(lambda: identify(ipanema, eye), 200) * 1e6,
            "coeff_us_3r3t_m7": median(lambda: identify(r7, eye), 200) * 1e6,
            "hull_ms_3r3t_m8_k4": median(lambda: hull_at(spatial8, spatial8.hull.center, subdivisions=4), 50) * 1e3,
            "recompute_ms": median(lambda: build_model(ipanema, rots[next(turn) % 20]), 25) * 1e3}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=pathlib.Path)
    parser.add_argument("new", type=pathlib.Path)
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--feasible", action="store_true", help="time FEASIBLE_KEYS instead of KEYS")
    parser.add_argument("--json", help="write {base, new, runs, method} to this file")
    parser.add_argument("--one-run", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one_run:  # child: args.base is the tree to time
        print(json.dumps(one_run(args.base, args.feasible)))
        return 0
    runs: dict[str, list[dict]] = {"base": [], "new": []}
    for _ in range(args.rounds):
        for name, tree in (("base", args.base), ("new", args.new)):
            env = dict(os.environ, PYTHONPATH=str(tree.resolve()))
            out = subprocess.run([sys.executable, __file__, str(tree.resolve()), str(tree.resolve()), "--one-run"]
                                 + (["--feasible"] if args.feasible else []),
                                 env=env, cwd="/", check=True, capture_output=True, text=True).stdout
            runs[name].append(json.loads(out.strip().splitlines()[-1]))
    keys = FEASIBLE_KEYS if args.feasible else KEYS
    best = {name: {k: min(r[k] for r in rs) for k in keys} for name, rs in runs.items()}
    for k in keys:
        base, new = best["base"][k], best["new"][k]
        print(f"{k:<22} base {base:9.4g}   new {new:9.4g}   ratio {base / new:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({**best, "runs": runs, "method": f"smallest median over {args.rounds} alternating rounds, "
                       "each a fresh process per checkout (base first)"}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
