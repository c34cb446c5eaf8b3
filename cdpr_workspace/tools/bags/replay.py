"""Offline replay: every pose of a bag through the node's tracker, outputs into a new bag.

Needs no DDS and no rclpy: messages are read and written with the `rosbags`
typestore, and the hull markers are written straight to CDR (`wire.markers`).
"""

from __future__ import annotations

import os
import sys

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from ...core.errors import CdprError, PoseError
from ...core.robot import load_robot
from ...runtime import defaults
from ...runtime.tracking import WorkspaceTracker
from ...wire.distance import distance_fields
from ...wire.markers import build_marker_array
from ...wire.pose import unpack_pose
from ...wire.bagfiles import DISTANCE_TYPE, MARKERS_TYPE, POSE_TYPE, count_messages, open_writer, read_raw, typestore

_FOREVER = QosTime(0x7FFFFFFF, 0xFFFFFFFF)  # rmw's "infinite" duration
#: The QoS the node offers on each output topic, recorded in the bag so that a player re-offers it.
HULL_QOS = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, _FOREVER, _FOREVER,
               QosLiveliness.AUTOMATIC, _FOREVER, False)
DISTANCE_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, _FOREVER, _FOREVER,
                   QosLiveliness.AUTOMATIC, _FOREVER, False)


def _progress(done: int, total: int, last: list) -> None:
    pct = int(100 * done / max(total, 1))
    if total >= 2000 and pct >= last[0] + 10:
        last[0] = pct
        print(f"  {pct:3d} % ({done}/{total} poses)", file=sys.stderr, flush=True)


def _distance_message(store, fields, stamp, frame_id: str):
    """A rosbags WorkspaceDistance from the shared message fields."""
    t = store.types
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)
    return t[DISTANCE_TYPE](header=header, distance=fields.distance, inside=fields.inside,
                            nearest=t["geometry_msgs/msg/Point"](*fields.nearest),
                            direction=t["geometry_msgs/msg/Vector3"](*fields.direction),
                            model_valid=fields.model_valid, stale=fields.stale, pose_age=fields.pose_age,
                            model_generation=fields.model_generation, workspace=fields.workspace,
                            distance_upper=fields.distance_upper)


def replay(bag, robot_file, out, topic=defaults.POSE_TOPIC, frame_id=defaults.FRAME_ID,
           orientation_tolerance=defaults.ORIENTATION_TOLERANCE_RAD, pose_timeout=defaults.POSE_TIMEOUT_S,
           hull_topic=defaults.HULL_TOPIC, distance_topic=defaults.DISTANCE_TOPIC) -> dict:
    """Run every pose of `bag` through the tracker the node uses; write distances and hulls to `out`."""
    robot = load_robot(robot_file)
    tracker = WorkspaceTracker(robot, orientation_tolerance)
    total = count_messages(bag, topic)
    if os.path.exists(out):
        raise CdprError(f"output bag {out} exists; remove it or choose another --out")
    store = typestore()
    writer = open_writer(out)
    dconn = writer.add_connection(distance_topic, DISTANCE_TYPE, typestore=store, offered_qos_profiles=[DISTANCE_QOS])
    hconn = writer.add_connection(hull_topic, MARKERS_TYPE, typestore=store, offered_qos_profiles=[HULL_QOS])
    read = rejected = 0
    distances: list[float] = []
    inside_flags: list[bool] = []
    stamps: list[float] = []
    topology = None
    last = [0]
    try:
        for log_ns, raw in read_raw(bag, topic):
            read += 1
            msg = store.deserialize_cdr(raw, POSE_TYPE)
            pose_in = unpack_pose(msg)
            try:
                pose = tracker.validate(pose_in.stamp, pose_in.position, pose_in.quaternion)
                generation = tracker.generation
                answer = tracker.answer(pose)
            except PoseError:
                rejected += 1
                continue
            if tracker.generation != generation:
                model = tracker.model
                topo = (model.hull.triangles.shape, model.hull.center_inside)
                markers = build_marker_array(model, frame_id, defaults.MESH_RGB, defaults.MESH_ALPHA,
                                             delete_all=topo != topology)
                topology = topo
                writer.write(hconn, log_ns, markers)  # already CDR bytes
            fields = distance_fields(answer, log_ns * 1e-9, pose_timeout)
            out_msg = _distance_message(store, fields, msg.header.stamp, frame_id)
            writer.write(dconn, log_ns, store.serialize_cdr(out_msg, DISTANCE_TYPE))
            distances.append(fields.distance)
            inside_flags.append(fields.inside)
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
