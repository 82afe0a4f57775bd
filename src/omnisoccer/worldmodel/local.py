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

:meth:`LocalWorldModel.observe` runs a camera frame's numerical steps (the ball row it
contributes, the obstacle rules, the fused teammates moved to the frame's time, the
assignment and track update, the pruning) as one compiled call, ``_observe_frame``, on the
frame's rows as the message holds them and the tracker's buffers in place; its plain NumPy
twin, tested to agree with it, is ``omnisoccer.worldmodel.local_reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from omnisoccer.net.messages import (
    COL_SIGMA,
    COL_X,
    Observation,
    Teammates,
    WorldModel,
)
from omnisoccer.worldmodel.frames import (
    INFO_SCALE,
    _admissible_obstacles,
    _best_balls,
    _field_box,
    frame_row,
)
from omnisoccer.worldmodel.fusion import FusionParams, StationFusion, ball_owner
from omnisoccer.worldmodel.kalman import BALL_PARAMS, BallTracker, TrackerError
from omnisoccer.worldmodel.tracks import _prune, _update_frames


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
        # The scalar arguments of the per-frame kernel (_observe_frame), in its order.
        fp = params.fusion
        self._rules = (
            fp.ball_range_max_m,
            fp.obstacle_range_max_m,
            fp.min_confidence,
            *_field_box(fp),
            float(team),
        )
        self._mate_var = _MATE_VAR + fp.teammate_gate_m**2
        self._timeout = self._own.params.teammate_timeout_s  # (s) its _drop_silent's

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
        row = frame_row(obs)
        f._take_report(obs, row)
        # ``f._drop_silent(obs.t, {})``: this robot is the only teammate ``f`` ever hears
        # of, and no roles come with its reports, so that is its own timeout test alone.
        mine = f.mates.get(self.robot)
        if mine is not None and obs.t - mine.obs.t > self._timeout:
            del f.mates[self.robot]
        # The fused model's teammates but this robot, for telling them from opponents in its
        # own sightings (the fused pose carries a confidence, not a covariance: _MATE_VAR).
        w = self.fused
        if w is None:
            mate_pose = mate_vel = _NO_MATES
            skip, mate_t = -1, 0.0
        else:
            mates = w.teammates
            mate_pose, mate_vel, mate_t = mates.pose_fcs, mates.vel_fcs, float(w.t)
            skip = mates.robot.index(self.robot) if self.robot in mates.robot else -1
        # The ball choice, the obstacle sightings' rules, their assignment and track update
        # and the pruning of the tracks: one compiled call.
        tracker = f.opponents
        tracker.reserve(len(obs.obstacles))
        best, n, next_id, t_now = _observe_frame(
            obs.balls,
            obs.obstacles,
            float(obs.t),
            row[INFO_SCALE],
            mate_pose,
            mate_vel,
            skip,
            mate_t,
            self._mate_var,
            *self._rules,
            tracker.buffers(),
            len(tracker),
            tracker.next_id,
            math.nan if tracker.t is None else tracker.t,
            tracker.rules,
        )
        if n >= 0:
            tracker.set_state(n, next_id, t_now)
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
        if n < 0:
            raise TrackerError("ObstacleTracker.update: non-finite positions or sigma <= 0")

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
                vel = np.array(b.vel_smooth)
                # Fresh and ours: frozen, the model keeps them (checked, not copied).
                pos.setflags(write=False)
                vel.setflags(write=False)
                owner = ball_owner(
                    pos, w.teammates, w.opponents, self.team, self._own.params.owner_distance_m
                )
                w = w.replace(
                    ball_pos_fcs=pos,
                    ball_vel_fcs=vel,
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


#: No teammates (positions and velocities (0, 3)), frozen like a message's arrays.
_NO_MATES = np.zeros((0, 3))
_NO_MATES.setflags(write=False)


@njit(cache=True)
def _observe_frame(
    balls,
    obstacles,
    t,
    scale,
    mate_pose,
    mate_vel,
    skip,
    mate_t,
    mate_var,
    ball_range_max,
    obstacle_range_max,
    min_conf,
    hx,
    hy,
    team,
    bufs,
    n,
    next_id,
    t_now,
    rules,
):  # pragma: no cover - compiled
    """One frame of a robot's own sightings (``balls`` (kb, 8), ``obstacles`` (ko, 10), taken
    at ``t`` (s), its pose confidence scale ``scale``): the ball row it contributes
    (``frames._best_balls``, not limited to the field), its admissible obstacle sightings
    (``frames._admissible_obstacles``) assigned jointly to the fused teammates (rows of
    ``mate_pose`` / ``mate_vel`` (q, 3) but ``skip``, reported at ``mate_t`` (s), moved by
    their velocity over ``t - mate_t`` clipped to +-0.3 s, variance ``mate_var`` (m^2)) and
    to the tracks (``bufs``, ``n``, ``next_id``, ``t_now``, ``rules``:
    ``ObstacleTracker.buffers``, its state and ``.rules``; ``tracks._update_frames``, in
    place), then the tracks pruned at ``t`` (``tracks._prune``). Returns ``(ball row or -1,
    track count, next id, tracker time)``; a count of -1 for non-finite obstacles (then the
    tracks are as they were)."""
    bfirst = np.empty(2, np.int64)
    bfirst[0], bfirst[1] = 0, balls.shape[0]
    best = _best_balls(balls, bfirst, ball_range_max, min_conf, hx, hy, False)[0]
    ofirst = np.empty(2, np.int64)
    ofirst[0], ofirst[1] = 0, obstacles.shape[0]
    info = np.empty((1, INFO_SCALE + 1))
    info[0, INFO_SCALE] = scale
    z, sigma, mk, first = _admissible_obstacles(
        obstacles, ofirst, info, obstacle_range_max, min_conf, hx, hy, team
    )
    nm = mate_pose.shape[0]
    nq = nm - 1 if 0 <= skip < nm else nm
    kp = np.empty((nq, 2))
    kv = np.empty(nq)
    r = 0
    for i in range(nm):
        if i != skip:
            lag = min(max(t - mate_t, -0.3), 0.3)
            kp[r, 0] = mate_pose[i, 0] + mate_vel[i, 0] * lag
            kp[r, 1] = mate_pose[i, 1] + mate_vel[i, 1] * lag
            kv[r] = mate_var
            r += 1
    kfirst = np.empty(2, np.int64)
    kfirst[0], kfirst[1] = 0, nq
    tf = np.empty(1)
    tf[0] = t
    out = np.empty(z.shape[0], np.int64)
    n, next_id, t_now = _update_frames(
        bufs, n, next_id, t_now, tf, first, z, sigma, mk, kp, kv, kfirst, rules, out
    )
    if n >= 0:
        n = _prune(bufs, n, t, rules)
    return best, n, next_id, t_now
