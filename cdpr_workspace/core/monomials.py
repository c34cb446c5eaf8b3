"""The monomial basis of the boundary polynomials and its tables.

Monomials are in graded order (constant, linear, quadratic, cubic), so every
monomial but the constant is a lower one times one variable (`monomial_tree`),
and the Taylor shift to a ray origin is a fixed list of (alpha, beta) pairs
(`shift_tables`).  Everything here is built once per basis.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
from numba import njit


def monomial_exponents(dim: int, degree: int) -> np.ndarray:
    """Exponents of all monomials of total degree <= `degree`, by degree then lexicographically."""
    rows = []
    for total in range(degree + 1):
        for e in itertools.product(range(total, -1, -1), repeat=dim):
            if sum(e) == total:
                rows.append(tuple(e) + (0,) * (3 - dim))
    return np.array(rows, dtype=np.int64)


def monomial_tree(exps: np.ndarray) -> np.ndarray:
    """Row k = (parent, variable): monomial k is monomial `parent` times that variable.

    In the graded order every monomial but the constant (row 0, (0, -1)) has a parent of
    lower degree before it, so all monomials at a point cost one product each.
    """
    lookup = {tuple(e): i for i, e in enumerate(exps.tolist())}
    tree = np.zeros((exps.shape[0], 2), dtype=np.int64)
    tree[0] = (0, -1)
    for k, e in enumerate(exps.tolist()[1:], start=1):
        var = next(j for j, x in enumerate(e) if x > 0)
        parent = list(e)
        parent[var] -= 1
        tree[k] = (lookup[tuple(parent)], var)
    return tree


def derivative_tables(exps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d/du_j of monomial k is factor[j, k] times monomial index[j, k] (index -1: derivative 0).

    Differentiation maps the basis into itself, so derivatives of shifted polynomials are
    polynomials of the same basis (see `derivative_rows`).
    """
    lookup = {tuple(e): i for i, e in enumerate(exps.tolist())}
    index = np.full((3, exps.shape[0]), -1, dtype=np.int64)
    factor = np.zeros((3, exps.shape[0]))
    for k, e in enumerate(exps.tolist()):
        for j in range(3):
            if e[j] > 0:
                lower = list(e)
                lower[j] -= 1
                index[j, k] = lookup[tuple(lower)]
                factor[j, k] = e[j]
    return index, factor


@njit(cache=True, nogil=True)
def derivative_rows(coeffs, s, index, factor, out):
    """out[j] = coefficients of d(polynomial s)/du_j, for j < out.shape[0]."""
    out[:, :] = 0.0
    for j in range(out.shape[0]):
        for k in range(coeffs.shape[1]):
            if index[j, k] >= 0:
                out[j, index[j, k]] += factor[j, k] * coeffs[s, k]


class ShiftPairs(NamedTuple):
    """Taylor-shift table of a basis: one row per pair (alpha, beta <= alpha) of monomials.

    p(u0 + w) = sum over pairs of factor * u0^gamma * c_alpha * w^beta, gamma = alpha - beta and
    factor = prod_j C(alpha_j, beta_j) (see `rays.taylor_shift`).
    """

    alpha: np.ndarray   # (npairs,) int64, monomial index of alpha
    beta: np.ndarray    # (npairs,) int64, monomial index of beta
    gamma: np.ndarray   # (npairs, 3) int64, exponents alpha - beta
    factor: np.ndarray  # (npairs,) float64, product of binomial coefficients


def shift_tables(exps: np.ndarray) -> ShiftPairs:
    """Every pair (alpha, beta <= alpha) of the basis with gamma = alpha - beta and prod C(alpha_j, beta_j)."""
    lookup = {tuple(e): i for i, e in enumerate(exps.tolist())}
    pa, pb, pg, pf = [], [], [], []
    for ia, alpha in enumerate(exps.tolist()):
        for bx in range(alpha[0] + 1):
            for by in range(alpha[1] + 1):
                for bz in range(alpha[2] + 1):
                    beta = (bx, by, bz)
                    pa.append(ia)
                    pb.append(lookup[beta])
                    pg.append((alpha[0] - bx, alpha[1] - by, alpha[2] - bz))
                    pf.append(math.comb(alpha[0], bx) * math.comb(alpha[1], by) * math.comb(alpha[2], bz))
    return ShiftPairs(np.array(pa, dtype=np.int64), np.array(pb, dtype=np.int64),
                      np.array(pg, dtype=np.int64), np.array(pf, dtype=np.float64))


def degree_starts(exps: np.ndarray) -> np.ndarray:
    """start[j]: index of the first monomial of total degree >= j, j = 0..4 (start[4] = count).

    The basis is graded and of degree <= 3, so the monomials of degree j are start[j]:start[j+1].
    """
    degrees = exps.sum(axis=1)
    if np.any(np.diff(degrees) < 0) or degrees.max() > 3:
        raise ValueError("the monomial basis must be graded and of degree <= 3")
    return np.searchsorted(degrees, np.arange(5), side="left").astype(np.int64)


@njit(cache=True, nogil=True)
def monomial_values(tree, u, out):
    """Values of all monomials at u (2 or 3 coordinates), one product each (see `monomial_tree`)."""
    out[0] = 1.0
    for k in range(1, tree.shape[0]):
        out[k] = out[tree[k, 0]] * u[tree[k, 1]]


@njit(cache=True, nogil=True, inline="always")
def monomial_jet(tree, w, mono, dmono):
    """Every monomial and its partial derivatives at w: mono[k] = w^alpha_k, dmono[k, j] =
    d mono[k] / d w_j, by the product rule along the same tree as `monomial_values`."""
    dim = w.shape[0]
    mono[0] = 1.0
    for j in range(dim):
        dmono[0, j] = 0.0
    for k in range(1, tree.shape[0]):
        parent = tree[k, 0]
        var = tree[k, 1]
        mono[k] = mono[parent] * w[var]
        for j in range(dim):
            dmono[k, j] = dmono[parent, j] * w[var]
        dmono[k, var] += mono[parent]


def monomials_at(tree: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Vandermonde-type matrix: monomials (columns) at the points (rows)."""
    out = np.empty((points.shape[0], tree.shape[0]))
    for p in range(points.shape[0]):
        monomial_values(tree, np.ascontiguousarray(points[p], dtype=float), out[p])
    return out
