"""A 4 v 4 match in the MuJoCo simulator with truth as belief: both teams' TeamBrain and
TeamRunner, PoseControllers and the automatic referee. It checks the team AI over whole
matches (roles, set pieces, no errors) apart from sensing and localization."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.hal.frames import ActuatorCommand
from omnisoccer.robot.control import PoseController
from omnisoccer.strategy import BehaviourRunner, TeamBrain, TeamRunner
from tests.strategy.worlds import truth_world

pytest.importorskip("mujoco")
from omnisoccer.sim.referee import Referee, RefereeRules
from omnisoccer.sim.simulator import Simulator


def play(home: str, away: str, seed: int, minutes: float):
    """Goals, mean rotations per minute per robot (home, away) and the brains."""
    sim = Simulator.from_presets("persia2003", ((home, 4), (away, 4)), seed=seed)
    ref = Referee(sim, RefereeRules(half_seconds=minutes * 30))
    teams = [np.flatnonzero(sim.team_of == t) for t in (0, 1)]
    d = (1, -1)
    brains = [
        TeamBrain(sim.field, {int(i): sim.robot_configs[i] for i in teams[t]}, t, d[t])
        for t in (0, 1)
    ]
    runners = [
        TeamRunner(
            [BehaviourRunner(sim.field, sim.robot_configs[i], int(i), t, d[t]) for i in teams[t]]
        )
        for t in (0, 1)
    ]
    ctls = [PoseController(sim.robot_configs[teams[t][0]], 4, sim.control_dt) for t in (0, 1)]
    n_plan = round(1 / 30 / sim.control_dt)
    ref.start()
    cmds: dict = {}
    rot = np.zeros(sim.n_robots)
    last = sim.truth().robot_poses[:, 2].copy()
    s = 0
    while not ref.ended:
        tr = sim.truth()
        game = ref.game_state()
        mouth = {int(i): sim.ball_in_mouth(int(i)) for i in range(sim.n_robots)}
        if s % n_plan == 0:
            for t in (0, 1):
                w = truth_world(sim, t, teams[t], teams[1 - t])
                asg = brains[t].decide(w, game)
                poses = {int(i): tr.robot_poses[i] for i in teams[t]}
                cmds.update(runners[t].step(asg, poses, w, game, mouth))
        for t in (0, 1):
            idx = teams[t]
            out = ctls[t].step(
                tr.robot_poses[idx],
                tr.robot_twists_fcs[idx],
                np.array([cmds[int(i)].target for i in idx]),
                np.array([cmds[int(i)].target_twist for i in idx]),
            )
            for k, i in enumerate(idx):
                c = cmds[int(i)]
                ok = c.kick is not None and c.kick[0] == mouth[int(i)] and game.running
                sim.apply(int(i), ActuatorCommand(out.voltages[k], *(c.kick if ok else (-1, 0.0))))
        sim.step_control()
        ref.step()
        th = sim.truth().robot_poses[:, 2]
        rot += np.abs(np.remainder(th - last + np.pi, 2 * np.pi) - np.pi)
        last = th.copy()
        s += 1
    rpm = rot / (2 * np.pi) / minutes
    return ref.stats.goals, (rpm[teams[0]].mean(), rpm[teams[1]].mean()), brains


@pytest.mark.slow
@pytest.mark.parametrize("seed", [11, 12, 13], ids=["seed11", "seed12", "seed13"])
def test_truth_match_roles_and_rotations(seed):
    minutes = 4.0
    _, (rpm3, rpm1), brains = play("omni3", "omni3-onehead", seed, minutes)
    for b in brains:
        for r in b.configs:
            times = b.roles.change_times(r)
            # gh-5: at most 3 role changes per robot per minute, never two within 1 s
            assert len(times) <= 3 * minutes
            assert np.all(np.diff(times) >= 1.0)
    assert rpm3 < rpm1  # gh-5: omni3 robots turn less than one-head robots
