"""Independent references for the wrench-feasible workspace: scipy's LP (HiGHS), no package kernels.

For each position, one LP finds cable forces f with A^T f = -w for every vertex w of the
required wrench box, f inside the force box shrunk by t, and maximises t: the position is
feasible iff t > 0.  Many positions go into one block-diagonal LP (they decouple, so each t
is its own maximum).  `facet_slacks` writes the capacity margin's facets out by brute force instead.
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
    d = robot.dim
    rot = np.asarray(rotation)[:d, :d]
    cols = []
    for a, b in zip(robot.anchors, robot.platform):
        rb = rot @ b
        cable = a - position - rb
        u = cable / np.linalg.norm(cable)
        p = robot.pattern.value
        if p in ("2T", "3T"):
            cols.append(u)
        elif p == "1R2T":
            cols.append(np.array([u[0], u[1], rb[0] * u[1] - rb[1] * u[0]]))
        else:
            cols.append(np.concatenate([u, np.cross(rb, u)]))
    return np.array(cols).T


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


def lp_force_margin(robot, rotation, positions) -> np.ndarray:
    """Largest t (N) such that every required wrench is met by forces in [f_min + t, f_max - t]; > 0 feasible."""
    feas = robot.feasibility
    m = robot.num_cables
    verts = wrench_vertices(robot, rotation)
    nv = len(verts)
    npts = len(positions)
    per = nv * m + 1  # forces of every vertex, then t
    eq_blocks, b_eq = [], []
    for pos in positions:
        a = sp.csr_matrix(unit_structure(robot, rotation, pos))
        eq_blocks.append(sp.hstack([sp.block_diag([a] * nv), sp.csr_matrix((a.shape[0] * nv, 1))]))
        b_eq.append(-verts.reshape(-1))
    eye = sp.identity(nv * m, format="csr")
    tcol = sp.csr_matrix(np.ones((nv * m, 1)))
    upper = sp.hstack([eye, tcol])        # f + t <= f_max
    lower = sp.hstack([-eye, tcol])       # -f + t <= -f_min
    one = sp.vstack([upper, lower])
    a_ub = sp.block_diag([one] * npts, format="csr")
    b_one = np.concatenate([np.tile(feas.f_max, nv), -np.tile(feas.f_min, nv)])
    b_ub = np.tile(b_one, npts)
    c = np.zeros(npts * per)
    c[per - 1::per] = -1.0
    span = float(np.max(feas.f_max - feas.f_min))
    bounds = [(None, None)] * (npts * per)
    for k in range(npts):
        bounds[k * per + per - 1] = (None, span)
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=sp.block_diag(eq_blocks, format="csr"), b_eq=np.concatenate(b_eq),
                  bounds=bounds, method="highs")
    if res.status == 2 and npts > 1:  # some position balances no required wrench with any forces: one by one
        return np.concatenate([lp_force_margin(robot, rotation, positions[k:k + 1]) for k in range(npts)])
    if res.status == 2:
        return np.array([-np.inf])
    assert res.status == 0, res.message
    return res.x[per - 1::per]


def lp_feasible(robot, rotation, positions, chunk: int = 500) -> np.ndarray:
    """Feasibility of each position by the LP (chunks keep each LP small), inside `bounds` too."""
    positions = np.atleast_2d(positions)
    t = np.concatenate([lp_force_margin(robot, rotation, positions[i:i + chunk])
                        for i in range(0, len(positions), chunk)])
    inside = t > 0.0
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
    ref = lp_feasible(model.robot, model.rotation, pts, chunk=100)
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
