"""Bag sub-commands of `cdpr-workspace`: replay (offline), play (into a live node), demo."""

from __future__ import annotations

import math
import os
import sys
import threading
import time

import numpy as np

from .errors import CdprError, PoseError

DEFAULT_TOPIC = "/platform_pose"


def add_commands(sub) -> None:
    """Register replay, play and demo."""
    rep = sub.add_parser("replay", help="offline: run a pose bag through the node's core, write an output bag")
    rep.add_argument("bag", help="input rosbag2 directory (MCAP or sqlite3)")
    rep.add_argument("--robot", required=True, help="robot YAML file")
    rep.add_argument("--out", required=True, help="output bag directory (MCAP)")
    rep.add_argument("--topic", default=DEFAULT_TOPIC, help=f"pose topic (default {DEFAULT_TOPIC})")
    rep.add_argument("--frame-id", default="world", help="frame_id of the outputs (default world)")
    rep.add_argument("--orientation-tolerance", type=float, default=1e-3, help="rad (default 1e-3)")
    rep.add_argument("--pose-timeout", type=float, default=0.1, help="s (default 0.1)")
    rep.add_argument("--json", action="store_true", help="print the summary as JSON")
    play = sub.add_parser("play", help="publish the poses of a bag to a running node")
    play.add_argument("bag", help="input rosbag2 directory")
    play.add_argument("--rate", type=float, default=1.0, help="time scale; 0 = as fast as possible (default 1)")
    play.add_argument("--topic", default=DEFAULT_TOPIC, help=f"pose topic (default {DEFAULT_TOPIC})")
    play.add_argument("--keep-stamps", action="store_true",
                      help="publish the recorded header stamps (default: restamp with the current time)")
    play.add_argument("--json", action="store_true", help="print the summary as JSON")
    demo = sub.add_parser("demo", help="the node on the bundled IPAnema 1 fed by the bundled pose bag")
    demo.add_argument("--bag", default=None, help="pose bag (default test/data/interior_slow)")
    demo.add_argument("--robot", default=None, help="robot YAML (default config/ipanema1.yaml)")
    demo.add_argument("--rate", type=float, default=1.0, help="playback time scale (default 1)")
    demo.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args):
    if args.command == "replay":
        return replay(args.bag, args.robot, args.out, topic=args.topic, frame_id=args.frame_id,
                      orientation_tolerance=args.orientation_tolerance, pose_timeout=args.pose_timeout)
    if args.command == "play":
        return play(args.bag, rate=args.rate, topic=args.topic, restamp=not args.keep_stamps)
    if args.command == "demo":
        return demo(args.bag, args.robot, args.rate)
    raise CdprError(f"unknown command {args.command}")


def _progress(done: int, total: int, last: list) -> None:
    pct = int(100 * done / max(total, 1))
    if total >= 2000 and pct >= last[0] + 10:
        last[0] = pct
        print(f"  {pct:3d} % ({done}/{total} poses)", file=sys.stderr, flush=True)


def replay(bag, robot_file, out, topic=DEFAULT_TOPIC, frame_id="world", orientation_tolerance=1e-3,
           pose_timeout=0.1, hull_topic="/workspace_hull", distance_topic="/workspace_distance") -> dict:
    """Run every pose of `bag` through the tracker the node uses; write distances and hulls to `out`."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message, serialize_message

    from .bagio import DISTANCE_TYPE, MARKERS_TYPE, count_messages, open_writer, read_raw, typestore
    from .markers import build_marker_array
    from .messages import distance_message
    from .robot import load_robot
    from .tracking import WorkspaceTracker

    robot = load_robot(robot_file)
    tracker = WorkspaceTracker(robot, orientation_tolerance)
    total = count_messages(bag, topic)
    if os.path.exists(out):
        raise CdprError(f"output bag {out} exists; remove it or choose another --out")
    store = typestore()
    writer = open_writer(out)
    dconn = writer.add_connection(distance_topic, DISTANCE_TYPE, typestore=store)
    hconn = writer.add_connection(hull_topic, MARKERS_TYPE, typestore=store)
    read = rejected = 0
    distances: list[float] = []
    inside_flags: list[bool] = []
    stamps: list[float] = []
    topology = None
    last = [0]
    try:
        for log_ns, raw in read_raw(bag, topic):
            read += 1
            msg = deserialize_message(raw, PoseStamped)
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            p, q = msg.pose.position, msg.pose.orientation
            try:
                pose = tracker.validate(stamp, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
                generation = tracker.generation
                answer = tracker.answer(pose)
            except PoseError:
                rejected += 1
                continue
            if tracker.generation != generation:
                model = tracker.model
                topo = (model.hull.triangles.shape, model.hull.center_inside)
                markers = build_marker_array(model, frame_id, (0.2, 0.6, 1.0), 0.4, delete_all=topo != topology)
                topology = topo
                writer.write(hconn, log_ns, markers)  # already CDR bytes
            out_msg = distance_message(answer, msg.header.stamp, frame_id, log_ns * 1e-9, pose_timeout)
            writer.write(dconn, log_ns, serialize_message(out_msg))
            distances.append(out_msg.distance)
            inside_flags.append(out_msg.inside)
            stamps.append(log_ns * 1e-9)
            _progress(read, total, last)
    finally:
        writer.close()
    return _summary(bag, out, read, rejected, distances, inside_flags, stamps, tracker)


def _summary(bag, out, read, rejected, distances, inside, times, tracker) -> dict:
    d = np.array(distances) if distances else np.zeros(0)
    t = np.array(times)
    dt = np.diff(t, append=t[-1] if t.size else 0.0)
    flags = np.array(inside, dtype=bool)
    finite = d[np.isfinite(d)]
    return {
        "bag": os.fspath(bag), "out": os.fspath(out), "poses_read": read, "poses_rejected": rejected,
        "rejected_by_reason": vars(tracker.rejects).copy(), "answered": int(d.size),
        "distance_min": float(finite.min()) if finite.size else None,
        "distance_max": float(finite.max()) if finite.size else None,
        "time_inside_s": float(dt[flags].sum()) if d.size else 0.0,
        "time_outside_s": float(dt[~flags].sum()) if d.size else 0.0,
        "recomputations": tracker.recomputations,
    }


def play(bag, rate=1.0, topic=DEFAULT_TOPIC, restamp=True, node=None, stop: threading.Event | None = None) -> dict:
    """Publish the poses of `bag` on `topic` with their recorded timing scaled by 1/rate (0: no waiting)."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.serialization import deserialize_message

    from .bagio import read_raw

    if not (rate >= 0 and math.isfinite(rate)):
        raise CdprError("--rate must be >= 0 (0 = as fast as possible)")
    own = node is None
    if own:
        rclpy.init()
        node = rclpy.create_node("cdpr_workspace_bag_player")
    pub = node.create_publisher(PoseStamped, topic.lstrip("/") if topic.startswith("/") else topic,
                                qos_profile_sensor_data)
    sent = 0
    try:
        # wait for the subscriber (the node) to be discovered, so the first poses are not lost
        deadline = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.5)  # matched on our side; give the other side time to match us too
        start_wall = time.monotonic()
        first_log = None
        for log_ns, raw in read_raw(bag, topic):
            if stop is not None and stop.is_set():
                break
            if first_log is None:
                first_log = log_ns
            if rate > 0:
                due = start_wall + (log_ns - first_log) * 1e-9 / rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if restamp:
                msg = deserialize_message(raw, PoseStamped)
                msg.header.stamp = node.get_clock().now().to_msg()
                pub.publish(msg)
            else:
                pub.publish(raw)  # the recorded CDR bytes, untouched
            sent += 1
    finally:
        if own:
            node.destroy_node()
            rclpy.try_shutdown()
    return {"bag": os.fspath(bag), "published": sent}


def demo(bag=None, robot_file=None, rate=1.0) -> dict:
    """Start the node on the bundled robot, play the bundled bag into it, print what it publishes."""
    import rclpy
    from cdpr_workspace_msgs.msg import WorkspaceDistance
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import MarkerArray
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from .node import WorkspaceNode
    from .resources import bundled_robot, data_dir

    bag = bag or os.fspath(data_dir() / "interior_slow")
    robot_file = robot_file or bundled_robot("ipanema1.yaml")
    rclpy.init()
    node = WorkspaceNode(parameter_overrides=[Parameter("robot_file", value=robot_file)])
    listener = rclpy.create_node("cdpr_workspace_demo_listener")
    received: list = []
    hulls: list = []

    def on_distance(msg):
        received.append(msg)
        if len(received) % 250 == 1:
            print(f"workspace_distance #{len(received):5d}: distance {msg.distance:+.4f} m inside={msg.inside} "
                  f"nearest=({msg.nearest.x:.3f}, {msg.nearest.y:.3f}, {msg.nearest.z:.3f}) "
                  f"stale={msg.stale} generation={msg.model_generation}", flush=True)

    def on_hull(msg):
        hulls.append(msg)
        mesh = [m for m in msg.markers if m.ns == "workspace_hull"]
        print(f"workspace_hull: {len(msg.markers)} markers, mesh of {len(mesh[0].points) // 3 if mesh else 0} "
              "triangles", flush=True)

    listener.create_subscription(WorkspaceDistance, "workspace_distance", on_distance, 10)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    listener.create_subscription(MarkerArray, "workspace_hull", on_hull, latched)
    player = rclpy.create_node("cdpr_workspace_bag_player")
    executor = SingleThreadedExecutor()
    for n in (node, listener):
        executor.add_node(n)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        time.sleep(0.5)
        print(f"playing {bag} into cdpr_workspace_node (robot {robot_file})", flush=True)
        played = play(bag, rate=rate, node=player)
        time.sleep(0.3)
    finally:
        executor.shutdown()
        spinner.join(timeout=2.0)
        for n in (node, listener, player):
            n.destroy_node()
        rclpy.try_shutdown()
    d = np.array([m.distance for m in received]) if received else np.zeros(0)
    summary = {"poses_published": played["published"], "distance_messages": len(received),
               "hull_messages": len(hulls), "distance_min": float(d.min()) if d.size else None,
               "distance_max": float(d.max()) if d.size else None,
               "inside_fraction": float(np.mean([m.inside for m in received])) if received else None,
               "rejected_poses": node.tracker.rejects.total, "recomputations": node.tracker.recomputations}
    return summary
