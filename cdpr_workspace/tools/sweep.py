"""Designers' sweep: volume over a grid of orientations, and the intersection workspace.

The intersection over an orientation set (positions inside the workspace for
every orientation of the set) is computed on the same rays from one common
centre: its star-shaped part has, along every ray, the smallest of the
per-orientation radii.
"""

from __future__ import annotations

import itertools
import sys

import numpy as np

from ..core.errors import CdprError
from ..core.hull import known, measure_planar, measure_spatial
from ..core.hull_volume import mesh_volume
from ..core.model import DEFAULT_SUBDIVISIONS
from ..core.rotation import rpy_to_matrix
from ..core.sphere import octahedron_sphere
from ..core.workspaces import build_workspace_model, hull_from_center


def orientation_grid(roll_deg, pitch_deg, yaw_deg, steps: int) -> list[tuple[float, float, float]]:
    """All (roll, pitch, yaw) in radians from `steps` values between each (lo, hi) in degrees."""
    axes = []
    for rng in (roll_deg, pitch_deg, yaw_deg):
        lo, hi = rng
        axes.append(np.radians(np.linspace(lo, hi, steps)) if hi != lo else np.radians([lo]))
    return [tuple(map(float, c)) for c in itertools.product(*axes)]


def sweep(robot, orientations, subdivisions: int = DEFAULT_SUBDIVISIONS, progress: bool = True,
          workspace: str = "closure") -> dict:
    """Volume at each orientation and the volume of the intersection over all of them."""
    if robot.pattern.planar and any(abs(r) + abs(p) > 0 for r, p, _ in orientations):
        raise CdprError("a planar robot only turns about z: sweep the yaw only")
    rows = []
    models = []
    for i, rpy in enumerate(orientations):
        model = build_workspace_model(workspace, robot, rpy_to_matrix(*rpy), subdivisions=subdivisions)
        models.append(model)
        rows.append({"roll": rpy[0], "pitch": rpy[1], "yaw": rpy[2], "volume": model.hull.volume,
                     "volume_polyhedron": model.hull.volume_polyhedron, "center_inside": model.hull.center_inside})
        if progress:
            done = int(30 * (i + 1) / len(orientations))
            print(f"\r  [{'#' * done}{'.' * (30 - done)}] {i + 1}/{len(orientations)}", end="", file=sys.stderr,
                  flush=True)
    if progress:
        print(file=sys.stderr)
    inter = intersection(models, subdivisions)
    return {"robot": robot.name, "workspace": workspace, "rows": rows, "intersection_volume": inter["volume"],
            "intersection_center": inter["center"], "intersection_message": inter["message"]}


def intersection(models, subdivisions: int = DEFAULT_SUBDIVISIONS) -> dict:
    """Star-shaped intersection of several orientations' workspaces from one common centre."""
    centre = None
    for model in models:
        if model.hull.center_inside and all(m.contains(model.hull.center)[0] for m in models):
            centre = model.hull.center
            break
    if centre is None:
        return {"volume": 0.0, "center": None,
                "message": "no common centre inside every orientation's workspace: the intersection is empty "
                           "or too small to find"}
    hulls = [hull_from_center(m, centre, subdivisions) for m in models]
    radii = np.min(np.vstack([h.radii for h in hulls]), axis=0)
    first = hulls[0]
    if first.planar:
        hull = measure_planar(centre, first.directions, radii, True, "intersection")
    else:
        mesh = octahedron_sphere(subdivisions)
        volume = mesh_volume(mesh, radii).volume  # the hull volume without more rays (scale-free)
        hull = measure_spatial(centre, first.directions, radii, mesh, True, "intersection", known(volume))
    return {"volume": hull.volume, "center": centre.tolist(), "message": "star-shaped from the common centre"}


def plot_sweep(result: dict, path: str) -> None:
    """Volume against yaw (one line per roll/pitch pair)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    fig, ax = plt.subplots(figsize=(6.5, 4.2), dpi=110)
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["roll"], r["pitch"]), []).append(r)
    for (roll, pitch), rs in groups.items():
        ax.plot(np.degrees([r["yaw"] for r in rs]), [r["volume"] for r in rs], "o-",
                label=f"roll {np.degrees(roll):.1f}°, pitch {np.degrees(pitch):.1f}°")
    ax.axhline(result["intersection_volume"], color="k", ls="--", lw=1, label="intersection over the set")
    ax.set_xlabel("yaw [deg]")
    ax.set_ylabel("workspace volume")
    ax.set_title(f"{result['robot']}: volume over orientations")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
