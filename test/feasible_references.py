"""Independent references for the wrench-feasible workspace: scipy's LP (HiGHS), no package kernels.

For each position, one LP finds cable forces f with A^T f = -w for every vertex w of the
required wrench box, f inside the force box shrunk by t, and maximises t: the position is
feasible iff t > 0.  A few dozen positions go into one block-diagonal LP (they decouple, so
each t is its own maximum).  `facet_slacks` writes the capacity margin's facets out by brute force instead.
"""

from __future__ import annotations

import itertools

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog


def unit_structure(robot, rotation, position) -> np.ndarray:
    """A^T with unit cable directions, written from the robot's anchors: n x m, moments in N m.

    Rows: 2T (fx, fy), 1R2T (fx, fy, mz), 3T (f), 3R3T and 2R3T (f, m): 2R3T keeps all six rows
    (rank 5), the LP does not need the projection.
    """
    return unit_structures(robot, rotation, np.asarray(position, dtype=float)[None, :])[0]


def unit_structures(robot, rotation, positions) -> np.ndarray:
    """`unit_structure` of many positions at once: (npts, n, m)."""
    d = robot.dim
    rot = np.asarray(rotation)[:d, :d]
    rb = robot.platform @ rot.T                                               # (m, d)
    cable = robot.anchors[None, :, :] - positions[:, None, :] - rb[None, :, :]  # (npts, m, d)
    u = cable / np.linalg.norm(cable, axis=2)[..., None]
    p = robot.pattern.value
    if p in ("2T", "3T"):
        cols = u
    elif p == "1R2T":
        cols = np.concatenate([u, (rb[None, :, 0] * u[..., 1] - rb[None, :, 1] * u[..., 0])[..., None]], axis=2)
    else:
        cols = np.concatenate([u, np.cross(np.broadcast_to(rb, u.shape), u)], axis=2)
    return np.transpose(cols, (0, 2, 1))


def wrench_vertices(robot, rotation) -> np.ndarray:
    """Vertices of the required wrench set (gravity wrench + wrench_set box), rows like `unit_structure`."""
    feas = robot.feasibility
    d = robot.dim
    rot = np.asarray(rotation)[:d, :d]
    weight = feas.mass * feas.gravity
    com = rot @ feas.center_of_mass
    p = robot.pattern.value
    if d == 2:
        base = np.array([weight[0], weight[1], com[0] * weight[1] - com[1] * weight[0]])
        boxes = [feas.wrench_force[0], feas.wrench_force[1], feas.wrench_moment[0]]
    else:
        base = np.concatenate([weight, np.cross(com, weight)])
        boxes = list(feas.wrench_force) + list(feas.wrench_moment)
    verts = [base + np.array(choice) for choice in itertools.product(*[sorted(set(b)) for b in boxes])]
    out = np.array(verts)
    if p in ("2T", "3T"):
        out = out[:, :d]
    return out


def facet_slacks(robot, rotation, position) -> np.ndarray:
    """Every facet side's slack (N, ascending) of the available wrench zonotope against the required set, moments
    divided by `robot.moment_scale`: for each n - 1 cables J with a null vector c of their columns (SVD, unit) and
    both signs, sum_i (f_mid_i c.a_i + f_half_i |c.a_i|) - max_w c.(-w); the smallest is the capacity margin."""
    feas = robot.feasibility
    a = unit_structure(robot, rotation, position).astype(float)
    verts = wrench_vertices(robot, rotation).astype(float)
    n, m = a.shape
    if n == 6:
        a[3:] /= robot.moment_scale
        verts[:, 3:] /= robot.moment_scale
    f_mid = 0.5 * (np.asarray(feas.f_min) + np.asarray(feas.f_max))
    f_half = 0.5 * (np.asarray(feas.f_max) - np.asarray(feas.f_min))
    out = []
    for cables in itertools.combinations(range(m), n - 1):
        _, sing, vt = np.linalg.svd(a[:, cables].T)
        if sing[-1] < 1e-9:
            continue
        for c in (vt[-1], -vt[-1]):
            dots = c @ a
            out.append(f_mid @ dots + f_half @ np.abs(dots) - np.max(-verts @ c))
    return np.sort(out)


def lp_force_margin(robot, rotation, positions, chunk: int = 32) -> np.ndarray:
    """Largest t (N) such that every required wrench is met by forces in [f_min + t, f_max - t]; > 0 feasible.

    One LP per `chunk` positions: HiGHS takes superlinear time in the size of the block-diagonal LP
    (800 positions of the 3T wrench-box case: 20 s in one LP, 1.1 s in LPs of 25 to 50).
    """
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    return np.concatenate([_block_margin(robot, rotation, positions[i:i + chunk])
                           for i in range(0, len(positions), chunk)])


def _block_margin(robot, rotation, positions) -> np.ndarray:
    """`lp_force_margin` of a few positions in one LP."""
    feas = robot.feasibility
    m = robot.num_cables
    verts = wrench_vertices(robot, rotation)
    nv = len(verts)
    npts = len(positions)
    per = nv * m + 1  # forces of every vertex, then t
    # A^T f_v = -w_v for every position k and vertex v: rows (k, v, i), columns (k, v, j)
    a = unit_structures(robot, rotation, positions)  # (npts, n, m)
    n = a.shape[1]
    k, v, i, j = np.meshgrid(np.arange(npts), np.arange(nv), np.arange(n), np.arange(m), indexing="ij")
    vals = np.broadcast_to(a[:, None, :, :], k.shape)
    keep = vals != 0.0
    a_eq = sp.csr_matrix((vals[keep], ((k * nv * n + v * n + i)[keep], (k * per + v * m + j)[keep])),
                         shape=(npts * nv * n, npts * per))
    b_eq = np.tile(-verts.reshape(-1), npts)
    # f + t <= f_max and -f + t <= -f_min, per position and force
    rows = np.arange(npts * 2 * nv * m)
    pos, f = np.divmod(rows, 2 * nv * m)
    col = pos * per + f % (nv * m)
    a_ub = sp.csr_matrix((np.concatenate([np.where(f < nv * m, 1.0, -1.0), np.ones(len(rows))]),
                          (np.concatenate([rows, rows]), np.concatenate([col, pos * per + per - 1]))),
                         shape=(len(rows), npts * per))
    b_one = np.concatenate([np.tile(feas.f_max, nv), -np.tile(feas.f_min, nv)])
    b_ub = np.tile(b_one, npts)
    c = np.zeros(npts * per)
    c[per - 1::per] = -1.0
    span = float(np.max(feas.f_max - feas.f_min))
    bounds = [(None, None)] * (npts * per)
    for k in range(npts):
        bounds[k * per + per - 1] = (None, span)
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    if res.status == 2 and npts > 1:  # some position balances no required wrench with any forces: one by one
        return np.concatenate([_block_margin(robot, rotation, positions[k:k + 1]) for k in range(npts)])
    if res.status == 2:
        return np.array([-np.inf])
    assert res.status == 0, res.message
    return res.x[per - 1::per]


def lp_feasible(robot, rotation, positions, chunk: int = 32) -> np.ndarray:
    """Feasibility of each position by the LP (`chunk` positions per LP), inside `bounds` too."""
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    inside = lp_force_margin(robot, rotation, positions, chunk) > 0.0
    if robot.bounds is not None:
        inside &= np.all((positions > robot.bounds[0]) & (positions < robot.bounds[1]), axis=1)
    return inside


def validated_feasible_contains(model, rng, lo, hi, count: int = 200):
    """The model's `contains`, after it agrees with the LP on random points of the box [lo, hi] and on some
    it calls feasible (a disagreement only within 1e-6 m of the boundary, at most two)."""
    pts = rng.uniform(lo, hi, size=(count, model.dim))
    many = rng.uniform(lo, hi, size=(50 * count, model.dim))
    pts = np.vstack([pts, many[model.contains(many)][: count // 2]])
    ours = model.contains(pts)
    ref = lp_feasible(model.robot, model.rotation, pts)
    assert ref.any(), "no validation point is feasible: the box or the robot is wrong"
    wrong = np.flatnonzero(ours != ref)
    for k in wrong:
        near = pts[k] + 1e-6 * np.vstack([np.eye(model.dim), -np.eye(model.dim)])
        assert np.any(lp_feasible(model.robot, model.rotation, near) != ref[k]), f"{pts[k]} misclassified"
    assert len(wrong) <= 2
    return model.contains


def monte_carlo_feasible_volume(model, lo, hi, samples: int = 1 << 19, replicates: int = 8, seed: int = 0):
    """(measure, standard error) of the wrench-feasible set inside the box [lo, hi] (which must hold it):
    randomised quasi-Monte Carlo (independently scrambled Sobol sets; their spread gives the error) with the
    LP-validated membership test, over the box shrunk to the feasible points of a coarse pass (with a margin
    of a tenth of the box)."""
    from scipy.stats import qmc

    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    contains = validated_feasible_contains(model, np.random.default_rng(seed), lo, hi)
    coarse = qmc.Sobol(model.dim, scramble=True, seed=seed + 1).random(1 << 14) * (hi - lo) + lo
    inside = coarse[contains(coarse)]
    if inside.shape[0] > 100:
        pad = 0.1 * (hi - lo)
        lo, hi = np.maximum(lo, inside.min(axis=0) - pad), np.minimum(hi, inside.max(axis=0) + pad)
    box = float(np.prod(hi - lo))
    fracs = [contains(qmc.Sobol(model.dim, scramble=True, seed=seed + 10 + r).random(samples // replicates)
                      * (hi - lo) + lo).mean() for r in range(replicates)]
    return float(np.mean(fracs)) * box, float(np.std(fracs, ddof=1)) * box / np.sqrt(replicates)
