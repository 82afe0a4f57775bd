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

Teams: 0 (home) attacks +x and defends the -x goal; 1 (away) the reverse. Sides are not
swapped at half time (the global field frame stays fixed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from omnisoccer.net.messages import GameState
from omnisoccer.sim.simulator import Simulator

SET_PIECES = ("KICKOFF", "FREEKICK", "GOALKICK", "THROWIN", "CORNER", "PENALTY", "DROP_BALL")


@dataclass(frozen=True)
class RefereeRules:
    """Timings (s) and distances (m) the referee applies."""

    half_seconds: float = 600.0
    prepare_s: float = 3.0
    kickoff_prepare_s: float = 6.0
    set_piece_seconds: float = 7.0
    set_piece_distance: float = 1.5
    stall_s: float = 10.0
    stall_speed: float = 0.1  # m/s: slower than this counts as stalled
    taken_distance: float = 0.3  # m the ball must move for a set piece to count as taken


@dataclass(frozen=True)
class RefereeCall:
    """One command as the RefBox would send it: at ``t`` (s), for ``team`` (-1: both)."""

    t: float
    command: str
    team: int = -1


@dataclass
class MatchStats:
    """What the referee counted: goals per team, calls by kind."""

    goals: list[int] = field(default_factory=lambda: [0, 0])
    calls: dict[str, int] = field(default_factory=dict)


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

    # ------------------------------------------------------------ state out
    def game_state(self) -> GameState:
        """The referee's view as the message the team brains read."""
        t = self.sim.t
        remaining = max(0.0, self.rules.half_seconds - (t - self.half_start))
        return GameState(
            t=t,
            command=self.command,
            target_team=self.target_team,
            phase=self.phase,
            score_home=self.stats.goals[0],
            score_away=self.stats.goals[1],
            time_remaining=remaining if self.phase in ("first_half", "second_half") else 0.0,
            command_t=self.command_t,
            ball_pos_fcs=self._spot,
        )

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
                self._pending = None
                self._call("START")
            return
        ball, ball_vel = self.sim.ball_truth()
        if self._check_goal_or_out(ball):
            return
        # A set piece not taken in time becomes a dropped ball.
        if np.isfinite(self._taken_by_deadline):
            moved = np.hypot(*(ball[:2] - self._spot)) > self.rules.taken_distance
            if moved:
                self._taken_by_deadline = np.inf
            elif t > self._taken_by_deadline:
                self._taken_by_deadline = np.inf
                self._announce("DROP_BALL", -1, self._inside(ball[:2]))
                return
        if np.hypot(*ball_vel[:2]) > self.rules.stall_speed:
            self._still_since = t
        elif t - self._still_since > self.rules.stall_s:
            self._announce("DROP_BALL", -1, self._inside(ball[:2]))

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

    def _check_goal_or_out(self, ball: np.ndarray) -> bool:
        f, r = self.field, self.sim.ball_radius
        hx, hy = f.half_length, f.half_width
        x, y, z = ball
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
        for i, p in enumerate(poses):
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
            elif (piece == "DROP_BALL" or own != team) and dist < d_min:
                direction = np.array([1.0, 0.0]) if dist < 1e-6 else rel / dist
                p[:2] = self._inside(spot + direction * (d_min + 0.1), 0.3)
                moved = True
        if moved:
            self.sim.reset_robots(poses, only_moved=True)
