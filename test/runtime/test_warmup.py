"""Warm-up compiles everything the node needs: no kernel is compiled while serving."""

import importlib
import math
import pkgutil

import numpy as np
from numba.core.registry import CPUDispatcher

import cdpr_workspace.core
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.rotation import rpy_to_matrix
from cdpr_workspace.runtime.tracking import WorkspaceTracker
from cdpr_workspace.runtime.warmup import warm_up

from references import CONFIG


def _signature_counts() -> dict:
    counts = {}
    for info in pkgutil.walk_packages(cdpr_workspace.core.__path__, "cdpr_workspace.core."):  # kernels live in core
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher):
                counts[f"{info.name.rsplit('.', 1)[-1]}.{name}"] = len(obj.signatures)
    return counts


def test_serving_after_warm_up_compiles_nothing():
    warm_up()
    before = _signature_counts()
    assert before["distance.distance_kernel"] >= 1 and before["hull._cast_from"] >= 1
    for name in ("ipanema1.yaml", "planar4.yaml", "spatial8.yaml"):
        tracker = WorkspaceTracker(load_robot(CONFIG / name))
        planar = tracker.robot.pattern.planar
        for rot in (np.eye(3), rpy_to_matrix(0.0, 0.0, 0.2) if planar else rpy_to_matrix(0.05, -0.04, 0.1)):
            tracker.recompute(rot)
            for xyz in ((1.8, 1.5, 0.8), (9.0, 9.0, 9.0), (2.0, 1.0, 1.0)):
                pose = tracker.validate(float(len(xyz)), xyz, (0.0, 0.0, 0.0, 1.0))
                tracker.answer(pose)
            tracker.model.contains(np.array([[1.8, 1.5, 0.8][:tracker.robot.dim]]))
        # a pose of a new orientation: the recompute takes the pose's rotation, a read-only array
        tracker.answer(tracker.validate(9.0, (1.8, 1.5, 0.8), (0.0, 0.0, math.sin(0.06), math.cos(0.06))))
    assert _signature_counts() == before


def test_the_volume_service_compiles_nothing_after_warm_up():
    """`get_workspace_volume` measures volume_full of either kind: the warm-up covers its line kernels."""
    from cdpr_workspace.core.workspaces import build_workspace_model, full_volume_of

    warm_up()
    before = _signature_counts()
    for name in ("spatial8.yaml", "planar4.yaml", "suspended8.yaml"):
        robot = load_robot(CONFIG / name)
        for kind in ("closure", "feasible"):
            full_volume_of(build_workspace_model(kind, robot, subdivisions=1), 16)
    assert _signature_counts() == before


def _build_in_a_fresh_process(args):
    """In a spawned worker: warm up, build a model from pickled arguments, and say what that compiled."""
    from cdpr_workspace.runtime.background import build_timed

    warm_up()
    before = _signature_counts()
    model, _ = build_timed(args)
    return model, sorted(k for k, v in _signature_counts().items() if before.get(k) != v)


def test_a_worker_process_compiles_nothing_and_its_model_answers_here_without_compiling():
    """The process recompute: its robot and the model it returns cross a pickle, which gives arrays back
    writable; they must arrive as read-only as built here, or the kernels compile for the new types."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    warm_up()
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        for name in ("ipanema1.yaml", "spatial8.yaml"):
            tracker = WorkspaceTracker(load_robot(CONFIG / name))
            pose = tracker.validate(1.0, (1.8, 1.5, 0.8), (0.0, 0.0, math.sin(0.03), math.cos(0.03)))
            model, compiled = pool.submit(_build_in_a_fresh_process, tracker.build_args(pose.rotation)).result()
            assert compiled == [], f"{name}: the worker compiled {compiled}"
            assert not model.hull.radii.flags.writeable
            before = _signature_counts()
            tracker.swap(model)
            tracker.answer(tracker.validate(2.0, (1.8, 1.5, 0.8), (0.0, 0.0, math.sin(0.03), math.cos(0.03))),
                           recompute=False)
            assert _signature_counts() == before, f"{name}: answering from the worker's model compiled"
