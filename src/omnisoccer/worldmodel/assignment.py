"""Linear sum assignment (the Hungarian problem) for the small matrices of one robot frame.

``assign(cost)`` solves ``min sum cost[r, c]`` over one-to-one row/column pairs of a
rectangular (nr, nc) cost matrix, pairing ``min(nr, nc)`` of them, as
``scipy.optimize.linear_sum_assignment`` does. It is the same shortest-augmenting-path method
(Crouse 2016, "On implementing 2D rectangular assignment algorithms", which scipy implements),
compiled with numba so that the obstacle tracker can call it from its own compiled update
without a round trip through Python (the matrices here are at most ~20 x 10). Costs must be
finite: gate with a large finite cost, not ``inf``.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.worldmodel.assignment_reference``.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def assign(cost: NDArray[np.float64]) -> NDArray[np.int64]:  # pragma: no cover - compiled
    """Optimal one-to-one pairs of a finite (nr, nc) ``cost`` matrix.

    Returns:
        (nr,) the column assigned to each row, -1 for rows left over when ``nr > nc``.
    """
    nr, nc = cost.shape
    transpose = nr > nc
    c = cost.T.copy() if transpose else cost
    if transpose:
        nr, nc = nc, nr
    u = np.zeros(nr)
    v = np.zeros(nc)
    spc = np.empty(nc)  # shortest path cost to each column
    path = np.full(nc, -1, np.int64)
    col4row = np.full(nr, -1, np.int64)
    row4col = np.full(nc, -1, np.int64)
    sr = np.zeros(nr, np.bool_)
    sc = np.zeros(nc, np.bool_)
    remaining = np.empty(nc, np.int64)
    for cur in range(nr):
        # Dijkstra from row `cur` over reduced costs c - u - v to the nearest free column.
        min_val = 0.0
        i = cur
        n_rem = nc
        for it in range(nc):
            remaining[it] = nc - it - 1
        sr[:] = False
        sc[:] = False
        spc[:] = np.inf
        sink = -1
        while sink == -1:
            index = -1
            lowest = np.inf
            sr[i] = True
            for it in range(n_rem):
                j = remaining[it]
                r = min_val + c[i, j] - u[i] - v[j]
                if r < spc[j]:
                    path[j] = i
                    spc[j] = r
                if spc[j] < lowest or (spc[j] == lowest and row4col[j] == -1):
                    lowest = spc[j]
                    index = it
            min_val = lowest
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            sc[j] = True
            n_rem -= 1
            remaining[index] = remaining[n_rem]
        # dual update keeps the reduced costs non-negative
        u[cur] += min_val
        for i in range(nr):
            if sr[i] and i != cur:
                u[i] += min_val - spc[col4row[i]]
        for j in range(nc):
            if sc[j]:
                v[j] -= min_val - spc[j]
        # augment along the path back to `cur`
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            j, col4row[i] = col4row[i], j
            if i == cur:
                break
    if not transpose:
        return col4row
    out = np.full(nc, -1, np.int64)  # rows of the original matrix
    for r in range(nr):
        out[col4row[r]] = r
    return out
