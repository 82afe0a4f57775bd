"""The compiled assignment agrees with its exhaustive twin in worldmodel/assignment_reference.py
(and both with scipy's linear_sum_assignment)."""

import numpy as np
from scipy.optimize import linear_sum_assignment

from omnisoccer.worldmodel.assignment import assign
from omnisoccer.worldmodel.assignment_reference import assign_reference


def test_assign_equals_its_exhaustive_twin_on_random_matrices():
    rng = np.random.default_rng(41)
    for _ in range(300):
        nr, nc = int(rng.integers(1, 6)), int(rng.integers(1, 6))
        cost = rng.uniform(0, 10, (nr, nc))
        if rng.random() < 0.3:  # gated pairs, as the tracker builds them
            cost[rng.random((nr, nc)) < 0.4] = 1e6
        got = assign(cost)
        np.testing.assert_array_equal(got, assign_reference(cost))
        rows, cols = linear_sum_assignment(cost)
        np.testing.assert_array_equal(got[rows], cols)
