"""Where a trained skill plays: the region of its training starts, and the hand-over between
the skill and the robot's own behaviours.

A policy trained from a few kinds of start (``Shoot-v0``'s ``"spot"`` and ``"mouth"``: the
ball at rest just in front of the robot, 2-5 m from the goal) knows nothing of the rest of
the game. :class:`SkillGate` states that region on the robot's observation
(``envs.observation``, so on its belief), and :class:`Handover` switches with a hysteresis,
as the Role Engine does, so that the robot does not bounce between the two at the edge:

- **enter** when all hold: play runs; the station made the robot the attacker
  (``attacker_only``); the ball is seen (confidence at least ``confidence_min``), at most
  ``reach_m`` from the robot's centre, slower than ``ball_speed_max``; the robot slower than
  ``robot_speed_max`` and turning slower than ``turn_rate_max`` (a training start stands
  still); the ball is
  ``goal_min_m`` to ``goal_max_m`` from the centre of the goal attacked; the direction from
  the robot to the ball is within ``line_deg`` of the direction from the ball to the goal's
  centre (the robot stands behind the ball) and within ``kicker_deg`` of a kicker's axis;
- **leave** when any holds: play stops; the robot is no longer the attacker; the ball is
  farther than ``leave_reach_m`` from the robot (kicked, lost) or farther than
  ``leave_goal_m`` from the goal's centre; the skill has played ``horizon_s``, its training
  episodes' length.

While the skill plays it sees the clock it was trained with: the observation's ``time_left``
counts down from 1 at the hand-over to 0 after ``horizon_s`` (:meth:`Handover.skill_obs`),
not over the match's length, which its training never showed it.

The defaults are where the shipped shooting skill (``envs.trained``) was measured to cost the
team least against its scripted striker from the same starts (``docs/envs.md``): the
``"spot"`` starts (the robot still, 0.45 m behind a still ball on the line to the goal's
centre, kicker 0 up to 30 deg off it, the ball 2-4 m from the goal line), and those
``"mouth"`` starts (the ball 0.38 m out along a kicker, 2-5 m from the goal line) whose ball
lies within ``line_deg`` = 15 deg of that line. Its training region, all ``"mouth"`` starts (up
to 45 deg off), is ``SkillGate(line_deg=45)``; there the skill kicks at once where the
scripted striker first lines the ball up, and scores less. A robot on the move is outside the
region: handed over from the scripted approach while moving, a skill trained from still starts
lost most of the balls it was given.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from omnisoccer.envs.observation import feature_names

_NAMES = feature_names(0)
_I = {name: i for i, name in enumerate(_NAMES)}
_ATTACKER = _I["role_attacker"]
_TIME_LEFT = _I["time_left"]


def _off(a: float, b: float) -> float:
    """The angle between directions ``a`` and ``b`` (rad), in [0, pi]."""
    return abs(math.remainder(a - b, math.tau))


@dataclass(frozen=True)
class SkillGate:
    """The region a skill plays in (see the module docs; metres, degrees, m/s)."""

    reach_m: float = 0.6
    leave_reach_m: float = 1.0
    goal_min_m: float = 1.8
    goal_max_m: float = 5.5
    leave_goal_m: float = 6.0
    line_deg: float = 15.0
    kicker_deg: float = 45.0
    ball_speed_max: float = 1.0
    robot_speed_max: float = 0.3
    turn_rate_max: float = 1.0
    confidence_min: float = 0.3
    attacker_only: bool = True
    horizon_s: float = 3.0

    def __post_init__(self) -> None:
        if not (0.0 < self.reach_m <= self.leave_reach_m):
            raise ValueError(
                f"skill gate: need 0 < reach_m ({self.reach_m}) <= leave_reach_m "
                f"({self.leave_reach_m})"
            )
        if not (0.0 <= self.goal_min_m < self.goal_max_m <= self.leave_goal_m):
            raise ValueError(
                f"skill gate: need 0 <= goal_min_m ({self.goal_min_m}) < goal_max_m "
                f"({self.goal_max_m}) <= leave_goal_m ({self.leave_goal_m})"
            )
        for name in (
            "line_deg",
            "kicker_deg",
            "ball_speed_max",
            "robot_speed_max",
            "turn_rate_max",
            "confidence_min",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"skill gate: {name} = {getattr(self, name)} must be >= 0")
        if not self.horizon_s > 0.0:
            raise ValueError(f"skill gate: horizon_s = {self.horizon_s} must be > 0")

    def as_dict(self) -> dict[str, float]:
        """Its fields as floats (a policy file's ``gate_*`` entries)."""
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, values: dict[str, float]) -> SkillGate:
        """The gate of :meth:`as_dict`'s entries.

        Raises:
            ValueError: an entry that is not a field (named), or values out of range.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"skill gate: unknown entries {unknown}; fields are {sorted(known)}")
        out = {k: float(v) for k, v in values.items()}
        if "attacker_only" in out:
            out["attacker_only"] = bool(out["attacker_only"])
        return cls(**out)

    def _geometry(self, obs: np.ndarray) -> tuple[float, float, float, float]:
        """(ball distance from the robot, ball distance from the goal's centre (m), robot->ball
        direction, ball->goal direction (rad, robot frame)) of observation ``obs``."""
        bx, by = float(obs[_I["ball_x"]]), float(obs[_I["ball_y"]])
        gx, gy = float(obs[_I["goal_x"]]), float(obs[_I["goal_y"]])
        to_goal = math.hypot(gx - bx, gy - by)
        return math.hypot(bx, by), to_goal, math.atan2(by, bx), math.atan2(gy - by, gx - bx)

    def enters(self, obs: np.ndarray, kicker_axes_rad: Sequence[float]) -> bool:
        """Whether observation ``obs`` lies inside the region (the entering test)."""
        if obs[_I["running"]] < 0.5 or obs[_I["ball_confidence"]] < self.confidence_min:
            return False
        if self.attacker_only and obs[_ATTACKER] < 0.5:
            return False
        if math.hypot(obs[_I["ball_vx"]], obs[_I["ball_vy"]]) > self.ball_speed_max:
            return False
        if math.hypot(obs[_I["vx"]], obs[_I["vy"]]) > self.robot_speed_max:
            return False
        if abs(obs[_I["omega"]]) > self.turn_rate_max:
            return False
        reach, to_goal, ball_dir, goal_dir = self._geometry(obs)
        if reach > self.reach_m or not (self.goal_min_m <= to_goal <= self.goal_max_m):
            return False
        if _off(ball_dir, goal_dir) > math.radians(self.line_deg):
            return False
        nearest = min(_off(ball_dir, axis) for axis in kicker_axes_rad)
        return nearest <= math.radians(self.kicker_deg)

    def stays(self, obs: np.ndarray) -> bool:
        """Whether a skill that plays goes on playing at ``obs`` (the leaving test)."""
        if obs[_I["running"]] < 0.5 or (self.attacker_only and obs[_ATTACKER] < 0.5):
            return False
        reach, to_goal, _, _ = self._geometry(obs)
        return reach <= self.leave_reach_m and to_goal <= self.leave_goal_m


class Handover:
    """Which of skill and behaviours plays one robot, cycle by cycle (module docs).

    Args:
        gate: the skill's region.
        kicker_axes_deg: the robot's kicker axes (deg, robot frame).
    """

    def __init__(self, gate: SkillGate, kicker_axes_deg: Sequence[float]) -> None:
        self.gate = gate
        self.axes = [math.radians(a) for a in kicker_axes_deg]
        self.active = False
        self.since = 0.0  # when the skill took over (s)
        self.handovers = 0  # times the skill took over
        self.cycles = 0  # planning cycles the skill played

    def update(self, obs: np.ndarray, t: float) -> bool:
        """Whether the skill plays this cycle, given the robot's observation ``obs`` at ``t``
        (s)."""
        if self.active:
            self.active = self.gate.stays(obs) and t - self.since <= self.gate.horizon_s
        elif self.gate.enters(obs, self.axes):
            self.active, self.since = True, t
            self.handovers += 1
        self.cycles += self.active
        return self.active

    def skill_obs(self, obs: np.ndarray, t: float) -> np.ndarray:
        """``obs`` as the skill sees it at ``t`` (s): ``time_left`` on its own clock."""
        out = obs.copy()
        out[_TIME_LEFT] = min(max(1.0 - (t - self.since) / self.gate.horizon_s, 0.0), 1.0)
        return out
