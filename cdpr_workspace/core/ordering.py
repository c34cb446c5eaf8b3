"""Insertion into a short sorted list: the one insertion sort of the kernels.

Root lists of a ray, the nearest seed points and the candidate surfaces of a distance
query are a few dozen entries long, where insertion as they come beats any sort.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, nogil=True, inline="always")
def insert_sorted(keys, ids, count, key, ident):
    """Insert (key, ident) into keys[:count] (ascending, ids alongside), growing it to count + 1.

    Equal keys keep their arrival order.  With count = len(keys) - 1 on a full list this keeps
    the smallest: the largest entry is overwritten (call only when key < keys[-1]).
    """
    m = count
    while m > 0 and keys[m - 1] > key:
        keys[m] = keys[m - 1]
        ids[m] = ids[m - 1]
        m -= 1
    keys[m] = key
    ids[m] = ident
