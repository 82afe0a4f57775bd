"""The automatic referee: it watches the simulated ball and robots and issues the MSL RefBox
commands (docs/msl-protocol.md) a human referee would: kick-off, goal, throw-in, goal kick, corner,
dropped ball after a stall, the two halves and the end.

Flow of a restart: the referee announces the set piece (``STOP`` then e.g. ``THROWIN`` for a
team) and places the ball; the robots have ``prepare_s`` to take their set-piece positions;
then the referee moves any robot still too close (opponents within ``set_piece_distance`` of
the ball; at kick-off anyone in the wrong half, or an opponent in the centre circle) and gives
``START``. Robots are only ever placed by the referee as a last resort: their odometry does not
see it, exactly as when a human referee carries a robot.
If the taking team has not played the ball within ``set_piece_seconds``, it is a dropped ball.

Today's rules (``RefereeRules.restarts == "today"``, the msl2024 preset) add the set pieces
for fouls. The referee whistles what it can see in the simulation and a human referee would
call without doubt: a **charge**, a robot driving at ``charge_speed`` or more into an opponent
that holds the ball (the ball within ``hold_distance`` of that opponent's body, the two
bodies touching). The fouled team gets a ``FREEKICK`` where the ball is, or a ``PENALTY`` from
the penalty mark when the ball was inside the fouling team's own penalty area. At a penalty
every robot but the taker (the taking team's robot nearest the mark) and the defending
goalkeeper (the defending robot nearest its goal) is moved out of the penalty area and the
set-piece distance, and that goalkeeper onto its goal line if it stands further out. The
ball is stalled when it has stayed within ``stall_radius`` of one point for ``stall_s`` (a
pushing match that jiggles it counts, not only a ball at rest).

What the referee counted for the statistics: ``MatchStats.longest_still_s`` (the longest time
in play the ball was slower than ``stall_speed``), ``longest_stuck_s`` (within
``stall_radius`` of one point), and ``taken``: per set piece after its ``START``, the piece,
the team and the seconds until the ball was played (``inf``: it never was).

Teams: 0 (home) attacks +x and defends the -x goal; 1 (away) the reverse. Sides are not
swapped at half time (the global field frame stays fixed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omnisoccer.core.config import FieldConfig
from omnisoccer.net.messages import GameState
from omnisoccer.sim.simulator import Simulator

SET_PIECES = ("KICKOFF", "FREEKICK", "GOALKICK", "THROWIN", "CORNER", "PENALTY", "DROP_BALL")


@dataclass(frozen=True)
class RefereeRules:
    """Timings (s) and distances (m) the referee applies (:meth:`from_field`: a field
    preset's; ``restarts`` and the foul thresholds: ``core.config.RulesConfig``)."""

    half_seconds: float = 600.0
    prepare_s: float = 3.0
    kickoff_prepare_s: float = 6.0
    set_piece_seconds: float = 7.0
    set_piece_distance: float = 1.5
    stall_s: float = 10.0
    stall_speed: float = 0.1  # m/s: slower than this counts as stalled
    taken_distance: float = 0.3  # m the ball must move for a set piece to count as taken
    dropped_ball_distance: float = 1.5
    restarts: str = "classic"  # "today": fouls, free kicks and penalties as well
    charge_speed: float = 1.0  # m/s
    hold_distance: float = 0.08  # m
    stall_radius: float = 0.5  # m (today's rules)

    @classmethod
    def from_field(cls, field: FieldConfig, half_seconds: float | None = None) -> RefereeRules:
        """The rules of the field preset ``field`` (its ``[rules]`` table, set-piece time
        and half length), with halves of ``half_seconds`` (s) if given."""
        r = field.rules
        return cls(
            half_seconds=field.half_minutes * 60.0 if half_seconds is None else half_seconds,
            prepare_s=r.prepare_seconds,
            kickoff_prepare_s=r.kickoff_prepare_seconds,
            set_piece_seconds=field.set_piece_seconds,
            set_piece_distance=r.set_piece_distance,
            stall_s=r.stall_seconds,
            dropped_ball_distance=r.dropped_ball_distance,
            restarts=r.restarts,
            charge_speed=r.charge_speed,
            hold_distance=r.hold_distance,
        )

    @property
    def today(self) -> bool:
        """Whether today's set pieces (fouls: free kicks, penalties) are refereed."""
        return self.restarts == "today"


@dataclass(frozen=True)
class RefereeCall:
    """One command as the RefBox would send it: at ``t`` (s), for ``team`` (-1: both)."""

    t: float
    command: str
    team: int = -1


@dataclass
class MatchStats:
    """What the referee counted: goals per team, calls by kind; the longest time in play (s)
    the ball was still (slower than the stall speed) and stuck (within the stall radius of
    one point); per set piece taken after its START, ``(piece, team, seconds to take)``
    (``inf``: not taken, a dropped ball followed); fouls ``(t, fouling robot, fouled robot)``."""

    goals: list[int] = field(default_factory=lambda: [0, 0])
    calls: dict[str, int] = field(default_factory=dict)
    longest_still_s: float = 0.0
    longest_stuck_s: float = 0.0
    taken: list[tuple[str, int, float]] = field(default_factory=list)
    fouls: list[tuple[float, int, int]] = field(default_factory=list)

    def summary(self) -> dict:
        """The figures of today's rules for a match summary: longest still and stuck ball
        (s), set pieces taken per kind, the slowest take (s), the share taken within the
        set-piece time, fouls."""
        by_kind: dict[str, list[float]] = {}
        for piece, _, dt in self.taken:
            by_kind.setdefault(piece, []).append(dt)
        finite = [dt for _, _, dt in self.taken if np.isfinite(dt)]
        return {
            "longest_still_s": round(self.longest_still_s, 2),
            "longest_stuck_s": round(self.longest_stuck_s, 2),
            "set_pieces": {
                k: {"count": len(v), "taken": int(np.isfinite(v).sum())}
                for k, v in sorted(by_kind.items())
            },
            "slowest_take_s": round(max(finite), 2) if finite else None,
            "fouls": len(self.fouls),
        }


class Referee:
    """Referees a match in ``sim``; call :meth:`step` after every control tick."""

    def __init__(self, sim: Simulator, rules: RefereeRules | None = None) -> None:
        self.sim = sim
        self.rules = rules or RefereeRules()
        self.field = sim.field
        self.stats = MatchStats()
        self.calls: list[RefereeCall] = []
        self.phase = "pre_game"
        self.half_start = 0.0
        self.command = "STOP"
        self.target_team = -1
        self.command_t = 0.0
        self._pending: tuple[str, int, np.ndarray] | None = None  # set piece being prepared
        self._prepare_until = 0.0
        self._spot = np.zeros(2)
        self._taken_by_deadline = np.inf
        self._still_since = 0.0
        self._piece_started: tuple[str, int, float] | None = None  # set piece since START
        self._stuck_at = np.zeros(2)  # today's rules: where the ball has stayed since...
        self._stuck_since = 0.0  # ...this time (s)
        self._radii = np.array([c.radius for c in sim.robot_configs])
        self._state: GameState | None = None  # the last game state built in full...
        self._state_key: tuple = ()  # ...and what it said besides the clock

    # ------------------------------------------------------------ state out
    def game_state(self) -> GameState:
        """The referee's view as the message the team brains read."""
        t = self.sim.t
        remaining = max(0.0, self.rules.half_seconds - (t - self.half_start))
        remaining = remaining if self.phase in ("first_half", "second_half") else 0.0
        goals = self.stats.goals
        key = (self.command, self.target_team, self.phase, *goals, self.command_t)
        key += tuple(self._spot.tolist())
        if self._state is not None and key == self._state_key:
            # Only the clock moved since the last one (most station cycles): that message
            # with the new time, not a message built and checked anew.
            return self._state.replace(t=t, time_remaining=remaining)
        self._state_key = key
        self._state = GameState(
            t=t,
            command=self.command,
            target_team=self.target_team,
            phase=self.phase,
            score_home=goals[0],
            score_away=goals[1],
            time_remaining=remaining,
            command_t=self.command_t,
            ball_pos_fcs=self._spot,
        )
        return self._state

    @property
    def running(self) -> bool:
        """True while the ball is in open play."""
        return self.command == "START"

    @property
    def ended(self) -> bool:
        return self.phase == "ended"

    # ------------------------------------------------------------ actions
    def _call(self, command: str, team: int = -1) -> None:
        t = self.sim.t
        self.calls.append(RefereeCall(t, command, team))
        self.stats.calls[command] = self.stats.calls.get(command, 0) + 1
        if command in ("GOAL", "HALF_TIME", "END_GAME", "FIRST_HALF", "SECOND_HALF"):
            return  # announcements: the game state's command stays what it was
        self.command, self.target_team, self.command_t = command, team, t

    def _announce(self, piece: str, team: int, spot: np.ndarray) -> None:
        self._call("STOP")
        self._call(piece, team)
        self._spot = np.asarray(spot, float)
        self.sim.place_ball(self._spot)
        self._pending = (piece, team, self._spot)
        self._prepare_until = self.sim.t + self.rules.prepare_s

    def kick_off(self, team: int) -> None:
        """Set up a kick-off for ``team``: the robots walk back to their halves meanwhile."""
        self._announce("KICKOFF", team, np.zeros(2))
        self._prepare_until = self.sim.t + self.rules.kickoff_prepare_s

    def award(self, piece: str, team: int, spot=None) -> None:
        """Call the set piece ``piece`` (one of :data:`SET_PIECES`) for ``team`` (-1: both,
        a dropped ball) at ``spot`` (m, FCS; default: where the ball is, and for a penalty the
        mark in front of the other team's goal), as a human referee may at any time; for
        scenarios and tests. The ball is placed and the usual preparation follows.

        Raises:
            ValueError: an unknown piece, or a team other than 0, 1 (-1 for a dropped ball).
        """
        if piece not in SET_PIECES:
            raise ValueError(f"Referee.award: {piece!r} is not one of {SET_PIECES}")
        if team not in ((-1,) if piece == "DROP_BALL" else (0, 1)):
            raise ValueError(f"Referee.award({piece!r}): bad team {team}")
        if spot is None:
            if piece == "PENALTY":
                c = self.field.config
                side = 1.0 if team == 0 else -1.0
                spot = np.array([side * (self.field.half_length - c.penalty_mark_distance), 0.0])
            else:
                spot = self._inside(self.sim.ball_truth()[0][:2])
        self._note_untaken()
        self._taken_by_deadline = np.inf
        if piece == "KICKOFF":
            self.kick_off(team)
        else:
            self._announce(piece, team, np.asarray(spot, float))

    def start(self) -> None:
        """Begin the first half with a kick-off for the home team."""
        self.phase, self.half_start = "first_half", self.sim.t
        self._call("FIRST_HALF")
        self.kick_off(0)

    # ------------------------------------------------------------ stepping
    def step(self) -> None:
        """Watch one control tick and make any call it needs."""
        if self.phase in ("pre_game", "ended"):
            return
        t = self.sim.t
        if t - self.half_start >= self.rules.half_seconds:
            self._end_half()
            return
        if self._pending is not None:
            if t >= self._prepare_until:
                self._enforce_distances()
                self._taken_by_deadline = t + self.rules.set_piece_seconds
                self._still_since = t
                self._taker = self._pending[1]
                self._piece_started = (self._pending[0], self._pending[1], t)
                self._stuck_at, self._stuck_since = self._spot.copy(), t
                self._pending = None
                self._call("START")
            return
        # Plain floats: a handful of scalar tests per tick, most of them far from their
        # thresholds (``_farther``).
        ball, ball_vel = self.sim.ball_floats()
        if self._check_goal_or_out(ball):
            self._note_untaken()
            return
        bx, by = ball[0], ball[1]
        # A set piece not taken in time becomes a dropped ball.
        if self._taken_by_deadline != np.inf:
            spot_x, spot_y = self._spot.tolist()
            if _farther(bx - spot_x, by - spot_y, self.rules.taken_distance):
                self._taken_by_deadline = np.inf
                if self._piece_started is not None:
                    piece, team, t0 = self._piece_started
                    self.stats.taken.append((piece, team, t - t0))
                    self._piece_started = None
            elif t > self._taken_by_deadline:
                self._taken_by_deadline = np.inf
                self._note_untaken()
                self._announce("DROP_BALL", -1, self._inside(ball[:2]))
                return
        rules, stats = self.rules, self.stats
        if _farther(ball_vel[0], ball_vel[1], rules.stall_speed):
            self._still_since = t
        elif t - self._still_since > rules.stall_s:
            stats.longest_still_s = max(stats.longest_still_s, t - self._still_since)
            self._announce("DROP_BALL", -1, self._inside(ball[:2]))
            return
        stats.longest_still_s = max(stats.longest_still_s, t - self._still_since)
        if not rules.today:
            return
        stuck_x, stuck_y = self._stuck_at.tolist()
        if _farther(bx - stuck_x, by - stuck_y, rules.stall_radius):
            self._stuck_at, self._stuck_since = np.array([bx, by]), t
        stuck = t - self._stuck_since
        stats.longest_stuck_s = max(stats.longest_stuck_s, stuck)
        if stuck > rules.stall_s:
            self._announce("DROP_BALL", -1, self._inside(ball[:2]))
            return
        self._check_foul(ball)

    def _note_untaken(self) -> None:
        """The set piece since START ends before its ball was played: counted as not taken."""
        if self._piece_started is not None:
            piece, team, _ = self._piece_started
            self.stats.taken.append((piece, team, float("inf")))
            self._piece_started = None

    # ------------------------------------------------------------ fouls (today's rules)
    def _check_foul(self, ball: list[float]) -> None:
        """Whistle a charge into a robot holding the ball: a free kick for the fouled team
        where the ball is, or a penalty if the ball is in the fouling team's penalty area."""
        rules, sim = self.rules, self.sim
        tr = sim.truth()
        p, v = tr.robot_poses[:, :2], tr.robot_twists_fcs[:, :2]
        r, br = self._radii, sim.ball_radius
        gap = np.hypot(p[:, 0] - ball[0], p[:, 1] - ball[1]) - r - br
        for j in np.flatnonzero(gap < rules.hold_distance).tolist():
            team_j = int(sim.team_of[j])
            for i in np.flatnonzero(sim.team_of != team_j).tolist():
                rel = p[j] - p[i]
                dist = float(np.hypot(*rel))
                if dist > r[i] + r[j] + 0.03 or dist < 1e-6 or gap[i] < gap[j]:
                    continue  # not touching, or the charger is the one at the ball
                if float(v[i] @ rel) / dist < rules.charge_speed:
                    continue
                self.stats.fouls.append((sim.t, i, j))
                self._foul(1 - team_j, team_j, ball[:2])
                return

    def _foul(self, fouling: int, fouled: int, at: np.ndarray) -> None:
        """A foul by team ``fouling`` with the ball at ``at`` (m, FCS)."""
        self._note_untaken()
        self._taken_by_deadline = np.inf
        c = self.field.config
        side = -1.0 if fouling == 0 else 1.0  # the x side of the fouling team's goal
        hx = self.field.half_length
        in_area = side * at[0] > hx - c.penalty_area.depth and abs(at[1]) < (
            c.penalty_area.width / 2
        )
        if in_area:
            mark = np.array([side * (hx - c.penalty_mark_distance), 0.0])
            self._announce("PENALTY", fouled, mark)
        else:
            self._announce("FREEKICK", fouled, self._inside(at))

    def _end_half(self) -> None:
        self._pending = None
        if self.phase == "first_half":
            self._call("HALF_TIME")
            self.phase, self.half_start = "second_half", self.sim.t
            self._call("SECOND_HALF")
            self.kick_off(1)
        else:
            self._call("STOP")
            self._call("END_GAME")
            self.phase = "ended"

    def _inside(self, xy: np.ndarray, margin: float = 0.5) -> np.ndarray:
        hx, hy = self.field.half_length - margin, self.field.half_width - margin
        return np.array([np.clip(xy[0], -hx, hx), np.clip(xy[1], -hy, hy)])

    def _check_goal_or_out(self, ball: list[float]) -> bool:
        """Call a goal or the ball out if the ball ``[x, y, z]`` (m, FCS) is past a line."""
        f, r = self.field, self.sim.ball_radius
        hx, hy = f.half_length, f.half_width
        x, y, z = ball
        if abs(x) <= hx + r and abs(y) <= hy + r:
            return False  # in the field: the usual case
        last = self.sim.last_touch
        last_team = int(self.sim.team_of[last]) if last >= 0 else -1
        if abs(x) > hx + r:
            end_team = 1 if x > 0 else 0  # the team defending this end
            in_mouth = abs(y) < f.config.goal.inner_width / 2 and z < f.config.goal.height
            if in_mouth:
                scorer = 1 - end_team
                self.stats.goals[scorer] += 1
                self._call("GOAL", scorer)
                self.kick_off(end_team)
            elif last_team == end_team:
                self._announce(
                    "CORNER",
                    1 - end_team,
                    np.array([np.sign(x) * (hx - 0.1), np.sign(y) * (hy - 0.1)]),
                )
            else:
                ga = f.config.goal_area
                self._announce(
                    "GOALKICK",
                    end_team,
                    np.array([np.sign(x) * (hx - ga.depth), np.sign(y) * ga.width / 2]),
                )
            return True
        if abs(y) > hy + r:
            team = 1 - last_team if last_team >= 0 else 0
            self._announce(
                "THROWIN",
                team,
                np.array([np.clip(x, -hx + 0.5, hx - 0.5), np.sign(y) * (hy - 0.1)]),
            )
            return True
        return False

    def _enforce_distances(self) -> None:
        """Move robots that stand where the set piece's rules forbid."""
        piece, team, spot = self._pending
        tr = self.sim.truth()
        poses = tr.robot_poses.copy()
        d_min = self.rules.set_piece_distance
        moved = False
        if piece == "PENALTY":
            moved = self._penalty_places(poses, team, spot)
        for i, p in enumerate(poses):
            if piece == "PENALTY":
                break
            own = int(self.sim.team_of[i])
            rel = p[:2] - spot
            dist = float(np.hypot(*rel))
            if piece == "KICKOFF":
                # The nearest legal place: in the own half, and for the defending team outside
                # the centre circle.
                side = -1.0 if own == 0 else 1.0
                q = p[:2].copy()
                if q[0] * side < 0.3:
                    q[0] = side * 0.3
                radius = self.field.config.centre_circle_radius + 0.3
                r = float(np.hypot(*(q - spot)))
                if own != team and r < radius:
                    q = spot + (q - spot) * (radius / max(r, 1e-6))
                if np.hypot(*(q - p[:2])) > 1e-6:
                    p[:2] = q
                    moved = True
            elif piece == "DROP_BALL" and dist < self.rules.dropped_ball_distance:
                direction = np.array([1.0, 0.0]) if dist < 1e-6 else rel / dist
                p[:2] = self._inside(
                    spot + direction * (self.rules.dropped_ball_distance + 0.1), 0.3
                )
                moved = True
            elif piece != "DROP_BALL" and own != team and dist < d_min:
                direction = np.array([1.0, 0.0]) if dist < 1e-6 else rel / dist
                p[:2] = self._inside(spot + direction * (d_min + 0.1), 0.3)
                moved = True
        if moved:
            self.sim.reset_robots(poses, only_moved=True)

    def _penalty_places(self, poses: np.ndarray, team: int, spot: np.ndarray) -> bool:
        """Penalty for ``team`` from ``spot``: all but the taker and the defending goalkeeper
        out of the penalty area and ``set_piece_distance`` from the mark (towards the centre
        line), the goalkeeper onto its goal line if it is further out. Moves ``poses``."""
        c, hx = self.field.config, self.field.half_length
        side = float(np.sign(spot[0]))  # the end of the defended goal
        xy = poses[:, :2]
        taking = np.flatnonzero(self.sim.team_of == team)
        defending = np.flatnonzero(self.sim.team_of != team)
        taker = int(taking[np.argmin(np.hypot(*(xy[taking] - spot).T))])
        keeper = int(defending[np.argmin(np.hypot(xy[defending, 0] - side * hx, xy[defending, 1]))])
        line_x = side * (hx - c.penalty_area.depth - 0.3)  # just outside the area
        d_min = self.rules.set_piece_distance
        moved = False
        for i, p in enumerate(poses):
            if i == taker:
                continue
            if i == keeper:
                if side * p[0] < hx - 0.6:
                    p[:2] = (side * (hx - 0.35), float(np.clip(p[1], -0.8, 0.8)))
                    moved = True
                continue
            q = p[:2].copy()
            if side * q[0] > side * line_x:
                q[0] = line_x
            if np.hypot(*(q - spot)) < d_min + 0.1:
                q[0] = spot[0] - side * (d_min + 0.1)
            q = self._inside(q, 0.3)
            if np.hypot(*(q - p[:2])) > 1e-6:
                p[:2] = q
                moved = True
        return moved


def _farther(dx: float, dy: float, r: float) -> bool:
    """``np.hypot(dx, dy) > r`` (m), the same answer, decided without the hypot when the
    larger leg alone says it: the hypot is at least the larger leg and at most sqrt(2) times
    it."""
    m = max(abs(dx), abs(dy))
    if m > r:
        return True
    if m * 1.4143 < r:
        return False
    return bool(np.hypot(dx, dy) > r)
