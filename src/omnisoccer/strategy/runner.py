"""Robot-side execution: :class:`BehaviourRunner` turns an :class:`Assignment`, the robot's
own pose and its world model into a :class:`MotionCommand` (target, feed-forward, kick) for
``robot.control.PoseController.step``; :class:`TeamRunner` does a whole team in one
vectorised planning step (in-process matches).

The assigned behaviour is re-run with the freshest pose and world model (so the kick fires
when the ball is in the mouth *now*), then the potential field (``potential.py``) gives the
next target and feed-forward velocity. Everything is computed in the attack frame
(``situation.py``) and turned back into FCS.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net.messages import Assignment, GameState, WorldModel
from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy.behaviours import BEHAVIOURS, BehaviourArgs, BehaviourParams, Intent
from omnisoccer.strategy.potential import EscapeState, FieldParams, plan_arrays
from omnisoccer.strategy.situation import Situation, from_attack, mate_vel_xy, to_attack

_OBSTACLE_RADIUS = 0.25  # m: other robots, when their size is not known
# Behaviours that may kick a ball landing in a kicker without the station's permission for this
# cycle (the ball arrives between station cycles); set pieces and "hold" never kick.
FIRST_TOUCH = frozenset({"keep_goal", "block", "mark", "take_position", "intercept"})


class StrategyError(ValueError):
    """Bad input to the brain or runner (unknown robot, wrong team, bad attack direction)."""


@dataclass(frozen=True)
class MotionCommand:
    """What a robot's controller gets: ``target`` (3,) and ``target_twist`` (3,) in FCS
    (m, rad, m/s, rad/s) and ``kick`` = (kicker index, ball speed m/s) or None. Its arrays
    are not changed once it is made: the agents' controllers keep their numbers until a new
    command comes (``AgentControl``)."""

    target: NDArray[np.float64]
    target_twist: NDArray[np.float64]
    kick: tuple[int, float] | None


def _check_direction(d: int) -> int:
    if d not in (1, -1):
        raise StrategyError(f"attack_direction = {d}: must be +1 (towards +x) or -1")
    return d


class BehaviourRunner:
    """Robot-side execution of an :class:`Assignment`.

    Args:
        field: the field's geometry.
        robot_config: this robot's preset.
        robot: its id.
        team: its team.
        attack_direction: +1 / -1 (see :class:`TeamBrain`).
        params: potential-field parameters (``speed_max`` and ``kp`` default to the preset's).
        behaviour_params: the behaviours' tuning (default ``BehaviourParams()``; the team
            preset's ``behaviours``, as its station's brain uses).
    """

    def __init__(
        self,
        field: FieldGeometry,
        robot_config: RobotConfig,
        robot: int,
        team: int,
        attack_direction: int = 1,
        params: FieldParams | None = None,
        behaviour_params: BehaviourParams | None = None,
    ) -> None:
        self.field = field
        self.robot = robot
        self.team = team
        self.d = _check_direction(attack_direction)
        self.config = robot_config
        self.kickers = KickerLayout.from_config(robot_config)
        ctl = robot_config.controller
        self.params = params or FieldParams(speed_max=ctl.speed_max, kp=ctl.position.kp)
        self.behaviour_params = behaviour_params or BehaviourParams()
        self.escape = EscapeState.zeros(1)
        self._radius = np.array([robot_config.radius], float)  # (1,) m, as the planner takes it
        #: (obstacles, own row, avoids the ball) -> the planner's (1, k) ignore row; read by
        #: the kernel, never written.
        self._ignore: dict[tuple[int, int, bool], NDArray[np.bool_]] = {}
        # Today's rules: a target beyond a line (a taker behind a ball on it) may use the
        # field's run-off; the classic rules keep every robot within ``params.limit``.
        today = field.config.rules.restarts == "today"
        self.runoff = float(field.config.border) if today else 0.0

    def intent(
        self,
        assignment: Assignment,
        pose: ArrayLike,
        world: WorldModel,
        game: GameState | None = None,
        engaged: int = -1,
        situation: Situation | None = None,
    ) -> tuple[Intent, Situation]:
        """The assigned behaviour re-run on the robot's own pose (FCS) and world model."""
        p = to_attack(np.asarray(pose, float), self.d)
        return self._intent(assignment, p, world, game, engaged, situation)

    def _intent(
        self,
        assignment: Assignment,
        p: NDArray[np.float64],
        world: WorldModel,
        game: GameState | None,
        engaged: int,
        situation: Situation | None,
    ) -> tuple[Intent, Situation]:
        """:meth:`intent` of the robot's pose ``p`` (3,) already in the attack frame."""
        if assignment.robot != self.robot:
            raise StrategyError(f"BehaviourRunner({self.robot}): assignment for {assignment.robot}")
        sit = situation
        if sit is None:
            g = game or GameState(t=world.t, command="START")
            sit = Situation.build(self.field, world, g, self.team, self.d)
        row = sit.mate_rows.get(self.robot, -1)
        vel = sit.table_memo(mate_vel_xy)[row] if row >= 0 else (0.0, 0.0)
        behaviour = assignment.behaviour
        fn = BEHAVIOURS.get(behaviour)
        if fn is None:
            raise StrategyError(f"unknown behaviour {behaviour!r}")
        d = self.d
        if behaviour in _OWN_AIM:
            # Ball-playing behaviours choose their own aim (dribble keeps it) and kick speed.
            aim = _message_to_attack(assignment.aim_fcs, d) if behaviour == "dribble" else None
            kick_speed = 0.0
        else:
            aim, kick_speed = _message_to_attack(assignment.aim_fcs, d), assignment.kick_speed
        args = BehaviourArgs(  # aim, target, mark, engaged, kick speed, permission, vel, params
            aim,
            _message_to_attack(assignment.target_fcs, d),
            assignment.mark,
            engaged,
            kick_speed,
            assignment.kick_kicker >= 0 or behaviour in FIRST_TOUCH,
            vel,
            self.behaviour_params,
        )
        return fn(sit, p, self.kickers, args), sit

    def step(
        self,
        assignment: Assignment,
        pose: ArrayLike,
        world: WorldModel,
        game: GameState | None = None,
        engaged: int = -1,
    ) -> MotionCommand:
        """Target, feed-forward and kick for this control cycle (all FCS)."""
        p = to_attack(np.asarray(pose, float), self.d)
        intent, sit = self._intent(assignment, p, world, game, engaged, None)
        target, twist = self._plan(intent, p, sit)
        if self.d > 0:  # the attack frame is the FCS: the planner's fresh rows serve
            return MotionCommand(target, twist, intent.kick)
        return MotionCommand(from_attack(target, self.d), twist * _FLIP_XY, intent.kick)

    def _plan(
        self, intent: Intent, p: NDArray[np.float64], sit: Situation
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:func:`run_batch` of this robot alone at ``p`` (3,): its target (3,) and target
        twist (3,) (attack frame). A robot in play with its target inside the lines (the
        usual case) is planned in one kernel call on arrays it keeps or builds at once."""
        t = intent.target
        if intent.leave or (
            self.runoff > self.params.limit and (abs(t[0]) > sit.hx or abs(t[1]) > sit.hy)
        ):
            batch = run_batch(
                [intent],
                p[None],
                [sit],
                [self.robot],
                self._radius,
                self.params,
                self.escape,
                self.runoff,
            )
            return batch[0]
        obs, vel, rad = _obstacles(sit)  # a robot's own situation: planned once, not kept
        key = (len(rad), sit.mate_rows.get(self.robot, -1), intent.avoid_ball)
        ignore = self._ignore.get(key)
        if ignore is None:  # (1, k): itself and, unless it walks round it, the ball
            ignore = self._ignore[key] = np.zeros((1, key[0]), np.bool_)
            if key[1] >= 0:
                ignore[0, key[1]] = True
            ignore[0, -1] = not intent.avoid_ball
        rows = np.empty((3, 3))  # pose, goal, goal velocity: the kernel's (1, 3) inputs
        rows[0], rows[1], rows[2] = p, t, intent.target_vel
        res = plan_arrays(
            rows[:1],
            rows[1:2],
            rows[2:],
            obs,
            vel,
            rad,
            self._radius,
            ignore,
            (sit.hx, sit.hy),
            self.params,
            self.escape,
        )
        return res.target[0], res.target_twist[0]


#: Behaviours that choose their own aim and kick speed (the station's are not passed on).
_OWN_AIM = frozenset({"go_to_ball", "dribble", "intercept", "block", "keep_goal"})
#: A velocity (vx, vy, w) from the attack frame of ``d = -1`` into FCS.
_FLIP_XY = np.array([-1.0, -1.0, 1.0])
_FLIP_XY.setflags(write=False)


def _message_to_attack(a: NDArray[np.float64], d: int) -> NDArray[np.float64]:
    """:func:`to_attack` of a message's point or pose ``a``: for ``d = +1`` a read-only
    float64 array (a message's) is its own attack-frame value, shared instead of copied."""
    if d > 0 and type(a) is np.ndarray and not a.flags.writeable and a.dtype == np.float64:
        return a
    return to_attack(a, d)


class TeamRunner:
    """All robots of one team executed together (in-process matches): one
    :class:`Situation` and one vectorised planning step per cycle.

    Args:
        runners: one :class:`BehaviourRunner` per robot, all of one team and direction.
    """

    def __init__(self, runners: Sequence[BehaviourRunner]) -> None:
        if not runners or len({(r.team, r.d) for r in runners}) != 1:
            raise StrategyError("TeamRunner: needs runners of one team and attack direction")
        self.runners = {r.robot: r for r in runners}
        first = runners[0]
        self.field, self.team, self.d = first.field, first.team, first.d
        self.params = first.params
        self.runoff = first.runoff
        self.escape = EscapeState.zeros(len(runners))

    def step(
        self,
        assignments: Iterable[Assignment],
        poses: Mapping[int, ArrayLike],
        world: WorldModel,
        game: GameState | None = None,
        engaged: Mapping[int, int] | None = None,
    ) -> dict[int, MotionCommand]:
        """Motion commands (FCS) for every assigned robot, from its own pose ``poses[id]``."""
        g = game or GameState(t=world.t, command="START")
        sit = Situation.build(self.field, world, g, self.team, self.d)
        engaged = engaged or {}
        intents, ps, ids, radii = [], [], [], []
        for a in assignments:
            run = self.runners.get(a.robot)
            if run is None:
                raise StrategyError(f"TeamRunner: no runner for robot {a.robot}")
            it, _ = run.intent(a, poses[a.robot], world, g, engaged.get(a.robot, -1), sit)
            intents.append(it)
            ps.append(to_attack(np.asarray(poses[a.robot], float), self.d))
            ids.append(a.robot)
            radii.append(run.config.radius)
        if len(self.escape.side) != len(ids):
            self.escape = EscapeState.zeros(len(ids))
        out = run_batch(
            intents, np.array(ps), [sit], ids, radii, self.params, self.escape, self.runoff
        )
        flip = np.array([self.d, self.d, 1.0])
        return {
            rid: MotionCommand(from_attack(tg, self.d), tw * flip, it.kick)
            for rid, it, (tg, tw) in zip(ids, intents, out, strict=True)
        }


def run_batch(
    intents: Sequence[Intent],
    poses: NDArray[np.float64],
    situations: Sequence[Situation],
    robots: Sequence[int],
    radii: Sequence[float],
    params: FieldParams,
    escape: EscapeState,
    runoff: float = 0.0,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Plan several robots of one team at once (attack frame). Obstacles: the other
    teammates, the opponents (with predicted motion) and the ball (the field's,
    ``Situation.ball_radius``) where an intent says so.

    ``runoff`` (m, 0: off) is how far beyond the lines a robot may go for a target outside
    the field (today's rules: the field's border, where a set piece's taker lines up behind
    a ball on a line): for such a robot the walls stand at that distance instead of
    ``params.limit``.

    Returns:
        per robot ``(target (3,), target_twist (3,))`` in the attack frame.
    """
    sit = situations[0]
    obs, vel, rad = sit.memo(_obstacles)
    r, k = len(intents), len(rad)
    ignore = np.zeros((r, k), np.bool_)
    goals = np.empty((r, 3))
    gvel = np.empty((r, 3))
    rows = sit.mate_rows
    for i, (it, rid) in enumerate(zip(intents, robots, strict=True)):
        j = rows.get(rid, -1)
        if j >= 0:
            ignore[i, j] = True
        ignore[i, -1] = not it.avoid_ball
        goals[i] = it.target
        gvel[i] = it.target_vel
    poses = np.ascontiguousarray(poses, float)
    radii = np.asarray(radii, float)
    res = plan_arrays(
        poses, goals, gvel, obs, vel, rad, radii, ignore, (sit.hx, sit.hy), params, escape
    )
    leave = [i for i, it in enumerate(intents) if it.leave]
    if leave:  # robots out of play: the walls stand beyond the field's border instead
        out = plan_arrays(
            poses[leave],
            goals[leave],
            gvel[leave],
            obs,
            vel,
            rad,
            radii[leave],
            ignore[leave],
            (sit.hx + _LEAVE_WALL_M, sit.hy + _LEAVE_WALL_M),
            params,
            None,
        )
        res.target[leave], res.target_twist[leave] = out.target, out.target_twist
    if runoff > params.limit:
        hx, hy = sit.hx, sit.hy
        wide = [
            i
            for i, it in enumerate(intents)
            if not it.leave and (abs(it.target[0]) > hx or abs(it.target[1]) > hy)
        ]
        if wide:  # a target beyond a line: the walls stand at the run-off's edge
            extra = runoff - params.limit
            out = plan_arrays(
                poses[wide],
                goals[wide],
                gvel[wide],
                obs,
                vel,
                rad,
                radii[wide],
                ignore[wide],
                (hx + extra, hy + extra),
                params,
                None,
            )
            res.target[wide], res.target_twist[wide] = out.target, out.target_twist
    return [(res.target[i], res.target_twist[i]) for i in range(r)]


def _obstacles(
    sit: Situation,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The planner's obstacles in ``sit`` (attack frame): centres (k, 2) (m), velocities
    (k, 2) (m/s) and radii (k,) (m) of the teammates, the opponents and, last, the ball
    (its velocity 0). Only the centres depend on the ball, so the situations of one
    model's tables share the rest (:func:`_table_obstacles`); the centres are a fresh
    array. Writable, as the planner's kernel takes its arrays (a read-only array would be
    another compiled variant of it), and never written."""
    rows, vel, rad = sit.table_memo(_table_obstacles)
    obs = rows.copy()
    obs[-1] = sit.ball
    return obs, vel, rad


def _table_obstacles(
    sit: Situation,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`_obstacles` without the ball's centre: the centres (k, 2) with the last row
    (the ball's) 0, the velocities (k, 2) and the radii (k,), of the situation's tables (a
    :meth:`Situation.table_memo` fact)."""
    # one concatenation per array: the tables' rows copied, then the ball's (0 for now)
    rows = np.concatenate((sit.mate_pose[:, :2], sit.opp_pos, _NO_ROW))
    vel = np.concatenate((sit.mate_vel[:, :2], sit.opp_vel, _NO_ROW))
    rad = np.full(len(rows), _OBSTACLE_RADIUS)
    rad[-1] = sit.ball_radius
    return rows, vel, rad


_NO_ROW = np.zeros((1, 2))  # the ball's row of the obstacle tables (m, m/s), never written
_NO_ROW.setflags(write=False)

#: How much further out (m) the planner's walls stand for a robot leaving the field: beyond
#: the field's border, so they never hold it in.
_LEAVE_WALL_M = 1.0
