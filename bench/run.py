"""Benchmarks of cdpr_workspace: prints a table, and with --json FILE one JSON object.

    .venv/bin/python bench/run.py [--json FILE] [--quick] [--no-node]

Medians unless named p99 (the coefficient, hull and recompute cases: the smallest of several
medians, see `CORE_RUNS`).  Every case is warmed up first; the node cases start
the real node as a separate process and talk to it over DDS.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from cdpr_workspace.core.distance import signed_distance  # noqa: E402
from cdpr_workspace.core.model import build_model, hull_at  # noqa: E402
from cdpr_workspace.core.polynomials import identify  # noqa: E402
from cdpr_workspace.core.robot import load_robot  # noqa: E402
from cdpr_workspace.core.sphere import octahedron_sphere  # noqa: E402
from cdpr_workspace.core.volume_full import full_volume  # noqa: E402
from cdpr_workspace.runtime.warmup import warm_up  # noqa: E402

CONFIG = ROOT / "config"
WIREX = {"r7_k3": (6.5, 6.0659), "r7_k4": (26.0, 6.3277), "r7_k5": (103.0, 6.3850), "grid": 6.4065}


def timed(fn, repeat: int, warm: int = 3) -> list[float]:
    """Seconds of each of `repeat` calls, after `warm` untimed calls."""
    for _ in range(warm):
        fn()
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def med(xs) -> float:
    return float(statistics.median(xs))


#: The core speed cases (coefficients, hulls, recompute) report the smallest of this many medians,
#: each over one run of calls: on a machine shared with other work, a run that another process
#: interrupts has a higher median, and the smallest median is the code's own figure.  Every call
#: goes through the public Python function, wrapper included.
CORE_RUNS = 5


def min_of_medians(fn, repeat: int, runs: int = CORE_RUNS) -> float:
    """Seconds: the smallest of `runs` medians of `repeat` calls each (see `CORE_RUNS`)."""
    return min(med(timed(fn, repeat)) for _ in range(runs))


def core_cases(quick: bool) -> dict:
    rep = 50 if quick else 300
    res: dict = {}
    robots = {"1r2t_m4": load_robot(CONFIG / "planar4.yaml"), "3r3t_m7": load_robot(ROOT / "test" / "data" / "robots" / "r7.yaml"),
              "3r3t_m8": load_robot(CONFIG / "spatial8.yaml"), "2r3t_m7": load_robot(CONFIG / "ipanema1.yaml")}
    eye = np.eye(3)
    for key, robot in robots.items():
        res[f"coeff_us_{key}"] = min_of_medians(lambda: identify(robot, eye), rep * 4) * 1e6
    models = {k: build_model(r) for k, r in robots.items()}
    m = models["1r2t_m4"]
    res["hull_ms_1r2t_m4_n360"] = min_of_medians(lambda: hull_at(m, m.hull.center, planar_rays=360), rep) * 1e3
    for key, level in (("3r3t_m7", 4), ("3r3t_m7", 5), ("3r3t_m8", 4), ("2r3t_m7", 4)):
        m = models[key]
        res[f"hull_ms_{key}_k{level}"] = min_of_medians(lambda: hull_at(m, m.hull.center, subdivisions=level),
                                                        rep // (4 if level == 5 else 1)) * 1e3
    r7 = robots["3r3t_m7"]
    r7_model = build_model(r7, center=(2, 1.5, 1))
    for level in (3, 4, 5):
        hull = hull_at(r7_model, np.array([2.0, 1.5, 1.0]), subdivisions=level)
        res[f"hull_ms_r7_k{level}"] = med(timed(lambda: hull_at(r7_model, np.array([2.0, 1.5, 1.0]),
                                                                 subdivisions=level), rep // 2)) * 1e3
        res[f"volume_r7_k{level}"] = hull.volume
        res[f"volume_polyhedron_r7_k{level}"] = hull.volume_polyhedron
    # the refined volume (computed on first use of hull.volume) and the whole-workspace measure
    res["volume_ms_r7_k4"] = med(timed(lambda: hull_at(r7_model, np.array([2.0, 1.5, 1.0])).volume, rep // 10)) * 1e3
    res["volume_full_ms_r7"] = med(timed(lambda: full_volume(r7_model), rep // 5)) * 1e3
    res["volume_full_r7"] = full_volume(r7_model).volume
    # distance: random interior and exterior positions
    rng = np.random.default_rng(0)
    for key in ("3r3t_m7", "3r3t_m8", "2r3t_m7", "1r2t_m4"):
        m = models[key]
        hull = m.hull
        pts = [hull.center + rng.uniform(0.1, 1.3) * (v - hull.center)
               for v in hull.vertices[rng.integers(len(hull.vertices), size=400 if quick else 2000)]]
        signed_distance(m, pts[0])
        times, inside, gaps = [], [], []
        for p in pts:
            t = time.perf_counter()
            r = signed_distance(m, p)
            times.append(time.perf_counter() - t)
            inside.append(r.inside)
            gaps.append(r.distance_upper - r.distance)  # certified gap between the two bounds
        times, inside = np.array(times), np.array(inside)
        suffix = "" if key == "3r3t_m7" else f"_{key}"
        res[f"distance_us_p50{suffix}"] = float(np.percentile(times, 50) * 1e6)
        res[f"distance_us_p99{suffix}"] = float(np.percentile(times, 99) * 1e6)
        gaps = np.array(gaps)
        res[f"distance_gap_mm_p99{suffix}"] = float(np.percentile(gaps, 99) * 1e3)
        res[f"distance_gap_mm_p99_inside{suffix}"] = float(np.percentile(gaps[inside], 99) * 1e3)
        res[f"distance_gap_mm_p99_outside{suffix}"] = float(np.percentile(gaps[~inside], 99) * 1e3)
        if key == "3r3t_m7":  # the controller's usual case, and the rest
            res["certified_distance_us_p50_r7"] = res["distance_us_p50"]  # every answer is certified now
            res["certified_distance_us_p99_r7"] = res["distance_us_p99"]
            res["distance_us_p50_inside"] = float(np.percentile(times[inside], 50) * 1e6)
            res["distance_us_p99_inside"] = float(np.percentile(times[inside], 99) * 1e6)
            res["distance_us_p50_outside"] = float(np.percentile(times[~inside], 50) * 1e6)
            res["distance_us_p99_outside"] = float(np.percentile(times[~inside], 99) * 1e6)
    # per-point baseline on the same rays (r7, k4), bisection to 1e-4 m like WireX
    from baseline import baseline_radii

    mesh = octahedron_sphere(4)
    center = np.array([2.0, 1.5, 1.0])
    rb = np.ascontiguousarray(r7.platform.copy())
    base = lambda: baseline_radii(r7.anchors, rb, center, mesh.directions, 0.1, 1e-4, 10.0)  # noqa: E731
    res["baseline_hull_ms_3r3t_m7_k4"] = med(timed(base, 3 if quick else 10, warm=1)) * 1e3
    ours = hull_at(r7_model, center, subdivisions=4)
    res["baseline_max_radius_diff_m"] = float(np.max(np.abs(base() - ours.radii)))
    ours_ms = med(timed(lambda: hull_at(r7_model, center, subdivisions=4), rep)) * 1e3
    res["speedup_hull_vs_baseline"] = res["baseline_hull_ms_3r3t_m7_k4"] / ours_ms
    res["speedup_hull_vs_wirex_k4"] = WIREX["r7_k4"][0] / res["hull_ms_r7_k4"]
    # recompute: orientation change -> coefficients + centre + hull, as the node does
    from cdpr_workspace.core.rotation import rpy_to_matrix

    ip = robots["2r3t_m7"]
    rots = [rpy_to_matrix(0.0, 0.0, 0.001 * k) for k in range(20)]
    it = iter(range(10 ** 9))
    res["recompute_ms"] = min_of_medians(lambda: build_model(ip, rots[next(it) % 20]), rep // 2) * 1e3
    res["core_timing_method"] = (f"coeff_us_*, hull_ms_* (but hull_ms_r7_*), recompute_ms: smallest of {CORE_RUNS} "
                                 "medians, each of one run of calls through the public function; others: one median")
    return res


#: The first answer of a node whose kernels compile (about 170 s in `make setup` on 2 cores) comes within this.
COLD_START_LIMIT_S = 600.0


def _node_cmd(*params: str) -> list[str]:
    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    args = [str(exe), "--ros-args"]
    for p in params:
        args += ["-p", p]
    return args


def node_cases(seconds: float) -> dict:
    """Latency and missed cycles of the real node (separate process), start-up times."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from load import flood, measuring_client

    res: dict = {}
    rclpy.init()
    client, arrivals, pub, ex = measuring_client("cdpr_workspace_bench", 100)

    def first_distance(env) -> float:
        drain()
        start = time.time()
        proc = subprocess.Popen(_node_cmd(f"robot_file:={CONFIG / 'ipanema1.yaml'}"), env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            while not arrivals and time.time() - start < COLD_START_LIMIT_S:
                msg = PoseStamped()
                msg.header.stamp = client.get_clock().now().to_msg()
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.8, 1.5, 0.8
                msg.pose.orientation.w = 1.0
                pub.publish(msg)
                ex.spin_once(timeout_sec=0.005)
            return arrivals[0][0] - start if arrivals else float("nan")
        finally:
            proc.send_signal(2)
            proc.wait(timeout=COLD_START_LIMIT_S)  # a node still compiling stops once configured

    def drain():
        end = time.time() + 0.5
        while time.time() < end:
            ex.spin_once(timeout_sec=0.01)
        arrivals.clear()

    cache = tempfile.mkdtemp(prefix="numba-cold-")
    env_cold = dict(os.environ, NUMBA_CACHE_DIR=cache)
    res["cold_start_s"] = first_distance(env_cold)
    res["warm_start_s"] = first_distance(env_cold)
    shutil.rmtree(cache, ignore_errors=True)

    ex.shutdown()
    client.destroy_node()
    rclpy.shutdown()
    # `_feasible`: the wrench-feasible workspace of spatial8 (8 cables, 10 kg) instead of IPAnema 1's closure
    feasible = (f"robot_file:={CONFIG / 'spatial8.yaml'}", "workspace:=feasible")
    # poses at 1 kHz from a second process into the node at 500 Hz (timer) or answering each pose (on_pose);
    # real conditions: one core kept busy by a CPU-bound process (a controller beside the node), the orientation
    # changing every 100 ms (a recompute each time) with the recompute in the background and, to compare,
    # inline; `_rt`: node and measuring client under SCHED_FIFO (realtime_priority 20), as a controller is run
    cases = (("", dict()), ("_on_pose", dict(publish_mode="on_pose")),
             ("_loaded", dict(busy_core=True)), ("_recompute", dict(orientation_step_s=0.1)),
             ("_recompute_inline", dict(orientation_step_s=0.1, node_params=("recompute:=inline",))),
             ("_on_pose_rt", dict(publish_mode="on_pose", realtime=20)),
             ("_loaded_rt", dict(busy_core=True, realtime=20)), ("_recompute_rt", dict(orientation_step_s=0.1,
                                                                                       realtime=20)),
             ("_feasible", dict(node_params=feasible)), ("_feasible_recompute", dict(orientation_step_s=0.1,
                                                                                     node_params=feasible)))
    # `_events_rt`: the configuration the README gives for control, EventsExecutor (half the CPU per message;
    # the default executor since 2026-12-25) under SCHED_FIFO; `_single_threaded`: the earlier default executor
    events_rt = dict(executor="events", realtime=20)
    cases += (("_single_threaded", dict(executor="single_threaded")),
              ("_loaded_single_threaded", dict(busy_core=True, executor="single_threaded")),
              ("_on_pose_events_rt", dict(publish_mode="on_pose", **events_rt)),
              ("_loaded_events_rt", dict(busy_core=True, **events_rt)),
              ("_recompute_events_rt", dict(orientation_step_s=0.1, **events_rt)),
              ("_feasible_events_rt", dict(node_params=feasible, **events_rt)),
              ("_feasible_recompute_events_rt", dict(orientation_step_s=0.1, node_params=feasible, **events_rt)))
    for key, kwargs in cases:
        kwargs = {"publish_mode": "timer", **kwargs}
        # the timer cases count missed cycles: probe the machine's stalls meanwhile, to tell the node's misses
        # from the machine's
        fig = flood(seconds=seconds, rate_hz=1000.0, control_rate_hz=500.0, probe=kwargs["publish_mode"] == "timer",
                    **kwargs)
        res[f"node_latency_ms_p50{key}"] = fig["answer_age_ms_p50"]
        res[f"node_latency_ms_p99{key}"] = fig["answer_age_ms_p99"]
        res[f"node_messages{key}"] = fig["distance_messages"]
        res[f"node_poses_sent{key}"] = fig["poses_sent"]
        # where poses are lost: before the node (it received fewer than were sent) or after it (it answered
        # more than the client got)
        res[f"node_poses_received{key}"] = fig["node_poses_received_total"]
        res[f"node_answers_sent{key}"] = fig["node_answers_total"]
        res[f"node_cpu_fraction{key}"] = fig["node_cpu_fraction"]
        # the node's CPU per pose received (per control cycle below, in timer mode) and its executor thread's
        # share: its cost, which other load on the machine changes less than its latency
        res[f"node_cpu_ms_per_pose{key}"] = fig["node_cpu_ms_per_pose"]
        res[f"node_busiest_thread_cpu_fraction{key}"] = fig["node_busiest_thread_cpu_fraction"]
        res[f"node_stale_answers{key}"] = fig["stale_answers"]
        # whether the machine let the node run: its executor thread runnable without a CPU for any cause (fraction
        # of the flood), the CPU (cores) the other processes used meanwhile, and what the hypervisor took (cores)
        res[f"node_executor_runqueue_wait_fraction{key}"] = fig["node_executor_runqueue_wait_fraction"]
        res[f"node_other_processes_cpu_cores{key}"] = fig["other_processes_cpu_cores"]
        res[f"node_machine_steal_cores{key}"] = fig["machine_steal_cores"]
        if kwargs["publish_mode"] == "timer":
            res[f"node_missed_cycles{key}"] = fig["missed_cycles"]  # seen by the client
            res[f"node_missed_periods{key}"] = fig["node_missed_periods"]  # counted by the node
            res[f"node_answers_late{key}"] = fig["node_answers_late"]  # more than half a period after their period
            res[f"node_cycles{key}"] = fig["control_cycles"]
            res[f"node_cpu_ms_per_cycle{key}"] = fig["node_cpu_ms_per_cycle"]
            res[f"node_empty_cycle_slots{key}"] = fig["empty_cycle_slots"]
            res[f"node_gaps_over_two_cycles{key}"] = fig["gaps_over_two_cycles"]
            # cycles lost in gaps between answers, and those of them in gaps a machine stall overlaps
            res[f"node_gap_lost_cycles{key}"] = fig["gap_lost_cycles"]
            res[f"node_gap_lost_cycles_in_machine_stalls{key}"] = fig["gap_lost_cycles_in_machine_stalls"]
            res[f"node_machine_stall_max_ms{key}"] = fig["machine_stall_max_ms"]
            res[f"node_machine_stall_ms_per_s{key}"] = fig["machine_stall_ms_per_s"]
        if fig["orientations"]:
            res[f"node_orientations{key}"] = fig["orientations"]
    return res


def host_stalls(seconds: float = 5.0) -> dict:
    """How much of `seconds` a busy loop of this process lost in stalls over 0.5 ms (the machine held up by
    its host or other work): a node cannot answer through a stall, so node figures mean little when this is
    high (a quiet 2-core VM: a few ms a second; a host under load: hundreds)."""
    start = last = time.perf_counter()
    stalls = []
    while last - start < seconds:
        now = time.perf_counter()
        if now - last > 5e-4:
            stalls.append(now - last)
        last = now
    total = sum(stalls)
    return {"host_stall_ms_per_s": 1e3 * total / seconds, "host_stall_max_ms": 1e3 * max(stalls, default=0.0),
            "host_stalls": len(stalls)}


def host_stalls_all_cores(seconds: float = 5.0) -> dict:
    """`host_stalls` on every core at once (one busy loop each), the worst core reported: a host that holds the
    VM up only while all its cores are busy shows here and not in `host_stalls` (2026-12-21, 17:25: one loop
    1.3 ms a second, two at once 29 and 48 ms, stalls up to 38 ms), and the node keeps both cores busy."""
    import multiprocessing

    cores = os.cpu_count() or 1
    with multiprocessing.get_context("fork").Pool(cores) as pool:
        runs = pool.map(host_stalls, [seconds] * cores)
    return {"host_stall_all_cores_ms_per_s": max(r["host_stall_ms_per_s"] for r in runs),
            "host_stall_all_cores_max_ms": max(r["host_stall_max_ms"] for r in runs)}


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "platform": platform.platform()}


def feasible_cases(quick: bool) -> dict:
    """The wrench-feasible workspace (issue 13): membership, hull, distance, recompute; spatial8 (8 cables)."""
    from cdpr_workspace.core.feasible.distance import feasible_distance
    from cdpr_workspace.core.feasible.lines import feasible_full_volume
    from cdpr_workspace.core.feasible.margin import margins_at
    from cdpr_workspace.core.feasible.model import build_feasible_model
    from cdpr_workspace.core.rotation import rpy_to_matrix

    rep = 5 if quick else 20
    res: dict = {}
    robot = load_robot(CONFIG / "spatial8.yaml")  # gravity only: 10 kg, forces 10 N to 1000 N
    model = build_feasible_model(robot)
    rng = np.random.default_rng(0)
    pts = np.ascontiguousarray(rng.uniform(robot.anchors.min(axis=0), robot.anchors.max(axis=0), size=(20000, 3)))
    margins, inside = np.empty(len(pts)), np.empty(len(pts), dtype=np.bool_)
    res["wfw_point_us_m8"] = med(timed(lambda: margins_at(model.tables, pts, margins, inside), rep)) / len(pts) * 1e6
    one = pts[:1]
    res["wfw_point_call_us_m8"] = med(timed(lambda: model.contains(one), rep * 100)) * 1e6
    center = model.hull.center
    res["wfw_hull_ms_m8_k4"] = med(timed(lambda: build_feasible_model(robot, center=center, subdivisions=4),
                                         rep)) * 1e3
    hull = model.hull
    qs = [hull.center + rng.uniform(0.1, 1.3) * (v - hull.center)
          for v in hull.vertices[rng.integers(len(hull.vertices), size=200 if quick else 1000)]]
    times = []
    for q in qs:
        t = time.perf_counter()
        feasible_distance(model, q)
        times.append(time.perf_counter() - t)
    res["wfw_distance_us_p50"] = float(np.percentile(times, 50) * 1e6)
    res["wfw_distance_us_p99"] = float(np.percentile(times, 99) * 1e6)
    rots = [rpy_to_matrix(0.0, 0.0, 0.001 * k) for k in range(20)]
    it = iter(range(10 ** 9))
    res["wfw_recompute_ms"] = med(timed(lambda: build_feasible_model(robot, rots[next(it) % 20]), rep)) * 1e3
    full = feasible_full_volume(model)  # the whole WFW along the default lines (4181)
    res["wfw_volume_full_ms_m8"] = med(timed(lambda: feasible_full_volume(model), 1 if quick else 3, warm=0)) * 1e3
    res["wfw_volume_full_m8"] = full.volume
    res["wfw_volume_full_error_m8"] = full.error
    wirex = load_robot(CONFIG / "ipanema1_wirex8.yaml")
    res["wfw_volume_ipanema1_wirex8_k3"] = build_feasible_model(wirex, center=(0.0, 0.0, 1.0),
                                                                subdivisions=3).hull.volume
    res["wfw_volume_wirex_sufficient_k3"] = 5.7314  # WireX's figure for the same design (issue 13)
    return res


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the results as one JSON object to this file")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions, 3 s of node load")
    parser.add_argument("--no-node", action="store_true", help="skip the node cases")
    args = parser.parse_args()
    warm_up()
    res = {"machine": machine()}
    res.update(core_cases(args.quick))
    res.update(feasible_cases(args.quick))
    if not args.no_node:
        res.update({f"before_node_{k}": v for k, v in {**host_stalls(), **host_stalls_all_cores()}.items()})
        res.update(node_cases(3.0 if args.quick else 12.0))
        res.update({f"after_node_{k}": v for k, v in {**host_stalls(), **host_stalls_all_cores()}.items()})
    from load import report

    report(res, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
