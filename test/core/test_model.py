"""The per-orientation model: one immutable object that a worker process can build and send back."""

import pickle

import numpy as np
import pytest

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot

from references import CONFIG


@pytest.mark.parametrize("name", ["spatial8.yaml", "planar4.yaml", "ipanema1.yaml"])
def test_a_model_pickles_with_its_lazy_volume(name):
    model = build_model(load_robot(CONFIG / name))
    copy = pickle.loads(pickle.dumps(model))  # before the volume was measured: the measurement travels
    assert np.array_equal(copy.hull.radii, model.hull.radii)
    assert copy.hull.volume == model.hull.volume and copy.hull.message == model.hull.message
    assert np.array_equal(copy.contains(model.hull.vertices[:50] * 0.999 + 0.001 * model.hull.center),
                          model.contains(model.hull.vertices[:50] * 0.999 + 0.001 * model.hull.center))
