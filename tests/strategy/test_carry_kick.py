"""Kicks from any mouth while carrying the ball under pressure (``behaviours.carry_kick``):
the ball sitting in whichever kicker's mouth is kicked on when an opponent presses and that
kicker's line is useful (goal, free teammate, open lane upfield). With three kickers the ball
is in some mouth from three directions; with one head only from one (omni3-edge)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.net.messages import GameState
from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy import BEHAVIOURS, BehaviourArgs, Situation
from omnisoccer.strategy.behaviours import BehaviourParams, carry_kick, kick_line
from tests.strategy.worlds import FIELD, OMNI3, ONEHEAD, game, truth_world, world

KL3 = KickerLayout.from_config(OMNI3)
KL1 = KickerLayout.from_config(ONEHEAD)
CONTACT = KL3.body_radius + 0.11  # m, centre to a ball touching the body


def _holding(x: float, y: float, heading_deg: float, kicker_deg: float):
    """A robot pose at (x, y) and the ball in the mouth of its kicker at ``kicker_deg``."""
    th = math.radians(heading_deg)
    d = th + math.radians(kicker_deg)
    return np.array([x, y, th]), (x + CONTACT * math.cos(d), y + CONTACT * math.sin(d))


def _sit(pose, ball, mates, opps):
    w = world(0, 1.0, ball, [[-5.5, 0.0, 0.0], list(pose), *mates], opps)
    return Situation.build(FIELD, w, game(1.0), 0, 1)


# Robot at the centre spot heading -60 deg: its kicker at 120 deg points 60 deg (up and left),
# the ball sits in that side mouth; a free teammate 3 m along that line; an opponent 0.8 m
# from the ball on the far side, pressing.
POSE, BALL = _holding(0.0, 0.0, -60.0, 120.0)
MATE = (BALL[0] + 3.0 * math.cos(math.radians(60)), BALL[1] + 3.0 * math.sin(math.radians(60)))
PRESSER = (BALL[0] + 0.75, BALL[1] - 0.3)


def test_a_pressed_ball_in_a_side_mouth_is_passed_to_the_free_teammate():
    sit = _sit(POSE, BALL, [[*MATE, 0.0]], [PRESSER])
    assert sit.nearest_opponent < BehaviourParams().press_distance_m
    it = BEHAVIOURS["dribble"](sit, POSE, KL3, BehaviourArgs())
    assert it.kick is not None and it.kick[0] == 1  # the side kicker, not the lined-up one
    assert math.isclose(it.kick[1], 1.5 + 0.8 * 3.0)  # the pass speed for 3 m
    assert np.allclose(it.aim, MATE)
    # a one-head robot in the same pose has no kicker there: the ball is not in its mouth
    assert BEHAVIOURS["dribble"](sit, POSE, KL1, BehaviourArgs()).kick is None


def test_no_kick_without_pressure_or_with_the_lane_blocked():
    far = (PRESSER[0] + 2.0, PRESSER[1] - 2.0)
    sit = _sit(POSE, BALL, [[*MATE, 0.0]], [far])
    assert BEHAVIOURS["dribble"](sit, POSE, KL3, BehaviourArgs()).kick is None  # keep dribbling
    on_lane = ((BALL[0] + MATE[0]) / 2, (BALL[1] + MATE[1]) / 2)
    sit = _sit(POSE, BALL, [[*MATE, 0.0]], [PRESSER, on_lane])
    assert carry_kick(sit, POSE, KL3, BehaviourArgs()) is None  # no pass, no kick-ahead either
    assert BEHAVIOURS["dribble"](sit, POSE, KL3, BehaviourArgs(kick_allowed=False)).kick is None


def test_an_open_lane_upfield_gets_a_kick_ahead_and_a_backward_line_none():
    sit = _sit(POSE, BALL, [], [PRESSER])  # nobody to pass to: the 60 deg lane is open
    k = carry_kick(sit, POSE, KL3, BehaviourArgs())
    assert k is not None and k[:2] == (1, BehaviourParams().ahead_speed_mps)
    back, bball = _holding(0.0, 0.0, 60.0, 120.0)  # the side kicker points at 180 deg
    sit = _sit(back, bball, [], [(bball[0] + 0.7, bball[1])])
    assert carry_kick(sit, back, KL3, BehaviourArgs()) is None


def test_the_robots_own_velocity_decides_whether_a_line_is_a_shot():
    pose, ball = _holding(2.0, 0.0, 0.0, 0.0)  # 3.6 m out, the front kicker on the goal centre
    sit = _sit(pose, ball, [], [(ball[0] + 0.2, ball[1] - 0.6)])
    assert carry_kick(sit, pose, KL3, BehaviourArgs())[:2] == (0, KL3.speed_max)  # a shot
    # driving sideways at 2.5 m/s the ball leaves 17 deg off: 1.1 m from the centre at the
    # goal line, outside the posts less the margin: no shot, but an open lane upfield
    moving = BehaviourArgs(vel=(0.0, 2.5))
    assert math.degrees(kick_line(KL3, 0.0, 0, KL3.speed_max, (0.0, 2.5))) > 17.0
    assert carry_kick(sit, pose, KL3, moving)[:2] == (0, BehaviourParams().ahead_speed_mps)


def _pressed_carry(preset: str, seconds: float = 1.5):
    """MuJoCo, truth as belief: robot 1 of ``preset`` 7.9 m from the goal (beyond the shooting
    range, so it dribbles) holds the ball in the mouth of the kicker pointing 40 deg upfield;
    an opponent stands 0.8 m from the ball on the other side; the keeper is home and the third
    teammate behind the ball (nobody to pass to). Returns the cycle (30 Hz) of robot 1's first
    kick (None: none) and how far upfield (m) the ball got."""
    pytest.importorskip("mujoco")
    from omnisoccer.hal.frames import ActuatorCommand
    from omnisoccer.robot.control import PoseController
    from omnisoccer.sim.simulator import Simulator
    from omnisoccer.strategy import BehaviourRunner, TeamBrain, TeamRunner

    sim = Simulator.from_presets("persia2003", ((preset, 3), ("omni3", 1)), seed=3)
    kl = KickerLayout.from_config(sim.robot_configs[1])
    side = int(np.argmax(kl.angles)) if len(kl.angles) > 1 else 0
    heading = math.radians(40.0) - float(kl.angles[side])
    pose, ball = _holding(-2.0, 0.0, math.degrees(heading), math.degrees(kl.angles[side]))
    ball = (
        ball[0] + 0.01 * math.cos(math.radians(40)),
        ball[1] + 0.01 * math.sin(math.radians(40)),
    )
    presser = (
        ball[0] + 0.8 * math.cos(math.radians(-80)),
        ball[1] + 0.8 * math.sin(math.radians(-80)),
    )
    sim.reset(poses=[[-5.5, 0.0, 0.0], pose, [-4.0, 2.0, 0.0], [*presser, math.pi]], ball=ball)
    ours = [0, 1, 2]
    cfgs = {i: sim.robot_configs[i] for i in ours}
    brain = TeamBrain(sim.field, cfgs, 0, 1)
    team = TeamRunner([BehaviourRunner(sim.field, cfgs[i], i, 0, 1) for i in ours])
    ctl = PoseController(cfgs[1], 3, sim.control_dt)
    game = GameState(t=0.0, command="START")
    n_plan = round(1 / 30 / sim.control_dt)
    first, cmds = None, {}
    for s in range(int(seconds / sim.control_dt)):
        tr = sim.truth()
        mouth = {i: sim.ball_in_mouth(i) for i in ours}
        if s % n_plan == 0:
            w = truth_world(sim, 0, ours, [3], opponent_ids=[7])
            cmds = team.step(
                brain.decide(w, game), {i: tr.robot_poses[i] for i in ours}, w, game, mouth
            )
        out = ctl.step(
            tr.robot_poses[ours],
            tr.robot_twists_fcs[ours],
            np.array([cmds[i].target for i in ours]),
            np.array([cmds[i].target_twist for i in ours]),
        )
        for k, i in enumerate(ours):
            c = cmds[i].kick
            ok = c is not None and c[0] == mouth[i]
            sim.apply(i, ActuatorCommand(out.voltages[k], *(c if ok else (-1, 0.0))))
        sim.apply(3, ActuatorCommand(np.zeros(3)))  # the presser stands
        sim.step_control()
        if first is None and sim.kicks_hit[1] > 0:
            first = s // n_plan
    return first, float(sim.truth().ball_pos[0] - ball[0])


def test_in_the_simulator_a_pressed_carrier_kicks_ahead_from_its_side_mouth():
    first, gained = _pressed_carry("omni3")
    assert first is not None and first <= 2, first  # within 2 station cycles (67 ms)
    assert gained > 2.0, gained  # the ball went on upfield, past the presser
