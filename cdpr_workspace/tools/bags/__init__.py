"""Bag sub-commands of `cdpr-workspace`: replay (offline, rosbags only), play and demo (live, rclpy)."""

from __future__ import annotations

from ...core.errors import CdprError
from ...runtime import defaults


def add_commands(sub) -> None:
    """Register replay, play and demo."""
    rep = sub.add_parser("replay", help="offline: run a pose bag through the node's core, write an output bag")
    rep.add_argument("bag", help="input rosbag2 directory (MCAP or sqlite3)")
    rep.add_argument("--robot", required=True, help="robot YAML file")
    rep.add_argument("--out", required=True, help="output bag directory (MCAP)")
    rep.add_argument("--topic", default=defaults.POSE_TOPIC, help=f"pose topic (default {defaults.POSE_TOPIC})")
    rep.add_argument("--frame-id", default=defaults.FRAME_ID,
                     help=f"frame_id of the outputs (default {defaults.FRAME_ID})")
    rep.add_argument("--orientation-tolerance", type=float, default=defaults.ORIENTATION_TOLERANCE_RAD,
                     help=f"rad (default {defaults.ORIENTATION_TOLERANCE_RAD})")
    rep.add_argument("--pose-timeout", type=float, default=defaults.POSE_TIMEOUT_S,
                     help=f"s (default {defaults.POSE_TIMEOUT_S})")
    rep.add_argument("--json", action="store_true", help="print the summary as JSON")
    play = sub.add_parser("play", help="publish the poses of a bag to a running node")
    play.add_argument("bag", help="input rosbag2 directory")
    play.add_argument("--rate", type=float, default=1.0, help="time scale; 0 = as fast as possible (default 1)")
    play.add_argument("--topic", default=defaults.POSE_TOPIC, help=f"pose topic (default {defaults.POSE_TOPIC})")
    play.add_argument("--keep-stamps", action="store_true",
                      help="publish the recorded header stamps (default: restamp with the current time)")
    play.add_argument("--json", action="store_true", help="print the summary as JSON")
    demo = sub.add_parser("demo", help="the node on the bundled IPAnema 1 fed by the bundled pose bag")
    demo.add_argument("--bag", default=None, help=f"pose bag (default the bundled {defaults.DEMO_BAG})")
    demo.add_argument("--robot", default=None, help=f"robot YAML (default the bundled {defaults.ROBOT_FILE})")
    demo.add_argument("--rate", type=float, default=1.0, help="playback time scale (default 1)")
    demo.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args):
    """Run one bag command; play and demo import rclpy, replay does not."""
    if args.command == "replay":
        from .replay import replay

        return replay(args.bag, args.robot, args.out, topic=args.topic, frame_id=args.frame_id,
                      orientation_tolerance=args.orientation_tolerance, pose_timeout=args.pose_timeout)
    if args.command == "play":
        from ...ros.bag_play import play

        return play(args.bag, rate=args.rate, topic=args.topic, restamp=not args.keep_stamps)
    if args.command == "demo":
        from ...ros.demo import demo

        return demo(args.bag, args.robot, args.rate)
    raise CdprError(f"unknown command {args.command}")
