"""The certified distance never overstates the margin, checked against an independent closure test.

The reference here is written without the package's polynomials: the structure matrix straight
from the geometry (as `references.structure_matrix_metres`, vectorised), its kernel by SVD, and
wrench closure as "some kernel vector is strictly positive" (kernel of dimension 1: one sign;
dimension 2: the rows of the kernel basis lie in an open half-plane).  For each query:

- no status change in the ball of the certified radius (inside `distance`, outside
  `-distance_upper`, less 1e-6 m): sampled on spheres inside it, densely for some points;
- the verified nearest point is a genuine crossing: the reference status is the point's just
  before it along the direction and not just after;
- the gap `distance_upper - distance` is at most 1 mm at the 99th percentile, inside and outside.
"""

import functools
import itertools

import numpy as np
import pytest

from cdpr_workspace.core.distance import signed_distance
from cdpr_workspace.core.distance.tables import named_tables
from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot, make_robot
from cdpr_workspace.core.rotation import rpy_to_matrix

from references import CONFIG, ROOT

#: The rule's rounding allowance (metres).
ROUND = 1e-6
#: Step before the verified nearest point (metres) where the reference must agree with the point,
#: and steps after it of which one at least must differ (the far side can be a thin sliver).
STEP = 2e-5
STEPS_AFTER = (2e-7, 2e-6, 2e-5)


def _structure_batch(robot, rotation, points):
    """Structure matrices (npts, rows, m) at positions in metres, from the geometry alone."""
    d = robot.dim
    rot = np.asarray(rotation)[:d, :d]
    rb = robot.platform @ rot.T                                   # (m, d)
    lengths = robot.anchors[None, :, :] - points[:, None, :] - rb[None, :, :]  # (npts, m, d)
    pattern = robot.pattern.value
    if pattern in ("2T", "3T"):
        cols = lengths
    elif pattern == "1R2T":
        moment = rb[None, :, 0] * lengths[..., 1] - rb[None, :, 1] * lengths[..., 0]
        cols = np.concatenate([lengths, moment[..., None]], axis=-1)
    else:  # 3R3T, and the full 6-row matrix of 2R3T (rank 5)
        cols = np.concatenate([lengths, np.cross(np.broadcast_to(rb, lengths.shape), lengths)], axis=-1)
    return np.transpose(cols, (0, 2, 1))


def closure_batch(robot, rotation, points) -> np.ndarray:
    """Independent wrench-closure test of many positions (metres)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    return _positively_spanning(_structure_batch(robot, rotation, pts), robot.pattern.dof)


def _positively_spanning(mats, dof) -> np.ndarray:
    """Whether the columns of each matrix (npts, rows, m) of rank `dof` positively span its range."""
    _, sv, vt = np.linalg.svd(mats)
    full_rank = sv[:, dof - 1] > 1e-10 * sv[:, 0]
    kernel = vt[:, dof:, :]                                       # (npts, k, m)
    k = kernel.shape[1]
    if k == 1:
        v = kernel[:, 0, :]
        ok = np.all(v > 0, axis=1) | np.all(v < 0, axis=1)
    elif k == 2:
        rows = np.transpose(kernel, (0, 2, 1))                    # (npts, m, 2)
        nonzero = np.all(np.linalg.norm(rows, axis=2) > 1e-12, axis=1)
        ang = np.sort(np.arctan2(rows[..., 1], rows[..., 0]), axis=1)
        gaps = np.diff(np.concatenate([ang, ang[:, :1] + 2 * np.pi], axis=1), axis=1)
        ok = nonzero & (gaps.max(axis=1) > np.pi)                 # all rows in an open half-plane
    else:
        raise AssertionError(f"reference written for redundancy 1 or 2, not {k}")
    return full_rank & ok


def _crossed8():
    """An 8-cable 3R3T robot crossed in both x and y (the issue's kind): each cable goes to the
    platform corner on the far side in x and y, the near side in z."""
    frame = np.array([(x, y, z) for z in (0.0, 2.5) for (x, y) in ((0, 0), (4, 0), (4, 3), (0, 3))], float)
    half = np.array([0.15, 0.1, 0.075])
    centre = frame.mean(axis=0)
    side = np.sign(frame - centre)
    platform = np.column_stack([-side[:, 0], -side[:, 1], side[:, 2]]) * half
    return make_robot("crossed8", frame, platform)


ROBOTS = {
    "ipanema1": lambda: load_robot(CONFIG / "ipanema1.yaml"),
    "planar4": lambda: load_robot(CONFIG / "planar4.yaml"),
    "spatial8": lambda: load_robot(CONFIG / "spatial8.yaml"),
    "suspended8": lambda: load_robot(CONFIG / "suspended8.yaml"),
    "ipanema1_wirex8": lambda: load_robot(CONFIG / "ipanema1_wirex8.yaml"),
    "r7": lambda: load_robot(ROOT / "test" / "data" / "robots" / "r7.yaml"),
    "crossed8": _crossed8,
}


def _directions(rng, n, dim):
    d = rng.normal(size=(n, dim))
    return d / np.linalg.norm(d, axis=1)[:, None]


def _queries(model, rng, count):
    """Half inside-biased (between the hull centre and its vertices and a bit beyond), half
    uniform in the anchors' box grown by 10 %."""
    hull, robot = model.hull, model.robot
    verts = hull.vertices[rng.integers(len(hull.vertices), size=count // 2)]
    near = hull.center + rng.uniform(0.05, 1.3, size=(count // 2, 1)) * (verts - hull.center)
    lo, hi = robot.anchors.min(axis=0), robot.anchors.max(axis=0)
    box = lo + (hi - lo) * rng.uniform(-0.1, 1.1, size=(count - count // 2, robot.dim))
    return np.vstack([near, box])


def _closure_in_blocks(robot, rotation, points, block=20_000) -> np.ndarray:
    """`closure_batch` of any number of positions (none too), a block at a time (bounded memory)."""
    points = np.asarray(points, dtype=float).reshape(-1, robot.dim)
    return np.concatenate([np.zeros(0, dtype=bool)] + [closure_batch(robot, rotation, points[i:i + block])
                                                       for i in range(0, len(points), block)])


def _check(robot, model, points, rng, samples):
    """Assert the rule at every point; returns (inside gaps, outside gaps) in metres.

    The reference runs on all points' samples at once; the random samples are drawn in the order of
    a point-by-point check (each point's ball, then the 400 around its nearest point if its ray grazes)."""
    rot = model.rotation
    dim = robot.dim
    status0 = closure_batch(robot, rot, points)
    checked = []  # (point, result, radius of its certified ball less the rounding allowance)
    skipped = 0
    for p, ref_in in zip(points, status0):
        res = signed_distance(model, p)
        assert res.distance <= res.distance_upper + 1e-12, (p, res)
        if res.inside != ref_in:
            skipped += 1  # on the boundary within rounding: the flags may differ there
            continue
        if not res.found:
            continue
        certified = res.distance if res.inside else -res.distance_upper
        assert certified >= 0.0, (p, res)
        checked.append((p, res, max(certified - ROUND, 0.0)))
    assert skipped <= 2, skipped
    # along each direction: just before the verified point, and just after it
    steps = []
    for p, res, _ in checked:
        reach = abs(res.distance_upper if res.inside else res.distance)
        steps += [p + t * res.direction for t in [max(reach - STEP, 0.0)] + [reach + h for h in STEPS_AFTER]]
    along = _closure_in_blocks(robot, rot, steps).reshape(len(checked), 1 + len(STEPS_AFTER))
    balls, nears = [], []
    for (p, res, radius), row in zip(checked, along):
        dirs = np.vstack([_directions(rng, samples, dim), res.direction[None, :]]) if radius > 0.0 else np.zeros((0, dim))
        balls.append(np.vstack([p + f * radius * dirs for f in (1.0, 0.6, 0.25)]))
        grazing = not np.any(row[1:] != res.inside)  # the other side is near, off the ray
        nears.append(res.nearest + STEP * _directions(rng, 400, dim) if grazing else np.zeros((0, dim)))
    ball_in = np.split(_closure_in_blocks(robot, rot, np.vstack(balls or [np.zeros((0, dim))])),
                       np.cumsum([len(b) for b in balls])[:-1])
    near_in = np.split(_closure_in_blocks(robot, rot, np.vstack(nears or [np.zeros((0, dim))])),
                       np.cumsum([len(n) for n in nears])[:-1])
    gaps_in, gaps_out = [], []
    for (p, res, _), ball, same, row, near, around in zip(checked, balls, ball_in, along, nears, near_in):
        # no status change inside the certified ball (this is what "never larger" means)
        assert np.all(same == res.inside), (p, res.distance, res.distance_upper, ball[same != res.inside][:3])
        # the verified point is a genuine crossing
        assert row[0] == res.inside, (p, res)
        if len(near):
            assert np.any(around != res.inside), (p, res)
        (gaps_in if res.inside else gaps_out).append(res.distance_upper - res.distance)
    return np.array(gaps_in), np.array(gaps_out)


@functools.lru_cache(maxsize=None)
def _random_points(name):
    """(inside gaps, outside gaps) of 2000 points of a robot, the rule asserted at each: computed
    once for both tests below."""
    robot = ROBOTS[name]()
    rng = np.random.default_rng(2026)
    rot = np.eye(3) if robot.dim == 2 or name != "spatial8" else rpy_to_matrix(0.05, -0.04, 0.08)
    model = build_model(robot, rot)
    assert model.valid
    gaps_in, gaps_out = _check(robot, model, _queries(model, rng, 2000), rng, samples=24)
    assert gaps_in.size > 300 and gaps_out.size > 300
    assert np.all(gaps_out >= 0.0)
    return gaps_in, gaps_out


@pytest.mark.parametrize("name", list(ROBOTS))
def test_random_points_never_overstate(name):
    """2000 points per robot: the rule holds at every one (asserted in `_check`)."""
    _random_points(name)


#: Where the 1 mm gap at p99 is missed (p99 measured on these 2000 points): none now.  The factored certificate
#: took r7 from 1.4 m to 8.1 mm, IPAnema 1 from 1.6 m to 75 mm, suspended8 from 1.8 m to 273 mm; the flip sets'
#: polyhedra of planes took IPAnema 1 (all its surfaces products of planes) to 0.37 mm and r7 to 2.1 mm, their
#: pairs with r7's cubic factors to 0.80 mm.  suspended8 has 18 factors nearer than the verified point at its far
#: points, more than FREE_FACTORS: the branch and bound over their flip sets took it from 273 mm (capped at the
#: 11th factor) to 10.3 mm, and the exact division of `factors` (two of its quotients are planes, which the
#: least-squares division left with rounding terms above degree 1) to 0.50 mm.  The turned spatial8 has no exact
#: factor (its platform plane is not parallel to the anchors'): its cells stalled near the zero-length points
#: c_1 and c_7 (1.1 m at p99, 114 of 948 outside points above 1 mm); the balls of `distance.pinch` around them
#: and two more levels of cells took it to 0.50 mm (worst 0.62 mm).
MISSED_OUTSIDE: dict = {}


def _marked(missed):
    return [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=f"missed: gap p99 {missed[n]}"))
            if n in missed else n for n in ROBOTS]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_inside_gap_is_at_most_1_mm_at_p99(name):
    gaps_in, _ = _random_points(name)
    assert np.percentile(gaps_in, 99) <= 1e-3, np.percentile(gaps_in, 99)


@pytest.mark.parametrize("name", _marked(MISSED_OUTSIDE))
def test_outside_gap_is_at_most_1_mm_at_p99(name):
    _, gaps_out = _random_points(name)
    assert np.percentile(gaps_out, 99) <= 1e-3, np.percentile(gaps_out, 99)


@pytest.mark.parametrize("name", ["spatial8", "crossed8", "ipanema1_wirex8", "r7"])
def test_closure_set_is_the_union_of_its_n_plus_1_cable_subsets(name):
    """What the subsets of the cells rest on (`distance.union`), checked with the reference alone:
    a pose is in closure iff some n + 1 of its cables are; and the package's subset tables say
    which, as the reference does for each subset."""
    robot = ROBOTS[name]()
    model = build_model(robot)
    rng = np.random.default_rng(5)
    points = _queries(model, rng, 3000)
    mats = _structure_batch(robot, model.rotation, points)
    dof, m = robot.pattern.dof, robot.num_cables
    subsets = list(itertools.combinations(range(m), dof + 1))
    per_subset = np.column_stack([_positively_spanning(mats[:, :, list(s)], dof) for s in subsets])
    whole = _positively_spanning(mats, dof)
    assert 300 < whole.sum() < 2700
    assert np.array_equal(whole, per_subset.any(axis=1))
    tables = named_tables.py_func(model.query_tables)
    assert tables.subset_surface.shape == (len(subsets), dof + 1)
    values = model._scaled_values(points, model.surfaces.coeffs)[1]
    cramer = tables.subset_sign[None] * values[:, tables.subset_surface]  # (npts, nsub, n + 1)
    inside_subset = np.all(cramer > 0, axis=2) | np.all(cramer < 0, axis=2)
    assert np.array_equal(inside_subset, per_subset)


def test_no_subset_tables_where_a_minor_vanishes_identically():
    """IPAnema 1 (three minors identically zero): the union does not apply; the rows alone do."""
    model = build_model(ROBOTS["ipanema1"]())
    assert np.any(model.surfaces.of_minor < 0)
    assert named_tables.py_func(model.query_tables).subset_surface.shape[0] == 0


@pytest.mark.parametrize("name", ["r7", "crossed8", "ipanema1"])
def test_dense_balls_around_some_points(name):
    """Few points, each with a dense sphere of 1500 directions at four radii of the certified ball."""
    robot = ROBOTS[name]()
    model = build_model(robot)
    rng = np.random.default_rng(7)
    points = _queries(model, rng, 24)
    _check(robot, model, points, rng, samples=1500)


def test_the_issue_point_kind_crossed_robot_interior():
    """The issue's failure: interior points of a crossed 8-cable robot whose search stopped near an
    edge got distances up to 29.5 mm too large.  Here every interior point of 300 keeps its
    certified ball free of boundary, densely sampled."""
    robot = _crossed8()
    model = build_model(robot)
    rng = np.random.default_rng(11)
    hull = model.hull
    verts = hull.vertices[rng.integers(len(hull.vertices), size=300)]
    points = hull.center + rng.uniform(0.05, 0.98, size=(300, 1)) * (verts - hull.center)
    gaps_in, _ = _check(robot, model, points, rng, samples=200)
    assert gaps_in.size > 250  # the rule holds at each (the gap there is the miss named above)


@pytest.mark.parametrize("p", [[2.82456, 1.932099, 0.032255], [2.428668, 2.318014, 0.039937],
                               [1.795331, 1.655377, 0.570245]])
def test_nodal_curve_points(p):
    """r7: nearest boundary point where two sheets of a factored minor cross (a nodal curve)."""
    robot = ROBOTS["r7"]()
    model = build_model(robot, center=(2, 1.5, 1))
    rng = np.random.default_rng(3)
    _check(robot, model, np.array([p]), rng, samples=3000)


@pytest.mark.parametrize("name,p", [("ipanema1.yaml", [2.964283, -0.19214, -0.184797]),
                                    ("ipanema1.yaml", [3.887545, 2.293287, -0.230959]),
                                    ("spatial8.yaml", [-0.453515, 0.879974, 2.715672])])
def test_edge_and_corner_points_seen_from_outside(name, p):
    """Exterior points whose nearest boundary point is a kink between surfaces (an edge) or a
    corner: the verified point is a crossing and the certified ball is free of boundary."""
    robot = load_robot(CONFIG / name)
    model = build_model(robot)
    rng = np.random.default_rng(4)
    _check(robot, model, np.array([p]), rng, samples=3000)
    res = signed_distance(model, p)
    assert not res.inside and res.distance_upper < 0.0


#: Outside points where the flip sets' polyhedra of planes close the gap.  IPAnema 1: bench/run.py's
#: points with the largest gaps before (1.4 to 20.6 mm; 19 mm at the second, whose nearest point
#: the search had missed: the ray towards the polyhedron's nearest point finds it).  r7: points of
#: `_queries` where a cubic factor and planes shape the nearest flip set (gaps 1.7 to 4.1 mm before
#: the pair of the polyhedron's separating plane and the cubic, 0.5 mm after).
CELL_POINTS = {
    "ipanema1": [[3.735975, 3.143519, 0.446248], [1.148511, -0.081141, 1.650975], [-0.117836, -0.153501, -0.093909],
                 [2.753817, 3.090327, 1.375213], [3.036933, 0.668155, -0.212327], [4.213229, 2.872576, 0.107943],
                 [-0.187715, -0.213041, 1.585136], [2.894733, -0.203298, -0.199767], [2.47924, 2.730302, 1.673835]],
    "r7": [[2.623633, 3.111484, 2.114937], [3.319648, 2.371837, 2.188403], [2.479175, 3.034989, 2.012574],
           [0.965451, 3.01072, 2.007196]],
}


@pytest.mark.parametrize("name", list(CELL_POINTS))
def test_flip_set_polyhedra_close_the_gap_outside(name):
    """Dense spheres of 3000 directions at three radii of each certified ball hold no closure point
    (the reference), the verified point is a crossing, and the gap is at most 1 mm at each point."""
    robot = ROBOTS[name]()
    model = build_model(robot)
    rng = np.random.default_rng(12)
    _, gaps_out = _check(robot, model, np.array(CELL_POINTS[name]), rng, samples=3000)
    assert gaps_out.size == len(CELL_POINTS[name])
    assert np.all(gaps_out <= 1e-3), gaps_out


def test_a_point_on_a_zero_length_cable_is_on_the_boundary():
    """Where a cable has zero length the pose is on the boundary: distance 0, from both sides."""
    robot = load_robot(CONFIG / "planar4.yaml")
    model = build_model(robot)
    rb = robot.platform[0] @ np.eye(2).T
    pinch = robot.anchors[0] - rb
    res = signed_distance(model, pinch)
    assert res.distance == 0.0 and res.distance_upper == 0.0 and not res.inside


@pytest.mark.parametrize("name", ["r7", "spatial8", "suspended8"])
def test_linear_factors_are_planes_where_the_reference_minors_vanish(name):
    """What the factored certificate outside rests on (`distance.factors`), checked with the
    geometry alone: on each plane found as a factor of a surface, every minor of that surface
    (a 6 x 6 determinant of the structure matrix from the geometry) vanishes, and off it not."""
    robot = ROBOTS[name]()
    model = build_model(robot)
    tables = named_tables.py_func(model.query_tables)
    dof, m = robot.pattern.dof, robot.num_cables
    minors = list(itertools.combinations(range(m), dof))
    rng = np.random.default_rng(8)
    planes = 0
    for a, atom in enumerate(tables.atom_coeffs):
        if np.any(atom[4:] != 0.0):
            continue  # a quotient, not a plane
        planes += 1
        normal, offset = atom[1:4], atom[0]  # scaled: normal . u + offset = 0
        base = -offset * normal / (normal @ normal)
        t1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        t2 = np.cross(normal, t1)
        t1, t2 = t1 / np.linalg.norm(t1), t2 / np.linalg.norm(t2)
        on = base + rng.uniform(-1, 1, (20, 1)) * t1 + rng.uniform(-1, 1, (20, 1)) * t2
        off = on + 0.05 * normal / np.linalg.norm(normal)
        metres = lambda u: robot.frame_center + robot.frame_scale * u  # noqa: E731
        mats_on = _structure_batch(robot, model.rotation, metres(on))
        mats_off = _structure_batch(robot, model.rotation, metres(off))
        for s in np.where(np.any(tables.surface_atoms == a, axis=1))[0]:
            for q in np.where(model.surfaces.of_minor == s)[0]:
                cols = list(minors[q])
                d_on = np.abs(np.linalg.det(mats_on[:, :, cols]))
                d_off = np.abs(np.linalg.det(mats_off[:, :, cols]))
                assert np.all(d_on <= 1e-9 * d_off.max()), (a, s, q, d_on.max(), d_off.max())
                assert np.median(d_off) > 1e-6 * d_off.max()
    assert planes >= 2


@pytest.mark.parametrize("name", ["ipanema1", "r7", "suspended8"])
def test_flip_bound_uncapped_is_below_every_verified_boundary_point(name):
    """`certify.flip_radius` alone, at a limit far beyond the verified distance: `certify` caps its bound there,
    which would hide an overstated polyhedron distance wherever the search finds the nearest point.  Below the
    distance to the verified boundary point (itself a crossing of the reference) at every outside point, and
    within 1 % of it at several (a bound 1 % too large fails here).  On suspended8 (up to 25 factors within the
    limit) this is the branch and bound over the flip sets, stopped by its node budget far out."""
    from cdpr_workspace.core.distance.certify import flip_radius
    from cdpr_workspace.core.rays import taylor_shift

    robot = ROBOTS[name]()
    model = build_model(robot)
    tables = named_tables(model.query_tables)
    rng = np.random.default_rng(31)
    points = _queries(model, rng, 1200)
    points = points[~closure_batch(robot, model.rotation, points)][:400]
    shifted = np.empty(tables.coeffs.shape)
    toward = np.zeros(robot.dim)
    tight = 0
    for p in points:
        res = signed_distance(model, p)
        if res.inside or not res.found:
            continue
        reach = -res.distance
        after = closure_batch(robot, model.rotation, [p + (reach + h) * res.direction for h in STEPS_AFTER])
        if not after.any():  # a grazing ray: the crossing is off it, within STEP
            assert closure_batch(robot, model.rotation, res.nearest + STEP * _directions(rng, 400, robot.dim)).any()
            reach += STEP
        u = np.ascontiguousarray((p - tables.frame_center) / tables.frame_scale)
        taylor_shift(tables.coeffs, tables.shift, u, shifted)
        bound = flip_radius((tables.atom_coeffs, tables.surface_atoms, tables.shift, u), shifted[:, 0].copy(),
                            tables.surface_index, tables.side_sign, tables.quadratic_vars, tables.degree_start,
                            tables.tensor_weights, 10.0, 0.0, 0.0, toward, np.zeros(5, dtype=np.int64)) * tables.frame_scale
        assert bound <= reach + ROUND, (p, bound, reach)
        tight += bound >= 0.99 * reach
    assert tight >= 5, tight


#: suspended8: the outside points of the 2000 with the largest gaps while the flip sets were capped at
#: FREE_FACTORS factors (18 factors nearer than the verified point; gaps 337 to 583 mm then).  The branch
#: and bound over the flip sets closes all but the third to at most 1 mm (that one to 3.2 mm: the bound of its
#: nearest accepted flip set, from single factors, pairs and planes, falls short).
FAR_SUSPENDED = [[8.471525, 6.432794, 5.622486], [-8.450173, 6.370818, 5.512961], [8.359218, -6.305312, 5.747992],
                 [-8.431072, -6.110429, 5.063416], [-7.932308, -6.19956, 5.070125], [-8.071131, 5.924077, 5.328274],
                 [8.076831, 6.52597, 5.329044], [7.908443, 5.849794, 5.359041]]


def test_flip_set_search_closes_the_far_suspended_points():
    """Dense spheres of 3000 directions at three radii of each certified ball of the far suspended8 points hold
    no closure point (the reference), the verified point is a crossing, and the gap is at most 1 mm at all but one
    (a bound 1 % larger reaches past the verified crossing, along its direction, which the sphere holds)."""
    robot = ROBOTS["suspended8"]()
    model = build_model(robot)
    rng = np.random.default_rng(13)
    _, gaps_out = _check(robot, model, np.array(FAR_SUSPENDED), rng, samples=3000)
    assert gaps_out.size == len(FAR_SUSPENDED)
    assert np.sum(gaps_out <= 1e-3) >= len(FAR_SUSPENDED) - 1 and np.all(gaps_out <= 4e-3), gaps_out


def _enumerated_flip_bound(tables, u, limit):
    """(bound, free factors): `flip_radius`'s bound at scaled point u by trying every flip set of the factors
    nearer than `limit` (no search, no pruning, no cap): for each that the closure test accepts, the bound of
    that flip set alone (`_flip_set_bound`, checked against the reference by the tests above); the smallest,
    at least the rows' bound."""
    from cdpr_workspace.core.closure import is_closure
    from cdpr_workspace.core.distance.certify import (
        _factored_rows,
        _flip_set_bound,
        quadratic_radius,
        surface_norms,
    )
    from cdpr_workspace.core.rays import taylor_shift

    atoms, surface_atoms, degree_start = tables.atom_coeffs, tables.surface_atoms, tables.degree_start
    shifted = np.empty(tables.coeffs.shape)
    taylor_shift(tables.coeffs, tables.shift, u, shifted)
    values = shifted[:, 0].copy()
    factors = np.empty(atoms.shape)
    taylor_shift(atoms, tables.shift, u, factors)
    norms = np.empty((atoms.shape[0], 3))
    surface_norms(factors, degree_start, tables.tensor_weights, norms)
    hess, toward = np.empty((3, 3)), np.empty(3)
    planar = np.all(factors[:, degree_start[2]:] == 0.0, axis=1)
    radii = np.array([min(limit, abs(factors[a, 0]) / norms[a, 0]) if planar[a] else
                      quadratic_radius(factors, a, tables.quadratic_vars, degree_start, norms[a], limit, hess, toward)
                      for a in range(atoms.shape[0])])
    rows = _factored_rows(values, radii, surface_atoms, tables.surface_index, tables.side_sign, limit)
    free = [a for a in np.argsort(radii, kind="stable") if radii[a] < limit]
    bit = np.full(atoms.shape[0], -1, dtype=np.int64)
    bit[free] = np.arange(len(free))
    held = np.zeros((values.shape[0], len(free)), dtype=bool)  # surface s holds free factor k
    for s, a in zip(*np.nonzero(surface_atoms >= 0)):
        if bit[surface_atoms[s, a]] >= 0:
            held[s, bit[surface_atoms[s, a]]] = True
    masks = np.arange(1, 1 << len(free))
    flipped = (masks[:, None] >> np.arange(len(free))[None, :]) & 1  # (masks, factors)
    parity = (flipped @ held.T.astype(np.int64)) % 2                 # (masks, surfaces)
    cells = (np.empty((int(planar.sum()), 3)), np.empty(int(planar.sum())), np.empty(3),
             np.full((len(free), len(free)), -1.0))
    geometry = (factors, planar, bit, np.array(free, dtype=np.int64), radii, tables.quadratic_vars, degree_start,
                tables.tensor_weights, hess, toward)
    best = limit
    for mask, odd in zip(masks, parity):
        if is_closure(np.where(odd == 1, -values, values), tables.surface_index, tables.side_sign):
            best = min(best, _flip_set_bound(int(mask), int(mask).bit_length() - 1, best, geometry, cells)[0])
    return max(best, rows), len(free)


#: Outside points of suspended8 (upright, and turned by yaw 0.05 rad) with 11 to 16 factors nearer than the
#: verified point: `flip_radius` searches their flip sets (more than FREE_FACTORS), few enough to enumerate.
#: (-2.742, -4.009, 4.885) at yaw 0.05 left the set when the pinch balls settled some of its cells: its verified
#: point is now 34 mm farther, with 17 factors nearer than it.
SEARCHED_SUSPENDED = {
    0.0: [[1.021, -6.323, 5.402], [5.046, 7.446, 5.296], [8.82, -2.618, 5.288], [7.379, -1.864, 5.84],
          [-8.329, -3.541, 5.552], [6.655, -5.827, 5.549], [-7.236, -0.585, 5.358], [-7.518, 1.12, 5.651]],
    0.05: [[-6.5, 0.918, 5.525], [-3.214, -3.368, 5.33], [5.962, 1.643, 5.988], [-6.581, 2.318, 6.673],
           [-6.273, -0.518, 5.775], [-2.873, 4.767, 5.181], [4.602, 2.371, 6.688]]}


@pytest.mark.parametrize("yaw", sorted(SEARCHED_SUSPENDED))
def test_flip_set_search_equals_the_enumeration_of_every_flip_set(yaw):
    """The branch and bound over the flip sets never gives more than trying every flip set (1e-9 scaled), and
    the same (1e-6) where its node budget was not hit; with a floor (the bound `certify` already holds, which
    ends the search early) the caller's max(floor, result) is the enumeration's max with the floor.  Catches
    a search that drops a node it may not (e.g. a row taken as decided one factor early)."""
    from cdpr_workspace.core.distance.certify import FLIP_NODES, FREE_FACTORS, flip_radius
    from cdpr_workspace.core.rays import taylor_shift

    model = build_model(ROBOTS["suspended8"](), rpy_to_matrix(0.0, 0.0, yaw))
    tables = named_tables(model.query_tables)
    shifted = np.empty(tables.coeffs.shape)
    searched = 0
    for p in SEARCHED_SUSPENDED[yaw]:
        res = signed_distance(model, np.array(p))
        assert not res.inside and res.found
        u = np.ascontiguousarray((np.array(p) - tables.frame_center) / tables.frame_scale)
        limit = -res.distance / tables.frame_scale
        truth, nfree = _enumerated_flip_bound(tables, u, limit)
        assert FREE_FACTORS < nfree <= 16, (p, nfree)
        taylor_shift(tables.coeffs, tables.shift, u, shifted)
        for floor in (0.0, 0.5 * truth, 0.999 * truth, 1.2 * truth):
            stats = np.zeros(5, dtype=np.int64)
            bound = flip_radius((tables.atom_coeffs, tables.surface_atoms, tables.shift, u), shifted[:, 0].copy(),
                                tables.surface_index, tables.side_sign, tables.quadratic_vars, tables.degree_start,
                                tables.tensor_weights, limit, 0.0, floor, np.zeros(3), stats)
            got, want = max(floor, bound), max(floor, truth)
            assert got <= want + 1e-9, (p, floor, got, want)
            if stats[4] < FLIP_NODES:
                assert got >= want - 1e-6, (p, floor, got, want, stats[4])
                searched += floor == 0.0
    assert searched >= len(SEARCHED_SUSPENDED[yaw]) // 2, searched


#: Turned spatial8 (rpy 0.05, -0.04, 0.08): the outside points of the 2000 with the largest gaps before the balls
#: of `distance.pinch` (1.03 to 1.25 m: the cells stalled within 35 mm of the zero-length points c_1 and c_7).
FAR_TURNED = [[-0.250289, 1.946634, 2.726064], [-0.119794, 2.545698, 2.594182], [-0.124035, 2.887605, 2.716258],
              [4.336278, 0.380431, -0.117766], [4.364495, 0.308129, -0.09307], [-0.071304, 2.350927, 2.599967],
              [-0.063846, 2.811309, 2.59694], [-0.279462, -0.019822, 2.499656], [-0.384692, 0.36763, 2.542679],
              [-0.293631, 1.492091, 2.543219]]


def _turned_spatial8():
    robot = ROBOTS["spatial8"]()
    return robot, build_model(robot, rpy_to_matrix(0.05, -0.04, 0.08))


def test_far_points_of_the_turned_spatial8_reach_their_verified_distance():
    """Dense spheres of 3000 directions at three radii of each certified ball hold no closure point (the
    reference), the verified point is a crossing, and the gap is at most 1 mm at each point; a bound 1 % larger
    would hold one (along the verified direction, 1 % of about 1.3 m past a crossing into the closure set)."""
    robot, model = _turned_spatial8()
    rng = np.random.default_rng(14)
    points = np.array(FAR_TURNED)
    _, gaps_out = _check(robot, model, points, rng, samples=3000)
    assert gaps_out.size == len(FAR_TURNED)
    assert np.all(gaps_out <= 1e-3), gaps_out
    results = [signed_distance(model, p) for p in points]
    larger = [p + 1.01 * -res.distance_upper * res.direction for p, res in zip(points, results)]
    assert closure_batch(robot, model.rotation, np.array(larger)).all()


def _ball_samples(rng, centre, radius, count):
    """Points of the open ball: uniform in volume, and a tenth on spheres of 0.9 to 0.999 of the radius."""
    dirs = _directions(rng, count, centre.shape[0])
    fractions = np.concatenate([rng.uniform(0.0, 1.0, count - count // 10) ** (1 / 3),
                                rng.uniform(0.9, 0.999, count // 10)])
    return centre + radius * fractions[:, None] * dirs


@pytest.mark.parametrize("name", ["spatial8_turned", "crossed8", "suspended8"])
def test_pinch_balls_hold_no_point_of_their_subsets_closure(name):
    """What the balls of `distance.pinch` claim, with the reference alone: within the ball around c_i = a_i - R b_i
    of each subset (the package's radius, scaled to metres), the reference finds that subset of cables out of
    closure at 3000 points.  Where the package gives no ball to a subset holding cable i, the reference finds
    that subset in closure within 2 mm of c_i for some (a ball there would be wrong: the test catches it)."""
    robot, model = _turned_spatial8() if name == "spatial8_turned" else (ROBOTS[name](), build_model(ROBOTS[name]()))
    tables = named_tables.py_func(model.query_tables)
    dof, m = robot.pattern.dof, robot.num_cables
    subsets = list(itertools.combinations(range(m), dof + 1))
    assert tables.pinch_radius.shape == (m, len(subsets))
    rng = np.random.default_rng(9)
    cs = robot.anchors - robot.platform @ np.asarray(model.rotation).T
    balls = refused = 0
    for i, k in zip(*np.nonzero(tables.pinch_radius >= 0.0)):
        radius = tables.pinch_radius[i, k] * tables.frame_scale
        cables = list(subsets[k])
        if radius > 0.0:
            pts = _ball_samples(rng, cs[i], radius, 3000)
            inside = _positively_spanning(_structure_batch(robot, model.rotation, pts)[:, :, cables], dof)
            assert not inside.any(), (i, k, radius, pts[inside][:3])
            balls += 1
        elif i in cables:
            pts = _ball_samples(rng, cs[i], 2e-3, 3000)
            refused += _positively_spanning(_structure_batch(robot, model.rotation, pts)[:, :, cables], dof).any()
    assert balls >= 8, balls
    if name == "spatial8_turned":
        assert refused >= 4, refused  # c_0, c_3, c_5 and c_6 have closure points of their subsets 0.1 mm away
