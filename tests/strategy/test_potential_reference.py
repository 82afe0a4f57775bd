"""The compiled potential-field kernel agrees with its NumPy twin in
strategy/potential_reference.py."""

import numpy as np
import pytest

from omnisoccer.strategy.potential import EscapeState, FieldParams, plan_arrays
from omnisoccer.strategy.potential_reference import plan_reference


@pytest.mark.parametrize("keep_side", [False, True], ids=["no_escape_memory", "escape_memory"])
def test_plan_kernel_equals_its_twin_on_random_scenes(keep_side):
    """Robots among moving obstacles near the walls, some within ``arrive`` of their goal, some
    ignoring obstacles: targets, feed-forward twists, forces and escape sides agree."""
    rng = np.random.default_rng(31)
    params = FieldParams()
    for trial in range(40):
        r, k = int(rng.integers(1, 6)), int(rng.integers(0, 9))
        pose = np.column_stack(
            [rng.uniform(-6, 6, r), rng.uniform(-4.5, 4.5, r), rng.uniform(-3, 3, r)]
        )
        goal = pose + rng.normal(0, 0.1 if trial % 4 == 0 else 2.0, (r, 3))
        goal_vel = rng.normal(0, 0.3, (r, 3))
        obs = pose[rng.integers(0, r, k), :2] + rng.normal(0, 0.6, (k, 2))
        obs_vel = rng.normal(0, 1.0, (k, 2))
        orad, rrad = rng.uniform(0.1, 0.3, k), rng.uniform(0.2, 0.3, r)
        ignore = rng.random((r, k)) < 0.2
        side = rng.choice([-1.0, 0.0, 1.0], r)
        want, want_side = plan_reference(
            pose,
            goal,
            goal_vel,
            obs,
            obs_vel,
            orad,
            rrad,
            ignore,
            (6.0, 4.5),
            params,
            side,
            keep_side,
        )
        escape = EscapeState(side.copy()) if keep_side else None
        got = plan_arrays(
            pose, goal, goal_vel, obs, obs_vel, orad, rrad, ignore, (6.0, 4.5), params, escape
        )
        tight = {"rtol": 1e-12, "atol": 1e-12}
        np.testing.assert_allclose(got.target, want.target, **tight)
        np.testing.assert_allclose(got.target_twist, want.target_twist, **tight)
        np.testing.assert_allclose(got.force, want.force, **tight)
        if keep_side:
            np.testing.assert_array_equal(escape.side, want_side)
