"""Shooting drill in the MuJoCo simulator (``experiments.drill``): brain + runner +
PoseController drive one robot from random starts to score against an empty goal (truth as
belief, so this tests the behaviours and the trajectory, not sensing). Issue 5: omni3 must
turn less than one-head."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")
from omnisoccer.experiments.drill import ONE, THREE, DrillJob, shooting_trials, starts


def _drill(preset: str, seed: int, trials: int = 6) -> tuple[int, float]:
    """Goals of ``trials`` far starts (10 s each) and the mean rotations per start."""
    got = shooting_trials(DrillJob(preset, "far", seed, trials))["trials"]
    return sum(t["scored_s"] is not None for t in got), float(
        np.mean([t["rotations"] for t in got])
    )


def test_drill_scores_and_omni3_turns_less():
    g3, turns3 = _drill(THREE, 1)
    g1, turns1 = _drill(ONE, 1)
    assert g3 >= 5 and g1 >= 4  # of 6 starts, within 10 s each
    # gh-5: the three-kicker robot turns less than the one-head robot
    assert turns3 < 0.6 * turns1, (turns3, turns1)


def test_near_starts_put_the_ball_beside_the_robot_the_same_for_a_seed():
    near = starts("near", 4, 50)
    gaps = [float(np.hypot(*(ball - pose[:2]))) for pose, ball in near]
    assert min(gaps) >= 0.4 and max(gaps) <= 0.7
    assert all(np.array_equal(a[1], b[1]) for a, b in zip(near, starts("near", 4, 50), strict=True))
    with pytest.raises(ValueError, match="drill start 'corner'"):
        starts("corner", 0, 1)
