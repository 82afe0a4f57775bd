"""The ground station's entry point: :class:`TeamBrain` (the robot side,
:class:`BehaviourRunner` / :class:`TeamRunner`, is in ``runner.py`` and re-exported here).

Per 30 Hz cycle the station calls ``TeamBrain.decide(world, game) -> Assignments``:

1. ``Situation.build``: the world in the team's attack frame (the team attacks +x there);
2. AI Core: fuzzy play state from the ball's region and ownership;
3. Role Engine: goalkeeper fixed, field roles by Hungarian cost with hysteresis;
4. ``_choose``: a behaviour (and its aim / mark) per robot from its role and the referee state;
5. the behaviour gives the target pose and kick request, turned back into FCS.

The team's tuning is data: :class:`TeamParams` gathers the frozen records of the brain
(:class:`BrainParams`), the AI Core, the Role Engine and the behaviours, and
:func:`load_team` reads it from a team preset (``core/presets/team-<name>.toml``) or a TOML
file, checked as the field and robot presets are.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from pydantic import Field
from pydantic.dataclasses import dataclass

from omnisoccer.core.config import (
    RECORD_CONFIG,
    ConfigModel,
    RobotConfig,
    load_preset,
    preset_names,
)
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net.messages import Assignments, GameState, WorldModel
from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy.behaviours import (
    BEHAVIOURS,
    BehaviourArgs,
    BehaviourParams,
    face_point,
    goal_aim,
    into_goal,
)
from omnisoccer.strategy.playstate import AiCore, AiCoreParams, PlayStateResult, ownership
from omnisoccer.strategy.roles import RoleEngine, RoleParams, role_places
from omnisoccer.strategy.runner import (  # re-exported: the robot side lives in runner.py
    BehaviourRunner,
    MotionCommand,
    StrategyError,
    TeamRunner,
    _check_direction,
    run_batch,
)
from omnisoccer.strategy.situation import Situation, from_attack, mate_vel_xy

SET_PIECES = ("KICKOFF", "FREEKICK", "GOALKICK", "THROWIN", "CORNER", "PENALTY")


@dataclass(frozen=True, config=RECORD_CONFIG)
class BrainParams:
    """Team-level parameters (frozen; a team preset's ``[brain]`` table).

    Attributes:
        set_piece_distance_m: our robots keep this far (m) from the ball of the opponents'
            set piece.
        drop_ball_distance_m: everyone keeps this far (m) from a dropped ball before START.
        taker_window_s: after START, our set-piece taker passes within this time (s).
        pass_pressure_m: the attacker passes when an opponent is this close (m) to the ball.
        out_of_play_m: a robot taken out of play (repair, sent off) stops this far (m)
            outside the nearest touch line.
        rule_margin_m: the robots keep at least the field preset's rule distance plus this
            (m) from the ball of the opponents' set piece (and under today's rules from a
            dropped ball), so the referee never has to carry them.
        in_play_m: under today's rules the opponents' set piece is in play once the ball is
            this far (m) from the spot (or the set-piece time has passed); until then our
            field players keep their set-piece places after START.
        taker_lane_m: under today's rules our field players stand at least this far (m)
            from the straight way of the opponents' taker (their robot nearest the ball) to
            the ball of their free kick, goal kick, throw-in or corner, so that keeping the
            distance never walls the taker off.
    """

    set_piece_distance_m: float = Field(default=2.0, ge=0)
    drop_ball_distance_m: float = Field(default=1.0, ge=0)
    taker_window_s: float = Field(default=5.0, ge=0)
    pass_pressure_m: float = Field(default=1.0, ge=0)
    out_of_play_m: float = Field(default=0.35, ge=0)
    rule_margin_m: float = Field(default=0.25, ge=0)
    in_play_m: float = Field(default=0.5, gt=0)
    taker_lane_m: float = Field(default=1.0, ge=0)


class TeamParams(ConfigModel):
    """A team's strategy tuning: one record per engine, each a table of a team preset.

    Attributes:
        brain: behaviour choice and set pieces (``[brain]``).
        play_state: the AI Core's smoothing (``[play_state]``).
        roles: the Role Engine's costs and hysteresis (``[roles]``).
        behaviours: the Behaviour Engine's tuning (``[behaviours]``), used by the station's
            brain and by every robot's :class:`BehaviourRunner`.
    """

    brain: BrainParams = Field(default_factory=BrainParams)
    play_state: AiCoreParams = Field(default_factory=AiCoreParams)
    roles: RoleParams = Field(default_factory=RoleParams)
    behaviours: BehaviourParams = Field(default_factory=BehaviourParams)


def load_team(name_or_path: str | Path = "default") -> TeamParams:
    """A team preset by name (``default``) or from a TOML file; a missing table or key keeps
    its default, and ``base = "<preset>"`` starts from another preset.

    Raises:
        ConfigError: a bad file, key or value (the message names file, key, value, reason).
    """
    return load_preset("team", TeamParams, name_or_path)


def team_presets() -> list[str]:
    """Names of the team presets shipped with the package."""
    return preset_names("team")


class TeamBrain:
    """The ground station's AI for one team.

    Args:
        field: the field's geometry.
        robot_configs: robot id -> preset of every robot in the team.
        team: 0 home, 1 away.
        attack_direction: +1 if the team attacks +x (FCS), -1 if it attacks -x.
        goalkeeper: the goalkeeper's robot id (default: the lowest id).
        params: team-level parameters (default ``BrainParams()``).
        ai_params: AI Core parameters (default ``AiCoreParams()``).
        role_params: Role Engine parameters (default ``RoleParams()``).
        behaviour_params: the behaviours' tuning (default ``BehaviourParams()``).

    A loaded team preset ``tp`` (:func:`load_team`) goes in as ``params=tp.brain,
    ai_params=tp.play_state, role_params=tp.roles, behaviour_params=tp.behaviours``.
    """

    def __init__(
        self,
        field: FieldGeometry,
        robot_configs: Mapping[int, RobotConfig],
        team: int,
        attack_direction: int = 1,
        goalkeeper: int | None = None,
        params: BrainParams | None = None,
        ai_params: AiCoreParams | None = None,
        role_params: RoleParams | None = None,
        behaviour_params: BehaviourParams | None = None,
    ) -> None:
        if not robot_configs:
            raise StrategyError("TeamBrain: robot_configs is empty")
        self.field = field
        self.team = team
        self.d = _check_direction(attack_direction)
        self.configs = dict(robot_configs)
        self.kickers = {r: KickerLayout.from_config(c) for r, c in self.configs.items()}
        self.goalkeeper = min(self.configs) if goalkeeper is None else goalkeeper
        if self.goalkeeper not in self.configs:
            raise StrategyError(f"TeamBrain: goalkeeper {self.goalkeeper} not in the team")
        self.params = params or BrainParams()
        self.behaviour_params = behaviour_params or BehaviourParams()
        self.ai = AiCore(ai_params)
        self.roles = RoleEngine(role_params)
        self.play: PlayStateResult | None = None
        self.role_of: dict[int, str] = {}
        #: robot id -> why it is out of play (``station.Lineup``): it leaves the field, and
        #: the roles (the goalkeeper's too) go to the robots still in play.
        self.out_of_play: dict[int, str] = {}
        self.role_keeper = self.goalkeeper  # who keeps goal this cycle
        self._piece: tuple[str, bool, float] | None = None  # (command, ours, t)
        self._today = field.config.rules.restarts == "today"  # today's set pieces
        self._taker: tuple[float, int] | None = None  # (call time, robot) of our set piece

    @property
    def play_state(self) -> str:
        """The current play state name ("" before the first cycle)."""
        return "" if self.play is None else self.play.state

    def decide(self, world: WorldModel, game: GameState) -> Assignments:
        """One station cycle: an assignment per teammate in ``world``, by robot id."""
        if world.team != self.team:
            raise StrategyError(f"TeamBrain(team={self.team}): got team {world.team}'s model")
        sit = Situation.build(self.field, world, game, self.team, self.d)
        if game.command in SET_PIECES:
            self._piece = (game.command, sit.ours, world.t)
        ids = [r for r in sit.mate_ids.tolist() if r in self.configs]
        leaving = [r for r in ids if r in self.out_of_play]
        if leaving:
            ids = [r for r in ids if r not in self.out_of_play]
        keeper = self.goalkeeper
        if keeper in self.out_of_play:
            keeper = min(ids, default=keeper)  # the lowest id in play keeps goal
        own = ownership(sit.nearest_mate, sit.nearest_opponent, world.ball_owner, self.team)
        self.play = self.ai.tick(world.t, sit.ball_xy[0] / sit.hx, own)
        field_ids = [r for r in ids if r != keeper]
        rows = [sit.mate_index(r) for r in field_ids]
        roles = self.roles.tick(
            world.t,
            np.array(field_ids, int),
            sit.mate_pose[rows, :2],
            self.play.state,
            sit.ball,
            sit.hx,
            sit.hy,
            sit.penalty_depth,
        )
        if self._today:
            roles = self._taker_swap(sit, game, roles)
        self.role_keeper = keeper
        if keeper in ids:
            roles[keeper] = "goalkeeper"
        self.role_of = roles
        out = [self._leave(sit, r) for r in leaving]
        cycle = _Cycle(sit, roles)
        vel = sit.table_memo(mate_vel_xy)
        for r in sorted(ids):
            i = sit.mate_index(r)
            pose = sit.mate_pose[i]
            name, args = self._choose(sit, r, pose, cycle.engaged[i], cycle, vel[i])
            intent = BEHAVIOURS[name](sit, pose, self.kickers[r], args)
            kk, ks = intent.kick if intent.kick is not None else (-1, 0.0)
            # The ball carrier may kick: when lined up (shoot, pass) and from any mouth when
            # pressed (behaviours.carry_kick, dribble included).
            if name in ("shoot", "pass", "dribble") and kk < 0 and args.kick_allowed:
                kk, ks = intent.kicker, args.kick_speed  # permission to kick when lined up
            target, aim = _to_fcs(intent.target, self.d), _to_fcs(intent.aim, self.d)
            out.append((r, roles[r], name, target, aim, kk, ks, args.mark))
        if leaving:
            out.sort(key=lambda row: row[0])
        return _assignments(world.t, out)

    def _leave(self, sit: Situation, r: int) -> _Row:
        """Robot ``r``'s row while it is out of play: straight out over the nearest touch
        line (attack frame y), ``out_of_play_m`` beyond it, heading kept; it never kicks."""
        pose = sit.mate_pose[sit.mate_index(r)]
        side = 1.0 if pose[1] >= 0 else -1.0
        x = float(min(max(pose[0], -sit.hx + 1.0), sit.hx - 1.0))  # np.clip's value
        target = np.array([x, side * (sit.hy + self.params.out_of_play_m), pose[2]])
        return (
            r,
            "out",
            "leave_field",
            _to_fcs(target, self.d),
            _to_fcs(target[:2], self.d),
            -1,
            0.0,
            -1,
        )

    # ------------------------------------------------------------ behaviour choice
    def _choose(
        self,
        sit: Situation,
        r: int,
        pose: NDArray[np.float64],
        engaged: int,
        cycle: _Cycle,
        vel: tuple[float, float],
    ) -> tuple[str, BehaviourArgs]:
        """Robot ``r``'s behaviour and its arguments, from its pose, the kicker that holds
        the ball (-1 none) and its velocity ``vel`` (m/s, attack frame: a kick leaves with
        it added)."""
        role = cycle.roles[r]
        cmd = sit.command
        bp = self.behaviour_params
        if cmd in ("STOP", "PARK", "END_PART", "HALF_TIME", "END_GAME"):
            return "hold", BehaviourArgs(target=pose.copy(), kick_allowed=False, vel=vel, params=bp)
        if cmd in SET_PIECES or cmd == "DROP_BALL":
            return "set_piece", BehaviourArgs(
                target=self._set_piece_pose(sit, r, role, cycle),
                kick_allowed=False,
                vel=vel,
                params=bp,
            )
        if role != "goalkeeper" and self._waiting_for_their_piece(sit):
            return "set_piece", BehaviourArgs(
                target=self._set_piece_pose(sit, r, role, cycle, self._piece[0], False),
                kick_allowed=False,
                vel=vel,
                params=bp,
            )
        if role == "goalkeeper":
            return "keep_goal", BehaviourArgs(engaged=engaged, vel=vel, params=bp)
        if role == "attacker":
            return self._attack(sit, r, pose, engaged, vel)
        if role == "supporter":
            x, y = cycle.slot(r)
            target = np.array([x, y, 0.0])
            return "take_position", BehaviourArgs(target=target, vel=vel, params=bp)
        # defender: mark the most dangerous unmarked opponent in our half, else block
        if self.play_state in ("defend", "contain"):
            for k in sit.memo(_mark_order):
                if k not in cycle.marked:
                    cycle.marked.add(k)
                    return "mark", BehaviourArgs(mark=k, engaged=engaged, vel=vel, params=bp)
        return "block", BehaviourArgs(engaged=engaged, vel=vel, params=bp)

    def _attack(
        self,
        sit: Situation,
        r: int,
        pose: NDArray[np.float64],
        engaged: int,
        vel: tuple[float, float],
    ) -> tuple[str, BehaviourArgs]:
        bx, by = sit.ball_xy
        dist = math.hypot(bx - pose[0], by - pose[1])
        speed = math.hypot(*sit.ball_vel_xy)
        bp = self.behaviour_params
        taker = (
            self._piece is not None
            and self._piece[1]
            and sit.command == "START"
            and sit.t - self._piece[2] <= self.params.taker_window_s
            and self._piece[0] != "PENALTY"
        )
        if speed > 1.0 and dist > 0.8:
            return "intercept", BehaviourArgs(engaged=engaged, vel=vel, params=bp)
        if taker and self._today and self._piece[0] in _ON_A_LINE:
            # A ball on a line: walk round it to the set-piece place behind it first (the
            # ball-playing approach would push it over the line), then pass or shoot.
            place = self._set_piece_pose(sit, r, "attacker", None, self._piece[0], True)
            if _bearing_gap(pose[:2] - sit.spot, place[:2] - sit.spot) > _LINED_UP_RAD:
                return "set_piece", BehaviourArgs(
                    target=place, kick_allowed=False, vel=vel, params=bp
                )
        if taker or sit.nearest_opponent < self.params.pass_pressure_m:
            mate = self._pass_target(sit, r, pose)
            if mate is not None:
                return "pass", BehaviourArgs(aim=mate, engaged=engaged, vel=vel, params=bp)
        aim = goal_aim(sit)
        in_range = _in_range(sit, aim, bp)
        if taker and self._today and in_range and not _shot_open(sit, aim, self.kickers[r], bp):
            # Our set piece in shooting range with no free receiver ahead and no open shot
            # (a corner, a free kick before the wall): the ball goes to the freest teammate
            # near it, a cut-back, rather than along the goal line into the keeper.
            mate = self._freest_mate(sit, r)
            if mate is not None:
                return "pass", BehaviourArgs(aim=mate, engaged=engaged, vel=vel, params=bp)
        if in_range:
            return "shoot", BehaviourArgs(aim=aim, engaged=engaged, vel=vel, params=bp)
        return "dribble", BehaviourArgs(aim=aim, engaged=engaged, vel=vel, params=bp)

    def _taker_swap(self, sit: Situation, game: GameState, roles: dict[int, str]) -> dict[int, str]:
        """Under today's rules our set piece's taker is the field player nearest the spot when
        it is called (chosen once per call): it plays the attacker, the attacker its role,
        from the call until the ball is in play (``in_play_m`` from the spot, or the
        set-piece time gone). The Role Engine's own roles are not changed."""
        cmd = sit.command
        if cmd in SET_PIECES and sit.ours and roles:
            if self._taker is None or self._taker[0] != game.command_t:
                spot = sit.spot
                near = min(
                    roles,
                    key=lambda r: math.hypot(
                        *(sit.mate_pose[sit.mate_index(r), :2] - spot).tolist()
                    ),
                )
                self._taker = (game.command_t, near)
        elif cmd != "START" or self._taker is None:
            self._taker = None
            return roles
        piece = self._piece
        if cmd == "START" and (
            piece is None
            or not piece[1]
            or sit.t - piece[2] > self.field.config.set_piece_seconds
            or math.hypot(sit.ball_xy[0] - sit.spot[0], sit.ball_xy[1] - sit.spot[1])
            >= self.params.in_play_m
        ):
            self._taker = None
            return roles
        taker = self._taker[1] if self._taker is not None else -1
        if taker not in roles or roles[taker] == "attacker":
            return roles
        out = dict(roles)
        for r, role in roles.items():
            if role == "attacker":
                out[r] = roles[taker]
        out[taker] = "attacker"
        return out

    def _waiting_for_their_piece(self, sit: Situation) -> bool:
        """Under today's rules, after START of the opponents' set piece: whether its ball is
        not in play yet (within ``in_play_m`` of the spot, within the set-piece time)."""
        piece = self._piece
        if piece is None or piece[1] or sit.command != "START" or not self._today:
            return False
        if sit.t - piece[2] > self.field.config.set_piece_seconds:
            return False
        bx, by = sit.ball_xy
        return math.hypot(bx - sit.spot[0], by - sit.spot[1]) < self.params.in_play_m

    def _pass_target(
        self, sit: Situation, r: int, pose: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """The free teammate furthest up the field, ahead of the ball or beside it, its lane
        ``pass_clear_m`` (the behaviours' tuning) from every opponent."""
        # Plain floats over the few rows; the lanes' clearance of the candidates in one
        # NumPy call (the rows ``m[ok]`` of the mask they stand for, in the same order).
        skip = {r, self.goalkeeper}
        if self.out_of_play:  # never pass to a robot leaving the field (nor its new keeper)
            skip.update(self.out_of_play)
            skip.add(self.role_keeper)
        ids = sit.mate_ids.tolist()
        rows = [
            i for i, ok in enumerate(sit.memo(_receivers).tolist()) if ok and ids[i] not in skip
        ]
        if rows and len(sit.opp_pos):
            clear = self.behaviour_params.pass_clear_m
            lanes = _line_clearance(sit.ball, sit.mate_pose[rows, :2], sit.opp_pos).tolist()
            rows = [i for i, c in zip(rows, lanes, strict=True) if c >= clear]
        if not rows:
            return None
        xs = sit.mate_pose[:, 0].tolist()
        best = max(rows, key=xs.__getitem__)  # the first of the furthest up: np.argmax's row
        return sit.mate_pose[best, :2].copy()

    def _freest_mate(self, sit: Situation, r: int) -> NDArray[np.float64] | None:
        """Our set piece's receiver when :meth:`_pass_target` has none: the field player
        (not ``r``, not the goalkeeper, none out of play) between ``_FREE_MIN_M`` and
        ``_FREE_MAX_M`` from the ball, behind it too, whose lane from the ball is furthest
        from every opponent, if that is ``_FREE_CLEAR_M`` or more; else None (attack frame,
        m)."""
        ids = sit.mate_ids
        d = sit.mate_ball_distance
        ok = (ids != r) & (ids != self.goalkeeper) & (d >= _FREE_MIN_M) & (d <= _FREE_MAX_M)
        if self.out_of_play:
            ok &= ~np.isin(ids, [*self.out_of_play, self.role_keeper])
        if not ok.any():
            return None
        m = sit.mate_pose[:, :2]
        clear = np.full(len(ids), -np.inf)
        clear[ok] = _line_clearance(sit.ball, m[ok], sit.opp_pos) if len(sit.opp_pos) else d[ok]
        best = int(np.argmax(clear))
        return m[best].copy() if clear[best] >= _FREE_CLEAR_M else None

    def _set_piece_pose(
        self,
        sit: Situation,
        r: int,
        role: str,
        cycle: _Cycle | None,
        cmd: str | None = None,
        ours: bool | None = None,
    ) -> NDArray[np.float64]:
        """Where robot ``r`` stands before the referee's START (attack frame) of the set piece
        ``cmd`` (default the situation's command) for us (``ours``, default the situation's).
        The taker lines up the kicker needing the least rotation from its heading now (under
        today's rules walking round the ball to that place, :func:`_round_ball`); the
        others watch the spot like any waiting robot (``face_point``). The opponents' set
        piece is kept at the field preset's rule distance plus ``rule_margin_m`` at least;
        under today's rules a dropped ball too, and at the opponents' penalty the field
        players stand behind the mark and the goalkeeper on its goal line."""
        cmd = sit.command if cmd is None else cmd
        ours = sit.ours if ours is None else ours
        spot = sit.spot
        rules = self.field.config.rules
        kl = self.kickers[r]
        bp, ball_radius = self.behaviour_params, sit.ball_radius
        heading = float(sit.mate_pose[sit.mate_index(r), 2])
        if role == "goalkeeper":
            x = -sit.hx + 0.35
            if cmd == "PENALTY" and not ours and self._today:  # on its goal line
                x = -sit.hx + kl.body_radius + 0.05
            th = face_point(spot, (x, 0.0, heading), kl, ball_radius, bp)
            return np.array([x, 0.0, th])
        if cmd == "DROP_BALL":
            ours = False
        if role == "attacker" and ours:
            aim = goal_aim(sit) if cmd == "PENALTY" else np.array([spot[0] - 2.0, spot[1] * 0.5])
            if cmd != "PENALTY":
                mate = self._pass_target(sit, r, sit.mate_pose[sit.mate_index(r)])
                if mate is None and self._today and _in_range(sit, goal_aim(sit), bp):
                    mate = self._freest_mate(sit, r)  # as after START (``_attack``)
                aim = aim if mate is None else mate
            ux, uy = aim[0] - spot[0], aim[1] - spot[1]
            n = math.hypot(ux, uy) or 1.0
            back = kl.body_radius + ball_radius + 0.15
            choice = kl.select(heading, math.atan2(uy, ux))
            bx, by = -ux / n * back, -uy / n * back  # the place behind the ball, from it
            if self._today:
                bx, by = _round_ball(sit.mate_pose[sit.mate_index(r), :2] - spot, bx, by)
            return np.array([spot[0] + bx, spot[1] + by, choice.heading])
        if role != "attacker" and cycle is not None:
            x, y = cycle.slot(r)
        else:
            x, y = float(spot[0] - 1.0), float(spot[1])
        margin = self.params.rule_margin_m
        theirs = max(self.params.set_piece_distance_m, rules.set_piece_distance + margin)
        drop = self.params.drop_ball_distance_m
        if self._today:
            drop = max(drop, rules.dropped_ball_distance + margin)
        keep = drop if cmd == "DROP_BALL" else (0.5 if ours else theirs)
        if cmd == "KICKOFF":
            x = min(x, -0.3)
            if not ours:
                keep = self.field.config.centre_circle_radius + 0.3
        if cmd == "PENALTY":
            if ours:  # behind the mark (today: by the rule distance too)
                x = min(x, spot[0] - (max(1.5, theirs) if self._today else 1.5))
            else:
                x = max(x, spot[0] + keep) if self._today else max(x, -0.5)
        dx, dy = x - spot[0], y - spot[1]
        n = math.hypot(dx, dy)
        if n < keep:  # push out of the exclusion circle round the ball, on our side of it
            if n < 1e-6:
                dx, dy, n = -1.0, 0.0, 1.0
            x, y = spot[0] + dx / n * keep, spot[1] + dy / n * keep
        if self._today and not ours:
            rel = sit.mate_pose[sit.mate_index(r), :2] - spot
            if math.hypot(*rel.tolist()) < keep:
                # inside the circle: out on its own side first, round the ball, never across
                bx, by = _round_ball(rel, x - spot[0], y - spot[1])
                x, y = float(spot[0] + bx), float(spot[1] + by)
        # np.clip's values, without its per-call cost on two numbers
        x = float(min(max(x, -sit.hx + 0.3), sit.hx - 0.3))
        y = float(min(max(y, -sit.hy + 0.3), sit.hy - 0.3))
        if math.hypot(x - spot[0], y - spot[1]) < keep:  # clipped back in: go towards the centre
            ux, uy = -spot[0], -spot[1]
            n = math.hypot(ux, uy) or 1.0
            x, y = spot[0] + ux / n * keep, spot[1] + uy / n * keep
        if self._today and not ours and cmd in _LANE_PIECES and len(sit.opp_pos):
            taken = cycle.lane_places if cycle is not None else []
            x, y = _off_the_lane(sit, x, y, keep, self.params.taker_lane_m, taken)
        return np.array([x, y, face_point(spot, (x, y, heading), kl, ball_radius, bp)])


class _Cycle:
    """What the robots' choices in one :meth:`TeamBrain.decide` share: the roles
    (``roles``, robot id -> role), the kicker holding the ball per teammate row (``engaged``,
    -1 none), the opponents already marked (``marked``, track ids) and each role's slots,
    worked out once for all its robots (:meth:`slot`)."""

    def __init__(self, sit: Situation, roles: dict[int, str]) -> None:
        self.sit = sit
        self.roles = roles
        self.engaged: list[int] = sit.mate_engaged.tolist()
        self.marked: set[int] = set()
        #: places (m) moved off the opponents' taker's way this cycle (``_off_the_lane``)
        self.lane_places: list[tuple[float, float]] = []
        self._slots: dict[str, dict[int, tuple[float, float]]] = {}

    def slot(self, r: int) -> tuple[float, float]:
        """Where robot ``r`` stands in its role (attack frame, m): the robots of one role take
        that role's spread of ``role_positions`` in the order of their ids."""
        role = self.roles[r]
        spread = self._slots.get(role)
        if spread is None:
            same = sorted(k for k, v in self.roles.items() if v == role)
            sit = self.sit
            xy = role_places((role,) * len(same), sit.ball, sit.hx, sit.hy, sit.penalty_depth)
            spread = self._slots[role] = {r: (xy[2 * i], xy[2 * i + 1]) for i, r in enumerate(same)}
        return spread[r]


#: Set pieces whose ball lies on a line (today: 0.1 m inside it), so the place behind it is
#: beyond the line and the taker comes from the other side.
_ON_A_LINE = frozenset({"THROWIN", "CORNER"})
#: After START the taker of such a piece plays the ball once its bearing from the ball is
#: within this (rad) of its set-piece place's.
_LINED_UP_RAD = math.radians(40.0)


#: The opponents' set pieces whose taker walks to the ball through our places (a kick-off's
#: comes from its own half, a penalty's and a dropped ball's stand where the referee puts them).
_LANE_PIECES = frozenset({"FREEKICK", "GOALKICK", "THROWIN", "CORNER"})


def _off_the_lane(
    sit: Situation,
    x: float,
    y: float,
    keep: float,
    lane: float,
    taken: list[tuple[float, float]],
) -> tuple[float, float]:
    """The place ``(x, y)`` (m, attack frame) of one of our robots at the opponents' set
    piece, moved out of their taker's way: the taker is the opponent nearest the spot (their
    goalkeeper, within 1 m of its goal line in front of the goal, aside), its way
    the segment from it to the spot. A place nearer than ``lane`` (m) to that segment moves
    square to it, to the side it is on (the other if that leaves the field, 0.3 m inside
    the lines), ``lane`` from it, and further along the lane's edge while it is within
    ``_LANE_SPACING_M`` of a place in ``taken`` (this cycle's places before it); a place
    that does not move but stands that close to one in ``taken`` steps back from the spot
    instead. It stays ``keep`` (m) from the spot at least, and is added to ``taken``."""
    spot = sit.spot
    sx, sy = float(spot[0]), float(spot[1])
    hx, hy = sit.hx - 0.3, sit.hy - 0.3
    opp = sit.opp_pos
    d = np.hypot(opp[:, 0] - sx, opp[:, 1] - sy)
    # their goalkeeper (on its goal line, in front of its goal) never takes a set piece
    d[(opp[:, 0] > sit.hx - 1.0) & (np.abs(opp[:, 1]) < sit.goal_half + 0.5)] = np.inf
    j = int(d.argmin())
    ox, oy = opp[j].tolist()
    ux, uy = ox - sx, oy - sy  # spot -> taker
    n = math.hypot(ux, uy)
    if np.isfinite(d[j]) and n >= keep and lane > 0.0:
        ux, uy = ux / n, uy / n
        along = (x - sx) * ux + (y - sy) * uy
        across = -(x - sx) * uy + (y - sy) * ux
        if 0.0 < along < n + lane and abs(across) < lane:  # in the taker's way
            along = max(along, math.sqrt(max(keep * keep - lane * lane, 0.0)))
            for side in (1.0 if across >= 0 else -1.0, -1.0 if across >= 0 else 1.0):
                a = along
                for _ in range(len(taken) + 1):
                    px, py = sx + a * ux - side * lane * uy, sy + a * uy + side * lane * ux
                    if _spaced(px, py, taken):
                        break
                    a += _LANE_SPACING_M
                if abs(px) <= hx and abs(py) <= hy:
                    taken.append((px, py))
                    return px, py
    rx, ry, rn = x - sx, y - sy, math.hypot(x - sx, y - sy) or 1.0
    px, py = x, y
    for k in range(len(taken)):  # not moved: one step back from the spot per crowded place
        if _spaced(px, py, taken):
            break
        qx = sx + rx / rn * (rn + (k + 1) * _LANE_SPACING_M)
        qy = sy + ry / rn * (rn + (k + 1) * _LANE_SPACING_M)
        if abs(qx) > hx or abs(qy) > hy:
            px, py = x, y
            break
        px, py = qx, qy
    taken.append((px, py))
    return px, py


def _spaced(x: float, y: float, taken: list[tuple[float, float]]) -> bool:
    """Whether ``(x, y)`` is ``_LANE_SPACING_M`` (m) or more from every place in ``taken``."""
    return all(math.hypot(x - qx, y - qy) >= _LANE_SPACING_M for qx, qy in taken)


#: Two of our places moved off the taker's way stand at least this far apart (m, centre to
#: centre: two bodies and a gap).
_LANE_SPACING_M = 0.7


def _bearing_gap(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The angle (rad, 0..pi) between the directions ``a`` and ``b`` (2,)."""
    gap = math.atan2(float(a[1]), float(a[0])) - math.atan2(float(b[1]), float(b[0]))
    return abs((gap + math.pi) % (2 * math.pi) - math.pi)


#: The taker of a set piece walks round the ball while its bearing from the ball is more
#: than this (rad) from the place behind it: the straight way there would push the ball.
_ROUND_RAD = math.radians(60.0)


def _round_ball(rel: NDArray[np.float64], bx: float, by: float) -> tuple[float, float]:
    """The taker's next place (m, from the ball) on its way to ``(bx, by)`` behind the ball,
    from where it is now (``rel``, m, from the ball): while its bearing is more than
    ``_ROUND_RAD`` from the place's, a point at the same distance on its own side, that
    bearing short of it, so the robot circles the ball instead of pushing through it."""
    back = math.hypot(bx, by)
    gap = math.atan2(float(rel[1]), float(rel[0])) - math.atan2(by, bx)
    gap = (gap + math.pi) % (2 * math.pi) - math.pi
    if abs(gap) <= _ROUND_RAD or back < 1e-9:
        return bx, by
    a = math.atan2(by, bx) + math.copysign(abs(gap) - _ROUND_RAD, gap)
    return back * math.cos(a), back * math.sin(a)


#: Our set piece's fallback receiver (``TeamBrain._freest_mate``) is this far (m) from the
#: ball at least and at most: a pass needs room to roll, and a long one on a 22 m field is
#: read and cut out.
_FREE_MIN_M = 1.5
_FREE_MAX_M = 9.0
#: ...and its lane this far (m) from every opponent at least (a body's radius and the ball's).
_FREE_CLEAR_M = 0.4


def _in_range(sit: Situation, aim: NDArray[np.float64], bp: BehaviourParams) -> bool:
    """Whether the ball is within ``bp.shoot_range_m`` of ``aim`` (m, attack frame)."""
    return math.hypot(aim[0] - sit.ball_xy[0], aim[1] - sit.ball_xy[1]) <= bp.shoot_range_m


def _shot_open(
    sit: Situation, aim: NDArray[np.float64], kl: KickerLayout, bp: BehaviourParams
) -> bool:
    """Whether a shot at ``aim`` (m, attack frame) from the ball now is on: within
    ``bp.shoot_range_m`` and on a line into the goal mouth no opponent reaches in time
    (``into_goal`` at the kicker's top speed)."""
    bx, by = sit.ball_xy
    if not _in_range(sit, aim, bp):
        return False
    return into_goal(sit, bp, speed=kl.speed_max)(math.atan2(aim[1] - by, aim[0] - bx))


def _receivers(sit: Situation) -> NDArray[np.bool_]:
    """(n,) per teammate row: placed to receive a pass, at most 1 m behind the ball and at
    least 1 m from it (its lane is checked later); read-only."""
    ok = (sit.mate_pose[:, 0] >= sit.ball[0] - 1.0) & (sit.mate_ball_distance >= 1.0)
    ok.setflags(write=False)
    return ok


def _mark_order(sit: Situation) -> tuple[int, ...]:
    """Track ids of the opponents a defender may mark, most dangerous (nearest our goal)
    first: those in our half and more than 1 m from the ball."""
    opp, ids = sit.opp_pos, sit.opp_ids.tolist()
    danger = np.hypot(opp[:, 0] + sit.hx, opp[:, 1])  # distance to our goal
    free = (opp[:, 0] < 0) & (sit.opp_ball_distance > 1.0)
    order = danger.argsort()
    return tuple(int(ids[j]) for j in order[free[order]].tolist())


def _to_fcs(p: NDArray[np.float64], d: int) -> NDArray[np.float64]:
    """``p`` (attack frame) in FCS: ``p`` itself for ``d = +1``, where the frames agree (the
    assignment copies it), else a new array."""
    return p if d > 0 else from_attack(p, d)


_Row = tuple[int, str, str, NDArray[np.float64], NDArray[np.float64], int, float, int]


def _assignments(t: float, rows: list[_Row]) -> Assignments:
    """The :class:`Assignments` table at ``t`` (s) of the rows ``(robot, role, behaviour,
    target_fcs, aim_fcs, kick_kicker, kick_speed, mark)``, in row order."""
    if not rows:
        return Assignments(t=t)
    robot, role, behaviour, target, aim, kicker, speed, mark = zip(*rows, strict=True)
    columns = np.array(target, float), np.array(aim, float), np.array(speed, float)
    # Fresh arrays of ours: the table keeps them (the constructor's checks, no copies).
    return Assignments.owned(
        t=t,
        robot=robot,
        role=role,
        behaviour=behaviour,
        target_fcs=columns[0],
        aim_fcs=columns[1],
        kick_kicker=kicker,
        kick_speed=columns[2],
        mark=mark,
    )


def _line_clearance(
    a: NDArray[np.float64], b: NDArray[np.float64], pts: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Smallest distance (m) from ``pts`` (k, 2) to each segment ``a``-``b[i]``, ``b`` (m, 2):
    (m,)."""
    ab = b - a  # (m, 2)
    t = np.clip(((pts - a) @ ab.T) / np.maximum((ab * ab).sum(1), 1e-9), 0.0, 1.0)  # (k, m)
    gap = a + t[..., None] * ab[None] - pts[:, None]  # (k, m, 2)
    return np.hypot(gap[..., 0], gap[..., 1]).min(axis=0)


__all__ = [
    "BehaviourRunner",
    "BrainParams",
    "MotionCommand",
    "StrategyError",
    "TeamBrain",
    "TeamParams",
    "TeamRunner",
    "load_team",
    "run_batch",
    "team_presets",
]
