"""Compile (or load from the on-disk cache) every Numba kernel before serving."""

from __future__ import annotations

import time

import numpy as np

from ..core.distance import signed_distance
from ..core.feasible.distance import feasible_distance
from ..core.feasible.lines import feasible_full_volume
from ..core.feasible.model import build_feasible_model
from ..core.hull_volume import star_volume
from ..core.model import build_model
from ..core.robot import Feasibility, load_robot, make_robot
from ..core.rotation import rpy_to_matrix
from ..core.sphere import octahedron_sphere
from ..core.volume_full import closure_box, full_volume
from ..core.workspaces import build_workspace_model, signed_distance_of
from .resources import bundled_robot


def warm_up() -> float:
    """Run every kernel once on tiny planar and spatial robots; returns seconds taken."""
    start = time.perf_counter()
    # crossed layouts (platform = anchors mirrored and shrunk, unequally in space): a platform
    # merely similar to the anchor frame makes every cable pass through one point, and a cube in
    # a cube is rank-deficient too; either way the workspace is empty and the hull kernels never run
    square = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)
    planar = make_robot("warmup_planar", square, (square - 0.5) * np.array([-0.1, 0.1]))
    box = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)], float)
    spatial = make_robot("warmup_spatial", box, (box - 0.5) * np.array([-0.1, 0.1, -0.05]))
    for robot in (planar, spatial):
        model = build_model(robot, subdivisions=1, planar_rays=16)
        if not model.valid:
            raise RuntimeError(f"warm-up robot {robot.name} has an empty workspace: the hull kernels would stay cold")
        center = model.hull.center
        signed_distance(model, center)
        signed_distance(model, center + 5.0)
        model.contains(np.atleast_2d(center))
        full_volume(model, 16)
        if robot.dim == 3:  # tolerance 0: the refinement casts rays, and then the lines, whatever the estimates
            star_volume(model.surfaces, model.polys.basis, model.to_scaled(center), octahedron_sphere(1),
                        model.hull.radii / robot.frame_scale, closure_box(model.polys.cs), tolerance=0.0)
    seed = load_robot(bundled_robot())  # the node's default, a 2R3T robot: its projection kernels too
    turned = rpy_to_matrix(0.0, 0.0, 0.03)
    turned.setflags(write=False)  # as a pose's rotation arrives
    for rotation in (np.eye(3), turned):
        model = build_model(seed, rotation, subdivisions=1)
        signed_distance(model, model.hull.center)
    for robot in (planar, spatial):  # clipped to a box (`bounds`) that cuts the workspace
        lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
        box = np.array([lo + 0.45 * (hi - lo), hi])
        clipped = build_workspace_model("closure", make_robot(robot.name, robot.anchors, robot.platform, bounds=box),
                                        subdivisions=1, planar_rays=16)
        if not clipped.valid:
            raise RuntimeError(f"warm-up robot {robot.name} has an empty clipped workspace")
        for p in (clipped.hull.center, lo + 0.4 * (hi - lo), hi + 1.0):
            signed_distance_of(clipped, p)
        clipped.hull.volume
    for robot in (planar, spatial):  # the wrench-feasible kernels, with a wrench box (its code paths too)
        dim, m = robot.dim, robot.num_cables
        loads = Feasibility(np.full(m, 1.0), np.full(m, 100.0), 1.0, np.zeros(dim), -9.81 * np.eye(dim)[dim - 1],
                            np.full((dim, 2), [-0.1, 0.1]), np.zeros((1 if dim == 2 else 3, 2)))
        loaded = make_robot(robot.name, robot.anchors, robot.platform, robot.pattern, loads)
        for kind_robot in (loaded, make_robot(robot.name, robot.anchors, robot.platform, robot.pattern, loads,
                                              np.array([robot.anchors.min(axis=0), robot.anchors.max(axis=0)]))):
            model = build_feasible_model(kind_robot, subdivisions=1, planar_rays=16)
            if not model.valid:
                raise RuntimeError(f"warm-up robot {robot.name} has an empty wrench-feasible workspace")
            feasible_distance(model, model.hull.center)
            feasible_distance(model, model.hull.center + 5.0)
            model.contains(np.atleast_2d(model.hull.center))
            feasible_full_volume(model, 16)  # the volume service's volume_full
    return time.perf_counter() - start


if __name__ == "__main__":  # `make setup` compiles the kernel cache this way
    from ..core import KERNEL_CACHE

    print(f"kernels compiled or loaded in {warm_up():.1f} s (cache: {KERNEL_CACHE or 'NUMBA_CACHE_DIR'})")
