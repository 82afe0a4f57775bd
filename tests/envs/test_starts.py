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


def test_a_kick_margin_holds_the_ball_until_a_kicker_clearly_wins():
    from omnisoccer.core.config import load_robot
    from omnisoccer.envs.pilot import ActionCodec

    robot = load_robot("omni3")
    plain, held = ActionCodec(robot), ActionCodec(robot, kick_margin=1.0)
    #   vx, vy, omega, none, kicker 0, 1, 2
    weak = [0, 0, 0, 0.1, 0.5, 0.9, -1.0]  # kicker 1 largest, 0.8 above "none"
    strong = [0, 0, 0, -0.5, 0.2, 0.9, 0.9]  # kickers 1 and 2 tie, 1.4 above "none"
    assert plain.decode(weak).kicker == 1
    assert held.decode(weak).kicker == -1
    assert held.decode(strong).kicker == 1  # the first of the largest, as without a margin
    assert held.decode(held.encode(kicker=2)).kicker == 2  # encode's kick always fires
    with pytest.raises(ValueError, match=r"kick_margin = 2\.0"):
        ShootEnv(kick_margin=2.0)


def test_aim_shaping_rewards_turning_the_holding_kicker_to_the_goal():
    env = ShootEnv(
        start="mouth", stack="truth", obs="truth", realism="ideal", aim_weight=1.0, time_limit_s=1.0
    )
    env.reset(seed=3)
    ep, sim = env.episode, env.episode.sim
    hx = sim.field.half_length
    tr = sim.truth()
    x, y, _ = tr.robot_poses[0].tolist()
    bx, by = tr.ball_pos[:2].tolist()
    aim = abs(math.remainder(math.atan2(-y, hx - x) - math.atan2(by - y, bx - x), math.tau))
    assert ep._potentials(0)[2] == pytest.approx(aim, abs=1e-12)
    assert 0.0 < aim <= math.pi / 4 + 0.1
    # Standing still: no change of the aim, no reward; the shaping sums to the aim's change.
    _, r, *_ = env.step(env.codec.encode())
    assert abs(r) < 0.01
    # The aim is where the robot stands, not where it faces: a step sideways changes it, and
    # the shaping over the steps sums to that change.
    start_aim, total = ep._potentials(0)[2], 0.0
    for _ in range(6):
        _, r, term, trunc, _ = env.step(env.codec.encode([0.0, 0.6, 0.0]))
        total += r
        if term or trunc:
            break
    change = start_aim - ep._potentials(0)[2]
    assert abs(change) > 0.05
    assert total == pytest.approx(change, abs=1e-9)


def test_a_kicked_ball_keeps_the_aim():
    env = ShootEnv(start="mouth", stack="truth", obs="truth", realism="ideal", time_limit_s=1.0)
    env.reset(seed=5)
    ep, sim = env.episode, env.episode.sim
    before, ball0 = ep._potentials(0), sim.truth().ball_pos[:2].copy()
    fire = env.codec.encode(kicker=sim.ball_in_mouth(0))
    for _ in range(5):
        env.step(fire)
    after = ep._potentials(0)
    assert float(np.hypot(*(sim.truth().ball_pos[:2] - ball0))) > 0.5  # the ball flew off
    assert after[2] == pytest.approx(before[2], abs=0.02)  # along the line the aim measures


def test_handover_starts_begin_where_the_scripted_approach_enters_the_gate():
    """From ``"handover"`` starts the episode begins on the learner's own belief inside the
    gate, its clock at zero, the robot often still moving, the same start for the same seed;
    the scripted striker played until then (the ball was reached)."""
    from omnisoccer.envs.skill import SkillGate
    from omnisoccer.envs.skills import HANDOVER_GATE

    env = ShootEnv(start="handover", time_limit_s=1.0)
    axes = [math.radians(a) for a in (0.0, 120.0, 240.0)]
    speeds, waits = [], []
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        assert HANDOVER_GATE.enters(obs, axes), f"seed {seed}: the start is outside the gate"
        assert info["t"] == 0.0 and obs[24] == 1.0  # the episode's clock starts here
        ep = env.episode
        waits.append(ep.t0)
        speeds.append(math.hypot(obs[4], obs[5]))
        truth = ep.sim.truth()
        reach = np.hypot(*(truth.ball_pos[:2] - truth.robot_poses[0, :2]))
        assert reach < HANDOVER_GATE.reach_m + 0.25, f"seed {seed}: ball {reach:.2f} m away"
    assert max(speeds) > 0.5, f"the robot never moves at the hand-over: {speeds}"
    assert max(waits) > 0.3  # the scripted approach played first
    again, _ = env.reset(seed=5)
    first, _ = ShootEnv(start="handover", time_limit_s=1.0).reset(seed=5)
    np.testing.assert_array_equal(again, first)
    with pytest.raises(TypeError, match="SkillGate"):
        ShootEnv(start="handover", gate={"line_deg": 45})
    tight = SkillGate(reach_m=0.45, line_deg=20.0, robot_speed_max=math.inf, turn_rate_max=math.inf)
    env = ShootEnv(start="handover", gate=tight, time_limit_s=1.0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        assert tight.enters(obs, axes), f"seed {seed}: outside the gate given"


def test_a_handover_start_whose_approaches_all_fail_is_a_plain_near_one(monkeypatch):
    from omnisoccer.envs import skills

    monkeypatch.setattr(skills, "HANDOVER_WAIT_S", 0.0)  # no approach can reach the gate
    env = ShootEnv(start="handover", time_limit_s=1.0)
    obs, info = env.reset(seed=2)
    assert info["t"] == 0.0 and obs[24] == 1.0
    assert env.episode.t0 < 0.1  # one planning cycle after the placement: nobody played it
    assert math.hypot(obs[4], obs[5]) < 0.1
