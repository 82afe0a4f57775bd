"""Readable twin of the compiled kernel in :mod:`omnisoccer.worldmodel.assignment`.

:func:`assign_reference` states the problem ``assign`` solves and solves it by enumeration, so
a reader can check it on small matrices; the kernel (shortest augmenting paths) stays the one
that runs. ``tests/worldmodel/test_assignment_reference.py`` checks that both agree.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray


def assign_reference(cost: NDArray[np.float64]) -> NDArray[np.int64]:
    """The optimal one-to-one pairs of a (nr, nc) ``cost`` matrix, by trying all of them.

    Of all injective maps ``c`` from ``min(nr, nc)`` rows to columns (or columns to rows when
    ``nr > nc``) the one with the least ``sum_r cost[r, c(r)]``; the first found of equal sums
    (in the lexicographic order of ``itertools.permutations``). Cost
    ``nc! / (nc - nr)!`` sums: for matrices up to ~7 x 7.

    Returns:
        (nr,) the column assigned to each row, -1 for rows left over when ``nr > nc``.
    """
    nr, nc = cost.shape
    best, best_sum = None, np.inf
    if nr <= nc:
        for cols in itertools.permutations(range(nc), nr):
            s = sum(cost[r, c] for r, c in enumerate(cols))
            if s < best_sum:
                best, best_sum = np.array(cols, np.int64), s
        return np.zeros(0, np.int64) if best is None else best
    out = np.full(nr, -1, np.int64)
    for rows in itertools.permutations(range(nr), nc):
        s = sum(cost[r, c] for c, r in enumerate(rows))
        if s < best_sum:
            best, best_sum = rows, s
    for c, r in enumerate(best or ()):
        out[r] = c
    return out
