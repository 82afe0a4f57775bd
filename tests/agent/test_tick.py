"""The 200 Hz tick of several agents in one call per stage (``AgentControl`` on the
simulator's frame and command arrays) against each agent fed and controlled alone through its
own HAL: the same numbers, to the bit, for robots of two presets (three and two wheels) with
actuation delays and a kick."""

from __future__ import annotations

import math

import numpy as np

from omnisoccer.agent import AgentControl, AgentParams, RobotAgent
from omnisoccer.net.messages import GameState
from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.sim import Simulator
from omnisoccer.sim.hal import SimHal
from omnisoccer.strategy.brain import MotionCommand

TARGETS = np.array([[1.0, 1.5, 1.0], [-2.0, -1.0, -2.5], [0.5, -2.0, 0.3], [-1.0, 2.5, 3.0]])


def _world():
    sim = Simulator.from_presets("persia2003", teams=(("omni3", 2), ("diff2", 2)), seed=4)
    sim.set_actuation_delay([0, 2, 2, 1])
    # The ball in robot 0's kicker 0's mouth: it kicks at once.
    x, y, th = sim.truth().robot_poses[0].tolist()
    layout = KickerLayout.from_config(sim.robot_configs[0])
    r = layout.body_radius + sim.ball_radius + 0.01
    sim.place_ball((x + r * math.cos(th), y + r * math.sin(th)))
    assert sim.ball_in_mouth(0) == 0
    poses = sim.truth().robot_poses
    agents = []
    for i in range(sim.n_robots):
        team = int(sim.team_of[i])
        a = RobotAgent(
            i,
            team,
            sim.robot_configs[i],
            sim.field,
            poses[i],
            1 - 2 * team,
            np.random.default_rng(i),
            AgentParams(control_dt=sim.control_dt),
        )
        a.on_game_state(GameState(t=0.0, command="START", phase="first_half"))
        a.motion = MotionCommand(TARGETS[i], np.zeros(3), (0, 4.0) if i == 0 else None)
        agents.append(a)
    return sim, SimHal(sim), agents


def test_batched_tick_equals_each_robot_alone():
    sim_a, hal_a, alone = _world()
    sim_b, hal_b, batched = _world()
    control = AgentControl(batched)
    for _ in range(240):  # 1.2 s
        sim_a.step_control()
        hal_a.sample()
        for i, a in enumerate(alone):
            a.on_hal_input(hal_a[i].read(), now=sim_a.t)
        for i, a in enumerate(alone):
            hal_a[i].write(a.control())
        sim_b.step_control()
        hal_b.sample()
        control.on_sensor_frames(hal_b.take_frames())
        hal_b.write_all(*control.command_arrays())
        assert hal_b[0].read().frames == ()  # taken: the reads bring no frame again
        np.testing.assert_array_equal(sim_b.wheels.voltage, sim_a.wheels.voltage)
        for a, b in zip(alone, batched, strict=True):
            np.testing.assert_array_equal(b.twist.twist_fcs, a.twist.twist_fcs)
            np.testing.assert_array_equal(b.localizer.estimate().pose, a.localizer.estimate().pose)
            assert (b.ball_in_mouth, b.kicker_ready) == (a.ball_in_mouth, a.kicker_ready)
    truth_a, truth_b = sim_a.truth(), sim_b.truth()
    np.testing.assert_array_equal(truth_b.robot_poses, truth_a.robot_poses)
    np.testing.assert_array_equal(truth_b.ball_pos, truth_a.ball_pos)
    np.testing.assert_array_equal(sim_b.kicks_hit, sim_a.kicks_hit)
    # Real motion: every robot drove, robot 0 kicked the ball away, twists are not zero.
    start = _world()[0].truth()
    moved = np.hypot(*(truth_a.robot_poses[:, :2] - start.robot_poses[:, :2]).T)
    assert moved.min() > 0.2, moved
    rolled = np.hypot(*(truth_a.ball_pos[:2] - start.ball_pos[:2]))
    assert sim_a.kicks_hit[0] == 1 and rolled > 0.3, rolled
    assert min(np.abs(a.twist.twist_fcs).max() for a in alone) > 0.1


def test_one_agent_still_runs_alone_after_sharing():
    """An agent of a shared tick fed alone (its frame, its control) moves its own rows only."""
    sim, hal, agents = _world()
    control = AgentControl(agents)
    for _ in range(20):
        sim.step_control()
        hal.sample()
        control.on_sensor_frames(hal.take_frames())
        hal.write_all(*control.command_arrays())
    others = [a.twist.twist_fcs for a in agents[1:]]
    own = agents[0].twist.twist_fcs
    sim.step_control()
    hal.sample()
    agents[0].on_hal_input(hal[0].read(), now=sim.t)
    assert all(
        np.array_equal(a.twist.twist_fcs, o) for a, o in zip(agents[1:], others, strict=True)
    )
    assert not np.array_equal(agents[0].twist.twist_fcs, own)
    cmd = agents[0].control()
    assert cmd.voltages.shape == (3,) and np.isfinite(cmd.voltages).all()
