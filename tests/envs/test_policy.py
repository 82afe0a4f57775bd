"""A policy (a callable observation -> action) plays a robot of an ordinary match."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from omnisoccer.envs.policy import attach_policy
from omnisoccer.match import load_match
from tests.envs.policies import forward


def test_a_policy_drives_a_robot_in_a_match_and_bad_actions_are_counted():
    match = load_match(seed=1, half_minutes=1.0, robots_per_team=2)
    calls = []

    def policy(obs):
        calls.append(obs)
        if len(calls) == 5:
            return np.full(3, np.nan)  # a broken policy: counted, the robot holds still
        return np.array([1.0, 0.0, 0.0, 1.0, -1.0, -1.0, -1.0], np.float32)

    runner = attach_policy(match, 1, policy)
    start = match.sim.truth().robot_poses[1].copy()
    match.run(seconds=1.5)
    assert len(calls) >= 40 and calls[0].shape == (39,)
    assert runner.errors == 1 and "shape" in runner.last_error
    moved = np.hypot(*(match.sim.truth().robot_poses[1, :2] - start[:2]))
    assert moved > 1.0  # 3 m/s along kicker 0, through the robot's own controller


def test_policy_specs_name_what_is_wrong():
    from omnisoccer.envs.policy import PolicySpecError, load_policy_spec

    robot, fn = load_policy_spec("3=tests.envs.policies:forward", 8)
    assert robot == 3 and fn is forward
    for spec, what in [
        ("3:forward", "ROBOT=module:callable"),
        ("x=tests.envs.policies:forward", "not a number"),
        ("9=tests.envs.policies:forward", "not in 0..7"),
        ("3=tests.envs.policies:nothing", "nothing"),
        ("3=tests.envs.policies:np", "not callable"),
    ]:
        with pytest.raises(PolicySpecError, match=what):
            load_policy_spec(spec, 8)


def test_the_command_line_refuses_a_bad_policy():
    from typer.testing import CliRunner

    from omnisoccer.cli import app

    for command in ("match", "up"):
        res = CliRunner().invoke(app, [command, "--policy", "3=no_such_module:f"])
        assert res.exit_code != 0 and "no_such_module" in res.output, command
    res = CliRunner().invoke(app, ["up", "--policy", "8=tests.envs.policies:forward"])
    assert res.exit_code != 0 and "not in 0..7" in res.output


def test_a_robot_process_plays_a_policy_in_place_of_its_behaviour_engine():
    from omnisoccer.envs.policy import PolicyRunner, PolicySpecError
    from omnisoccer.runtime.robot_service import RobotService, RobotSettings

    s = RobotSettings(robot=1, sim_port=1, station_port=1, policy="tests.envs.policies:forward")
    svc = RobotService(s, bytes(32), bytes(32), None)
    assert svc.agent.runner is svc.policy and isinstance(svc.policy, PolicyRunner)
    svc.agent.plan(0.1)
    assert svc.policy.errors == 0
    twist = svc.agent.motion.target_twist
    assert np.hypot(*twist[:2]) == pytest.approx(1.0, abs=0.05)  # 1 m/s along kicker 0
    with pytest.raises(PolicySpecError, match="no_such_module"):
        RobotService(
            RobotSettings(robot=1, sim_port=1, station_port=1, policy="no_such_module:f"),
            bytes(32),
            bytes(32),
            None,
        )


def test_a_policy_trained_with_a_kick_margin_brings_it():
    match = load_match(seed=1, half_minutes=1.0, robots_per_team=2)

    def policy(obs):  # kicker 0's score 0.8 above "none": fires only without a margin
        return np.array([0.0, 0.0, 0.0, 0.0, 0.8, -1.0, -1.0], np.float32)

    obs = np.zeros(39, np.float32)
    assert attach_policy(match, 1, policy).codec.decode(policy(obs)).kicker == 0
    assert attach_policy(match, 1, policy, kick_margin=1.0).codec.decode(policy(obs)).kicker == -1
    policy.kick_margin = 1.0  # the callable carries its training's margin
    assert attach_policy(match, 1, policy).codec.decode(policy(obs)).kicker == -1
