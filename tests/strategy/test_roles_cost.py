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


def test_plain_float_costs_are_the_array_formula() -> None:
    """The Role Engine's cost in plain floats (``roles._costs``) is the array expression's
    (``roles._cost_reference``) to the bit: random robots and slots, on a slot, far apart,
    tiny and huge offsets, both change costs."""
    from omnisoccer.strategy.roles import _change_cost, _cost_reference, _costs, _slot_weights

    rng = np.random.default_rng(8)
    states = ("defend", "contain", "build", "attack")
    for k in range(2000):
        n = int(rng.integers(1, 6))
        roles = field_roles(states[k % 4], n)
        ball = rng.uniform(-6, 6, 2)
        slots = role_positions(roles, ball, 6.0, 4.0, 1.0)
        scale = (1e-9, 1e-3, 1.0, 5.0, 1e6)[k % 5]
        xy = slots[rng.integers(0, n, n)] + rng.normal(0, scale, (n, 2))
        current = tuple(str(rng.choice(("", *ROLES[1:]))) for _ in range(n))
        w = _slot_weights(roles, float(rng.choice([1.0, 3.0, 2.7])))
        change = _change_cost(roles, current, float(rng.choice([0.0, 2.0, 1.3])))
        got = np.array(_costs(xy.tolist(), slots.reshape(-1).tolist(), w, change))
        want = _cost_reference(xy, slots, np.array(w), np.array(change))
        assert got.tobytes() == want.tobytes(), k
