"""The Role Engine's assignment cost (strategy/roles.py, RoleEngine.propose) against the cost
written out in full."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from omnisoccer.strategy.roles import ROLES, RoleEngine, RoleParams, field_roles, role_positions


def _reference(xy, slots, roles, current, params):
    """``w_j |xy_i - slot_j| + change_cost_m [role_j != current_i]``, element by element."""
    cost = np.empty((len(xy), len(slots)))
    for i, (x, y) in enumerate(xy):
        for j, (sx, sy) in enumerate(slots):
            w = params.attacker_weight if roles[j] == "attacker" else 1.0
            d = np.sqrt((x - sx) ** 2 + (y - sy) ** 2)
            cost[i, j] = d * w + params.change_cost_m * (roles[j] != current[i])
    return cost


@pytest.mark.parametrize("seed", range(6))
def test_propose_minimises_the_written_out_cost(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    params = RoleParams(change_cost_m=float(rng.uniform(0.5, 3.0)))
    engine = RoleEngine(params)
    ids = rng.permutation(20)[:n]
    engine.current = {int(r): str(rng.choice(ROLES[1:])) for r in ids if rng.random() < 0.7}
    roles = field_roles(str(rng.choice(list(("defend", "contain", "build", "attack")))), n)
    ball = rng.uniform(-4, 4, 2)
    slots = role_positions(roles, ball, 6.0, 4.0, 1.0)
    xy = rng.uniform(-5, 5, (n, 2))
    got = engine.propose(ids, xy, roles, slots, ball)
    current = [engine.current.get(int(r), "") for r in ids]
    rows, cols = linear_sum_assignment(_reference(xy, slots, roles, current, params))
    assert got == {int(ids[r]): roles[c] for r, c in zip(rows, cols, strict=True)}
