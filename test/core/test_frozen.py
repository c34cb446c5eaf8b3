"""The core's frozen dataclasses hold read-only arrays and compare without raising."""

import dataclasses

import numpy as np
import pytest

from cdpr_workspace.core.frozen import read_only
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot, make_robot
from cdpr_workspace.core.sphere import octahedron_sphere
from cdpr_workspace.runtime.tracking import WorkspaceTracker

from references import CONFIG


def _arrays(value, where):
    """Every array reachable through dataclass fields and tuples, with where it was found."""
    if isinstance(value, np.ndarray):
        yield where, value
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _arrays(getattr(value, f.name), f"{where}.{f.name}")
    elif isinstance(value, tuple):
        for i, v in enumerate(value):
            yield from _arrays(v, f"{where}[{i}]")


@pytest.fixture(scope="module")
def instances():
    model = build_model(load_robot(CONFIG / "ipanema1.yaml"))
    tracker = WorkspaceTracker(model.robot)
    pose = tracker.validate(1.0, (1.8, 1.5, 0.8), (0.0, 0.0, 0.0, 1.0))
    return {"model": model, "robot": model.robot, "polys": model.polys, "basis": model.polys.basis,
            "surfaces": model.surfaces, "hull": model.hull, "sphere": octahedron_sphere(2), "pose": pose}


def test_every_array_is_read_only(instances):
    found = [(w, a) for name, obj in instances.items() for w, a in _arrays(obj, name)]
    assert len(found) > 30  # the walk reaches the arrays (tuples of shift tables included)
    writable = [w for w, a in found if a.flags.writeable]
    assert not writable, writable
    hull = instances["hull"]
    with pytest.raises(ValueError, match="read-only"):
        hull.radii[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        instances["robot"].anchors += 1.0


@pytest.mark.parametrize("name", ["model", "robot", "polys", "basis", "surfaces", "hull", "sphere", "pose"])
def test_equality_and_hash_do_not_raise(instances, name):
    obj = instances[name]
    assert obj == obj and not (obj != obj)
    assert obj != dataclasses.replace(obj)  # a copy is another object: identity, never an array truth value
    assert hash(obj) == hash(obj)
    assert len({obj, obj}) == 1


def test_the_callers_arrays_stay_writable():
    anchors = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)
    robot = make_robot("square", anchors, (anchors - 0.5) * np.array([-0.1, 0.1]))
    assert not robot.anchors.flags.writeable
    rotation = np.eye(3)
    model = build_model(robot, rotation, subdivisions=1, planar_rays=16)
    assert rotation.flags.writeable and not model.rotation.flags.writeable
    rotation[0, 0] = 5.0  # the model holds its own copy: the caller cannot change it afterwards
    assert model.rotation[0, 0] == 1.0
    anchors[0, 0] = -3.0
    assert anchors.flags.writeable and robot.anchors[0, 0] == 0.0


def test_read_only_keeps_tuple_types():
    from typing import NamedTuple

    class Pair(NamedTuple):
        a: np.ndarray
        b: int

    pair = read_only(Pair(np.zeros(2), 3))
    assert isinstance(pair, Pair) and pair.b == 3 and not pair.a.flags.writeable
    plain = read_only((np.zeros(1), (np.ones(1),)))
    assert type(plain) is tuple and not plain[1][0].flags.writeable


def test_read_only_keeps_a_tuple_that_holds_no_writable_array():
    frozen = np.zeros(2)
    frozen.setflags(write=False)
    kept = (frozen, 3)
    assert read_only(kept) is kept
    mixed = (frozen, np.zeros(2))
    copied = read_only(mixed)
    assert copied is not mixed and copied[0] is frozen and not copied[1].flags.writeable


def test_frozen_of_read_only_is_the_constructors_instance(instances):
    from cdpr_workspace.core.frozen import frozen_of_read_only

    polys = instances["polys"]
    values = {f.name: getattr(polys, f.name) for f in dataclasses.fields(polys)}
    fast, built = frozen_of_read_only(type(polys), **values), type(polys)(**values)
    assert type(fast) is type(built)
    assert all(getattr(fast, f.name) is getattr(built, f.name) for f in dataclasses.fields(polys))
    assert fast.rank_deficient == built.rank_deficient
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.coeffs = None
    values.pop("projection")
    with pytest.raises(AttributeError):  # a field left out fails where it is read
        _ = frozen_of_read_only(type(polys), **values).projection
