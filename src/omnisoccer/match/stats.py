"""Match statistics, gathered from ground truth beside the robots' beliefs.

Rotations: every robot's heading change summed with a 5 degree dead band (a turn counts once it
has moved 5 degrees from where the last counted turn left it), one rotation per 2 pi. The dead
band keeps the control jitter of a few milliradians per tick from adding up to whole turns.
Possession: per tick, the team of the robot nearest the ball if it is within 0.5 m.
Shots: kicks that hit the ball and send it towards the opponent goal's mouth (+-0.5 m).
Localization error: each robot's estimate against truth at every camera frame; frames within
``PLACEMENT_GRACE_S`` of the referee carrying the robot (a kidnapping as far as its odometry
knows) are counted apart, in ``localization_rmse_all_m`` only. ``localization_median_m`` is
the median over robots of each robot's median error.
Role changes: per robot, how often the station's assignment gives it another role than the
cycle before, per minute, averaged over the robots.
Ball error: at every station cycle where a team's fused model holds the ball (confidence > 0.3),
the fused ball against truth, and on the same cycle each of that team's robots' own ball filter
(its own sightings only, predicted to the same time) against truth. ``fused`` pools both teams,
``best_single`` is the best robot's median; ``per_team`` compares each station with the best
robot of its own team (a station fuses only its team's robots) and gives the ratio, over all
the station's cycles (``ratio``) and over only the cycles that robot had a ball of its own
(``ratio_paired``: both estimators on the same cycles).
Opponent error: each fused opponent, and each opponent a robot sees itself, against the nearest
true opponent. Opponents right: the share of station cycles whose fused model (confidence > 0.3)
holds as many opponents as there are; ``..._when_seen`` only over the cycles in which at least
two robots of the team saw every opponent in their last camera frame, each
opponent as a sighting of its own (``runner.sees_each``: two robots in contact seen as one blob
are not both seen).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

POSSESSION_RADIUS_M = 0.5
ROTATION_DEADBAND_RAD = math.radians(5.0)
PLACEMENT_GRACE_S = 2.0
# Squared distances within this relative margin may be in either order as distances (their
# rounding errors are a few 1e-16); beyond it they are not.
_ROUNDING_MARGIN = 1e-9
# A squared distance (m^2) above this is a distance of at least POSSESSION_RADIUS_M.
_POSSESSION_SQ_CLEAR = POSSESSION_RADIUS_M**2 * (1.0 + _ROUNDING_MARGIN)


@dataclass
class MatchStats:
    """Accumulators; :meth:`summary` turns them into the figures a user reads."""

    n_robots: int
    team_of: NDArray[np.int64]
    presets: list[str]
    rotation_rad: NDArray[np.float64] = field(init=False)
    possession_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    shots: NDArray[np.int64] = field(default_factory=lambda: np.zeros(2, np.int64))
    kicks: NDArray[np.int64] = field(default_factory=lambda: np.zeros(2, np.int64))
    loc_err: list[list[float]] = field(init=False)
    loc_err_placed: list[float] = field(default_factory=list)
    ball_fused_err: list[list[float]] = field(default_factory=lambda: [[], []])  # per team
    ball_single_err: list[list[float]] = field(init=False)
    ball_fused_paired_err: list[list[float]] = field(init=False)  # per robot: its cycles
    opponents_right: list[bool] = field(default_factory=list)
    opponents_right_seen: list[bool] = field(default_factory=list)  # several robots see all
    opp_fused_err: list[float] = field(default_factory=list)
    opp_single_err: list[list[float]] = field(init=False)
    role_changes: NDArray[np.int64] = field(init=False)
    seconds: float = 0.0
    _roles: dict[int, str] = field(default_factory=dict)  # each robot's last assigned role
    _anchor: list[float] | None = None  # headings (rad) where each robot's last turn ended

    def __post_init__(self) -> None:
        self.rotation_rad = np.zeros(self.n_robots)
        self.loc_err = [[] for _ in range(self.n_robots)]
        self.ball_single_err = [[] for _ in range(self.n_robots)]
        self.ball_fused_paired_err = [[] for _ in range(self.n_robots)]
        self.opp_single_err = [[] for _ in range(self.n_robots)]
        self.role_changes = np.zeros(self.n_robots, np.int64)

    def on_roles(self, robots: tuple[int, ...], roles: tuple[str, ...]) -> None:
        """One station cycle's assignment: count each robot's change of role."""
        last = self._roles
        for i, role in zip(robots, roles, strict=True):
            if last.get(i, role) != role:
                self.role_changes[i] += 1
            last[i] = role

    def on_tick(
        self, t: float, dt: float, poses: NDArray[np.float64], ball: NDArray[np.float64]
    ) -> None:
        """Per control tick: rotation and possession, from the robots' true poses (N, 3)
        (m, rad, FCS, headings wrapped to (-pi, pi]) and the ball's centre (>= 2,) (m)."""
        bx, by = ball[:2].tolist()
        xs, ys, headings = poses.T.tolist()
        self.on_tick_floats(dt, xs, ys, headings, bx, by)

    def on_tick_floats(
        self,
        dt: float,
        xs: list[float],
        ys: list[float],
        headings: list[float],
        bx: float,
        by: float,
    ) -> None:
        """:meth:`on_tick` on plain floats: every robot's true ``x``, ``y`` (m) and heading
        (rad, wrapped to (-pi, pi]), the ball's ``bx``, ``by`` (m), FCS (the simulator's
        ``Simulator.planar_floats``)."""
        self.seconds += dt
        if self._anchor is None:
            self._anchor = list(headings)
        # Eight robots: plain floats (the same wrap as wrap_pi) beat a dozen array operations.
        anchor, rotation = self._anchor, self.rotation_rad
        for i, h in enumerate(headings):
            d = math.pi - (math.pi - (h - anchor[i])) % (2 * math.pi)
            if abs(d) >= ROTATION_DEADBAND_RAD:
                rotation[i] += abs(d)
                anchor[i] = h
        # Possession: the nearest robot by NumPy's hypot (an array's elements are the same
        # floats one by one), taken only for the robots whose squared distance is within
        # rounding of the least (no other can be nearest), and none when even the least is
        # clearly beyond the radius.
        sq = [(x - bx) * (x - bx) + (y - by) * (y - by) for x, y in zip(xs, ys, strict=True)]
        least = min(sq)
        if least > _POSSESSION_SQ_CLEAR:
            return
        cut = least * (1.0 + _ROUNDING_MARGIN)
        nearest, dist = -1, math.inf
        for i, d2 in enumerate(sq):
            if d2 <= cut:
                d = float(np.hypot(xs[i] - bx, ys[i] - by))
                if d < dist:  # the first of equals, as argmin
                    nearest, dist = i, d
        if dist < POSSESSION_RADIUS_M:
            self.possession_s[self.team_of[nearest]] += dt

    def on_kick(
        self,
        robot: int,
        ball_pos: NDArray[np.float64],
        ball_vel: NDArray[np.float64],
        goal_x: float,
        goal_half_width: float,
    ) -> None:
        """A kick that hit the ball: is it a shot at the goal at ``goal_x``?"""
        team = int(self.team_of[robot])
        self.kicks[team] += 1
        vx = ball_vel[0]
        if abs(vx) < 1e-6 or np.sign(vx) != np.sign(goal_x - ball_pos[0]):
            return
        y_at_goal = ball_pos[1] + ball_vel[1] * (goal_x - ball_pos[0]) / vx
        if abs(y_at_goal) < goal_half_width + 0.5:
            self.shots[team] += 1

    def summary(self, score: tuple[int, int]) -> dict:
        """The figures as one JSON-able dict."""
        minutes = max(self.seconds / 60.0, 1e-9)
        rpm = self.rotation_rad / (2 * np.pi) / minutes
        loc = np.concatenate([np.asarray(e) for e in self.loc_err if e] or [np.zeros(1)])
        loc_all = np.concatenate([loc, np.asarray(self.loc_err_placed)])
        singles = [_median(e) for e in self.ball_single_err]
        opp_singles = [_median(e) for e in self.opp_single_err]
        total_pos = max(self.possession_s.sum(), 1e-9)
        per_team = {
            name: float(rpm[self.team_of == t].mean()) for t, name in enumerate(("home", "away"))
        }
        return {
            "minutes": round(self.seconds / 60.0, 3),
            "score": {"home": score[0], "away": score[1]},
            "possession": {
                "home": round(self.possession_s[0] / total_pos, 3),
                "away": round(self.possession_s[1] / total_pos, 3),
            },
            "shots": {"home": int(self.shots[0]), "away": int(self.shots[1])},
            "kicks": {"home": int(self.kicks[0]), "away": int(self.kicks[1])},
            "rotations_per_minute": {k: round(v, 3) for k, v in per_team.items()},
            "rotations_per_minute_per_robot": [round(float(r), 3) for r in rpm],
            "presets": self.presets,
            "localization_rmse_m": round(float(np.sqrt(np.mean(loc**2))), 4),
            "localization_max_m": round(float(loc.max()), 3),
            "localization_rmse_all_m": round(float(np.sqrt(np.mean(loc_all**2))), 4),
            "localization_median_m": _median(
                [float(np.median(e)) for e in self.loc_err if e], least=1
            ),
            "role_changes_per_robot_per_minute": round(
                float(self.role_changes.mean()) / minutes, 3
            ),
            "ball_error_m": {
                "fused": _median(self.ball_fused_err[0] + self.ball_fused_err[1], 1),
                "best_single": _min(singles),
                "per_team": [self._ball_team(t, singles) for t in (0, 1)],
            },
            "ball_error_single_m": singles,
            "opponent_error_m": {
                "fused": _median(self.opp_fused_err, 1),
                "best_single": _min(opp_singles),
            },
            "opponents_right_fraction": _mean(self.opponents_right),
            "opponents_right_fraction_when_seen": _mean(self.opponents_right_seen),
        }

    def _ball_team(self, team: int, singles: list[float | None]) -> dict:
        """One team's fused ball error against its own best robot: ``ratio`` over every cycle
        the station holds the ball, ``ratio_paired`` over only the cycles on which that robot
        had a ball of its own (the same cycles for both: the fair comparison of two
        estimators; the station also holds the ball on harder cycles where robots have none)."""
        fused = _median(self.ball_fused_err[team], 1)
        mine = [i for i, t in enumerate(self.team_of) if t == team and singles[i] is not None]
        best_i = min(mine, key=lambda i: singles[i]) if mine else None
        best = None if best_i is None else singles[best_i]
        paired = None if best_i is None else _median(self.ball_fused_paired_err[best_i], 1)
        return {
            "fused": fused,
            "best_single": best,
            "ratio": round(fused / best, 3) if fused is not None and best else None,
            "fused_paired": paired,
            "ratio_paired": round(paired / best, 3) if paired is not None and best else None,
        }


def _median(values: list[float], least: int = 10) -> float | None:
    """Median (rounded) of ``values``, or None with fewer than ``least`` of them."""
    return round(float(np.median(values)), 4) if len(values) >= least else None


def _min(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return min(vals) if vals else None


def _mean(values: list[bool]) -> float | None:
    return round(float(np.mean(values)), 3) if values else None
