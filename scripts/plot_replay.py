"""Picture of what a replayed bag holds, read back from the bag alone (as a bag viewer sees it).

    .venv/bin/python scripts/plot_replay.py OUT_BAG picture.png

Left: the /workspace_hull mesh (top view) with the platform path coloured by
inside/outside; right: /workspace_distance over time.
"""

from __future__ import annotations

import sys

import numpy as np
from cdpr_workspace_msgs.msg import WorkspaceDistance
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from visualization_msgs.msg import MarkerArray


def main() -> int:
    bag, out = sys.argv[1], sys.argv[2]
    dist, hull = [], None
    with Reader(bag) as reader:
        for conn, stamp, raw in reader.messages():
            if conn.topic == "/workspace_distance":
                dist.append((stamp * 1e-9, deserialize_message(bytes(raw), WorkspaceDistance)))
            elif conn.topic == "/workspace_hull" and hull is None:
                hull = deserialize_message(bytes(raw), MarkerArray)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.6), dpi=110)
    mesh = [m for m in hull.markers if m.ns == "workspace_hull"][0]
    tri = np.array([[p.x, p.y] for p in mesh.points]).reshape(-1, 3, 2)
    ax0.add_collection(PolyCollection(tri, facecolors=(0.25, 0.55, 0.95, 0.15), edgecolors="none"))
    anchors = [m for m in hull.markers if m.ns == "anchors"][0]
    ax0.plot([p.x for p in anchors.points], [p.y for p in anchors.points], "o", color=(0.9, 0.3, 0.1))
    pos = np.array([[m.nearest.x - abs(m.distance) * m.direction.x, m.nearest.y - abs(m.distance) * m.direction.y]
                    for _, m in dist])
    inside = np.array([m.inside for _, m in dist])
    ax0.scatter(pos[:, 0], pos[:, 1], c=np.where(inside, "tab:green", "tab:red"), s=4)
    ax0.set_aspect("equal")
    ax0.autoscale()
    ax0.set_title("/workspace_hull (top view) and platform path (green inside, red outside)", fontsize=9)
    ax0.set_xlabel("x [m]")
    ax0.set_ylabel("y [m]")
    t = np.array([s for s, _ in dist])
    ax1.plot(t - t[0], [m.distance for _, m in dist], color="tab:blue")
    ax1.axhline(0, color="k", lw=0.8)
    ax1.set_xlabel("bag time [s]")
    ax1.set_ylabel("signed distance [m]")
    ax1.set_title("/workspace_distance/distance", fontsize=9)
    ax1.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
