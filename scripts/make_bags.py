"""Write the bundled pose bags of test/data from deterministic trajectories (IPAnema 1).

    .venv/bin/python scripts/make_bags.py [OUTDIR]

Bags (topic /platform_pose, geometry_msgs/msg/PoseStamped, frame world):
  interior_slow      10 s at 100 Hz, a slow loop through the interior
  leave_reenter       6 s at 100 Hz, a straight path out of the workspace and back
  orientation_steps   4 s at 100 Hz, fixed position, yaw steps at 1, 2 and 3 s
  fast_1khz           2 s at 1 kHz, a small interior circle
  bad_messages        2 s at 100 Hz with NaN positions, zero quaternions, out-of-order stamps
  interior_slow_sqlite  the interior path again in sqlite3 storage
"""

from __future__ import annotations

import math
import pathlib
import shutil
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdpr_workspace.wire.bagfiles import POSE_TYPE, open_writer, typestore  # noqa: E402

T0 = 1_700_000_000.0
CENTER = np.array([1.72, 1.52, 0.77])
TOPIC = "/platform_pose"


def yaw_quaternion(yaw: float):
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def interior_slow():
    for k in range(1000):
        t = k / 100.0
        a = 2 * math.pi * t / 10.0
        yield t, CENTER + np.array([0.5 * math.cos(a), 0.4 * math.sin(a), 0.2 * math.sin(2 * a)]), (0, 0, 0, 1)


def leave_reenter():
    for k in range(600):
        t = k / 100.0
        s = 2.6 * math.sin(math.pi * t / 6.0)  # out to x + 2.6 m and back
        yield t, CENTER + np.array([s, 0.0, 0.0]), (0, 0, 0, 1)


def orientation_steps():
    yaws = [0.0, 0.05, 0.1, 0.05]
    for k in range(400):
        t = k / 100.0
        yield t, CENTER, yaw_quaternion(yaws[min(int(t), 3)])


def fast_1khz():
    for k in range(2000):
        t = k / 1000.0
        a = 2 * math.pi * t
        yield t, CENTER + 0.2 * np.array([math.cos(a), math.sin(a), 0.0]), (0, 0, 0, 1)


def bad_messages():
    for k in range(200):
        t = k / 100.0
        pos = CENTER + np.array([0.3 * math.sin(t), 0.0, 0.0])
        quat = (0, 0, 0, 1)
        if k % 20 == 5:
            pos = np.array([math.nan, 1.0, 1.0])
        elif k % 20 == 10:
            quat = (0.0, 0.0, 0.0, 0.0)
        shift = 0.0
        if k % 20 == 15:
            shift = -0.5  # stamp older than the previous pose: out of order
        elif k % 20 == 17:
            quat = (0.0, 0.0, 0.0, 2.0)  # not unit: normalised, accepted
        yield t, pos, quat, shift


TRAJECTORIES = {
    "interior_slow": (interior_slow, "mcap"),
    "leave_reenter": (leave_reenter, "mcap"),
    "orientation_steps": (orientation_steps, "mcap"),
    "fast_1khz": (fast_1khz, "mcap"),
    "bad_messages": (bad_messages, "mcap"),
    "interior_slow_sqlite": (interior_slow, "sqlite3"),
}


def write_bag(path: pathlib.Path, samples, storage: str) -> int:
    store = typestore()
    PoseStamped = store.types[POSE_TYPE]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Pose = store.types["geometry_msgs/msg/Pose"]
    Point = store.types["geometry_msgs/msg/Point"]
    Quaternion = store.types["geometry_msgs/msg/Quaternion"]
    if path.exists():
        shutil.rmtree(path)
    writer = open_writer(path, storage)
    conn = writer.add_connection(TOPIC, POSE_TYPE, typestore=store)
    count = 0
    for sample in samples:
        t, pos, quat = sample[:3]
        stamp = T0 + t + (sample[3] if len(sample) > 3 else 0.0)
        sec = int(math.floor(stamp))
        msg = PoseStamped(
            header=Header(stamp=Time(sec=sec, nanosec=int(round((stamp - sec) * 1e9)) % 1_000_000_000),
                          frame_id="world"),
            pose=Pose(position=Point(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                      orientation=Quaternion(x=float(quat[0]), y=float(quat[1]), z=float(quat[2]),
                                             w=float(quat[3]))))
        receive_ns = int(round((T0 + t) * 1e9))  # log time: when it was recorded, in order
        writer.write(conn, receive_ns, store.serialize_cdr(msg, POSE_TYPE))
        count += 1
    writer.close()
    return count


def main() -> int:
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "test" / "data"
    out.mkdir(parents=True, exist_ok=True)
    for name, (make, storage) in TRAJECTORIES.items():
        n = write_bag(out / name, make(), storage)
        print(f"{out / name}: {n} poses ({storage})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
