"""Shoot-v0's kinds of start: the geometry of the ``"mouth"`` starts (the ball resting in a
kicker's mouth, in front of the goal) and that a kick fires from them at once."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from omnisoccer.envs import ShootEnv
from omnisoccer.envs.skills import MOUTH_GAP_M


def test_mouth_starts_hold_the_ball_in_a_kicker_facing_the_goal():
    env = ShootEnv(start="mouth", stack="truth", obs="truth", time_limit_s=1.0)
    used = set()
    for seed in range(12):
        env.reset(seed=seed)
        sim = env.episode.sim
        hx = sim.field.half_length
        tr = sim.truth()
        x, y, th = tr.robot_poses[0].tolist()
        bx, by = tr.ball_pos[:2].tolist()
        j = sim.ball_in_mouth(0)
        assert j >= 0, f"seed {seed}: the ball is in no kicker's mouth"
        used.add(j)
        assert 2.0 - 0.02 <= hx - bx <= 5.0 + 0.02 and abs(by) <= 1.5 + 0.02
        assert math.hypot(bx - x, by - y) == pytest.approx(MOUTH_GAP_M, abs=0.02)
        kicker = th + math.radians(sim.robot_configs[0].kickers.angles_deg[j])
        line = math.atan2(-by, hx - bx)
        off = math.remainder(kicker - line, math.tau)
        assert abs(off) <= math.pi / 4 + 0.05, f"seed {seed}: kicker {off:.2f} rad off the line"
    assert used == {0, 1, 2}  # every kicker is drawn


def test_a_kick_fires_from_a_mouth_start_at_once():
    env = ShootEnv(start="mouth", stack="truth", obs="truth", realism="ideal", time_limit_s=1.0)
    env.reset(seed=3)
    j = env.episode.sim.ball_in_mouth(0)
    action = env.codec.encode([0.0, 0.0, 0.0], kicker=j)
    for _ in range(3):
        env.step(action)
    speed = float(np.hypot(*env.episode.sim.truth().ball_vel[:2]))
    assert speed > 3.0


def test_a_bad_start_is_named():
    with pytest.raises(ValueError, match="start='corner'"):
        ShootEnv(start="corner")
