"""The closure set of a redundant robot as a union of non-redundant ones, for the certificate.

With m > n + 1 cables the zero set of a minor can cross the interior of the closure set W (the
status does not change there).  Gale duality:
the columns positively span R^n iff their kernel (dimension r = m - n) holds a strictly positive
vector, i.e. iff the m Gale vectors g_i (the rows of a kernel basis) lie in an open half-space
{c . g > 0}.  That open cone of c is not all of R^r; on the relative interior of a facet of it,
c . g_i = 0 for one cable i and c . g_j > 0 for every other j, unless g_j is parallel to g_i,
which happens only where the minor of the n columns other than i and j vanishes.  So, away from
the zero sets of the minors, the m - 1 cables other than i still positively span, and by
induction W is the union of the closure sets W_S of the (n + 1)-cable subsets S.  Each W_S is
non-redundant: it is where the n + 1 Cramer values sigma_S,i N_S,i (the minors of S with the
signs of its kernel vector) share one strict sign.

So a set of points (a cell of `cells`) lies in W when, for one S, the n + 1 Cramer values
certainly share one strict sign over it, and outside W when every S certainly has values of
both signs there (the zero sets are a null set and the distance an infimum).  That test does not
see the rows of the closure tables at all: near a curve where n - 1 columns lose rank, every
term of their row vanishes while the status holds, and no row test can settle a cell there;
the subsets without those columns can.  Where a minor vanishes identically (symmetric designs
such as IPAnema 1), Gale vectors are parallel everywhere and the argument fails: such models
get no subset tables, and the row test alone applies.
"""

from __future__ import annotations

import itertools

import numpy as np


def subset_tables(surfaces, minor_index: np.ndarray, side_sign: np.ndarray, num_cables: int,
                  dof: int) -> tuple[np.ndarray, np.ndarray]:
    """For each (n + 1)-cable subset S: the surfaces of its n + 1 minors and the signs sigma_S,i
    making the surface values S's Cramer kernel vector ((nsub, n + 1) int64 and float64).

    None (shape (0, n + 1)) when a minor vanishes identically: the union does not apply then.
    `minor_index`, `side_sign`: `closure.side_tables`; `surfaces`: `surfaces.BoundarySurfaces`.
    """
    empty = (np.zeros((0, dof + 1), dtype=np.int64), np.zeros((0, dof + 1)))
    of_minor = surfaces.of_minor
    if np.any(of_minor < 0):
        return empty
    # the sign of each minor's factor onto its surface, read off the closure tables
    factor = np.zeros(of_minor.shape[0])
    factor[minor_index.ravel()] = (surfaces.sign / side_sign).ravel()
    minors = {s: i for i, s in enumerate(itertools.combinations(range(num_cables), dof))}
    surf, sign = [], []
    for subset in itertools.combinations(range(num_cables), dof + 1):
        # Cramer: the kernel of the n x (n + 1) matrix is x_i = (-1)^i det(columns other than i)
        rows = [minors[subset[:i] + subset[i + 1:]] for i in range(dof + 1)]
        surf.append([of_minor[q] for q in rows])
        sign.append([(-1.0) ** i * factor[q] for i, q in enumerate(rows)])
    return np.array(surf, dtype=np.int64), np.array(sign)


def subset_cables(num_cables: int, dof: int) -> np.ndarray:
    """(nsub, n + 1) int64: the cables of each subset of `subset_tables`, in its order; value p of a
    subset is the minor of its cables other than the p-th (Cramer)."""
    return np.array(list(itertools.combinations(range(num_cables), dof + 1)), dtype=np.int64).reshape(-1, dof + 1)
