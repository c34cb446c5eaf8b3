"""Compile (or load from the on-disk cache) every Numba kernel before serving."""

from __future__ import annotations

import time

import numpy as np

from .distance import signed_distance
from .model import build_model
from .robot import make_robot


def warm_up() -> float:
    """Run every kernel once on tiny planar and spatial robots; returns seconds taken."""
    start = time.perf_counter()
    planar = make_robot("warmup_planar", [(0, 0), (1, 0), (1, 1), (0, 1)],
                        [(-0.05, -0.05), (0.05, -0.05), (0.05, 0.05), (-0.05, 0.05)])
    box = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)], float)
    plat = np.array([(1, -1, 1), (-1, -1, 1), (-1, 1, 1), (1, 1, 1), (1, -1, -1), (-1, -1, -1), (-1, 1, -1),
                     (1, 1, -1)], float) * 0.05
    spatial = make_robot("warmup_spatial", box, plat)
    for robot in (planar, spatial):
        model = build_model(robot, subdivisions=1, planar_rays=16)
        center = model.hull.center
        signed_distance(model, center)
        signed_distance(model, center + 5.0)
        model.contains(np.atleast_2d(center))
    return time.perf_counter() - start
