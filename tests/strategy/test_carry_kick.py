"""Kicks from any mouth while carrying the ball under pressure (``behaviours.carry_kick``):
the ball sitting in whichever kicker's mouth is kicked on when an opponent presses and that
kicker's line is useful (goal, free teammate, open lane upfield). With three kickers the ball
is in some mouth from three directions; with one head only from one (omni3-edge)."""

from __future__ import annotations

import math

import numpy as np

from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy import BEHAVIOURS, BehaviourArgs, Situation
from omnisoccer.strategy.behaviours import AHEAD_SPEED, PRESS_DISTANCE, carry_kick, kick_line
from tests.strategy.worlds import FIELD, OMNI3, ONEHEAD, game, world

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
    assert sit.nearest_opponent < PRESS_DISTANCE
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
    assert k is not None and k[:2] == (1, AHEAD_SPEED)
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
    assert carry_kick(sit, pose, KL3, moving)[:2] == (0, AHEAD_SPEED)
