"""Pictures of the workspace with matplotlib: shaded hull, anchors, cables, axes in metres."""

from __future__ import annotations

import numpy as np

from ..core.hull import triangle_corners


def _shade(tris: np.ndarray, rgb=(0.25, 0.55, 0.95)) -> np.ndarray:
    normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1), 1e-300)[:, None]
    light = np.array([0.4, -0.5, 0.77])
    light /= np.linalg.norm(light)
    k = 0.35 + 0.65 * np.clip(normal @ light, 0.0, 1.0)
    return np.column_stack([k[:, None] * np.array(rgb)[None, :], np.full(len(k), 0.85)])


def _title(model, label: str) -> str:
    hull = model.hull
    what = "area" if hull.planar else "volume"
    unit = "m²" if hull.planar else "m³"
    if not hull.center_inside:
        return f"{model.robot.name} {label}\nempty workspace"
    return f"{model.robot.name} {label}\n{what} {hull.volume:.4g} {unit} ({model.robot.pattern.value})"


def draw(ax, model, label: str) -> None:
    """Draw one model into a matplotlib axis (3-D axis for spatial robots)."""
    robot, hull = model.robot, model.hull
    rot = model.rotation[: robot.dim, : robot.dim]
    attach = hull.center + robot.platform @ rot.T
    if hull.planar:
        if hull.center_inside:
            ax.fill(hull.vertices[:, 0], hull.vertices[:, 1], color=(0.25, 0.55, 0.95, 0.5), lw=1.5,
                    edgecolor=(0.1, 0.3, 0.7))
        for a, b in zip(robot.anchors, attach):
            ax.plot([a[0], b[0]], [a[1], b[1]], color="0.3", lw=0.8)
        ax.plot(robot.anchors[:, 0], robot.anchors[:, 1], "o", color=(0.9, 0.3, 0.1))
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, alpha=0.3)
    else:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        if hull.center_inside:
            tris = triangle_corners(model.hull)
            ax.add_collection3d(Poly3DCollection(tris, facecolors=_shade(tris), edgecolors="none"))
        for a, b in zip(robot.anchors, attach):
            ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="0.3", lw=0.8)
        ax.scatter(robot.anchors[:, 0], robot.anchors[:, 1], robot.anchors[:, 2], color=(0.9, 0.3, 0.1), s=25,
                   depthshade=False)
        lo = np.minimum(robot.anchors.min(axis=0), hull.vertices.min(axis=0))
        hi = np.maximum(robot.anchors.max(axis=0), hull.vertices.max(axis=0))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.view_init(elev=22, azim=-60)
    ax.set_title(_title(model, label), fontsize=10)


def render(models_and_labels, path: str) -> dict:
    """Save a PNG with one panel per (model, label)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    count = len(models_and_labels)
    planar = models_and_labels[0][0].hull.planar
    fig = plt.figure(figsize=(5.5 * count, 5.0), dpi=110)
    for i, (model, label) in enumerate(models_and_labels):
        ax = fig.add_subplot(1, count, i + 1, **({} if planar else {"projection": "3d"}))
        draw(ax, model, label)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return {"path": path, "panels": count}
