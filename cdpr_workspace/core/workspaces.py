"""The kinds of workspace, by name: one dispatch for the tracker, the CLI and the node."""

from __future__ import annotations

from .clipped import (
    ClippedModel,
    build_clipped_model,
    clipped_distance,
    clipped_full_volume,
    clipped_hull,
)
from .errors import CdprError
from .model import DEFAULT_PLANAR_RAYS, DEFAULT_SUBDIVISIONS, build_model
from .robot import Robot
from .volume_full import FullVolume, full_volume

#: Names of the workspace kinds, and their WorkspaceDistance / GetWorkspaceVolume codes.
KINDS = {"closure": 0, "feasible": 1}


def check_kind(kind: str) -> str:
    """The kind's name, or a CdprError naming the choices."""
    if kind not in KINDS:
        raise CdprError(f"unknown workspace kind {kind!r}; use one of {', '.join(KINDS)}")
    return kind


def build_workspace_model(kind: str, robot: Robot, rotation=None, center=None,
                          subdivisions: int = DEFAULT_SUBDIVISIONS, planar_rays: int = DEFAULT_PLANAR_RAYS):
    """A WorkspaceModel ("closure") or FeasibleModel ("feasible") at `rotation`."""
    if check_kind(kind) == "closure":
        if robot.bounds is not None:
            return build_clipped_model(robot, rotation, center=center, subdivisions=subdivisions,
                                       planar_rays=planar_rays)
        return build_model(robot, rotation, center=center, subdivisions=subdivisions, planar_rays=planar_rays)
    from .feasible.model import build_feasible_model

    return build_feasible_model(robot, rotation, center=center, subdivisions=subdivisions, planar_rays=planar_rays)


def hull_from_center(model, center, subdivisions: int = DEFAULT_SUBDIVISIONS):
    """The hull of `model`'s workspace cast from a centre known to be inside."""
    if getattr(model, "kind", "closure") == "feasible":
        from .feasible.model import build_feasible_model

        return build_feasible_model(model.robot, model.rotation, center=center, subdivisions=subdivisions).hull
    if isinstance(model, ClippedModel):
        return clipped_hull(model.base, center, "given centre", subdivisions)
    from .model import hull_at

    return hull_at(model, center, subdivisions=subdivisions)


def signed_distance_of(model, position, stats=None):
    """Signed distance of either kind of model (see `core.distance` and `core.feasible.distance`)."""
    if getattr(model, "kind", "closure") == "feasible":
        from .feasible.distance import feasible_distance

        return feasible_distance(model, position)
    if isinstance(model, ClippedModel):
        return clipped_distance(model, position, stats)
    from .distance import signed_distance

    return signed_distance(model, position, stats)


def prepared(model):
    """`model` with nothing left to build on first use: its converged volume measured and one signed distance
    queried at its centre, which builds the distance tables (13 ms on IPAnema 1, `WorkspaceModel.query_tables`).
    Run where a model is built off the control path, so that its first answers wait for none of it."""
    model.hull.volume
    signed_distance_of(model, model.hull.center)
    return model


def full_volume_of(model, lines: int | None = None) -> FullVolume:
    """The whole workspace's measure (`volume_full`) of either kind of model, clipped to the bounds when the
    robot has them (`volume_full`, `clipped`, `feasible.lines`)."""
    if getattr(model, "kind", "closure") == "feasible":
        from .feasible.lines import feasible_full_volume

        return feasible_full_volume(model, lines)
    if isinstance(model, ClippedModel):
        return clipped_full_volume(model, lines)
    return full_volume(model, lines)
