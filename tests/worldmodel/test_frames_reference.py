"""The compiled per-sighting rules agree with their NumPy twins in
worldmodel/frames_reference.py."""

import numpy as np
import pytest

from omnisoccer.net.messages import (
    BALL_COLUMNS,
    COL_BEARING,
    COL_CONFIDENCE,
    COL_DISTANCE,
    COL_SIGMA,
    COL_SIGMA_RADIAL,
    COL_SIGMA_TANGENTIAL,
    COL_TEAM,
    COL_X,
    COL_Y,
    OBSTACLE_COLUMNS,
)
from omnisoccer.worldmodel.frames import _admissible_obstacles, _ball_sightings, _best_balls
from omnisoccer.worldmodel.frames_reference import (
    admissible_obstacles_reference,
    ball_sightings_reference,
    best_balls_reference,
)


def _batch(rng, cols):
    m = int(rng.integers(1, 7))
    counts = rng.integers(0, 4, m)
    first = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    k = int(first[-1])
    rows = np.zeros((k, cols))
    rows[:, [COL_X, COL_Y]] = rng.uniform(-7, 7, (k, 2))
    rows[:, COL_SIGMA] = rng.uniform(0.01, 0.3, k)
    rows[:, COL_CONFIDENCE] = rng.choice([0.45, 0.9, 0.1], k)
    rows[:, COL_DISTANCE] = rng.uniform(0, 9, k)
    rows[:, COL_BEARING] = rng.uniform(-np.pi, np.pi, k)
    rows[:, COL_SIGMA_RADIAL] = rng.uniform(0.001, 0.3, k)
    rows[:, COL_SIGMA_TANGENTIAL] = rng.uniform(0.001, 0.1, k)
    if cols > COL_TEAM:
        rows[:, COL_TEAM] = rng.choice([-1.0, 0.0, 1.0], k)
    info = rng.uniform(0, 1, (m, 12))
    info[:, 2] = rng.uniform(1, 3, m)
    return rows, first, info


@pytest.mark.parametrize("isotropic", [False, True], ids=["full", "isotropic"])
def test_ball_rules_equal_their_twins(isotropic):
    rng = np.random.default_rng(45)
    for _ in range(60):
        balls, first, info = _batch(rng, BALL_COLUMNS)
        for in_field in (False, True):
            np.testing.assert_array_equal(
                _best_balls(balls, first, 6.0, 0.3, 6.5, 4.5, in_field),
                best_balls_reference(balls, first, 6.0, 0.3, 6.5, 4.5, in_field),
            )
        k2 = rng.uniform(1, 4, len(info))
        args = (balls, first, info, k2, 6.0, 0.3, 6.5, 4.5, 0.3, 0.01, isotropic)
        np.testing.assert_allclose(
            _ball_sightings(*args),
            ball_sightings_reference(*args).reshape(-1, 8),
            rtol=1e-12,
            atol=1e-15,
        )


def test_obstacle_rules_equal_their_twin():
    rng = np.random.default_rng(46)
    for _ in range(60):
        rows, first, info = _batch(rng, OBSTACLE_COLUMNS)
        got = _admissible_obstacles(rows, first, info, 6.0, 0.3, 6.5, 4.5, 0.0)
        want = admissible_obstacles_reference(rows, first, info, 6.0, 0.3, 6.5, 4.5, 0.0)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g, w)
