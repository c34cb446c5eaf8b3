"""Flood test: poses at 10 kHz into the real node (separate process) for a while.

    .venv/bin/python bench/load.py [--seconds 30] [--rate-hz 10000] [--busy-core] [--orientation-step-s 0.1]
                                   [--json FILE]

Reports the rate of workspace_distance (it must stay at control_rate_hz), the
age of the answered pose when the answer arrives (the node must answer the
newest pose, not a backlog), and the node's resident memory at start and end.
`--busy-core` keeps one core busy with a CPU-bound process (a controller beside
the node); `--orientation-step-s` turns the platform every so many seconds, so
each new orientation makes the node recompute. The node's own counts (poses it
received, answers it sent, from its /diagnostics) tell where poses are lost:
before the node (DDS, queue depth) or after it (the measuring client). Whether the
machine let the node run is measured too: the time its executor thread waited for
a CPU, and the CPU every other process used meanwhile (a stall probe, `--probe`,
sees the host's stalls only: at FIFO 99 it is never kept waiting by other work).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np

from cdpr_workspace.ros.parameters import BY_NAME

ROOT = pathlib.Path(__file__).resolve().parents[1]


def rss_kib(pid: int) -> int:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def measuring_client(name: str, depth: int, diagnostics: list | None = None):
    """(node, arrivals, pose publisher, executor): arrivals collects (arrival time, answered pose stamp, stale);
    `diagnostics`, if given, collects the node's /diagnostics values (dicts)."""
    import rclpy
    from cdpr_workspace_msgs.msg import WorkspaceDistance
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import qos_profile_sensor_data

    node = rclpy.create_node(name)
    arrivals: list[tuple[float, float, bool]] = []
    node.create_subscription(WorkspaceDistance, "workspace_distance",
                             lambda m: arrivals.append((time.time(), m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                                                        m.stale)),
                             depth)
    if diagnostics is not None:
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diagnostics.extend(
            {kv.key: kv.value for kv in st.values} for st in m.status), 10)
    pub = node.create_publisher(PoseStamped, "platform_pose", qos_profile_sensor_data)
    # the measuring side spins an EventsExecutor too: with the SingleThreadedExecutor its own wait-set overhead
    # (about 0.5 ms of Python per spin) delays taking the answers and is counted as the node's latency
    ex = EventsExecutor()
    ex.add_node(node)
    return node, arrivals, pub, ex


def cpu_seconds(pid: int) -> float:
    """User plus system CPU time of a process so far (s)."""
    return _stat_cpu(f"/proc/{pid}/stat")


def thread_cpu_seconds(pid: int) -> dict[int, float]:
    """User plus system CPU time of each thread of a process so far (s), by thread id."""
    times = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            times[int(tid)] = _stat_cpu(f"/proc/{pid}/task/{tid}/stat")
        except OSError:
            pass  # the thread ended meanwhile
    return times


def run_seconds_of_other_tasks(exclude: set[int]) -> dict[int, float]:
    """Run time so far of every thread on the machine outside the processes `exclude`, by thread id (s), from the
    scheduler's own count (/proc/stat's tick samples miss much of a process that runs in short bursts)."""
    times = {}
    for pid in (int(p) for p in os.listdir("/proc") if p.isdigit()):
        if pid in exclude:
            continue
        try:
            for tid in os.listdir(f"/proc/{pid}/task"):
                times[int(tid)] = int(open(f"/proc/{pid}/task/{tid}/schedstat").read().split()[0]) * 1e-9
        except OSError:
            pass  # the process or thread ended meanwhile
    return times


def steal_seconds() -> float:
    """CPU time the hypervisor took from this VM's cores so far (s, summed over the cores; /proc/stat's steal)."""
    fields = open("/proc/stat").readline().split()
    return int(fields[8]) / os.sysconf("SC_CLK_TCK")


def runqueue_wait_seconds(pid: int) -> float:
    """Time the main thread of `pid` (the node's executor) has spent runnable but waiting for a CPU (s)."""
    return int(open(f"/proc/{pid}/task/{pid}/schedstat").read().split()[1]) * 1e-9


def _stat_cpu(path: str) -> float:
    fields = open(path).read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _delta(after: dict, before: dict, key: str) -> int:
    """A node count over the flood, from two diagnostics reports (-1: no report came)."""
    if key not in after or key not in before:
        return -1
    return int(after[key]) - int(before[key])


def schedule_threads(policy: int, priority: int) -> None:
    """Every thread of this process under `policy` (the measuring client runs like the controller it stands for)."""
    for tid in os.listdir("/proc/self/task"):
        os.sched_setscheduler(int(tid), policy, os.sched_param(priority))


def _probe_core(cpu: int, period_s: float, threshold_s: float, stop, out) -> None:
    """One core's stall probe (a spawned process): pinned to `cpu` at SCHED_FIFO 99, it sleeps `period_s` again
    and again and sends `out` every wake-up later than `threshold_s` as (wall time it was due, wall time it woke).
    Nothing in the guest can hold up a FIFO 99 task, so a late wake-up is the core held up by the host or the
    kernel: no task on that core could run then either."""
    os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
        realtime = True
    except PermissionError:
        realtime = False  # without privileges the probe's own wake-ups are held up by other work too
    stalls = []
    offset = time.time() - time.monotonic()
    due = time.monotonic() + period_s
    while not stop.is_set():
        wait = due - time.monotonic()
        if wait > 0.0:
            time.sleep(wait)
        woke = time.monotonic()
        if woke - due > threshold_s:
            stalls.append((due + offset, woke + offset))
        due = max(due + period_s, woke)
    if realtime:
        # back to SCHED_OTHER before reporting and exiting: a FIFO 99 process tearing down holds its core (tens of
        # ms; on every core at once, the node could not run, and missed 80 to 110 periods after each flood)
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    out.put((cpu, realtime, stalls))


class MachineProbe:
    """Stall probes on every core while the node is measured (`_probe_core`): which of the node's lost cycles
    fall where a core of the machine was held up (`gap_losses`), so a miss the node caused is told from one it could not
    avoid. Each probe costs a wake-up a millisecond (about 2 % of a core)."""

    def __init__(self, period_s: float = 1e-3, threshold_s: float = 1e-3):
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")  # no fork of a process that runs DDS threads
        self.stop, self.out = ctx.Event(), ctx.Queue()
        self.procs = [ctx.Process(target=_probe_core, args=(cpu, period_s, threshold_s, self.stop, self.out),
                                  daemon=True) for cpu in sorted(os.sched_getaffinity(0))]
        for proc in self.procs:
            proc.start()

    def finish(self) -> tuple[bool, list[tuple[float, float]]]:
        """(every probe ran under SCHED_FIFO, every stall of every core as (start, end) wall times)."""
        self.stop.set()
        results = [self.out.get(timeout=10) for _ in self.procs]
        for proc in self.procs:
            proc.join(timeout=5)
        return all(r[1] for r in results), sorted(s for r in results for s in r[2])


def gap_losses(arrivals: np.ndarray, cycle: float, stalls: list[tuple[float, float]]) -> tuple[int, int]:
    """(cycles lost in the gaps between answers, sorted arrival times, of more than one cycle; of those, the ones
    in gaps that a machine stall of at least half a cycle overlaps: losses the node could not have avoided on that
    core). A gap's loss counts the cycles it spans without an answer, whether or not a burst of late answers
    follows it, so the first figure can exceed the deficit of answers (`missed_cycles`)."""
    lost_all = lost_stalled = 0
    long_stalls = [(a, b) for a, b in stalls if b - a >= 0.5 * cycle]
    for t0, t1 in zip(arrivals[:-1], arrivals[1:]):
        lost = int(round((t1 - t0) / cycle)) - 1
        if lost > 0:
            lost_all += lost
            if any(a < t1 and b > t0 for a, b in long_stalls):
                lost_stalled += lost
    return lost_all, lost_stalled


def busy_process() -> subprocess.Popen:
    """A CPU-bound process that keeps one core busy until killed."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def flood(seconds: float = 30.0, rate_hz: float = 10_000.0, control_rate_hz: float = 500.0,
          publish_mode: str = "timer", executor: str = BY_NAME["executor"].default, busy_core: bool = False,
          orientation_step_s: float = 0.0, node_params: tuple[str, ...] = (), realtime: int = 0,
          probe: bool = False) -> dict:
    """Publish poses at `rate_hz` into a fresh node process; figures of what comes back. `probe`: measure the
    machine's stalls meanwhile (`MachineProbe`) and count the cycles lost in them (`gap_losses`)."""
    import rclpy
    from geometry_msgs.msg import PoseStamped

    exe = pathlib.Path(sys.executable).parent / "cdpr-workspace-node"
    params = [f"robot_file:={ROOT / 'config' / 'ipanema1.yaml'}", f"control_rate_hz:={control_rate_hz}",
              f"publish_mode:={publish_mode}", f"executor:={executor}", f"realtime_priority:={realtime}", *node_params]
    proc = subprocess.Popen([str(exe), "--ros-args", *[a for p in params for a in ("-p", p)]],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    machine = MachineProbe() if probe else None
    rclpy.init()
    diagnostics: list[dict] = []
    node, arrivals, pub, ex = measuring_client("cdpr_workspace_flood", 1000, diagnostics)
    if realtime:
        schedule_threads(os.SCHED_FIFO, realtime)
    busy = None
    msg = PoseStamped()
    msg.pose.orientation.w = 1.0
    import gc

    gc.collect()
    gc.freeze()  # keep the measuring side's own collections short too
    try:
        deadline = time.time() + 60
        while not arrivals and time.time() < deadline:
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.8, 1.5, 0.8
            pub.publish(msg)
            ex.spin_once(timeout_sec=0.01)
        if not arrivals:
            raise RuntimeError("the node never answered")
        if busy_core:
            busy = busy_process()
        # the node's counts before the flood (its next diagnostics report), to count the flood alone
        diagnostics.clear()
        end = time.time() + 2.5
        while not diagnostics and time.time() < end:
            ex.spin_once(timeout_sec=0.01)
        counts_before = diagnostics[-1] if diagnostics else {}
        rss_start = rss_kib(proc.pid)
        cpu_start = cpu_seconds(proc.pid)
        wait_start = runqueue_wait_seconds(proc.pid)
        steal_start = steal_seconds()
        ours = {proc.pid, os.getpid(), *(p.pid for p in (machine.procs if machine is not None else [])),
                *([busy.pid] if busy else [])}
        others_start = run_seconds_of_other_tasks(ours)
        threads_start = thread_cpu_seconds(proc.pid)
        arrivals.clear()
        diagnostics.clear()
        sent = 0
        orientations = 0
        start_wall = time.time()
        start = time.perf_counter()
        period = 1.0 / rate_hz
        while True:
            now = time.perf_counter()
            if now - start >= seconds:
                break
            wait = start + sent * period - now
            if wait > 0.0:
                # take answers as they come (so their age is the node's) until the next pose is due;
                # blocking in the wait set instead of polling leaves the CPU to the node, as a real
                # controller would
                ex.spin_once(timeout_sec=wait)
                continue
            msg.header.stamp = node.get_clock().now().to_msg()
            phase = sent * 1e-4
            msg.pose.position.x = 1.8 + 0.2 * np.sin(phase)
            msg.pose.position.y = 1.5 + 0.2 * np.cos(phase)
            msg.pose.position.z = 0.8
            if orientation_step_s > 0:
                # a new yaw (0, 0.01, ..., 0.04 rad, again) every orientation_step_s: each one a recompute
                step = int((now - start) / orientation_step_s)
                yaw = 0.01 * (step % 5)
                msg.pose.orientation.z, msg.pose.orientation.w = np.sin(yaw / 2), np.cos(yaw / 2)
                orientations = step + 1
            pub.publish(msg)
            sent += 1
        end_wall = time.time()
        # the node's CPU over the flood alone (not the wait for its last report below)
        cpu_used = cpu_seconds(proc.pid) - cpu_start
        waited = runqueue_wait_seconds(proc.pid) - wait_start
        stolen = steal_seconds() - steal_start
        # what the rest of the machine ran meanwhile (at least: a thread that ended during the flood is not counted)
        others_used = sum(t - others_start.get(tid, 0.0) for tid, t in run_seconds_of_other_tasks(ours).items())
        threads_end = thread_cpu_seconds(proc.pid)
        probe_realtime, stalls = machine.finish() if machine is not None else (False, [])
        machine = None
        if busy is not None:
            busy.kill()
            busy.wait()
        # the node's own counts: the next diagnostics report after the flood covers all of it
        reports = len(diagnostics)
        end = time.time() + 2.5
        while time.time() < end and len(diagnostics) < reports + 2:
            ex.spin_once(timeout_sec=0.01)
        node_counts = diagnostics[-1] if diagnostics else {}
        rss_end = rss_kib(proc.pid)
        t0 = time.monotonic()
        proc.send_signal(2)
        proc.wait(timeout=5)
        shutdown_s = time.monotonic() - t0
    finally:
        if machine is not None:
            machine.finish()
        if realtime:
            schedule_threads(os.SCHED_OTHER, 0)
        if busy is not None and busy.poll() is None:
            busy.kill()
        if proc.poll() is None:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    arr = np.array(arrivals)
    # answers to flood poses while the flood runs (before it, and after it, the node answers an old pose
    # and flags it stale, as it should)
    arr = arr[(arr[:, 1] >= start_wall) & (arr[:, 0] <= end_wall)]
    age_ms = (arr[:, 0] - arr[:, 1]) * 1e3
    span = arr[-1, 0] - arr[0, 0]
    windows = np.array_split(age_ms, 10)
    per_window_p99 = [float(np.percentile(w, 99)) for w in windows if w.size]
    t = np.sort(arr[:, 0])
    cycle = 1.0 / control_rate_hz
    slots = np.floor((t - t[0]) / cycle).astype(int)
    # cycles that produced no message: the deficit against one message per cycle; slots of one
    # cycle length that hold no message are reported too (timer jitter makes them larger)
    missed = max(0, int(slots[-1] + 1 - len(t)))
    empty_slots = int(slots[-1] + 1 - np.unique(slots).size)
    stalls = [(a, b) for a, b in stalls if b > start_wall and a < end_wall]
    probed = {} if not probe else {
        "machine_probe_realtime": probe_realtime, "machine_stalls": len(stalls),
        "machine_stall_max_ms": 1e3 * max((b - a for a, b in stalls), default=0.0),
        "machine_stall_ms_per_s": 1e3 * sum(b - a for a, b in stalls) / (end_wall - start_wall),
        **dict(zip(("gap_lost_cycles", "gap_lost_cycles_in_machine_stalls"), gap_losses(t, cycle, stalls)))}
    return {**probed, "seconds": seconds, "poses_sent": sent, "send_rate_hz": sent / seconds,
            "distance_messages": int(len(arr)), "distance_rate_hz": float((len(arr) - 1) / span),
            "answer_age_ms_p50": float(np.percentile(age_ms, 50)),
            "answer_age_ms_p99": float(np.percentile(age_ms, 99)),
            "answer_age_ms_max": float(age_ms.max()),
            "answer_age_ms_p99_per_tenth": per_window_p99, "rss_start_kib": rss_start, "rss_end_kib": rss_end,
            "rss_growth_kib": rss_end - rss_start, "shutdown_s": shutdown_s,
            "control_cycles": int(slots[-1] + 1), "missed_cycles": missed, "empty_cycle_slots": empty_slots,
            "gaps_over_two_cycles": int(np.sum(np.diff(t) > 2 * cycle)),
            "stale_answers": int(arr[:, 2].sum()), "orientations": orientations,
            "node_poses_received_total": _delta(node_counts, counts_before, "poses_received_total"),
            "node_answers_total": _delta(node_counts, counts_before, "distance_messages_total"),
            "node_control_ticks": _delta(node_counts, counts_before, "control_ticks_total"),
            "node_missed_periods": _delta(node_counts, counts_before, "control_periods_missed_total"),
            "node_cpu_fraction": cpu_used / (end_wall - start_wall),
            # the node's executor thread runnable but without a CPU, for any cause (other processes, the client, the
            # busy core, the probes, the node's own other threads); the CPU of every other process of this PID
            # namespace, in cores (a lower bound: threads that ended meanwhile are not counted); the CPU time the
            # hypervisor took from the VM, in cores (neither figure above sees it)
            "node_executor_runqueue_wait_fraction": waited / (end_wall - start_wall),
            "other_processes_cpu_cores": others_used / (end_wall - start_wall),
            "machine_steal_cores": stolen / (end_wall - start_wall),
            "node_answers_late": _delta(node_counts, counts_before, "control_answers_late_total"),
            # CPU per control cycle (timer) or per pose received (on_pose): the node's cost per unit of work,
            # less sensitive to other load on the machine than its latency; the busiest thread is the executor's
            "node_cpu_ms_per_cycle": 1e3 * cpu_used / ((end_wall - start_wall) * control_rate_hz),
            "node_cpu_ms_per_pose": 1e3 * cpu_used / max(_delta(node_counts, counts_before, "poses_received_total"), 1),
            "node_busiest_thread_cpu_fraction": max((t - threads_start.get(tid, 0.0) for tid, t in threads_end.items()),
                                                    default=0.0) / (end_wall - start_wall),
            "node_recompute_ms_last": float(node_counts.get("last_recompute_ms", "nan"))}


def report(res: dict, json_path: str | None) -> None:
    """Print figures as a table (nested dicts flattened with dots); optionally save them as JSON."""
    flat = {}
    for k, v in res.items():
        if isinstance(v, dict):
            flat.update({f"{k}.{mk}": mv for mk, mv in v.items()})
        else:
            flat[k] = v
    width = max(len(k) for k in flat) + 2
    for k, v in flat.items():
        print(f"{k:<{width}} {v:.4g}" if isinstance(v, float) else f"{k:<{width}} {v}")
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(res, fh, indent=1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rate-hz", type=float, default=10_000.0)
    parser.add_argument("--mode", default="timer", choices=["timer", "on_pose"], help="node publish_mode")
    parser.add_argument("--executor", default=BY_NAME["executor"].default, choices=BY_NAME["executor"].choices)
    parser.add_argument("--busy-core", action="store_true", help="keep one core busy with a CPU-bound process")
    parser.add_argument("--orientation-step-s", type=float, default=0.0, help="new orientation this often (s)")
    parser.add_argument("--node-param", action="append", default=[], help="extra node parameter NAME:=VALUE")
    parser.add_argument("--realtime", type=int, default=0, help="SCHED_FIFO priority of node and client (0: off)")
    parser.add_argument("--probe", action="store_true", help="measure the machine's stalls meanwhile (a FIFO 99 "
                        "probe on each core) and count the cycles lost in them")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    report(flood(args.seconds, args.rate_hz, publish_mode=args.mode, executor=args.executor, busy_core=args.busy_core,
                 orientation_step_s=args.orientation_step_s, node_params=tuple(args.node_param),
                 realtime=args.realtime, probe=args.probe), args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
