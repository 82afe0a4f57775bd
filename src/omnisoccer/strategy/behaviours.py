"""Behaviour Engine: what one robot does next, as a target pose and an optional kick.

Every behaviour is a pure function ``f(sit, pose, kickers, args) -> Intent`` in the team's
attack frame (see ``situation.py``; the team attacks +x). ``pose`` is the robot's own
``[x, y, theta]``, ``kickers`` its :class:`~omnisoccer.robot.kickers.KickerLayout`: on omni3
every ball-handling behaviour faces the ball with the kicker that needs the least rotation
(``KickerLayout.select``), so the robot turns at most 60 degrees; a one-head robot may need 180.

Behaviours (:data:`BEHAVIOURS`): ``go_to_ball``, ``dribble`` (push the ball towards the aim),
``shoot``, ``pass``, ``intercept``, ``block``, ``mark``, ``keep_goal``, ``take_position``,
``set_piece`` (position given by the brain) and ``hold`` (stand still, e.g. after STOP).
Robots that are not playing the ball (block, mark, take_position, set pieces) walk round it.

Tuning is data: :class:`BehaviourParams` (a frozen record, SI units in its field names, loadable
from a team preset's ``[behaviours]`` table) reaches every behaviour as ``args.params``. Physical
sizes are not tuning: the ball's radius is the field preset's (``Situation.ball_radius``), a
robot's body and kickers its own preset's (:class:`~omnisoccer.robot.kickers.KickerLayout`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator
from pydantic.dataclasses import dataclass

from omnisoccer.core.config import RECORD_CONFIG
from omnisoccer.robot.kickers import KickChoice, KickerLayout
from omnisoccer.strategy.situation import Situation


def _read_only(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a.setflags(write=False)
    return a


# Defaults of an Intent, shared: nobody writes an intent's arrays (the brain and the runner
# copy what they keep).
_STILL = _read_only(np.zeros(3))  # m/s, rad/s
_NOWHERE = _read_only(np.zeros(2))  # m

# A shot is taken only on a line no opponent can reach before the ball has passed it: an
# opponent already within its body radius plus the ball's of the line (``opponent_radius_m``
# plus ``Situation.ball_radius``) is in the way, and one further off starts towards it
# ``shot_reaction_s`` after the kick and accelerates at ``shot_accel_mps2``, so it covers
# 0.5 a (t - reaction)^2 by the time t the ball passes it. A shot the keeper can reach gives the
# ball away (while an 8 m/s shot travels 5 m the keeper covers 0.41 m). The other groups of
# parameters are explained where they are used: waiting (``face_tolerance``), taking the ball on
# its line (``direct_line``) and kicks from any mouth (``carry_kick``).


@dataclass(frozen=True, config=RECORD_CONFIG)
class BehaviourParams:
    """Behaviour Engine tuning (SI units, angles in rad; a team preset's ``[behaviours]``
    table). The comments above it give the reasoning behind each group; the defaults are the
    tuned values.

    Attributes:
        shoot_range_m: a shot is taken within this distance (m) of the goal aim.
        opponent_radius_m: an opponent's body radius (m), for the open-line test of a shot
            (their preset is not known).
        shot_reaction_s: an opponent's vision latency and decision cycle (s).
        shot_accel_mps2: an opponent's acceleration (m/s^2; our robots' ``accel_max``).
        align_max_rad: the widest heading error (rad) at which a kick is taken.
        align_min_rad: the kick's heading tolerance never gets tighter than this (rad).
        aim_slack_m: how far (m) beside the aim point the kicked ball may arrive.
        clear_cone_rad: a clearance goes at most this far (rad) off straight upfield.
        ready_turn_rad: a layout whose nearest kicker is never further than this (rad) from any
            direction is ready to receive from anywhere, and does not turn while waiting.
        receive_speed_mps: a slower ball (m/s) is not coming at anyone (velocity noise).
        receive_horizon_s: how far ahead (s) an arrival of the ball at a robot counts.
        receive_margin_m: the ball's path may pass this far (m) outside the body and still
            count as arriving.
        direct_range_m: the ball (centre to centre, m) is taken straight on its bearing only
            within this distance.
        direct_turn_rate_radps: the turn rate (rad/s) a robot keeps while driving at the ball.
        direct_speed_mps: how fast (m/s) it closes the gap meanwhile.
        press_distance_m: an opponent within this distance (m) of the ball presses: a ball in
            a mouth is kicked on at once (the brain's ``pass_pressure_m``).
        shot_spread_m_per_m: margin (m) inside the posts per metre to the goal line, for the
            spread of a kick from any mouth (0.04: ~2.3 deg).
        ahead_cone_rad: a kick-ahead goes at most this far (rad) off straight upfield.
        ahead_lane_m: the length (m) of the lane a kick-ahead needs...
        ahead_clear_m: ...free of opponents on either side (m), and 0.3 m inside the lines.
        ahead_speed_mps: ball speed (m/s) of a kick-ahead.
        pass_clear_m: a pass lane's clearance (m) from every opponent (the brain's passes and
            the kicks from any mouth).
        approach_gap_m: lined up behind the ball, the robot stops this far (m) short of
            touching it.
        walk_round_m: from the wrong side, the waypoint behind the ball is this far (m) beyond
            contact, so the robot walks round the ball instead of through it.
        dribble_ready_m: within this distance (m) of its place behind the ball a robot pushes
            the ball on...
        dribble_step_m: ...towards a point this far (m) ahead of itself...
        dribble_speed_mps: ...at this speed (m/s).
        pass_speed_base_mps, pass_speed_per_m: a pass's ball speed (m/s) is
            ``base + per_m * distance``...
        pass_speed_min_mps, pass_speed_max_mps: ...held within these bounds (m/s).
        clear_speed_mps: ball speed (m/s) of a clearance (capped by the kicker's maximum).
        keeper_shot_speed_mps: the goalkeeper goes to where the ball crosses its line only
            for a ball this fast (m/s) or faster (a shot), arriving within
            ``receive_horizon_s``; a slower one is carried, and it keeps the bisector.
    """

    shoot_range_m: float = Field(default=7.0, gt=0)
    opponent_radius_m: float = Field(default=0.25, ge=0, le=1.0)
    shot_reaction_s: float = Field(default=0.1, ge=0)
    shot_accel_mps2: float = Field(default=3.0, ge=0)
    align_max_rad: float = Field(default=math.radians(12.0), gt=0, le=math.pi)
    align_min_rad: float = Field(default=math.radians(4.0), gt=0, le=math.pi)
    aim_slack_m: float = Field(default=0.5, gt=0)
    clear_cone_rad: float = Field(default=math.radians(70.0), gt=0, le=math.pi)
    ready_turn_rad: float = Field(default=math.radians(60.0), ge=0, le=math.pi)
    receive_speed_mps: float = Field(default=0.8, ge=0)
    receive_horizon_s: float = Field(default=1.5, gt=0)
    receive_margin_m: float = Field(default=0.15, ge=0)
    direct_range_m: float = Field(default=1.5, ge=0)
    direct_turn_rate_radps: float = Field(default=3.0, ge=0)
    direct_speed_mps: float = Field(default=1.5, gt=0)
    press_distance_m: float = Field(default=1.0, ge=0)
    shot_spread_m_per_m: float = Field(default=0.04, ge=0)
    ahead_cone_rad: float = Field(default=math.radians(60.0), ge=0, le=math.pi)
    ahead_lane_m: float = Field(default=2.5, gt=0)
    ahead_clear_m: float = Field(default=0.6, ge=0)
    ahead_speed_mps: float = Field(default=4.0, gt=0)
    pass_clear_m: float = Field(default=0.6, ge=0)
    approach_gap_m: float = Field(default=0.02, ge=0)
    walk_round_m: float = Field(default=0.35, ge=0)
    dribble_ready_m: float = Field(default=0.12, ge=0)
    dribble_step_m: float = Field(default=0.5, gt=0)
    dribble_speed_mps: float = Field(default=1.2, ge=0)
    pass_speed_base_mps: float = Field(default=1.5, ge=0)
    pass_speed_per_m: float = Field(default=0.8, ge=0)
    pass_speed_min_mps: float = Field(default=2.0, ge=0)
    pass_speed_max_mps: float = Field(default=6.0, gt=0)
    clear_speed_mps: float = Field(default=6.0, gt=0)
    keeper_shot_speed_mps: float = Field(default=2.0, ge=0)

    @model_validator(mode="after")
    def _align_order(self) -> BehaviourParams:
        if self.align_min_rad > self.align_max_rad:
            raise ValueError(
                f"align_min_rad ({self.align_min_rad}) exceeds align_max_rad ({self.align_max_rad})"
            )
        return self


#: Today's tuning: what a behaviour uses when it is given none.
DEFAULT_PARAMS = BehaviourParams()

# Intent and BehaviourArgs are named tuples: immutable records like frozen dataclasses, but
# built faster, and every robot's decision builds a few of them every cycle.


class Intent(NamedTuple):
    """A behaviour's output, attack frame.

    Attributes:
        target: (3,) target pose ``[x, y, theta]`` (m, rad).
        target_vel: (3,) feed-forward velocity of the target (m/s, rad/s).
        kick: ``(kicker index, ball speed m/s)`` to fire now, or None.
        avoid_ball: whether the path planner must walk around the ball.
        aim: (2,) where the ball is meant to go (m).
        kicker: the kicker the behaviour lines up (-1 none).
        leave: the target is off the field on purpose (a robot out of play): the planner's
            walls outside the lines do not hold it in.
    """

    target: NDArray[np.float64]
    target_vel: NDArray[np.float64] = _STILL
    kick: tuple[int, float] | None = None
    avoid_ball: bool = False
    aim: NDArray[np.float64] = _NOWHERE
    kicker: int = -1
    leave: bool = False


class BehaviourArgs(NamedTuple):
    """Arguments a behaviour may use.

    Attributes:
        aim: (2,) aim point (m) for shoot/pass/dribble, None for the default (goal).
        target: (3,) pose for take_position / set_piece / hold.
        mark: opponent track id to mark, -1 the most dangerous one.
        engaged: kicker holding the ball now (-1 none).
        kick_speed: ball speed (m/s) for a pass or shot, 0 for the kicker's maximum.
        kick_allowed: False when the station forbids kicking (e.g. before START).
        vel: the robot's own velocity ``(vx, vy)`` (m/s, attack frame): a kicked ball leaves
            with it added to the kicker's push (``sim.simulator``), so a kick's line bends.
        params: the team's behaviour tuning.
    """

    aim: NDArray[np.float64] | None = None
    target: NDArray[np.float64] | None = None
    mark: int = -1
    engaged: int = -1
    kick_speed: float = 0.0
    kick_allowed: bool = True
    vel: tuple[float, float] = (0.0, 0.0)
    params: BehaviourParams = DEFAULT_PARAMS


Behaviour = Callable[[Situation, NDArray[np.float64], KickerLayout, BehaviourArgs], Intent]
PoseLike = NDArray[np.float64] | tuple[float, float, float]  # [x, y, theta] (m, rad)


def _unit(dx: float, dy: float) -> tuple[float, float, float]:
    n = math.hypot(dx, dy)
    return (dx / n, dy / n, n) if n > 1e-9 else (1.0, 0.0, 0.0)


def _pose(x: float, y: float, th: float) -> NDArray[np.float64]:
    """A target pose (3,), read-only like the rest of an intent."""
    return _read_only(np.array([x, y, th]))


# While waiting, a robot turns only once no kicker is within its face tolerance of the ball.
# A layout whose nearest kicker is never more than ``ready_turn_rad`` from any direction (omni3:
# 60 deg, the paper's argument) is ready to receive wherever the ball comes from, so it never
# turns while waiting. A robot with a wider gap (one head: 180 deg) keeps its kicker on the
# ball, as one-head robots do to be ready to receive: within the angle at which a ball rolling
# straight at it still lands in the mouth, asin(mouth_width / 2 / (radius + ball radius))
# (11 deg). Once the ball is actually rolling at a waiting robot (``incoming``: faster than
# ``receive_speed_mps``, arriving within ``receive_horizon_s``), every layout turns its nearest
# kicker onto the point where it will arrive, within that mouth angle: the three-kicker robot
# needs at most 60 deg for it, so it can wait without turning and still receive in a mouth.
def mouth_angle(kl: KickerLayout, ball_radius: float) -> float:
    """Half-angle (rad) of a kicker's mouth seen from the robot's centre, for a ball of
    ``ball_radius`` (m)."""
    return math.asin(min(1.0, kl.mouth_width / 2 / (kl.body_radius + ball_radius)))


def face_tolerance(kl: KickerLayout, ball_radius: float, params: BehaviourParams) -> float:
    """How far (rad) the nearest kicker may point from the ball (radius ``ball_radius``, m)
    before a waiting robot turns: the layout's largest needed rotation if that is within
    ``params.ready_turn_rad`` (it never turns), else the half-angle of a kicker's mouth seen
    from the robot's centre."""
    if _never_turns(kl, params):
        return kl.max_rotation() + 1e-6
    return mouth_angle(kl, ball_radius)


def _never_turns(kl: KickerLayout, params: BehaviourParams) -> bool:
    """Whether no direction is further than ``params.ready_turn_rad`` from ``kl``'s nearest
    kicker."""
    return kl.max_rotation() <= params.ready_turn_rad + 1e-9


def incoming(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, params: BehaviourParams
) -> float | None:
    """Bearing (rad, attack frame) from the robot's centre of the point where a ball rolling
    at it (at least ``params.receive_speed_mps``) will touch its body within
    ``params.receive_horizon_s``, or None. A path passing up to ``params.receive_margin_m``
    outside the body counts, with its closest point as the arrival."""
    vx, vy = sit.ball_vel_xy
    v2 = vx * vx + vy * vy
    speed = params.receive_speed_mps
    if v2 < speed * speed:
        return None
    bx, by = sit.ball_xy
    ex, ey = bx - float(pose[0]), by - float(pose[1])
    t_close = -(ex * vx + ey * vy) / v2  # s: closest approach of the straight path
    if t_close <= 0.0 or t_close > params.receive_horizon_s:
        return None
    contact = kl.body_radius + sit.ball_radius
    miss = math.hypot(ex + vx * t_close, ey + vy * t_close)
    if miss > contact + params.receive_margin_m:
        return None
    t_hit = t_close - math.sqrt(max(contact * contact - miss * miss, 0.0) / v2)
    t_hit = max(t_hit, 0.0)
    return math.atan2(ey + vy * t_hit, ex + vx * t_hit)


def face_point(
    point: NDArray[np.float64],
    pose: PoseLike,
    kl: KickerLayout,
    ball_radius: float,
    params: BehaviourParams,
    arrival: float | None = None,
) -> float:
    """Heading (rad) to hold while waiting at ``pose`` and watching ``point`` (2,) (m): the
    current one while a kicker is within :func:`face_tolerance` of it, else the one that points
    the nearest kicker at it. With ``arrival`` (the bearing, rad, at which a rolling ball will
    touch the robot, :func:`incoming`) the nearest kicker goes onto that bearing instead,
    within the mouth's half-angle (for a ball of ``ball_radius``, m)."""
    heading = float(pose[2])
    if arrival is not None:
        choice = kl.select(heading, arrival)
        return heading if abs(choice.rotation) <= mouth_angle(kl, ball_radius) else choice.heading
    bearing = math.atan2(point[1] - pose[1], point[0] - pose[0])
    if _never_turns(kl, params) and abs(bearing - heading) < 1e3:
        # The choice below would keep the heading (omni3): skip it. Its rotation exceeds
        # max_rotation by rounding only, under 1e-13 for angles of this size, far inside the
        # tolerance's 1e-6 margin.
        return heading
    choice = kl.select(heading, bearing)
    tol = face_tolerance(kl, ball_radius, params)
    return heading if abs(choice.rotation) <= tol else choice.heading


def face_ball(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    params: BehaviourParams,
    at: PoseLike | None = None,
) -> float:
    """:func:`face_point` on the ball for a robot at ``pose`` waiting to stand at ``at``
    (default ``pose``); a ball rolling at the robot where it is now counts (:func:`incoming`)."""
    spot = pose if at is None else at
    arrival = incoming(sit, pose, kl, params)
    return face_point(sit.ball, spot, kl, sit.ball_radius, params, arrival)


def goal_aim(sit: Situation) -> NDArray[np.float64]:
    """Aim point (m) in the opponents' goal: the half further from their nearest defender.
    (2,), read-only: computed once per situation, every robot's decision asks for it."""
    return sit.memo(_goal_aim)


def _goal_aim(sit: Situation) -> NDArray[np.float64]:
    gx, half = sit.hx, sit.goal_half * 0.6
    aim = np.array([gx, 0.0])
    if len(sit.opp_pos):
        d = np.hypot(sit.opp_pos[:, 0] - gx, sit.opp_pos[:, 1])
        j = int(d.argmin())
        if d[j] < 1.5:
            aim = np.array([gx, -half if sit.opp_pos[j, 1] > 0 else half])
    aim.setflags(write=False)
    return aim


# ------------------------------------------------------------------ ball handling
# Taking the ball on the line it is on. The kick direction is always the bearing of the ball
# from the robot's centre, whatever the layout, so walking round the ball onto the aim line
# costs every robot the same; what the layout changes is the turn needed to meet the ball with
# a kicker on the line the robot already stands on (omni3: at most 60 deg, one head: up to 180).
# A kicking behaviour (shoot, pass) whose robot is within ``direct_range_m`` of the ball and
# whose current bearing to it is a line the kick accepts (into the goal mouth; within a pass's
# tolerance) goes straight at the ball if its nearest kicker can turn onto that line before it
# gets there. So the three-kicker robot takes the ball straight from most bearings where a
# one-head robot must first walk round it (the paper's "it reacts faster").


def direct_line(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    accept: Callable[[float], bool],
    params: BehaviourParams,
) -> tuple[KickChoice, float, float, float] | None:
    """The kicker that takes the ball on its current bearing from ``pose``, or None.

    Returns ``(choice, ux, uy, gap)``: the kicker choice for the bearing, the unit vector of the
    bearing (attack frame) and the gap (m) between body and ball, when the ball is within
    ``params.direct_range_m``, ``accept`` takes the bearing (rad) and the turn fits the
    approach: at most the mouth's half-angle plus ``params.direct_turn_rate_radps`` times the
    time to close the gap at ``params.direct_speed_mps``."""
    px, py = float(pose[0]), float(pose[1])
    bx, by = sit.ball_xy
    dx, dy = bx - px, by - py
    dist = math.hypot(dx, dy)
    if dist > params.direct_range_m or dist < 1e-6:
        return None
    bearing = math.atan2(dy, dx)
    if not accept(bearing):
        return None
    choice = kl.select(float(pose[2]), bearing)
    ball_radius = sit.ball_radius
    gap = max(0.0, dist - kl.body_radius - ball_radius)
    turn = params.direct_turn_rate_radps * gap / params.direct_speed_mps
    if abs(choice.rotation) > mouth_angle(kl, ball_radius) + turn:
        return None
    return choice, dx / dist, dy / dist, gap


def go_to_ball(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    direct: Callable[[float], bool] | None = None,
) -> Intent:
    """Get behind the ball on the line from the aim, the right kicker facing the aim; with
    ``direct`` (an accepted direction, rad), straight at the ball on its current bearing when
    :func:`direct_line` allows it."""
    aim = goal_aim(sit) if args.aim is None else args.aim
    bx, by = sit.ball_xy
    vel = np.array([*sit.ball_vel_xy, 0.0])
    if direct is not None:
        line = direct_line(sit, pose, kl, direct, args.params)
        if line is not None:
            choice, ux, uy, _ = line
            back = kl.body_radius + sit.ball_radius + args.params.approach_gap_m
            target = _pose(bx - ux * back, by - uy * back, choice.heading)
            return Intent(target, vel, None, False, np.asarray(aim, float), choice.kicker)
    ux, uy, _ = _unit(aim[0] - bx, aim[1] - by)
    contact = kl.body_radius + sit.ball_radius
    choice = kl.select(float(pose[2]), math.atan2(uy, ux))
    rx, ry = float(pose[0]) - bx, float(pose[1]) - by
    along = rx * ux + ry * uy
    across = abs(-rx * uy + ry * ux)
    wrong_side = along > -0.5 * contact or (along < 0 and across > 0.7 * abs(along) + contact)
    if wrong_side:  # a waypoint behind the ball, beside it: walk round, not through it
        back = contact + args.params.walk_round_m
    else:
        back = contact + args.params.approach_gap_m
    target = _pose(bx - ux * back, by - uy * back, choice.heading)
    return Intent(target, vel, None, wrong_side, np.asarray(aim, float), choice.kicker)


def dribble(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    direct: Callable[[float], bool] | None = None,
) -> Intent:
    """Push the ball towards the aim once behind it, else go to the ball; with ``direct`` (a
    kick's accepted directions) a ball the robot can take on its current bearing
    (:func:`direct_line`) is met straight, for the kick, instead of being walked round. A ball
    in any kicker's mouth while an opponent presses is kicked on when that kicker's line is
    useful (:func:`carry_kick`)."""
    return _with_carry_kick(sit, pose, kl, args, _carry(sit, pose, kl, args, direct))


def _carry(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    direct: Callable[[float], bool] | None,
) -> Intent:
    """:func:`dribble`'s motion, without a kick."""
    if direct is not None and direct_line(sit, pose, kl, direct, args.params) is not None:
        return go_to_ball(sit, pose, kl, args, direct)
    g, p = go_to_ball(sit, pose, kl, args), args.params
    if g.avoid_ball or math.hypot(g.target[0] - pose[0], g.target[1] - pose[1]) > p.dribble_ready_m:
        return g
    ux, uy, _ = _unit(g.aim[0] - sit.ball[0], g.aim[1] - sit.ball[1])
    step, v = p.dribble_step_m, p.dribble_speed_mps
    target = _pose(float(pose[0]) + step * ux, float(pose[1]) + step * uy, float(g.target[2]))
    return Intent(target, np.array([v * ux, v * uy, 0.0]), None, False, g.aim, g.kicker)


def align_tolerance(distance: float, params: BehaviourParams) -> float:
    """Heading error (rad) allowed for a kick over ``distance`` (m): the ball may arrive
    ``params.aim_slack_m`` beside the aim, between ``params.align_min_rad`` and
    ``params.align_max_rad`` (4 and 12 degrees)."""
    slack = math.atan2(params.aim_slack_m, max(distance, 1e-6))
    return min(params.align_max_rad, max(params.align_min_rad, slack))


def _mouth_kicker(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> int:
    """The kicker holding the ball: the robot's own sensor if it says so, else geometry."""
    if args.engaged >= 0:
        return args.engaged if args.engaged < len(kl.angles) else -1
    px, py, th = pose.tolist()
    bx, by = sit.ball_xy
    dx, dy = bx - px, by - py
    reach = kl.mouth_reach(sit.ball_radius)
    if dx * dx + dy * dy > reach * reach:  # far from every mouth: the usual case
        return -1
    c, s = math.cos(th), math.sin(th)
    return kl.ball_in_mouth((c * dx + s * dy, -s * dx + c * dy), sit.ball_radius)


def ready_kicker(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    accept: Callable[[float], bool],
) -> int:
    """The kicker that holds the ball now and whose direction (rad, attack frame) ``accept``
    takes, or -1.

    Any kicker counts, not only the one being lined up: a ball arriving in another kicker's
    mouth that happens to face the goal is shot at once (three kickers, three chances)."""
    j = _mouth_kicker(sit, pose, kl, args)
    return j if j >= 0 and accept(kl.direction(float(pose[2]), j)) else -1


def towards(sit: Situation, aim: NDArray[np.float64], tol: float) -> Callable[[float], bool]:
    """Accept kick directions within ``tol`` (rad) of the line from the ball to ``aim``."""
    want = math.atan2(aim[1] - sit.ball[1], aim[0] - sit.ball[0])
    return lambda d: abs(math.remainder(d - want, 2 * math.pi)) <= tol


def upfield(params: BehaviourParams) -> Callable[[float], bool]:
    """Accept kick directions (rad) that make a clearance: within ``params.clear_cone_rad``
    (70 degrees) of straight upfield."""
    cone = params.clear_cone_rad
    return lambda d: abs(math.remainder(d, 2 * math.pi)) <= cone


def into_goal(
    sit: Situation, params: BehaviourParams, margin: float = 0.15, speed: float = 0.0
) -> Callable[[float], bool]:
    """Accept kick directions whose line crosses the opponents' goal line between the posts
    (``margin`` m inside them); with ``speed`` (m/s, the shot's) only lines that no opponent
    ahead of the ball can reach in time.

    An opponent at distance ``along`` down the line and ``across`` from it blocks the line when
    ``across < block + 0.5 * accel * max(along / speed - reaction, 0) ** 2``, with ``block``
    its body radius plus the ball's (``params.opponent_radius_m + sit.ball_radius``), ``accel``
    ``params.shot_accel_mps2`` and ``reaction`` ``params.shot_reaction_s``."""
    bx, by = float(sit.ball[0]), float(sit.ball[1])
    lim = sit.goal_half - margin
    opp = sit.opp_pos.tolist() if speed > 0 else []
    block = params.opponent_radius_m + sit.ball_radius
    accel, reaction = params.shot_accel_mps2, params.shot_reaction_s

    def ok(d: float) -> bool:
        c = math.cos(d)
        if c <= 1e-6:
            return False
        s = math.sin(d)
        if abs(by + s / c * (sit.hx - bx)) > lim:
            return False
        for ox, oy in opp:
            along = (ox - bx) * c + (oy - by) * s
            if along <= 0.0:
                continue
            late = max(along / speed - reaction, 0.0)
            if abs((oy - by) * c - (ox - bx) * s) < block + 0.5 * accel * late * late:
                return False
        return True

    return ok


def _kick_at(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    speed: float,
    accept: Callable[[float], bool] | None = None,
) -> Intent:
    if accept is None:
        aim = goal_aim(sit) if args.aim is None else args.aim
        dist = math.hypot(aim[0] - sit.ball[0], aim[1] - sit.ball[1])
        accept = towards(sit, aim, align_tolerance(dist, args.params))
    g = _carry(sit, pose, kl, args, accept)  # the kick's own lines are taken straight
    j = ready_kicker(sit, pose, kl, args, accept) if args.kick_allowed else -1
    if j >= 0:
        return Intent(g.target, g.target_vel, (j, min(speed, kl.speed_max)), False, g.aim, j)
    return _with_carry_kick(sit, pose, kl, args, g)


# ------------------------------------------------------------------ kicks from any mouth
# A robot with the ball loses it to an opponent's touch before any kick in most possessions:
# the attackers' duel is a pushing match, and beyond the shooting range the attacker only
# dribbles. So a ball sitting in ANY kicker's mouth while an opponent presses (within
# ``press_distance_m`` of the ball, about to take it) is kicked at once when that kicker's line is
# useful: into the goal mouth (the margin inside the posts grows with the distance, for the
# kick's spread), along the line to a free teammate, or upfield into a lane free of opponents.
# Nothing is lined up for it: the kicker is whichever one the ball is in, so the layout alone
# sets how often that happens (three mouths catch a ball about three times as often as one,
# and point three ways). Every line is the one the ball will leave along: the kicker's push
# plus the robot's own velocity.


def kick_line(
    kl: KickerLayout, heading: float, kicker: int, speed: float, vel: tuple[float, float]
) -> float:
    """Direction (rad) a ball kicked by ``kicker`` at ``speed`` (m/s) leaves along from a
    robot at ``heading`` (rad) moving at ``vel`` (m/s): the push plus the robot's velocity."""
    d = kl.direction(heading, kicker)
    return math.atan2(vel[1] + speed * math.sin(d), vel[0] + speed * math.cos(d))


def _lane_clear(sit: Situation, ax: float, ay: float, bx: float, by: float, clear: float) -> bool:
    """Whether every opponent is at least ``clear`` (m) from the segment a-b (m)."""
    ux, uy = bx - ax, by - ay
    n2 = ux * ux + uy * uy
    for ox, oy in sit.opp_pos.tolist():
        t = 0.0 if n2 < 1e-12 else min(1.0, max(0.0, ((ox - ax) * ux + (oy - ay) * uy) / n2))
        if math.hypot(ax + t * ux - ox, ay + t * uy - oy) < clear:
            return False
    return True


def carry_kick(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> tuple[int, float, tuple[float, float]] | None:
    """``(kicker, speed m/s, aim point m)`` for the ball in a kicker's mouth while an opponent
    presses (within ``press_distance_m``), or None: a shot if its line crosses the goal mouth
    (``0.15 + shot_spread_m_per_m`` per metre inside the posts), else a pass if it runs within
    :func:`align_tolerance` of a free teammate (ahead of the ball or at most 1 m behind, 1 m or
    more away, outside our penalty area, the lane ``pass_clear_m`` from every opponent), else a
    kick-ahead if it is within ``ahead_cone_rad`` of upfield with an open lane
    (``ahead_lane_m`` long, ``ahead_clear_m`` wide). Attack frame; tuning ``args.params``."""
    p = args.params
    if sit.nearest_opponent >= p.press_distance_m:
        return None
    j = _mouth_kicker(sit, pose, kl, args)
    if j < 0:
        return None
    heading = float(pose[2])
    bx, by = sit.ball_xy
    shot = kick_line(kl, heading, j, kl.speed_max, args.vel)
    if into_goal(sit, p, 0.15 + p.shot_spread_m_per_m * max(sit.hx - bx, 0.0), kl.speed_max)(shot):
        return j, kl.speed_max, (sit.hx, by + math.tan(shot) * (sit.hx - bx))
    for (mx, my, _), dm in zip(
        sit.mate_pose.tolist(), sit.mate_ball_distance.tolist(), strict=True
    ):
        if dm < 1.0 or mx < bx - 1.0 or mx < -sit.hx + sit.penalty_depth:
            continue
        speed = pass_speed(dm, p)
        line = kick_line(kl, heading, j, speed, args.vel)
        want = math.atan2(my - by, mx - bx)
        if abs(math.remainder(line - want, 2 * math.pi)) <= align_tolerance(dm, p) and _lane_clear(
            sit, bx, by, mx, my, p.pass_clear_m
        ):
            return j, speed, (mx, my)
    line = kick_line(kl, heading, j, p.ahead_speed_mps, args.vel)
    if abs(math.remainder(line, 2 * math.pi)) > p.ahead_cone_rad:
        return None
    ex, ey = bx + p.ahead_lane_m * math.cos(line), by + p.ahead_lane_m * math.sin(line)
    if abs(ey) > sit.hy - 0.3 or ex > sit.hx - 0.3:
        return None
    if not _lane_clear(sit, bx, by, ex, ey, p.ahead_clear_m):
        return None
    return j, p.ahead_speed_mps, (ex, ey)


def _with_carry_kick(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs, g: Intent
) -> Intent:
    """``g`` (the robot's motion) with :func:`carry_kick`'s kick when it has one."""
    if not args.kick_allowed:
        return g
    k = carry_kick(sit, pose, kl, args)
    if k is None:
        return g
    j, speed, aim = k
    return Intent(g.target, g.target_vel, (j, min(speed, kl.speed_max)), False, np.array(aim), j)


def shoot(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Line up on the goal with the least-rotation kicker; kick as soon as the ball is in the
    mouth of any kicker whose line crosses the goal mouth. Out of range, dribble."""
    aim = goal_aim(sit) if args.aim is None else args.aim
    a = args if args.aim is not None else args._replace(aim=aim)
    if math.hypot(aim[0] - sit.ball[0], aim[1] - sit.ball[1]) > args.params.shoot_range_m:
        return dribble(sit, pose, kl, a)
    speed = args.kick_speed or kl.speed_max
    accept = into_goal(sit, args.params, speed=min(speed, kl.speed_max))
    return _kick_at(sit, pose, kl, a, speed, accept)


def pass_speed(distance_m: float, params: BehaviourParams) -> float:
    """A pass's ball speed (m/s) over ``distance_m`` (m): ``base + per_m * distance``, held
    within ``[pass_speed_min_mps, pass_speed_max_mps]``."""
    v = params.pass_speed_base_mps + params.pass_speed_per_m * distance_m
    return min(params.pass_speed_max_mps, max(params.pass_speed_min_mps, v))


def pass_ball(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Kick to ``args.aim`` (a teammate) at a speed that grows with the distance."""
    if args.aim is None:
        return shoot(sit, pose, kl, args)
    dist = math.hypot(args.aim[0] - sit.ball[0], args.aim[1] - sit.ball[1])
    speed = args.kick_speed or pass_speed(dist, args.params)
    return _kick_at(sit, pose, kl, args, speed)


def first_touch(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    clear: bool,
) -> Intent | None:
    """A kick for a robot that is not lining the ball up (waiting, intercepting) when the ball
    lands in any of its kickers: a shot if that kicker's line crosses the goal mouth within
    ``args.params.shoot_range_m``, else with an opponent pressing a kick on
    (:func:`carry_kick`), else with ``clear`` a clearance (6 m/s) if the ball is in our
    defensive third and the kicker points upfield (:func:`upfield`). None: no kick now.

    With three kickers the ball arriving at the robot is in some mouth about three times as
    often as with one, and the waiting robot has just turned its nearest kicker onto it
    (:func:`face_ball`)."""
    if not args.kick_allowed:
        return None
    j = _mouth_kicker(sit, pose, kl, args)
    if j < 0:
        return None
    direction = kl.direction(float(pose[2]), j)
    bx, by = sit.ball_xy
    aim = goal_aim(sit)
    here = _pose(*pose.tolist())
    in_range = math.hypot(aim[0] - bx, aim[1] - by) <= args.params.shoot_range_m
    if in_range and into_goal(sit, args.params, speed=kl.speed_max)(direction):
        return Intent(here, kick=(j, kl.speed_max), aim=aim, kicker=j)
    on = carry_kick(sit, pose, kl, args)
    if on is not None:  # pressed: pass, shoot or kick ahead rather than be robbed
        return Intent(
            here, kick=(on[0], min(on[1], kl.speed_max)), aim=np.array(on[2]), kicker=on[0]
        )
    if clear and bx < -sit.hx / 3 and upfield(args.params)(direction):
        return Intent(
            here,
            kick=(j, min(args.params.clear_speed_mps, kl.speed_max)),
            aim=np.array([0.0, by]),
            kicker=j,
        )
    return None


def intercept(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    speed: float = 2.5,
) -> Intent:
    """Meet a moving ball where the robot, at ``speed`` m/s, first gets to its path (solved
    in closed form; at most 3 s ahead, inside the field), facing where it comes from; a ball
    that lands in a kicker is shot or cleared at once (:func:`first_touch`)."""
    first = first_touch(sit, pose, kl, args, clear=True)
    if first is not None:
        return first
    bx, by = sit.ball_xy
    vx, vy = sit.ball_vel_xy
    px, py = float(pose[0]), float(pose[1])
    # earliest tau >= 0 with |b + v tau - p| = speed tau:
    #   (v.v - s^2) tau^2 + 2 (b - p).v tau + |b - p|^2 = 0
    ex, ey = bx - px, by - py
    qa = vx * vx + vy * vy - speed * speed
    qb = 2.0 * (ex * vx + ey * vy)
    qc = ex * ex + ey * ey
    tau = 3.0  # s: the horizon when the ball cannot be caught
    if abs(qa) < 1e-9:
        if qb < 0:
            tau = min(tau, -qc / qb)
    else:
        disc = qb * qb - 4 * qa * qc
        if disc >= 0:
            roots = [(-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa)]
            pos = [x for x in roots if x >= 0]
            if pos:
                tau = min(tau, min(pos))
    hx, hy = sit.hx, sit.hy
    tx = min(hx, max(-hx, bx + vx * tau))
    ty = min(hy, max(-hy, by + vy * tau))
    dx, dy = bx - tx, by - ty  # face where the ball comes from
    if math.hypot(dx, dy) < 1e-6:
        dx, dy = (-vx, -vy) if math.hypot(vx, vy) > 1e-6 else (bx - px, by - py)
    th = kl.select(float(pose[2]), math.atan2(dy, dx)).heading
    return Intent(_pose(tx, ty, th), _STILL, None, False, sit.ball)


# ------------------------------------------------------------------ defence
def block(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    distance: float = 1.2,
) -> Intent:
    """Stand on the line from the ball to our goal, ``distance`` (m) from the ball; shoot or
    clear a ball that lands in a kicker (:func:`first_touch`)."""
    first = first_touch(sit, pose, kl, args, clear=True)
    if first is not None:
        return first
    gx, gy = -sit.hx, 0.0
    bx, by = sit.ball_xy
    ux, uy, n = _unit(gx - bx, gy - by)
    d = min(distance, max(0.0, n - sit.penalty_depth - 0.3))
    x, y = bx + ux * d, by + uy * d
    x = max(x, -sit.hx + sit.penalty_depth + 0.3)
    return Intent(_pose(x, y, face_ball(sit, pose, kl, args.params)), avoid_ball=True, aim=sit.ball)


def mark(
    sit: Situation,
    pose: NDArray[np.float64],
    kl: KickerLayout,
    args: BehaviourArgs,
    distance: float = 0.7,
) -> Intent:
    """Stand between an opponent and our goal, ``distance`` (m) from it (goal side); shoot or
    clear a ball that lands in a kicker (:func:`first_touch`)."""
    if not len(sit.opp_pos):
        return block(sit, pose, kl, args)
    first = first_touch(sit, pose, kl, args, clear=True)
    if first is not None:
        return first
    tracks = sit.opp_ids.tolist()
    if args.mark in tracks:
        i = tracks.index(args.mark)
    else:
        i = int(np.argmin(np.hypot(sit.opp_pos[:, 0] + sit.hx, sit.opp_pos[:, 1])))
    ox, oy = sit.opp_pos[i].tolist()
    ux, uy, _ = _unit(-sit.hx - ox, -oy)
    x = max(ox + ux * distance, -sit.hx + sit.penalty_depth + 0.3)
    vel = np.array([*sit.opp_vel[i].tolist(), 0.0])
    return Intent(
        _pose(x, oy + uy * distance, face_ball(sit, pose, kl, args.params)),
        vel,
        avoid_ball=True,
        aim=np.array([ox, oy]),
    )


def bisector_y(sit: Situation, gx: float) -> float:
    """Where (attack frame y, m) the bisector of the angle the ball sees our goal's posts
    under crosses the keeper's line ``x = gx``: the place that leaves the shot the same gap
    on either side of the keeper. A ball level with the line or behind it: its own y."""
    bx, by = sit.ball_xy
    dx = -sit.hx - bx
    if bx - gx < 0.05:
        return by
    a1 = math.hypot(dx, sit.goal_half - by)
    a2 = math.hypot(dx, -sit.goal_half - by)
    wx = dx / a1 + dx / a2
    wy = (sit.goal_half - by) / a1 + (-sit.goal_half - by) / a2
    return by + wy * (gx - bx) / wx


def shot_at_goal(sit: Situation, gx: float, params: BehaviourParams) -> bool:
    """Whether the ball (attack frame) is a shot rolling at our goal line ``x = gx`` (m): at
    ``keeper_shot_speed_mps`` or faster, towards it, arriving within ``receive_horizon_s``.
    A slower ball is carried or pushed (a dribble, a duel), and its straight path over
    metres says where the noise of its velocity points, not where the shot will go."""
    bx, _ = sit.ball_xy
    vx, vy = sit.ball_vel_xy
    if vx > -0.5 or math.hypot(vx, vy) < params.keeper_shot_speed_mps:
        return False
    return (gx - bx) / vx <= params.receive_horizon_s


def keep_goal(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Stay on the goal line where a shot would cross it (:func:`shot_at_goal`), else on
    the bisector of the posts' angle seen from the ball (:func:`bisector_y`); clear a slow
    ball close by, and kick at once a ball that lands in any kicker pointing upfield
    (:func:`upfield`)."""
    gx = -sit.hx + 0.35
    bx, by = sit.ball_xy
    vx, vy = sit.ball_vel_xy
    y = bisector_y(sit, gx)
    if shot_at_goal(sit, gx, args.params):  # a shot coming at us: where it crosses our line
        y = by + vy * (gx - bx) / vx
    lim = sit.goal_half - 0.15
    y = min(max(y, -lim), lim)
    if args.kick_allowed:  # the ball in any kicker facing upfield: clear it at once
        j = ready_kicker(sit, pose, kl, args, upfield(args.params))
        if j >= 0:
            return Intent(
                _pose(float(pose[0]), float(pose[1]), float(pose[2])),
                kick=(j, min(args.params.clear_speed_mps, kl.speed_max)),
                aim=np.array([0.0, by]),
                kicker=j,
            )
    near = bx < -sit.hx + sit.penalty_depth and abs(by) < sit.penalty_half
    if near and math.hypot(vx, vy) < 1.0 and math.hypot(bx - pose[0], by - pose[1]) < 1.2:
        clear = BehaviourArgs(
            np.array([0.0, 3.0 if by > 0 else -3.0]),
            engaged=args.engaged,
            kick_allowed=args.kick_allowed,
            params=args.params,
        )
        return _kick_at(sit, pose, kl, clear, 6.0, upfield(args.params))
    return Intent(_pose(gx, y, face_ball(sit, pose, kl, args.params)), aim=sit.ball)


def take_position(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Go to ``args.target``'s position facing the ball with the nearest kicker; shoot a ball
    that lands in a kicker facing the goal (:func:`first_touch`)."""
    first = first_touch(sit, pose, kl, args, clear=False)
    if first is not None:
        return first
    t = pose if args.target is None else args.target
    x, y = float(t[0]), float(t[1])
    there = (x, y, float(pose[2]))  # there, with today's heading
    heading = face_ball(sit, pose, kl, args.params, there)
    return Intent(_pose(x, y, heading), avoid_ball=True, aim=sit.ball)


def set_piece(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Go to the set-piece pose ``args.target`` exactly (heading included); never kick."""
    t = pose if args.target is None else args.target
    return Intent(np.array(t, float), avoid_ball=True, aim=sit.ball)


def hold(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Stand still where the robot is (after STOP)."""
    t = pose if args.target is None else args.target
    return Intent(np.array(t, float), avoid_ball=True, aim=sit.ball)


def leave_field(
    sit: Situation, pose: NDArray[np.float64], kl: KickerLayout, args: BehaviourArgs
) -> Intent:
    """Out of play (repair, sent off, substituted): go to ``args.target``, off the field
    beyond a touch line, and stop there; never kick, walk around the ball."""
    t = pose if args.target is None else args.target
    return Intent(np.array(t, float), avoid_ball=True, aim=sit.ball, leave=True)


BEHAVIOURS: dict[str, Behaviour] = {
    "go_to_ball": go_to_ball,
    "dribble": dribble,
    "shoot": shoot,
    "pass": pass_ball,
    "intercept": intercept,
    "block": block,
    "mark": mark,
    "keep_goal": keep_goal,
    "take_position": take_position,
    "set_piece": set_piece,
    "hold": hold,
    "leave_field": leave_field,
}
