"""Behaviours, potential field, symmetry and cost of the team brain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.robot.control import PoseController
from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy import (
    BEHAVIOURS,
    BehaviourArgs,
    BehaviourRunner,
    EscapeState,
    Situation,
    StrategyError,
    TeamBrain,
    TeamRunner,
    plan,
)
from omnisoccer.strategy.behaviours import BehaviourParams, bisector_y, into_goal
from tests.strategy.worlds import FIELD, OMNI3, ONEHEAD, game, mirror_world, world

P = BehaviourParams()
BALL_R = FIELD.config.ball.diameter / 2

MATES = [[-5.5, 0.2, 0.0], [0.5, 0.3, 2.0], [-2.0, -1.5, 1.0], [2.0, 2.0, -0.5]]
OPPS = [[3.0, 0.4], [1.2, 1.4], [-1.0, -2.5], [5.6, 0.1]]


def _sit(
    ball,
    mates=MATES,
    opps=OPPS,
    ball_vel=(0.0, 0.0),
    command="START",
    team=0,
    d=1,
    target_team=-1,
    spot=(0.0, 0.0),
):
    w = world(team, 1.0, ball, mates, opps, ball_vel=ball_vel)
    return Situation.build(FIELD, w, game(1.0, command, target_team, spot), team, d)


@pytest.mark.parametrize("robot", [OMNI3, ONEHEAD], ids=["omni3", "onehead"])
def test_shoot_uses_least_rotation_kicker(robot):
    kl = KickerLayout.from_config(robot)
    sit = _sit((3.0, 0.0), opps=[[-3.0, 3.0]])
    pose = np.array([2.5, 0.0, math.radians(100.0)])  # behind the ball, kicker 0 turned away
    it = BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs())
    choice = kl.select(pose[2], 0.0)
    assert it.kicker == choice.kicker
    rot = abs(math.remainder(it.target[2] - pose[2], 2 * math.pi))
    if robot is OMNI3:
        assert it.kicker == 2 and math.degrees(rot) == pytest.approx(20.0, abs=1e-6)
    else:
        assert it.kicker == 0 and math.degrees(rot) == pytest.approx(100.0, abs=1e-6)


def test_shoot_kicks_when_ball_in_mouth_and_aligned():
    kl = KickerLayout.from_config(OMNI3)
    sit = _sit((3.0, 0.0), opps=[[-3.0, 3.0]])
    contact = kl.body_radius + 0.11 + 0.01
    # kicker 1 (120 deg) faces +x: heading -120 deg, robot just behind the ball
    pose = np.array([3.0 - contact, 0.0, math.radians(-120.0)])
    it = BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs())
    assert it.kick == (1, kl.speed_max)
    it = BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs(kick_allowed=False))
    assert it.kick is None


def test_shoot_holds_fire_on_a_line_the_keeper_can_reach():
    """At 8 m/s from 3 m the ball passes a keeper on its line (2.65 m on) after 0.33 s, and the
    keeper has covered 0.5 x 3 x (0.33 - 0.1)^2 = 0.08 m: it blocks the line if it stands
    within 0.36 + 0.08 = 0.44 m of it. From 6.5 m the ball takes 0.77 s, and the keeper
    covers 0.67 m."""
    kl = KickerLayout.from_config(OMNI3)
    contact = kl.body_radius + 0.11 + 0.01

    def kick(ball_x, keeper_y):
        sit = _sit((ball_x, 0.0), opps=[[-3.0, 3.0], [5.65, keeper_y]])
        pose = np.array([ball_x - contact, 0.0, math.radians(-120.0)])  # kicker 1 faces +x
        return BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs()).kick

    assert kick(3.0, 0.0) is None  # the keeper stands on the line
    assert kick(3.0, 0.40) is None  # it gets there in time
    assert kick(3.0, 0.50) == (1, kl.speed_max)  # it does not
    assert kick(-0.5, 0.50) is None  # from 6.5 m it does
    assert kick(-0.5, 1.1) == (1, kl.speed_max)  # (0.36 + 0.67 = 1.03 m)
    # without a speed the line test is the goal mouth's alone (passes, clearances)
    sit = _sit((3.0, 0.0), opps=[[5.65, 0.0]])
    assert into_goal(sit, P)(0.0) and not into_goal(sit, P, speed=8.0)(0.0)


def test_kick_alignment_tightens_with_distance():
    from omnisoccer.strategy.behaviours import align_tolerance

    assert math.degrees(align_tolerance(1.0, P)) == pytest.approx(12.0)
    assert math.degrees(align_tolerance(4.0, P)) == pytest.approx(7.13, abs=0.01)
    assert math.degrees(align_tolerance(30.0, P)) == pytest.approx(4.0)
    kl = KickerLayout.from_config(OMNI3)
    sit = _sit((3.0, 0.0), opps=[[-3.0, 3.0]])
    contact = kl.body_radius + 0.11 + 0.01
    off = math.radians(-120.0 + 11.0)  # 11 deg off over 3 m: the ball would miss by 0.6 m
    pose = np.array([3.0 - contact, 0.0, off])
    assert BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs()).kick is None


def _ball_in_mouth_of(pose, kicker, kl):
    a = pose[2] + kl.angles[kicker]
    contact = kl.body_radius + 0.11 + 0.02
    return (pose[0] + contact * math.cos(a), pose[1] + contact * math.sin(a))


def test_first_touch_shot_with_any_kicker_facing_the_goal():
    kl = KickerLayout.from_config(OMNI3)
    pose = np.array([2.0, 0.3, math.radians(120.0 + 5.0)])  # kicker 2 points 5 deg left
    sit = _sit(_ball_in_mouth_of(pose, 2, kl), opps=[[-3.0, 3.0]])
    it = BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs())
    assert it.kick == (2, kl.speed_max)  # its line crosses the goal mouth: shoot now
    pose = np.array([2.0, 0.3, math.radians(120.0 + 25.0)])  # 25 deg off: wide of the post
    sit = _sit(_ball_in_mouth_of(pose, 2, kl), opps=[[-3.0, 3.0]])
    assert BEHAVIOURS["shoot"](sit, pose, kl, BehaviourArgs()).kick is None


def test_keeper_clears_a_ball_in_any_upfield_kicker():
    kl = KickerLayout.from_config(OMNI3)
    pose = np.array([-5.65, 0.0, math.radians(-120.0 + 30.0)])  # kicker 1 points 30 deg left
    sit = _sit(_ball_in_mouth_of(pose, 1, kl))
    it = BEHAVIOURS["keep_goal"](sit, pose, kl, BehaviourArgs())
    assert it.kick is not None and it.kick[0] == 1
    assert BEHAVIOURS["keep_goal"](sit, pose, kl, BehaviourArgs(kick_allowed=False)).kick is None


def test_go_to_ball_walks_round_from_the_wrong_side():
    kl = KickerLayout.from_config(OMNI3)
    sit = _sit((1.0, 0.0), opps=[[-3.0, 3.0]])
    it = BEHAVIOURS["go_to_ball"](sit, np.array([1.8, 0.1, 0.0]), kl, BehaviourArgs())
    assert it.avoid_ball and it.target[0] < 1.0 - 0.3


def test_keep_goal_stays_in_goal_and_intercept_on_path():
    kl = KickerLayout.from_config(OMNI3)
    sit = _sit((-3.0, 2.0), ball_vel=(-3.0, -1.0))
    it = BEHAVIOURS["keep_goal"](sit, np.array([-5.6, 0.0, 0.0]), kl, BehaviourArgs())
    assert it.target[0] == pytest.approx(-5.65) and abs(it.target[1]) <= 0.85
    it = BEHAVIOURS["intercept"](sit, np.array([-4.0, 0.0, 0.0]), kl, BehaviourArgs())
    # on the ball's line: y - 2 = (x + 3) / 3
    assert it.target[1] - 2.0 == pytest.approx((it.target[0] + 3.0) / 3.0, abs=1e-6)
    # ... where robot (2.5 m/s) and ball (|v| = 3.16 m/s) arrive at the same time
    tau = np.hypot(it.target[0] + 3.0, it.target[1] - 2.0) / np.hypot(3.0, 1.0)
    assert np.hypot(it.target[0] + 4.0, it.target[1]) == pytest.approx(2.5 * tau, abs=1e-6)


@pytest.mark.parametrize("ball", [(-2.2, 0.9), (0.0, 2.0), (-4.5, -2.0), (3.0, 0.0)])
def test_keeper_stands_on_the_bisector_of_the_posts(ball):
    """Seen from the ball, the keeper's place on its line splits the goal mouth's angle in
    two equal halves (a ball 2 m wide at midfield: 0.16 m off the centre, not 0.8 m)."""
    sit = _sit(ball)
    y = bisector_y(sit, -5.65)
    at = math.atan2(y - ball[1], -5.65 - ball[0])
    left = math.atan2(1.0 - ball[1], -6.0 - ball[0])
    right = math.atan2(-1.0 - ball[1], -6.0 - ball[0])
    gap = math.remainder(left - at, 2 * math.pi), math.remainder(at - right, 2 * math.pi)
    assert gap[0] == pytest.approx(gap[1], abs=1e-9) and gap[0] != 0.0  # the same side
    if ball == (0.0, 2.0):
        assert y == pytest.approx(0.16, abs=0.01)


def test_keeper_follows_a_shot_to_its_line_but_not_a_carried_ball():
    """A ball pushed at 1.3 m/s from midfield with a 0.2 m/s sideways wobble points 1 m off
    the centre 6.3 m on: the keeper stays on the posts' bisector (1 cm off the centre). A
    shot at 8 m/s on the same line, and a 3 m/s ball from 2.7 m (0.9 s away), go to where
    they cross the line."""
    kl = KickerLayout.from_config(OMNI3)
    keeper = np.array([-5.65, 0.0, 0.0])
    carried = _sit((0.7, 0.15), opps=[[1.2, 0.15]], ball_vel=(-1.3, -0.2))
    y = BEHAVIOURS["keep_goal"](carried, keeper, kl, BehaviourArgs()).target[1]
    assert y == pytest.approx(bisector_y(carried, -5.65)) and 0.0 < y < 0.02
    shot = _sit((0.7, 0.15), opps=[[1.2, 0.15]], ball_vel=(-8.0, -1.0))
    cross = 0.15 - 1.0 * (-5.65 - 0.7) / -8.0
    assert BEHAVIOURS["keep_goal"](shot, keeper, kl, BehaviourArgs()).target[1] == (
        pytest.approx(cross)
    )
    near = _sit((-3.0, 0.5), opps=[[1.2, 0.15]], ball_vel=(-3.0, -0.6))
    cross = 0.5 - 0.6 * (-5.65 + 3.0) / -3.0
    assert BEHAVIOURS["keep_goal"](near, keeper, kl, BehaviourArgs()).target[1] == (
        pytest.approx(cross)
    )


@pytest.mark.parametrize("robot", [OMNI3, ONEHEAD], ids=["omni3", "onehead"])
def test_waiting_robot_turns_by_kicker_layout(robot):
    """gh-8: omni3 (no kicker ever more than 60 deg from the ball) never turns while waiting;
    a one-head robot keeps its kicker within the mouth's half-angle (11.2 deg) of the ball."""
    from omnisoccer.strategy.behaviours import face_tolerance

    kl = KickerLayout.from_config(robot)
    want = 60.0 if robot is OMNI3 else math.degrees(math.asin(0.07 / (0.25 + 0.11)))
    assert math.degrees(face_tolerance(kl, BALL_R, P)) == pytest.approx(want, abs=1e-3)
    target = np.array([0.0, 0.0, 0.0])
    for off in (5.0, 10.0, 15.0, 59.0, 100.0, 179.0):
        ball = (2.0 * math.cos(math.radians(off)), 2.0 * math.sin(math.radians(off)))
        sit = _sit(ball, opps=[[-3.0, 3.0]])
        th = BEHAVIOURS["take_position"](sit, np.zeros(3), kl, BehaviourArgs(target=target))
        th = math.degrees(th.target[2])
        if robot is OMNI3 or off <= want:  # a kicker is within the tolerance: hold on
            assert th == 0.0
        else:  # turn the one kicker onto the ball
            assert th == pytest.approx(off, abs=1e-6)


@pytest.mark.parametrize("robot", [OMNI3, ONEHEAD], ids=["omni3", "onehead"])
def test_waiting_robot_turns_a_kicker_onto_an_incoming_ball(robot):
    """A ball rolling at a waiting robot gets the nearest kicker turned onto the point where it
    will arrive (within the mouth's 11.2 deg): omni3 needs at most 60 deg for it, one-head up
    to 180 deg. A ball rolling past, away, or too slowly changes nothing."""
    kl = KickerLayout.from_config(robot)
    pose = np.zeros(3)
    args = BehaviourArgs(target=pose)
    for bearing in (20.0, 90.0, 150.0, -100.0):
        u = np.array([math.cos(math.radians(bearing)), math.sin(math.radians(bearing))])
        sit = _sit(tuple(2.0 * u), opps=[[-3.0, 3.0]], ball_vel=tuple(-2.5 * u))  # at us
        th = BEHAVIOURS["take_position"](sit, pose, kl, args).target[2]
        choice = kl.select(th, math.radians(bearing))
        assert abs(choice.rotation) <= math.radians(11.3)
        assert abs(math.remainder(th, 2 * math.pi)) <= math.radians(
            60.0 if robot is OMNI3 else 180.0
        )
        want = math.remainder(math.radians(bearing) - kl.angles[choice.kicker], 2 * math.pi)
        assert th == pytest.approx(want, abs=1e-9)
        still = BEHAVIOURS["take_position"](
            _sit(tuple(2.0 * u), opps=[[-3.0, 3.0]]), pose, kl, args
        )
        for vel in (2.5 * u, -0.5 * u, (-2.5 * u[1], 2.5 * u[0])):  # away, slow, past
            sit = _sit(tuple(2.0 * u), opps=[[-3.0, 3.0]], ball_vel=tuple(vel))
            it = BEHAVIOURS["take_position"](sit, pose, kl, args)
            assert it.target[2] == still.target[2]
    # A pass that will graze the body 0.3 m off centre arrives at that side, not at the centre.
    sit = _sit((3.0, 0.3), opps=[[-3.0, 3.0]], ball_vel=(-3.0, 0.0))
    th = BEHAVIOURS["block"](sit, pose, kl, BehaviourArgs()).target[2]
    arrival = math.atan2(0.3, math.sqrt(0.36**2 - 0.3**2))
    assert abs(kl.select(th, arrival).rotation) <= math.radians(11.3)


def test_waiting_robots_shoot_or_clear_a_ball_landing_in_any_kicker():
    """First touch without lining up: a shot when the holding kicker's line crosses the goal
    mouth in range, a defender's clearance (6 m/s) upfield in our third, else nothing; and the
    runner lets these behaviours fire between station cycles."""
    kl = KickerLayout.from_config(OMNI3)
    pose = np.array([2.5, 0.3, math.radians(120.0 + 3.0)])  # kicker 2 points 3 deg left
    sit = _sit(_ball_in_mouth_of(pose, 2, kl), opps=[[-3.0, 3.0]])
    for name in ("take_position", "block", "mark", "intercept"):
        it = BEHAVIOURS[name](sit, pose, kl, BehaviourArgs(target=pose))
        assert it.kick == (2, kl.speed_max), name
        assert np.allclose(it.target, pose)  # stand still for the kick
        assert BEHAVIOURS[name](sit, pose, kl, BehaviourArgs(kick_allowed=False)).kick is None
    pose = np.array([-4.0, 1.0, math.radians(-120.0 + 40.0)])  # kicker 1 points 40 deg left
    sit = _sit(_ball_in_mouth_of(pose, 1, kl), opps=[[-3.0, 3.0]])
    for name in ("block", "mark", "intercept"):
        assert BEHAVIOURS[name](sit, pose, kl, BehaviourArgs()).kick == (1, 6.0), name
    assert BEHAVIOURS["take_position"](sit, pose, kl, BehaviourArgs(target=pose)).kick is None
    pose = np.array([-1.0, 1.0, math.radians(-120.0 + 40.0)])  # middle third: keep the ball
    sit = _sit(_ball_in_mouth_of(pose, 1, kl), opps=[[-3.0, 3.0]])
    assert BEHAVIOURS["block"](sit, pose, kl, BehaviourArgs()).kick is None
    pose = np.array([-4.0, 1.0, math.radians(-120.0 + 100.0)])  # kicker 1 points backwards
    sit = _sit(_ball_in_mouth_of(pose, 1, kl), opps=[[-3.0, 3.0]])
    assert BEHAVIOURS["block"](sit, pose, kl, BehaviourArgs()).kick is None

    from omnisoccer.net.messages import Assignment

    pose = np.array([-4.0, 1.0, math.radians(-120.0 + 40.0)])
    w = world(0, 1.0, _ball_in_mouth_of(pose, 1, kl), MATES, [[-3.0, 3.0]])
    runner = BehaviourRunner(FIELD, OMNI3, 2, 0, 1)
    for name, kick in (("block", (1, 6.0)), ("set_piece", None), ("hold", None)):
        a = Assignment(robot=2, t=1.0, role="defender", behaviour=name, target_fcs=pose)
        assert runner.step(a, pose, w, game(1.0), engaged=1).kick == kick, name


@pytest.mark.parametrize("robot", [OMNI3, ONEHEAD], ids=["omni3", "onehead"])
def test_set_piece_headings_start_from_the_robots_heading(robot):
    """gh-8: the taker lines up the kicker nearest its heading now (omni3 <= 60 deg of turn),
    the others watch the spot like waiting robots (omni3 keeps its heading)."""
    kl = KickerLayout.from_config(robot)
    spot = (1.0, 1.0)
    rng = np.random.default_rng(3)
    for _ in range(10):
        mates = [
            [x, y, th]
            for (x, y), th in zip(
                [(-5.5, 0.2), (0.5, 0.3), (-2.0, -1.5), (2.0, 2.0)],
                rng.uniform(-3, 3, 4),
                strict=True,
            )
        ]
        w = world(0, 1.0, spot, mates, OPPS)
        brain = _brain(configs={r: robot for r in range(4)})
        for a in brain.decide(w, game(1.0, "FREEKICK", target_team=0, spot=spot)):
            th = mates[a.robot][2]
            turn = abs(math.remainder(a.target_fcs[2] - th, 2 * math.pi))
            x, y = a.target_fcs[:2]
            if a.role == "attacker":  # the taker faces its aim with one kicker
                assert math.degrees(turn) <= (60.0 if robot is OMNI3 else 180.0) + 1e-6
                continue
            bearing = math.atan2(spot[1] - y, spot[0] - x)
            off = kl.select(a.target_fcs[2], bearing).rotation
            if robot is OMNI3:
                assert turn == 0.0
            else:  # one kicker on the spot, within the mouth's half-angle
                assert math.degrees(abs(off)) <= 11.3


def _brain(team=0, d=1, configs=None):
    ids = range(4) if team == 0 else range(4, 8)
    return TeamBrain(FIELD, configs or {r: OMNI3 for r in ids}, team=team, attack_direction=d)


@pytest.mark.parametrize("command", ["KICKOFF", "FREEKICK", "CORNER", "PENALTY", "DROP_BALL"])
def test_set_piece_distances(command):
    spot = {
        "KICKOFF": (0.0, 0.0),
        "FREEKICK": (1.0, 1.0),
        "CORNER": (-5.8, 3.8),
        "PENALTY": (-3.0, 0.0),
        "DROP_BALL": (0.5, -1.0),
    }[command]
    brain = _brain()
    w = world(0, 1.0, spot, MATES, OPPS)
    asg = brain.decide(w, game(1.0, command, target_team=1, spot=spot))  # theirs
    keep = {"KICKOFF": 1.3, "DROP_BALL": 1.0}.get(command, 2.0)
    for a in asg:
        assert a.behaviour == "set_piece" and a.kick_kicker == -1
        if a.role != "goalkeeper":
            assert np.hypot(*(a.target_fcs[:2] - spot)) >= keep - 1e-9
        if command == "KICKOFF":
            assert a.target_fcs[0] <= -0.3 + 1e-9
    mine = _brain().decide(w, game(1.0, command, target_team=0, spot=spot))
    taker = next(a for a in mine if a.role == "attacker")
    if command != "DROP_BALL":
        assert np.hypot(*(taker.target_fcs[:2] - spot)) < 0.6


def test_stop_holds_position():
    asg = _brain().decide(world(0, 1.0, (0.0, 0.0), MATES, OPPS), game(1.0, "STOP"))
    for a in asg:
        assert a.behaviour == "hold"
        assert np.allclose(a.target_fcs, MATES[a.robot])


def test_symmetry_mirrored_world_gives_mirrored_decisions():
    """gh-5: the away team (attacking -x) in the point-reflected world decides the same."""
    home, away = _brain(0, 1), TeamBrain(FIELD, {r: OMNI3 for r in range(4)}, 1, -1)
    rng = np.random.default_rng(5)
    for k in range(60):
        t = k / 30
        ball = rng.uniform([-5, -3], [5, 3])
        mates = np.column_stack(
            [rng.uniform(-5, 5, 4), rng.uniform(-3.5, 3.5, 4), rng.uniform(-3, 3, 4)]
        )
        opps = rng.uniform([-5, -3.5], [5, 3.5], (4, 2))
        w = world(0, t, ball, mates, opps, ball_vel=rng.normal(0, 1, 2))
        a_home = home.decide(w, game(t))
        a_away = away.decide(mirror_world(w, 1), game(t))
        for h, a in zip(a_home, a_away, strict=True):
            assert (h.role, h.behaviour, h.kick_kicker) == (a.role, a.behaviour, a.kick_kicker)
            assert np.allclose(h.target_fcs[:2], -a.target_fcs[:2], atol=1e-9)
            dth = math.remainder(h.target_fcs[2] + math.pi - a.target_fcs[2], 2 * math.pi)
            assert abs(dth) < 1e-9
        assert home.play_state == away.play_state


def test_potential_field_avoids_obstacle_on_the_line():
    """A robot drives past an obstacle sitting exactly on its path (a local minimum) and
    never touches it."""
    pose = np.array([[-2.0, 0.0, 0.0]])
    goal = np.array([[2.0, 0.0, 0.0]])
    obs = np.array([[0.0, 0.0]])
    esc = EscapeState.zeros(1)
    closest = np.inf
    for _ in range(300):
        out = plan(pose, goal, obs, 0.25, 0.25, (6.0, 4.0), escape=esc)
        v = out.target_twist[0, :2] + 3.0 * (out.target[0, :2] - pose[0, :2])
        pose[0, :2] += v / max(1.0, np.hypot(*v) / 2.5) / 30
        closest = min(closest, float(np.hypot(*pose[0, :2])))
    assert np.hypot(*(pose[0, :2] - goal[0, :2])) < 0.1
    assert closest > 0.5  # two radii: no contact


def test_potential_field_keeps_inside_limits_and_predicts_motion():
    pose = np.array([[5.0, 0.0, 0.0]])
    for _ in range(150):  # a goal outside the field: the virtual wall 0.6 m out stops it
        out = plan(pose, [[9.0, 0.0, 0.0]], np.zeros((0, 2)), [], 0.25, (6.0, 4.0))
        v = out.target_twist[0, :2] + 3.0 * (out.target[0, :2] - pose[0, :2])
        pose[0, :2] += v / max(1.0, np.hypot(*v) / 2.5) / 30
    assert 5.7 < pose[0, 0] < 6.6 - 0.25
    # an opponent on the path that is leaving it: predicted clear, so little repulsion
    still = plan([[0.0, 0.0, 0.0]], [[2.0, 0.0, 0.0]], [[0.8, 0.1]], 0.25, 0.25, (6.0, 4.0))
    leaving = plan(
        [[0.0, 0.0, 0.0]],
        [[2.0, 0.0, 0.0]],
        [[0.8, 0.1]],
        0.25,
        0.25,
        (6.0, 4.0),
        obstacle_vel=[[0.0, 3.0]],
    )
    push = [float(np.hypot(*(o.force[0] - [1.0, 0.0]))) for o in (still, leaving)]
    assert push[1] < 0.1 * push[0]


def test_runner_closed_loop_reaches_ball_and_shoots():
    """Station brain + robot runner + PoseController on a kinematic robot: it gets behind
    the ball and fires the kicker that needs least rotation, within 8 s."""
    brain = _brain()
    runner = BehaviourRunner(FIELD, OMNI3, 1, 0, 1)
    ctl = PoseController(OMNI3, 1, 1 / 30)
    pose = np.array([1.0, 1.5, 0.3])
    vel = np.zeros(3)
    ball = np.array([3.0, 0.5])
    opps = [[-4.0, 3.0], [-4.0, -3.0], [-5.0, 0.0], [-3.0, 0.0]]
    kick = None
    for k in range(240):
        t = k / 30
        mates = [MATES[0], pose.tolist(), MATES[2], [-3.0, 2.0, 0.0]]
        w = world(0, t, ball, mates, opps)
        a = brain.decide(w, game(t))[1]
        cmd = runner.step(a, pose, w)
        if cmd.kick is not None:
            kick = cmd.kick
            break
        out = ctl.step(pose[None], vel[None], cmd.target[None], cmd.target_twist[None])
        vel = np.array([*out.command_xy[0], out.command_omega[0]])
        pose = pose + vel / 30
    assert kick is not None, (pose, a.behaviour)
    assert kick[1] == pytest.approx(8.0)


def test_brain_deterministic():
    """The same inputs give the same assignments (no hidden randomness or clock)."""

    def run():
        brain = _brain()
        out = []
        for k in range(90):
            t = k / 30
            w = world(0, t, (2.0 - 0.05 * k, 0.3), MATES, OPPS, ball_vel=(-1.5, 0.0))
            asg = brain.decide(w, game(t))
            out += [(a.role, a.behaviour, *a.target_fcs.round(12)) for a in asg]
        return out

    assert run() == run()


def test_errors():
    with pytest.raises(StrategyError, match="attack_direction"):
        TeamBrain(FIELD, {0: OMNI3}, 0, attack_direction=0)
    brain = _brain()
    with pytest.raises(StrategyError, match="team 1"):
        brain.decide(world(1, 0.0, (0, 0), MATES, OPPS), game(0.0))


@pytest.mark.parametrize(
    ("field_name", "preset", "n"),
    [("persia2003", "diff2", 4), ("msl2024", "omni3", 5), ("msl2024", "omni3-onehead", 5)],
    ids=["persia-diff2", "msl-omni3", "msl-onehead"],
)
def test_other_fields_and_robot_types(field_name, preset, n):
    """The same AI runs any team size, field and robot type."""
    from omnisoccer.core.config import load_field, load_robot
    from omnisoccer.core.field import FieldGeometry

    field = FieldGeometry(load_field(field_name))
    cfg = load_robot(preset)
    rng = np.random.default_rng(0)
    hx, hy = field.half_length, field.half_width
    mates = np.column_stack([rng.uniform(-hx, hx, n), rng.uniform(-hy, hy, n), np.zeros(n)])
    opps = np.column_stack([rng.uniform(-hx, hx, n), rng.uniform(-hy, hy, n)])
    brain = TeamBrain(field, {r: cfg for r in range(n)}, 0, 1)
    team = TeamRunner([BehaviourRunner(field, cfg, r, 0, 1) for r in range(n)])
    for k in range(30):
        w = world(0, k / 30, (1.0, 0.5), mates, opps)
        asg = brain.decide(w, game(k / 30))
        cmds = team.step(asg, {r: mates[r] for r in range(n)}, w)
    roles = [a.role for a in asg]
    assert roles.count("goalkeeper") == 1 and roles.count("attacker") == 1
    assert len(cmds) == n and all(np.all(np.isfinite(c.target)) for c in cmds.values())
