"""One robot's observation vector, from its own belief or from the simulator's truth.

Both sources fill the same layout (:func:`feature_names`), in the robot's **attack frame**
for its own position (its team attacks +x there) and in its **robot frame** for everything
else (+x along kicker 0, +y to its left), SI units:

| index | name | belief source | unit |
|---|---|---|---|
| 0, 1 | ``x``, ``y`` | pose estimate (attack frame) | m |
| 2, 3 | ``cos_theta``, ``sin_theta`` | heading estimate (attack frame) | 1 |
| 4, 5, 6 | ``vx``, ``vy``, ``omega`` | own velocity (free-wheel encoders) | m/s, rad/s |
| 7, 8 | ``ball_x``, ``ball_y`` | world model's ball | m |
| 9, 10 | ``ball_vx``, ``ball_vy`` | world model's ball velocity | m/s |
| 11 | ``ball_confidence`` | world model (truth: 1) | [0, 1] |
| 12, 13 | ``goal_x``, ``goal_y`` | centre of the goal attacked, from the pose estimate | m |
| 14, 15 | ``own_goal_x``, ``own_goal_y`` | centre of the own goal | m |
| 16, 17, 18 | ``opponent_x``, ``_y``, ``_confidence`` | nearest opponent (0 0 0: none) | m, 1 |
| 19, 20, 21 | ``mate_x``, ``_y``, ``_confidence`` | nearest teammate (0 0 0: none) | m, 1 |
| 22 | ``localization_confidence`` | localization (truth: 1) | [0, 1] |
| 23 | ``running`` | the referee's START: play runs | 0 / 1 |
| 24 | ``time_left`` | share of the episode left | [0, 1] |
| 25 .. 28 | ``play_<state>`` | the station's play state, one-hot | 0 / 1 |
| 29 .. 32 | ``role_<role>`` | the station's role for the robot, one-hot | 0 / 1 |
| 33 .. 33+k | ``in_mouth_<i>`` | kicker ``i`` holds the ball (sensor) | 0 / 1 |
| 33+k .. 33+2k | ``ready_<i>`` | kicker ``i`` is charged (sensor) | 0 / 1 |

The belief is what the robot itself runs on: its localization estimate, its velocity estimate
and the world model its behaviours read (``LocalWorldModel.current``: the station's fused
model while fresh, its own otherwise). Truth replaces the pose, the velocity, the ball and the
robots with the simulator's; the play state, the role, the kicker sensors and the game are
the same in both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from omnisoccer.agent.agent import RobotAgent
from omnisoccer.net.messages import PLAY_STATES, WorldModel

ROLES = ("goalkeeper", "attacker", "supporter", "defender")
OBS_SOURCES = ("belief", "truth")
SEEN_CONFIDENCE = 0.3  # tracks below this confidence count as not seen (the match's threshold)

_BASE = (
    "x",
    "y",
    "cos_theta",
    "sin_theta",
    "vx",
    "vy",
    "omega",
    "ball_x",
    "ball_y",
    "ball_vx",
    "ball_vy",
    "ball_confidence",
    "goal_x",
    "goal_y",
    "own_goal_x",
    "own_goal_y",
    "opponent_x",
    "opponent_y",
    "opponent_confidence",
    "mate_x",
    "mate_y",
    "mate_confidence",
    "localization_confidence",
    "running",
    "time_left",
)


def feature_names(n_kickers: int) -> tuple[str, ...]:
    """The names of the observation's entries for a robot with ``n_kickers`` kickers."""
    return (
        *_BASE,
        *(f"play_{s}" for s in PLAY_STATES),
        *(f"role_{r}" for r in ROLES),
        *(f"in_mouth_{i}" for i in range(n_kickers)),
        *(f"ready_{i}" for i in range(n_kickers)),
    )


POSITION_BOUND_M = 40.0  # |entry| of a position in the observation never exceeds this (m)
SPEED_BOUND = 20.0  # m/s (and rad/s for omega): the same for velocities


def observation_bounds(n_kickers: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """(low, high) of every entry (see the module table); observations are clipped to them."""
    high = []
    for name in feature_names(n_kickers):
        if name in ("vx", "vy", "omega", "ball_vx", "ball_vy"):
            high.append(SPEED_BOUND)
        elif name.endswith(("_x", "_y")) or name in ("x", "y"):
            high.append(POSITION_BOUND_M)
        else:
            high.append(1.0)
    hi = np.array(high, np.float32)
    lo = np.where([n.startswith(("cos", "sin")) for n in feature_names(n_kickers)], -1.0, 0.0)
    lo = np.where(hi > 1.0, -hi, lo).astype(np.float32)
    return lo, hi


def observation_size(n_kickers: int) -> int:
    """Length of the observation vector for a robot with ``n_kickers`` kickers."""
    return len(feature_names(n_kickers))


def _nearest(
    x: float, y: float, c: float, s: float, pts: list[tuple[float, float, float]]
) -> tuple[float, float, float]:
    """The nearest of ``pts`` ((x, y, confidence), FCS) in the robot frame of pose (x, y) with
    heading cos ``c``, sin ``s``; zeros when there is none."""
    best, out = math.inf, (0.0, 0.0, 0.0)
    for px, py, conf in pts:
        dx, dy = px - x, py - y
        d = dx * dx + dy * dy
        if d < best:
            best, out = d, (c * dx + s * dy, -s * dx + c * dy, conf)
    return out


class Observer:
    """Observations of one robot (see the module table).

    Args:
        agent: the robot's agent (its belief, sensors and the station's orders).
        half_length: the field's half length (m), for the goals.
        attack_direction: +1 if the robot's team attacks +x (FCS), else -1.
        source: ``"belief"`` or ``"truth"``.
        team_of: every robot's team (the truth source's teammates and opponents).
    """

    def __init__(
        self,
        agent: RobotAgent,
        half_length: float,
        attack_direction: int,
        source: str,
        team_of: Sequence[int] = (),
    ) -> None:
        if source not in OBS_SOURCES:
            raise ValueError(f"obs={source!r}: choose from {OBS_SOURCES}")
        self.agent, self.hx, self.d, self.source = agent, half_length, attack_direction, source
        self._team_of = [int(t) for t in team_of]
        self.k = len(agent.config.kickers.angles_deg)
        self.size = observation_size(self.k)
        self.low, self.high = observation_bounds(self.k)

    def observe(self, t: float, time_left: float, truth=None) -> NDArray[np.float32]:
        """The observation at ``t`` (s); ``truth`` (``sim.Truth``) is needed with
        ``source="truth"``; ``time_left`` is the share of the episode left ([0, 1])."""
        a = self.agent
        world: WorldModel = a.local.current(t)
        if self.source == "truth":
            i = a.robot
            x, y, th = truth.robot_poses[i].tolist()
            vx, vy, w = truth.robot_twists_fcs[i].tolist()
            bx, by = truth.ball_pos[:2].tolist()
            bvx, bvy = truth.ball_vel[:2].tolist()
            ball_conf, loc_conf = 1.0, 1.0
            poses = truth.robot_poses.tolist()
            team_of = self._team_of
            mine = [j != i and team_of[j] == a.team for j in range(len(poses))]
            mates = [(p[0], p[1], 1.0) for p, m in zip(poses, mine, strict=True) if m]
            opps = [(p[0], p[1], 1.0) for j, p in enumerate(poses) if team_of[j] != a.team]
        else:
            est = a.localizer.estimate()
            x, y, th = est.pose.tolist()
            vx, vy, w = a.twist.twist_fcs.tolist()
            bx, by = world.ball_pos_fcs.tolist()
            bvx, bvy = world.ball_vel_fcs.tolist()
            ball_conf, loc_conf = float(world.ball_confidence), float(est.confidence)
            tm, op = world.teammates, world.opponents
            mates = [
                (p[0], p[1], cf)
                for r, p, cf in zip(
                    tm.robot, tm.pose_fcs.tolist(), tm.confidence.tolist(), strict=True
                )
                if r != a.robot and cf > SEEN_CONFIDENCE
            ]
            opps = [
                (p[0], p[1], cf)
                for p, cf in zip(op.pos_fcs.tolist(), op.confidence.tolist(), strict=True)
                if cf > SEEN_CONFIDENCE
            ]
        c, s = math.cos(th), math.sin(th)
        d, hx = self.d, self.hx

        def rcs(px: float, py: float) -> tuple[float, float]:
            dx, dy = px - x, py - y
            return c * dx + s * dy, -s * dx + c * dy

        def rvec(ux: float, uy: float) -> tuple[float, float]:
            return c * ux + s * uy, -s * ux + c * uy

        out = [
            d * x,
            d * y,
            d * c,
            d * s,
            *rvec(vx, vy),
            w,
            *rcs(bx, by),
            *rvec(bvx, bvy),
            ball_conf,
            *rcs(d * hx, 0.0),
            *rcs(-d * hx, 0.0),
            *_nearest(x, y, c, s, opps),
            *_nearest(x, y, c, s, mates),
            loc_conf,
            1.0 if a.game.running else 0.0,
            min(max(time_left, 0.0), 1.0),
            *(1.0 if world.play_state == p else 0.0 for p in PLAY_STATES),
            *(1.0 if a.assignment.role == r else 0.0 for r in ROLES),
            *(1.0 if a.ball_in_mouth == k else 0.0 for k in range(self.k)),
            *(1.0 if k < len(a.kicker_ready) and a.kicker_ready[k] else 0.0 for k in range(self.k)),
        ]
        ob = np.array(out, dtype=np.float32)
        return ob.clip(self.low, self.high, out=ob)  # np.clip's values, without its wrapper
