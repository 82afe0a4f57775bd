"""Taking the ball on the line it is on (``behaviours.direct_line``): the three-kicker robot
meets the ball straight from most bearings, a one-head robot only when its kicker can turn
onto the bearing before it gets there (omni3-adv)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy import BEHAVIOURS, BehaviourArgs, Situation
from omnisoccer.strategy.behaviours import (
    BehaviourParams,
    direct_line,
    into_goal,
    mouth_angle,
)
from tests.strategy.worlds import FIELD, OMNI3, ONEHEAD, game, world

MATES = [[-5.5, 0.0, 0.0], [-2.0, -3.0, 0.0]]


def _sit(ball, opps=((-3.0, 3.0),)):
    w = world(0, 1.0, ball, MATES, opps)
    return Situation.build(FIELD, w, game(1.0), 0, 1)


def _at(ball, bearing_deg, dist, heading_deg):
    b = math.radians(bearing_deg)
    return np.array(
        [ball[0] - dist * math.cos(b), ball[1] - dist * math.sin(b), math.radians(heading_deg)]
    )


def test_the_turn_must_fit_the_approach():
    """The allowed turn (rad) is the mouth's half-angle plus the turn rate x gap / speed."""
    p = BehaviourParams()
    kl = KickerLayout.from_config(ONEHEAD)
    ball = (3.0, 1.0)
    sit = _sit(ball)
    contact = kl.body_radius + 0.11
    ok = into_goal(sit, p)
    for gap in (0.0, 0.5, 1.0):
        turn = p.direct_turn_rate_radps * gap / p.direct_speed_mps
        allowed = mouth_angle(kl, sit.ball_radius) + turn
        inside = _at(ball, -20.0, contact + gap, -20.0 + math.degrees(allowed) - 1.0)
        outside = _at(ball, -20.0, contact + gap, -20.0 + math.degrees(allowed) + 1.0)
        assert direct_line(sit, inside, kl, ok, p) is not None, gap
        assert direct_line(sit, outside, kl, ok, p) is None, gap
    far = _at(ball, -20.0, p.direct_range_m + 0.05, -20.0)
    assert direct_line(sit, far, kl, ok, p) is None  # out of range: line up as before
    wide = _at(ball, 60.0, contact + 0.3, 60.0)  # facing the ball, but its line misses the goal
    assert direct_line(sit, wide, kl, ok, p) is None


@pytest.mark.parametrize("robot", [OMNI3, ONEHEAD], ids=["omni3", "onehead"])
def test_shoot_takes_the_ball_straight_only_when_a_kicker_can_turn_onto_it(robot):
    """0.3 m from a ball whose bearing crosses the goal mouth (20 deg off the centre line), the
    robot's heading 90 deg off that bearing: omni3's nearest kicker is 30 deg off and turns in
    time, so it drives straight at the ball; the one-head robot (90 deg) walks round onto the
    aim line as before."""
    kl = KickerLayout.from_config(robot)
    ball = (3.5, 1.0)
    sit = _sit(ball)
    contact = kl.body_radius + 0.11
    pose = _at(ball, -20.0, contact + 0.3, -20.0 + 90.0)
    it = BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs())
    line = math.atan2(ball[1] - it.target[1], ball[0] - it.target[0])
    if robot is OMNI3:
        assert math.degrees(line) == pytest.approx(-20.0, abs=1e-6)  # on its current bearing
        assert it.kicker == 2 and not it.avoid_ball
        assert math.degrees(abs(math.remainder(it.target[2] - pose[2], 2 * math.pi))) == (
            pytest.approx(30.0, abs=1e-6)
        )
    else:
        aim = math.atan2(it.aim[1] - ball[1], it.aim[0] - ball[0])
        assert line == pytest.approx(aim, abs=1e-6)  # behind the ball on the aim line


def test_dribble_without_a_kick_still_lines_up_on_the_aim():
    """Out of shooting range (no kick to take) the ball is walked round onto the aim line even
    when the robot's kicker already faces it 30 deg off that line."""
    kl = KickerLayout.from_config(OMNI3)
    ball = (-2.5, 0.5)
    sit = _sit(ball)
    contact = kl.body_radius + 0.11
    pose = _at(ball, 30.0, contact + 0.3, 30.0 + 120.0)  # kicker 2 on the ball
    it = BEHAVIOURS["dribble"](sit, pose, kl, BehaviourArgs())
    line = math.atan2(ball[1] - it.target[1], ball[0] - it.target[0])
    assert line == pytest.approx(math.atan2(it.aim[1] - ball[1], it.aim[0] - ball[0]), abs=1e-6)
    shot = BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs())
    far = BehaviourParams().shoot_range_m
    assert math.hypot(shot.aim[0] - ball[0], shot.aim[1] - ball[1]) > far
    assert np.allclose(shot.target, it.target)  # beyond range shoot dribbles
