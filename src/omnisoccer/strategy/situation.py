"""The team's view of one cycle, in its **attack frame**.

Messages use one global field frame (FCS: the home team attacks +x). The strategy reasons in
the attack frame of the team it plays for, where that team always attacks +x:

    p_attack = attack_direction * p_fcs,   theta_attack = theta_fcs (+ pi if attack_direction < 0)

i.e. the identity for the home team and a half turn about the centre spot for the away team.
Every decision is made in this frame and turned back with the same map, so mirroring the
world for the other team mirrors the decisions exactly (the symmetry test).

Worked example: for the away team (``attack_direction = -1``) a ball at FCS (2, 1) is at
(-2, -1) in its attack frame: in its own half, on its right.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.net.messages import GameState, Opponents, Teammates, WorldModel

_T = TypeVar("_T")
_UNKNOWN = object()  # a fact not computed yet (Situation.memo)


def to_attack(p: ArrayLike, d: int) -> NDArray[np.float64]:
    """Points (..., 2) or poses (..., 3) from FCS to the attack frame of direction ``d``."""
    if d < 0 and type(p) is np.ndarray and p.ndim == 1 and p.dtype == np.float64:
        # the common cases (one pose, one point), without array calls
        if p.shape[0] == 3:
            x, y, th = p.tolist()
            th += math.pi
            return np.array([-x, -y, math.pi - (math.pi - th) % (2.0 * math.pi)])
        if p.shape[0] == 2:
            x, y = p.tolist()
            return np.array([-x, -y])
    a = np.array(p, dtype=float)
    if d < 0:
        if a.ndim == 1 and a.shape[0] == 3:
            x, y, th = float(a[0]), float(a[1]), float(a[2]) + math.pi
            return np.array([-x, -y, math.pi - (math.pi - th) % (2.0 * math.pi)])
        a[..., :2] = -a[..., :2]
        if a.shape[-1] == 3:
            a[..., 2] = _wrap(a[..., 2] + math.pi)
    return a


def from_attack(p: ArrayLike, d: int) -> NDArray[np.float64]:
    """Inverse of :func:`to_attack` (the map is its own inverse)."""
    return to_attack(p, d)


def _distances(xy: NDArray[np.float64], p: tuple[float, float]) -> NDArray[np.float64]:
    """(k,) distances (m) from points ``xy`` (k, 2+) to the point ``p`` (x, y), read-only."""
    d = np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])
    d.setflags(write=False)
    return d


def mate_vel_xy(sit: Situation) -> tuple[tuple[float, float], ...]:
    """Per teammate row of ``sit``: its velocity ``(vx, vy)`` (m/s, attack frame) as floats
    (a :meth:`Situation.table_memo` fact: the station's choices and every robot's behaviour
    read their own)."""
    return tuple((vx, vy) for vx, vy, _ in sit.mate_vel.tolist())


def _wrap(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


_TWO_PI = 2.0 * math.pi
_FLIP_XY = np.array([-1.0, -1.0, 1.0])  # a velocity (vx, vy, w) into the attack frame of d = -1
_FLIP_XY.setflags(write=False)


def _poses_to_attack(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`to_attack` of poses ``p`` (n, 3) for ``d = -1``, row by row in plain floats
    (the same operations; a handful of rows costs less so than in array calls)."""
    flat: list[float] = []
    pi = math.pi
    for x, y, th in p.tolist():
        flat += (-x, -y, pi - (pi - (th + pi)) % _TWO_PI)
    return np.array(flat, float).reshape(-1, 3)


def _points_to_attack(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`to_attack` of points ``p`` (m, 2) for ``d = -1``: a new array."""
    return -p


def _point_to_attack(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`to_attack` of one point ``p`` (2,) for ``d = -1``: a new array."""
    x, y = p.tolist()
    return np.array([-x, -y])


#: field -> (field, its half length, half width, goal half width, penalty area depth and
#: half width, ball radius) (m), worked out once per field.
_FIELD_FACTS: dict[int, tuple[FieldGeometry, tuple[float, ...]]] = {}


def _field_facts(field: FieldGeometry) -> tuple[float, ...]:
    """``field``'s numbers a situation carries (m): see :data:`_FIELD_FACTS`."""
    got = _FIELD_FACTS.get(id(field))
    if got is None or got[0] is not field:
        c = field.config
        facts = (
            field.half_length,
            field.half_width,
            c.goal.inner_width / 2,
            c.penalty_area.depth,
            c.penalty_area.width / 2,
            field.ball_radius,
        )
        if len(_FIELD_FACTS) > 64:
            _FIELD_FACTS.clear()
        got = _FIELD_FACTS[id(field)] = (field, facts)
    return got[1]


#: The situations built last (``Situation.build``), each with what it was built from: the
#: key of :data:`_TABLES`, the model's ball arrays and time (by identity: a copy of the model
#: shares them), its ball owner, and its ball confidence (by identity). The objects are kept
#: alive here, so no identity is reused while its entry lasts.
_RECENT: deque[tuple[tuple[object, ...], tuple[object, ...], float, Situation]] = deque(maxlen=8)
#: The attack-frame tables (:func:`_tables`) built last, by the model's teammates and
#: opponents tables, the game state and the field (by identity), team and direction; with
#: each, its teammates' and then opponents' positions in one (n + m, 2) array (m).
_TABLES: deque[tuple[tuple[object, ...], dict[str, object], NDArray[np.float64]]] = deque(maxlen=4)


#: A message's tuple column of ints -> it as a read-only int array (:func:`_ints`).
_INTS: dict[tuple[int, ...], NDArray[np.int64]] = {}


def _ints(column: tuple[int, ...]) -> NDArray[np.int64]:
    """``np.array(column, int)``, read-only: the robot ids, kickers holding the ball and
    track ids repeat from cycle to cycle, so each tuple's array is made once and shared."""
    got = _INTS.get(column)
    if got is None:
        if len(_INTS) >= 512:  # track ids grow over a match: start afresh now and then
            _INTS.clear()
        got = _INTS[column] = np.array(column, int)
        got.setflags(write=False)
    return got


def _same(a: tuple[object, ...], b: tuple[object, ...]) -> bool:
    """Whether keys ``a`` and ``b`` (mates, opponents, game, field, team, d) agree: the
    same objects, the same team and direction."""
    return (
        a[0] is b[0]
        and a[1] is b[1]
        and a[2] is b[2]
        and a[3] is b[3]
        and a[4] == b[4]
        and a[5] == b[5]
    )


def _tables(
    field: FieldGeometry, mates: Teammates, opps: Opponents, game: GameState, team: int, d: int
) -> dict[str, object]:
    """A situation's fields that do not depend on the model's ball or time: the field's
    numbers, the teammates and opponents and the game state's command, side and spot, in
    the attack frame of ``d``; every array read-only (situations share them)."""
    mp, mv, op, ov = mates.pose_fcs, mates.vel_fcs, opps.pos_fcs, opps.vel_fcs
    spot = game.ball_pos_fcs
    if d < 0:  # for d = +1 the attack frame is the FCS: the (frozen) message arrays serve
        mp, op, spot = _poses_to_attack(mp), _points_to_attack(op), _point_to_attack(spot)
        mv, ov = mv * _FLIP_XY, -ov
        for a in (mp, mv, op, ov, spot):
            a.setflags(write=False)
    robot = mates.robot
    ids, engaged, tracks = _ints(robot), _ints(mates.ball_engaged), _ints(opps.track)
    hx, hy, goal_half, penalty_depth, penalty_half, ball_radius = _field_facts(field)
    return {
        "hx": hx,
        "hy": hy,
        "goal_half": goal_half,
        "penalty_depth": penalty_depth,
        "penalty_half": penalty_half,
        "ball_radius": ball_radius,
        "mate_ids": ids,
        "mate_pose": mp,
        "mate_vel": mv,
        "mate_engaged": engaged,
        "opp_ids": tracks,
        "opp_pos": op,
        "opp_vel": ov,
        "command": game.command,
        "ours": game.target_team in (team, -1) and game.command != "STOP",
        "spot": spot,
        "mate_rows": {r: i for i, r in enumerate(robot)},
        "_table_memo": {},  # shared by every situation of these tables (Situation.table_memo)
    }


@dataclass(frozen=True)
class Situation:
    """One cycle's facts in the attack frame (m, m/s, rad).

    Attributes:
        t: time (s).
        hx, hy: half length and half width of the field (m).
        goal_half: half the goal's inner width (m).
        penalty_depth, penalty_half: penalty area depth (m) and half width (m).
        ball_radius: the ball's radius (m), from the field preset.
        ball, ball_vel: (2,) ball position and velocity.
        ball_conf: ball confidence in [0, 1].
        owner: +1 we have the ball, -1 they do, 0 loose.
        mate_ids: (n,) teammate robot ids; mate_pose (n, 3) and mate_vel (n, 3) their states.
        mate_engaged: (n,) kicker holding the ball, -1 none.
        opp_ids: (m,) opponent track ids; opp_pos, opp_vel (m, 2).
        command: RefBox command; ``ours`` whether a set piece is for this team.
        command_age: seconds since the command.
        spot: (2,) set-piece ball placement.
        mate_rows: robot id -> row in the mate arrays.
        ball_xy, ball_vel_xy: ``ball`` and ``ball_vel`` as floats (derived).
        mate_ball_distance, opp_ball_distance: (n,), (m,) distance (m) from each teammate's
            centre and each opponent to the ball (derived, on first use).
        nearest_mate, nearest_opponent: the smallest of those (m), 9 m if there is none
            (derived, on first use).

    The derived attributes are computed from the others, the ball's floats at construction,
    the ball distances when first asked for (most robots' behaviours never ask); a
    ``dataclasses.replace`` copy computes its own. Its float arrays are read-only, so a
    decision may hand them on (an intent's aim, a message's field) without a copy. Facts that
    several robots' decisions share within a cycle (the goal aim, ...) are computed once per
    situation and kept with it (:meth:`memo`); a changed copy starts with none. Facts of the
    tables alone (the teammates, the opponents, the game state and the field: not the ball,
    not the time) are kept with the tables (:meth:`table_memo`), shared by the situations
    :meth:`build` makes of one model's tables with different balls (a team's robots, each
    acting on its own ball).
    """

    t: float
    hx: float
    hy: float
    goal_half: float
    penalty_depth: float
    penalty_half: float
    ball_radius: float
    ball: NDArray[np.float64]
    ball_vel: NDArray[np.float64]
    ball_conf: float
    owner: int
    mate_ids: NDArray[np.int64]
    mate_pose: NDArray[np.float64]
    mate_vel: NDArray[np.float64]
    mate_engaged: NDArray[np.int64]
    opp_ids: NDArray[np.int64]
    opp_pos: NDArray[np.float64]
    opp_vel: NDArray[np.float64]
    command: str
    ours: bool
    command_age: float
    spot: NDArray[np.float64]
    mate_rows: dict[int, int]
    ball_xy: tuple[float, float] = field(init=False, repr=False, compare=False)
    ball_vel_xy: tuple[float, float] = field(init=False, repr=False, compare=False)
    _memo: dict[Callable[[Situation], object], object] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    _table_memo: dict[Callable[[Situation], object], object] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        derive = functools.partial(object.__setattr__, self)  # frozen: set once, here
        ball_xy = tuple(self.ball.tolist())
        derive("ball_xy", ball_xy)
        derive("ball_vel_xy", tuple(self.ball_vel.tolist()))

    def _ball_distances(self) -> None:
        """Work out the four ball-distance facts (:attr:`mate_ball_distance`,
        :attr:`opp_ball_distance`, :attr:`nearest_mate`, :attr:`nearest_opponent`) at once
        and keep them in the instance's dict (frozen: set once, here): both tables'
        distances in one pass over their positions (the teammates' and then the opponents',
        (n + m, 2); a situation :meth:`build` made hands them over as ``_xy``), 9 m the
        nearest of none."""
        facts = self.__dict__
        xy = facts.get("_xy")
        if xy is None:
            xy = np.concatenate((self.mate_pose[:, :2], self.opp_pos[:, :2]))
        both = _distances(xy, self.ball_xy)
        n_m = len(self.mate_pose)
        mate_d, opp_d = both[:n_m], both[n_m:]  # read-only views
        near = both.tolist()  # a Python min of the few values: cheaper than NumPy's
        near_m = min(near[:n_m], default=9.0)
        near_o = min(near[n_m:], default=9.0)
        facts.update(
            mate_ball_distance=mate_d,
            opp_ball_distance=opp_d,
            nearest_mate=near_m,
            nearest_opponent=near_o,
        )

    @functools.cached_property
    def mate_ball_distance(self) -> NDArray[np.float64]:
        """(n,) distance (m) from each teammate's centre to the ball, read-only (derived on
        first use: most robots' behaviours never ask)."""
        self._ball_distances()
        return self.__dict__["mate_ball_distance"]

    @functools.cached_property
    def opp_ball_distance(self) -> NDArray[np.float64]:
        """(m,) distance (m) from each opponent to the ball, read-only (derived on first use)."""
        self._ball_distances()
        return self.__dict__["opp_ball_distance"]

    @functools.cached_property
    def nearest_mate(self) -> float:
        """The smallest :attr:`mate_ball_distance` (m), 9 m if there is none (derived on
        first use)."""
        self._ball_distances()
        return self.__dict__["nearest_mate"]

    @functools.cached_property
    def nearest_opponent(self) -> float:
        """The smallest :attr:`opp_ball_distance` (m), 9 m if there is none (derived on
        first use)."""
        self._ball_distances()
        return self.__dict__["nearest_opponent"]

    @classmethod
    def build(
        cls, field: FieldGeometry, world: WorldModel, game: GameState, team: int, d: int
    ) -> Situation:
        """The attack-frame view of ``world`` and ``game`` for ``team`` attacking ``d`` (+-1).

        A situation depends only on the model's tables, ball and time and on the game
        state. One built from the same objects, by identity (the station's model and the
        copies of it its robots act on: ``WorldModel.replace`` keeps the tables and the
        ball), is handed out again, memo and all; one whose model differs in its ball alone
        (a robot acting on its own ball) shares the other's tables in the attack frame
        (:data:`_RECENT`, :data:`_TABLES`). A team so works out its tables once per cycle,
        not once per robot, and the values are those a build from scratch gives."""
        mates, opps = world.teammates, world.opponents
        key = (mates, opps, game, field, team, d)
        ball = (world.ball_pos_fcs, world.ball_vel_fcs, world.t, world.ball_owner)
        conf = world.ball_confidence
        pos = ball[0]
        for k, b, c, sit in tuple(_RECENT):  # a copy: another thread may append
            if (  # the ball's array first: it tells most situations apart at once
                b[0] is pos
                and c is conf
                and b[1] is ball[1]
                and b[2] is ball[2]
                and b[3] == ball[3]
                and _same(k, key)
            ):
                return sit
        got = None
        for entry in tuple(_TABLES):
            if entry[0][0] is mates and _same(entry[0], key):  # the teammates first: as above
                got = entry
                break
        if got is None:
            part = _tables(field, mates, opps, game, team, d)
            xy = np.concatenate((part["mate_pose"][:, :2], part["opp_pos"]))  # type: ignore[index]
            got = (key, part, xy)
            _TABLES.append(got)
        _, part, xy = got
        sit = cls._with_ball(part, xy, world, game, team, d)
        _RECENT.append((key, ball, conf, sit))
        return sit

    @classmethod
    def _with_ball(
        cls,
        part: dict[str, object],
        xy: NDArray[np.float64],
        world: WorldModel,
        game: GameState,
        team: int,
        d: int,
    ) -> Situation:
        """A new situation of the tables ``part`` (:func:`_tables`) and ``world``'s ball;
        ``xy`` (n + m, 2) the tables' teammates' and then opponents' positions (m), whose
        distances to the ball are worked out in one pass when first asked for
        (:meth:`_ball_distances`)."""
        ball, ball_vel = world.ball_pos_fcs, world.ball_vel_fcs
        if d < 0:  # for d = +1 the attack frame is the FCS: the (frozen) message arrays serve
            ball, ball_vel = _point_to_attack(ball), -ball_vel
            ball.setflags(write=False)
            ball_vel.setflags(write=False)
        owner = 0 if world.ball_owner < 0 else (1 if world.ball_owner == team else -1)
        # The frozen dataclass's constructor sets each field through object.__setattr__;
        # the instance's dict directly is the same object at a fraction of the cost.
        sit = object.__new__(cls)
        fields = sit.__dict__
        fields.update(part)
        fields.update(
            t=world.t,
            ball=ball,
            ball_vel=ball_vel,
            ball_conf=world.ball_confidence,
            owner=owner,
            command_age=max(0.0, world.t - game.command_t),
            ball_xy=tuple(ball.tolist()),
            ball_vel_xy=tuple(ball_vel.tolist()),
            _xy=xy,  # for the ball distances, when first asked (_ball_distances)
            _memo={},
        )
        return sit

    @property
    def own_goal(self) -> NDArray[np.float64]:
        """(2,) centre of our goal line."""
        return np.array([-self.hx, 0.0])

    @property
    def opp_goal(self) -> NDArray[np.float64]:
        """(2,) centre of the opponents' goal line."""
        return np.array([self.hx, 0.0])

    def memo(self, fact: Callable[[Situation], _T]) -> _T:
        """``fact(self)``, computed on the first call and kept: ``fact`` must depend on the
        situation alone, and its value must not be changed by the caller (return read-only
        arrays)."""
        value = self._memo.get(fact, _UNKNOWN)
        if value is _UNKNOWN:
            value = self._memo[fact] = fact(self)
        return value  # type: ignore[return-value]

    def table_memo(self, fact: Callable[[Situation], _T]) -> _T:
        """:meth:`memo` for a ``fact`` that depends on the situation's tables alone (the
        teammates, the opponents, the game state's command, side and spot, the field's
        numbers; never the ball, ``t`` or ``command_age``): kept with the tables, so every
        situation :meth:`build` makes of them shares it. A situation made otherwise (the
        constructor, ``dataclasses.replace``) keeps its own."""
        memo = self._table_memo
        value = memo.get(fact, _UNKNOWN)
        if value is _UNKNOWN:
            value = memo[fact] = fact(self)
        return value  # type: ignore[return-value]

    def mate_index(self, robot: int) -> int:
        """Row of teammate ``robot`` in the mate arrays, -1 if unknown."""
        return self.mate_rows.get(robot, -1)
