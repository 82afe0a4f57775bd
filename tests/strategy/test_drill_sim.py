"""Shooting drill in the MuJoCo simulator: brain + runner + PoseController drive one robot
from random starts to score against an empty goal (truth as belief, so this tests the
behaviours and the trajectory, not sensing). Issue 5: omni3 must turn less than one-head."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.hal.frames import ActuatorCommand
from omnisoccer.net.messages import GameState
from omnisoccer.robot.control import PoseController
from omnisoccer.strategy import BehaviourRunner, TeamBrain
from tests.strategy.worlds import truth_world

pytest.importorskip("mujoco")
from omnisoccer.sim.simulator import Simulator


def _drill(preset: str, seed: int, trials: int = 6, seconds: float = 10.0):
    sim = Simulator.from_presets("persia2003", ((preset, 1), ("omni3", 1)), seed=seed)
    cfg = sim.robot_configs[0]
    rng = np.random.default_rng(seed)
    n_plan = round(1 / 30 / sim.control_dt)
    goals, turns = 0, []
    for _ in range(trials):
        ball = np.array([rng.uniform(-1, 3), rng.uniform(-2.5, 2.5)])
        pose = np.array([rng.uniform(-4, 2), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
        sim.reset(poses=[pose, [-5.8, 3.8, 0.0]], ball=ball)  # robot 1 parked in a corner
        brain = TeamBrain(sim.field, {0: cfg, 9: cfg}, 0, 1, goalkeeper=9)  # no keeper
        runner = BehaviourRunner(sim.field, cfg, 0, 0, 1)
        ctl = PoseController(cfg, 1, sim.control_dt)
        game = GameState(t=0.0, command="START")
        rot, last = 0.0, pose[2]
        for s in range(int(seconds / sim.control_dt)):
            tr = sim.truth()
            mouth = sim.ball_in_mouth(0)
            if s % n_plan == 0:
                w = truth_world(sim, 0, [0])
                cmd = runner.step(brain.decide(w, game)[0], tr.robot_poses[0], w, game, mouth)
            out = ctl.step(
                tr.robot_poses[0][None],
                tr.robot_twists_fcs[0][None],
                cmd.target[None],
                cmd.target_twist[None],
            )
            kick = cmd.kick if cmd.kick is not None and cmd.kick[0] == mouth else (-1, 0.0)
            sim.apply(0, ActuatorCommand(out.voltages[0], *kick))
            sim.apply(1, ActuatorCommand(np.zeros(3)))
            sim.step_control()
            th = sim.truth().robot_poses[0, 2]
            rot += abs(math.remainder(th - last, 2 * math.pi))
            last = th
            b = sim.truth().ball_pos
            if b[0] > sim.field.half_length and abs(b[1]) < sim.field.config.goal.inner_width / 2:
                goals += 1
                break
            if not sim.field.in_field(b[:2]):
                break
        turns.append(rot / (2 * math.pi))
    return goals, float(np.mean(turns))


def test_drill_scores_and_omni3_turns_less():
    g3, turns3 = _drill("omni3", 1)
    g1, turns1 = _drill("omni3-onehead", 1)
    assert g3 >= 5 and g1 >= 4  # of 6 starts, within 10 s each
    # gh-5: the three-kicker robot turns less than the one-head robot
    assert turns3 < 0.6 * turns1, (turns3, turns1)
