"""A robot's own world model, used when the ground station's fused model is stale.

Each robot tracks the ball from its own camera (source ``"own"``) and, while it does not see
the ball, from the fused ball the station last sent (source ``"team"``); the tracker re-starts
whenever that source changes (CAMBADA). Opponents are tracked from its own obstacle sightings,
minus the teammates the last fused model placed (teammates are never counted as opponents).

:meth:`LocalWorldModel.current` picks the model to act on:

* fused model fresh (age <= ``stale_after_s``): the fused model, except that the robot's own
  ball replaces the fused one when it saw the ball within ``own_ball_range_m`` (Falcons: 5 m)
  in the last ``own_ball_fresh_s`` seconds;
* otherwise: the local model (own ball, own pose, stale teammates with decayed confidence,
  own opponent tracks), with ``source="local"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from omnisoccer.net.messages import (
    COL_SIGMA,
    COL_X,
    Observation,
    Teammates,
    WorldModel,
)
from omnisoccer.worldmodel.frames import FrameBatch, best_balls
from omnisoccer.worldmodel.fusion import FusionParams, KnownRobots, StationFusion, ball_owner
from omnisoccer.worldmodel.kalman import BALL_PARAMS, BallTracker


@dataclass(frozen=True)
class LocalParams:
    """Local world model parameters (s, m).

    Attributes:
        stale_after_s: a fused model older than this is stale (s).
        own_ball_range_m: own ball sightings this close are preferred to the fused ball (m).
        own_ball_fresh_s: own ball seen at most this long ago counts as seen (s).
        extrapolate_min_speed_mps: an own ball slower than this (m/s) is acted on where it was
            last measured, a faster one moved on by its low-passed velocity.
        fusion: rules for the robot's own sightings (the station's, with the robot's ball
            filter ``BALL_PARAMS``, which weighs each sighting with the isotropic sigma it
            carries: its camera's errors from the robot's sensor model and its own pose
            error, ``COL_SIGMA``).
    """

    stale_after_s: float = 0.5
    own_ball_range_m: float = 5.0
    own_ball_fresh_s: float = 0.2
    extrapolate_min_speed_mps: float = 0.3
    fusion: FusionParams = field(default_factory=lambda: FusionParams(ball=BALL_PARAMS))


#: Position variance (m^2) of a teammate placed from the fused model.
_MATE_VAR = 0.01


class LocalWorldModel:
    """One robot's fallback world model.

    Args:
        robot: the robot's id.
        team: its team (0 home, 1 away).
        params: parameters.
    """

    def __init__(self, robot: int, team: int, params: LocalParams = LocalParams()) -> None:
        self.robot = robot
        self.team = team
        self.params = params
        # The robot's own sightings go through the same rules as at the station; only this
        # robot reports to it, and the fused teammates are injected as known robots.
        self._own = StationFusion(team, params.fusion, ball=BallTracker(params.fusion.ball))
        self.fused: WorldModel | None = None
        self.last_obs: Observation | None = None
        self._own_ball_t = -math.inf
        self._known_of: WorldModel | None = None  # the fused model self._own.known is from

    def receive(self, world: WorldModel) -> None:
        """Store a fused model from the ground station (newer ones only)."""
        if world.team != self.team:
            raise ValueError(f"LocalWorldModel(team={self.team}): got team {world.team}'s model")
        if self.fused is None or world.t >= self.fused.t:
            self.fused = world

    def observe(self, obs: Observation) -> None:
        """Fold in this robot's own observation of one camera frame."""
        if obs.robot != self.robot:
            raise ValueError(f"LocalWorldModel(robot={self.robot}): got robot {obs.robot}'s data")
        self.last_obs = obs
        f = self._own
        frames = FrameBatch.of([obs])
        f._update_teammates(frames, obs.t, {})
        best = int(best_balls(frames, f.params, in_field=False)[0])
        if best >= 0:
            x, y, d, sigma = obs.balls[best, COL_X : COL_SIGMA + 1].tolist()  # x, y, d, sigma
            f.ball.update(obs.t, (x, y), sigma, "own")
            if d <= self.params.own_ball_range_m:
                self._own_ball_t = obs.t
        elif self.fused is not None and self.fused.ball_confidence > 0.3:
            fb = self.fused
            f.ball.update(
                fb.t,
                (float(fb.ball_pos_fcs[0]), float(fb.ball_pos_fcs[1])),
                max(fb.ball_sigma, 0.02),
                "team",
            )
        if self.fused is not self._known_of:
            self._known_of = self.fused
            f.known = _other_teammates(self.fused, self.robot, f.params.teammate_gate_m)
        f._track_obstacles(frames)
        f.opponents.prune(obs.t)

    def own_ball(self, t: float) -> tuple[float, float] | None:
        """Where this robot's own sightings alone put the ball at ``t`` (s), or None if it has
        not seen it within ``own_ball_fresh_s`` (for scoring the fusion against one robot)."""
        b = self._own.ball
        if not (b.initialised and b.source == "own" and t - self._own_ball_t <= 1.0):
            return None
        return b.position_at(t)

    def is_stale(self, t: float) -> bool:
        """Whether the fused model is missing or older than ``stale_after_s`` at ``t`` (s)."""
        return self.fused is None or t - self.fused.t > self.params.stale_after_s

    def current(self, t: float) -> WorldModel:
        """The model to act on at ``t`` (s): fused if fresh, else local (see module doc)."""
        own_ball = (
            self._own.ball.initialised
            and self._own.ball.source == "own"
            and t - self._own_ball_t <= self.params.own_ball_fresh_s
        )
        if not self.is_stale(t):
            w = self.fused
            assert w is not None
            if own_ball:
                b = self._own.ball
                pos = np.array(b.extrapolate(t, self.params.extrapolate_min_speed_mps))
                owner = ball_owner(
                    pos, w.teammates, w.opponents, self.team, self._own.params.owner_distance_m
                )
                w = w.replace(
                    ball_pos_fcs=pos,
                    ball_vel_fcs=np.array(b.vel_smooth),
                    ball_sigma=b.sigma,
                    ball_confidence=1.0,
                    ball_owner=owner,
                )
            return w
        local = self._own.world(t)
        mates = self._merge_mates(local.teammates, t)
        owner = (
            ball_owner(
                local.ball_pos_fcs,
                mates,
                local.opponents,
                self.team,
                self._own.params.owner_distance_m,
            )
            if local.ball_confidence > 0
            else -1
        )
        play = self.fused.play_state if self.fused is not None else ""
        return local.replace(teammates=mates, ball_owner=owner, play_state=play, source="local")

    def _merge_mates(self, own: Teammates, t: float) -> Teammates:
        """Self from the own pose; the others from the last fused model, confidence decayed."""
        parts = [own.take([i for i, r in enumerate(own.robot) if r == self.robot])]
        if self.fused is not None:
            decay = math.exp(-max(0.0, t - self.fused.t) / self._own.params.teammate_tau_s)
            fused = self.fused.teammates
            others = fused.take([i for i, r in enumerate(fused.robot) if r != self.robot])
            parts.append(others.replace(confidence=others.confidence * decay))
        mates = Teammates.concat(parts)
        return mates.take(sorted(range(len(mates)), key=mates.robot.__getitem__))


def _other_teammates(world: WorldModel | None, robot: int, gate: float) -> KnownRobots:
    """The fused model's teammates but ``robot``, for telling them from opponents in its own
    sightings (the fused pose carries a confidence, not a covariance: ``_MATE_VAR``)."""
    if world is None:
        return KnownRobots.build([])
    var, t = _MATE_VAR + gate**2, world.t
    mates = world.teammates
    flat: list[float] = []  # NumPy converts a flat list faster than nested tuples
    for rid, (x, y, _), (vx, vy, _) in zip(
        mates.robot, mates.pose_fcs.tolist(), mates.vel_fcs.tolist(), strict=True
    ):
        if rid != robot:
            flat += (rid, t, x, y, vx, vy, var)
    return KnownRobots(np.array(flat, float).reshape(-1, 7))
