"""rosbag2 files through `rosbags`: read raw pose CDR, write node-topic output bags."""

from __future__ import annotations

import os
from typing import Iterator

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ..runtime.resources import interface_file

POSE_TYPE = "geometry_msgs/msg/PoseStamped"
DISTANCE_TYPE = "cdpr_workspace_msgs/msg/WorkspaceDistance"
MARKERS_TYPE = "visualization_msgs/msg/MarkerArray"


def _distance_msg_text() -> str:
    return interface_file("msg/WorkspaceDistance.msg").read_text()


def typestore():
    """Jazzy typestore plus this project's messages."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(_distance_msg_text(), DISTANCE_TYPE))
    return store


def read_raw(path: str | os.PathLike, topic: str, msgtype: str = POSE_TYPE) -> Iterator[tuple[int, bytes]]:
    """(log time ns, raw CDR bytes) of every message on `topic` (MCAP or sqlite3 storage)."""
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            have = sorted({c.topic for c in reader.connections})
            raise ValueError(f"{path}: no topic {topic!r} in the bag (topics: {have}); pass --topic")
        bad = [c.msgtype for c in conns if c.msgtype != msgtype]
        if bad:
            raise ValueError(f"{path}: topic {topic!r} has type {bad[0]}, expected {msgtype}")
        for conn, timestamp, raw in reader.messages(connections=conns):
            yield timestamp, bytes(raw)


def count_messages(path: str | os.PathLike, topic: str) -> int:
    with Reader(path) as reader:
        return sum(c.msgcount for c in reader.connections if c.topic == topic)


def open_writer(path: str | os.PathLike, storage: str = "mcap") -> Writer:
    """A rosbag2 writer (version 9) with MCAP (default) or sqlite3 storage."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(path, version=9, storage_plugin=plugin)
    writer.open()
    return writer
