"""Signed distance against an independent ray-marching reference."""

import numpy as np
import pytest

from cdpr_workspace.core.distance import signed_distance
from cdpr_workspace.core.errors import PoseError
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.core.sphere import circle_directions

from references import CONFIG, closure_reference, structure_matrix_metres


def _fibonacci(n):
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5 ** 0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def _march(model, p, dirs, tmax, steps):
    """First status change along each direction: sampled, then bisected (no roots involved); every
    direction's steps in one batch."""
    status = model.contains(p)[0]
    ts = np.linspace(0, tmax, steps + 1)[1:]
    changed = np.concatenate([model.contains((p + dirs[i:i + 500, None, :] * ts[None, :, None]).reshape(-1, p.size))
                              .reshape(-1, steps) != status for i in range(0, len(dirs), 500)])
    hit = np.flatnonzero(changed.any(axis=1))
    first = changed[hit].argmax(axis=1)
    a, b = np.where(first > 0, ts[first - 1], 0.0), ts[first]
    for _ in range(40):
        mid = 0.5 * (a + b)
        same = model.contains(p + mid[:, None] * dirs[hit]) == status
        a, b = np.where(same, mid, a), np.where(same, b, mid)
    best = np.full(len(dirs), np.inf)
    best[hit] = b
    return best


def reference_distance(model, p, rng):
    dim = model.dim
    dirs = _fibonacci(3000) if dim == 3 else circle_directions(720)
    t = _march(model, p, dirs, 4.0, 400)
    k = int(np.argmin(t))
    best, bd = t[k], dirs[k]
    for spread in (0.03, 0.006, 0.0012):
        local = bd + spread * rng.normal(size=(120, dim))
        local /= np.linalg.norm(local, axis=1)[:, None]
        tl = _march(model, p, local, best * 1.05, 60)
        j = int(np.argmin(tl))
        if tl[j] < best:
            best, bd = tl[j], local[j]
    return best


@pytest.mark.parametrize("name", ["ipanema1.yaml", "planar4.yaml", "spatial8.yaml", "../test/data/robots/r7.yaml"])
def test_interior_distance_matches_reference(name):
    robot = load_robot(CONFIG / name)
    model = build_model(robot)
    rng = np.random.default_rng(21)
    hull = model.hull
    checked = 0
    while checked < 6:
        v = hull.vertices[rng.integers(len(hull.vertices))]
        p = hull.center + rng.uniform(0.2, 0.95) * (v - hull.center)
        res = signed_distance(model, p)
        assert res.inside and res.distance > 0
        ref = reference_distance(model, p, rng)
        assert abs(res.distance_upper - ref) < 1e-3, (name, p, res.distance_upper, ref)  # the verified point
        assert res.distance <= ref + 1e-6, (name, p, res.distance, ref)  # the published margin: never larger
        # the nearest point is on the boundary: the status flips across it
        n = res.direction
        assert model.contains(res.nearest - 1e-6 * n)[0] and not model.contains(res.nearest + 1e-6 * n)[0]
        checked += 1


@pytest.mark.parametrize("name", ["planar4.yaml", "spatial8.yaml", "../test/data/robots/r7.yaml"])
def test_exterior_distance_is_a_boundary_point_and_close(name):
    robot = load_robot(CONFIG / name)
    model = build_model(robot)
    rng = np.random.default_rng(4)
    hull = model.hull
    for _ in range(5):
        v = hull.vertices[rng.integers(len(hull.vertices))]
        p = v + rng.uniform(0.02, 0.15) * (v - hull.center) / np.linalg.norm(v - hull.center)
        res = signed_distance(model, p)
        if res.inside:
            continue
        assert res.distance < 0
        ref = reference_distance(model, p, rng)
        # never reports more margin than exists, and is close to the reference
        assert -res.distance >= ref - 1e-3
        assert -res.distance - ref < 1e-3, (name, p, res.distance, ref)
        # the nearest point is on the boundary (it may be an edge or a corner seen from outside)
        ball = res.nearest + 1e-4 * rng.normal(size=(400, model.dim))
        status = model.contains(ball)
        assert status.any() and not status.all()


def test_nearest_point_on_a_nodal_edge_of_a_factored_minor():
    """r7 has four coplanar cables at z = 0, so three minors share a linear factor and the nearest
    boundary point of these positions lies where two sheets of one minor's surface cross (its
    gradient vanishes there).  The first version stopped a pattern search 5 to 7 mm short of it;
    1971 is an interior one whose nearest surface was not the one of the best first hit."""
    model = build_model(load_robot(CONFIG / "../test/data/robots/r7.yaml"), center=(2, 1.5, 1))
    rng = np.random.default_rng(12)
    for p in ([2.82456, 1.932099, 0.032255], [2.428668, 2.318014, 0.039937], [1.795331, 1.655377, 0.570245]):
        res = signed_distance(model, p)
        ref = reference_distance(model, np.array(p), rng)
        verified = res.distance_upper if res.inside else -res.distance
        assert abs(verified - ref) < 1e-4, (p, res.distance, ref)
        assert abs(res.distance) <= ref + 1e-6 if res.inside else -res.distance_upper <= ref + 1e-6
        ball = res.nearest + 1e-5 * rng.normal(size=(400, 3))
        status = model.contains(ball)
        assert status.any() and not status.all()


@pytest.mark.parametrize("name,p", [("spatial8.yaml", [-0.453515, 0.879974, 2.715672]),
                                    ("ipanema1.yaml", [1.426535, 2.750242, 0.071612])])
def test_no_false_crossing_where_two_minors_vanish_together(name, p):
    """Along some rays two minors change sign at the same point (the status stays), and a
    nearly vanishing cubic coefficient puts a spurious root near 1e12.  The status after the
    double root was sampled half-way to that root, in rounding noise, and reported a crossing:
    0.046 m instead of 0.335 m (spatial8), 0.5 mm instead of 66 mm (IPAnema 1)."""
    model = build_model(load_robot(CONFIG / name))
    res = signed_distance(model, p)
    ref = reference_distance(model, np.array(p), np.random.default_rng(2))
    assert not res.inside
    assert abs(-res.distance - ref) < 1e-3, (p, res.distance, ref)



@pytest.mark.parametrize("p", [[2.964283, -0.19214, -0.184797], [3.887545, 2.293287, -0.230959]])
def test_exterior_kink_between_tangent_surfaces_is_reached(p):
    """IPAnema 1 far outside: minors sharing a factor meet tangentially and only the pattern
    search gets to the nearest point; with a fixed set of 16 polls it stopped 4.8 and 1.3 mm
    short of the reference, now it is no farther than the reference.  At the first point the
    nearest point is a corner of the closure set that rays from the point meet only in a narrow
    cone: the reference's rays stop 1.5 mm beyond it (0.4330 m), the answer (the ray towards the
    nearest point of the certificate's polyhedron) reaches it (0.4315 m).  So the answer may be
    below the reference, by at most 2 mm, and is a crossing of the independent closure test."""
    robot = load_robot(CONFIG / "ipanema1.yaml")
    model = build_model(robot)
    res = signed_distance(model, p)
    ref = reference_distance(model, np.array(p), np.random.default_rng(1))
    assert not res.inside
    assert ref - 2e-3 <= -res.distance <= ref + 1e-4, (p, res.distance, ref)  # reached, and not trivially 0
    assert -res.distance_upper <= ref + 1e-6, (p, res.distance_upper, ref)  # below the reference (an upper bound)
    dof = robot.pattern.dof
    before = res.nearest - 2e-5 * res.direction
    assert not closure_reference(structure_matrix_metres(robot, model.rotation, before), dof)
    rng = np.random.default_rng(3)
    dirs = np.vstack([res.direction, rng.normal(size=(400, 3))])
    near = res.nearest + 2e-5 * dirs / np.linalg.norm(dirs, axis=1)[:, None]  # along the ray, or off it (grazing)
    assert any(closure_reference(structure_matrix_metres(robot, model.rotation, q), dof)
               for q in near)  # a genuine boundary point: the true distance is at most 2e-5 m more


def test_every_form_of_the_position_gets_the_same_answer():
    """signed_distance calls its kernel's entry point without type checks (`core.dispatch`): a list, a
    read-only, strided or 1 x 3 position must reach it as the array type it was resolved for; a wrong
    type there reads garbage, not a close answer."""
    model = build_model(load_robot(CONFIG / "../test/data/robots/r7.yaml"))
    p = model.hull.center + np.array([0.3, -0.2, 0.1])
    ref = signed_distance(model, p)
    frozen = p.copy()
    frozen.setflags(write=False)
    for q in (p.tolist(), frozen, np.repeat(p, 2)[::2], p.reshape(1, 3)):
        r = signed_distance(model, q)
        assert (r.distance, r.distance_upper, r.inside, r.found) == (ref.distance, ref.distance_upper, ref.inside,
                                                                     ref.found)
        assert np.array_equal(r.nearest, ref.nearest) and np.array_equal(r.direction, ref.direction)
    stats = np.zeros(5, dtype=np.int64)
    assert signed_distance(model, p, stats).distance == ref.distance and stats[0] > 0  # through the dispatcher
    with pytest.raises(PoseError, match="coordinates"):
        signed_distance(model, [1.0, 2.0])


def test_the_packed_tables_give_back_the_models_arrays():
    from cdpr_workspace.core.distance.tables import named_tables, pack_tables

    model = build_model(load_robot(CONFIG / "spatial8.yaml"))
    tables = named_tables.py_func(model.query_tables)
    basis = model.polys.basis
    pairs = [(tables.coeffs, model.surfaces.coeffs), (tables.tree, basis.tree), (tables.degree_start, basis.degree_start),
             (tables.derivative_index, basis.derivative[0]), (tables.derivative_factor, basis.derivative[1]),
             (tables.surface_index, model.surfaces.index), (tables.side_sign, model.surfaces.sign),
             (tables.zero_length, model.polys.cs), (tables.seeds, model.seed_points),
             (tables.frame_center, model.robot.frame_center), *zip(tables.shift, basis.shift)]
    for packed, source in pairs:
        assert packed.dtype == source.dtype and np.array_equal(packed, source) and not packed.flags.writeable
    assert tables.subset_surface.shape[0] > 0 and tables.frame_scale == model.robot.frame_scale
    with pytest.raises(TypeError, match="distance table 9"):
        pack_tables(tables._replace(surface_index=tables.surface_index.astype(np.int32)))
