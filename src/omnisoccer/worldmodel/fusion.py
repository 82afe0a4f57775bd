"""Ground-station fusion: every robot's :class:`Observation` into one team :class:`WorldModel`.

The paper's rules (section 6.2.2) as a pipeline of small named steps, run once per station
cycle by :meth:`StationFusion.step`:

1. ``_update_teammates``: teammates are known from their own pose reports (never from being
   seen); confidence = pose confidence x age decay; dropped after ``teammate_timeout``.
2. ``_admissible``: a sighting is used only if it is within range of its robot (closer objects
   are more accurate: each carries its distance-dependent sigma; beyond ``*_range_max`` it is
   ignored), inside the field (plus a margin), and confident enough; a robot with a poor pose
   has its sightings' sigma grown by ``1 / sqrt(pose_confidence)``.
3. ``_fuse_ball``: all admissible ball sightings, in time order, into one constant-velocity
   Kalman filter with a 3-sigma gate and a speed limit (the filter is the low-pass) that also
   tracks each robot's pose error carried into its sightings (:class:`OffsetBallFilter`;
   optionally the robots' pose time-stamp error): white noise from the robots' measured
   camera noise plus the white share of the pose error, the offset's variance the rest of
   the reported pose covariance scaled to the localizer's real error (``_sighting_noise``).
   The model's ball is the filter's prediction to the cycle, its velocity shrunk by its
   significance (a resting ball's velocity estimate is noise).
4. ``_track_obstacles``: each robot's obstacle sightings, in one assignment (Hungarian)
   against the other teammates' reported poses and the opponent tracks: those taken by a
   teammate are dropped, the rest update tracks or start new ones (robot by robot, so
   duplicates merge by assignment); the tracker decays confidence with age and low-passes
   velocities; ``_exclude_teammates`` drops any track standing on a teammate.
6. ``_ball_owner``: which team has the ball (an engaged kicker, else the nearest robot within
   ``owner_distance``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from omnisoccer.net.messages import BallSighting, Observation, RobotState, TrackedObject, WorldModel
from omnisoccer.vision.calibration import NoiseCalibration
from omnisoccer.worldmodel.kalman import BallTracker, CvParams
from omnisoccer.worldmodel.offsets import OffsetBallFilter
from omnisoccer.worldmodel.tracks import ObstacleTracker, TrackParams

#: The station's ball filter. Its sightings carry their true spread (white vision noise of
#: millimetres to a few centimetres, the pose errors as per-robot offsets), so the process noise
#: is what the ball really does between frames: it rests or rolls slowly most of the time
#: (median 0.01-0.13 m/s in 1-minute matches, rolling friction ~0.35 m/s^2). With a robot's
#: 4 m/s^2 the velocity followed the sightings' noise, and predicting it over the ~65 ms from
#: the newest capture to the cycle doubled the error; kicks are caught by the gate and the
#: two-outlier re-start instead. 0.2 against 0.5 m/s^2: fused 0.58 -> 0.54 cm (replayed seed 1).
STATION_BALL_PARAMS = CvParams(accel_sigma=0.2)


class FusionError(ValueError):
    """An observation the station cannot use (wrong team, bad time); says which and why."""


@dataclass(frozen=True)
class FusionParams:
    """Ground-station fusion parameters (m, s).

    Attributes:
        field_half: (half length, half width) of the field (m), for the in-field check.
        field_margin: sightings further than this outside the lines are ignored (m).
        ball_range_max: ball sightings further from their robot are ignored (m).
        obstacle_range_max: obstacle sightings further from their robot are ignored (m).
        min_confidence: sightings below this detector confidence are ignored.
        teammate_timeout: a teammate silent this long is dropped (s; Falcons: 7 s).
        teammate_tau: teammate confidence decays as ``exp(-age / tau)`` (s).
        ball_timeout: a ball not seen this long is lost (s; Falcons: 2 s).
        ball_tau: ball confidence decays as ``exp(-age / tau)`` (s).
        teammate_gate: extra position slack (m, 1 sigma) when matching sightings to teammates.
        exclusion_radius: opponent tracks this close to a teammate are dropped (m).
        owner_distance: a robot whose centre is this close to the ball owns it (m).
        robots_per_team: opponents to expect at most.
        pose_lag_sigma: prior sigma (s) of the robots' common pose time-stamp error, which
            the ball filter can learn (``OffsetBallFilter.time_lag``); 0: not estimated. Off
            since the localizer's pose lag was removed (4-6 ms before ``0500303``, 0.22 ms
            after; replayed on the 2-minute matches 200-202 the state only added noise:
            per-team ratio median 0.696 -> 0.673).
        pose_time_sigma: per-robot pose time-stamp error (s, 1 sigma): a robot moving at
            ``v`` misplaces what it sees by ``v`` times it, and turning at ``w`` by ``d w``
            times it at distance ``d`` (0: the pose no longer lags).
        pose_sigma_scale: the localizer's reported pose sigmas times this are its real pose
            error: in the 2-minute matches 200-202 it reports 0.63-0.69 cm and 0.13 deg for
            true errors of 0.10-0.19 cm and 0.037 deg (median), and a sighting's pose part
            is 0.14-0.43 cm median by distance (``scripts/wm_analyse.py``).
        pose_white_share: the share of a sighting's pose variance that is new from frame to
            frame (white, added to the vision noise); the rest is the robot's slowly drifting
            offset. The pose part's autocorrelation is 0.73-0.78 one frame apart.
        offset_tau: correlation time (s) of a robot's pose error (autocorrelation of a
            sighting's pose part 0.73-0.78 after one frame, 0.35-0.38 after ten, 0 after 30
            in matches).
        ball_vel_significance: the station's ball is moved on to the cycle time by its
            velocity only as far as the filter can tell that velocity from zero
            (``OffsetBallFilter.vel_significance``): a resting ball's velocity estimate
            (2-3 cm/s of noise) moved it 0.1-0.2 cm over the 65 ms from the newest capture.
        ball: ball filter parameters (``STATION_BALL_PARAMS``).
        vision: the robots' measured camera noise (``omnisoccer vision calibrate``), for the
            white part of a ball sighting's error; ``None``: the sighting's reported sigma
            less its pose part.
        tracks: opponent tracker parameters.
    """

    field_half: tuple[float, float] = (6.0, 4.0)
    field_margin: float = 1.0
    ball_range_max: float = 9.0
    obstacle_range_max: float = 10.0
    min_confidence: float = 0.3
    teammate_timeout: float = 7.0
    teammate_tau: float = 2.0
    ball_timeout: float = 2.0
    ball_tau: float = 0.8
    teammate_gate: float = 0.1
    exclusion_radius: float = 0.35
    owner_distance: float = 0.5
    robots_per_team: int = 4
    pose_lag_sigma: float = 0.0
    pose_time_sigma: float = 0.0
    pose_sigma_scale: float = 0.3
    pose_white_share: float = 0.25
    offset_tau: float = 0.5
    ball_vel_significance: float = 4.0
    ball: CvParams = STATION_BALL_PARAMS
    vision: NoiseCalibration | None = field(default_factory=NoiseCalibration.load)
    tracks: TrackParams = field(default_factory=TrackParams)

    @classmethod
    def for_field(
        cls, half_length: float, half_width: float, robots_per_team: int, **kw: object
    ) -> FusionParams:
        """Parameters for a field of the given half sizes (m) and team size."""
        tracks = TrackParams(max_tracks=robots_per_team)
        return cls(
            field_half=(half_length, half_width),
            robots_per_team=robots_per_team,
            tracks=tracks,
            **kw,
        )  # type: ignore[arg-type]


@dataclass
class _Mate:
    obs: Observation
    role: str = ""


@dataclass(frozen=True)
class KnownRobots:
    """Teammates' last reported positions, for the obstacle assignment (FCS).

    Attributes:
        rows: (q, 7) per robot ``[id, t, x, y, vx, vy, var]``: robot id, time of its report
            (s), reported position (m) and velocity (m/s), and the position variance for
            matching a sighting to it (m^2).
    """

    rows: NDArray[np.float64]

    @classmethod
    def build(cls, rows: list[tuple[float, ...]]) -> KnownRobots:
        """From ``(id, t, x, y, vx, vy, var)`` tuples."""
        return cls(np.array(rows, float).reshape(-1, 7))

    def __len__(self) -> int:
        return len(self.rows)

    def at(
        self, t: float, exclude: int = -1, lag_min: float = -0.3, lag_max: float = 0.3
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Positions (q', 2) (m) at ``t`` (s), moved by their velocity over ``t`` minus their
        report time clipped to ``[lag_min, lag_max]`` (s), and variances (q',) (m^2), of all
        robots but ``exclude``."""
        return _known_at(self.rows, float(t), float(exclude), lag_min, lag_max)


@njit(cache=True)
def _known_at(rows, t, exclude, lag_min, lag_max):  # pragma: no cover - compiled
    m = 0
    for i in range(rows.shape[0]):
        if rows[i, 0] != exclude:
            m += 1
    pos = np.empty((m, 2))
    var = np.empty(m)
    r = 0
    for i in range(rows.shape[0]):
        if rows[i, 0] != exclude:
            lag = min(max(t - rows[i, 1], lag_min), lag_max)
            pos[r, 0] = rows[i, 2] + rows[i, 4] * lag
            pos[r, 1] = rows[i, 3] + rows[i, 5] * lag
            var[r] = rows[i, 6]
            r += 1
    return pos, var


class StationFusion:
    """The ground station's world model for one team.

    Usage per cycle: :meth:`add` every observation that arrived, then :meth:`step`.

    Args:
        team: the team whose robots report here (0 home, 1 away).
        params: fusion parameters.
        ball: the ball filter; by default the station's :class:`OffsetBallFilter`. A robot's
            own model (``LocalWorldModel``) passes a plain ``BallTracker``: one robot's pose
            offset cannot be told from the ball.
    """

    def __init__(
        self, team: int, params: FusionParams = FusionParams(), ball: BallTracker | None = None
    ) -> None:
        if team not in (0, 1):
            raise FusionError(f"StationFusion: team {team} must be 0 or 1")
        self.team = team
        self.params = params
        self.ball: OffsetBallFilter | BallTracker = (
            OffsetBallFilter(
                params.ball,
                params.offset_tau,
                params.pose_lag_sigma,
                vel_significance=params.ball_vel_significance,
            )
            if ball is None
            else ball
        )
        self.opponents = ObstacleTracker(params.tracks)
        self.mates: dict[int, _Mate] = {}
        self._pending: list[Observation] = []
        self.known = KnownRobots.build([])  # the teammates the obstacle sightings may be
        self.t = -math.inf

    def add(self, obs: Observation) -> None:
        """Queue one robot's observation for the next :meth:`step`."""
        if obs.team != self.team:
            raise FusionError(
                f"StationFusion(team={self.team}): observation from robot {obs.robot} "
                f"of team {obs.team}"
            )
        self._pending.append(obs)

    def step(self, t: float, roles: dict[int, str] | None = None) -> WorldModel:
        """Fold in the queued observations and return the team's model at ``t`` (s).

        Args:
            t: station time (s); observations newer than ``t`` are kept for later.
            roles: current role per robot id, copied into the teammates' states.
        """
        ready = sorted((o for o in self._pending if o.t <= t), key=lambda o: (o.t, o.robot))
        self._pending = [o for o in self._pending if o.t > t]
        self.t = t
        self._update_teammates(ready, t, roles or {})
        self.known = self.known_from_mates()
        for obs in ready:
            self._fuse_ball(obs)
            self._track_obstacles(obs)
        self._exclude_teammates(t)
        self.opponents.prune(t)
        # The filters stay at their last measurement's time: observations still in flight
        # (camera latency) are older than t and must not arrive "out of sequence". The model
        # is extrapolated to t only for output (world()).
        return self.world(t)

    # ------------------------------------------------------------ output
    def world(self, t: float) -> WorldModel:
        """The current model at ``t`` (s) without folding in anything new."""
        p = self.params
        mates = self.teammates(t)
        opps = self.opponents.objects(t)
        if self.ball.initialised and self.ball.age(t) <= p.ball_timeout:
            bpos = np.array(self.ball.position_at(t))  # the filter's prediction to t
            bvel = np.array(self.ball.vel_smooth)
            bconf = math.exp(-max(0.0, self.ball.age(t)) / p.ball_tau)
            bsig = self.ball.sigma
        elif self.ball.initialised:  # lost: its last estimate, with zero confidence
            bpos, bvel, bconf, bsig = np.array(self.ball.pos), np.zeros(2), 0.0, 10.0
        else:
            bpos, bvel, bconf, bsig = np.zeros(2), np.zeros(2), 0.0, 10.0
        owner = ball_owner(bpos, mates, opps, self.team, p.owner_distance) if bconf > 0 else -1
        return WorldModel(
            team=self.team,
            t=t,
            ball_pos_fcs=bpos,
            ball_vel_fcs=bvel,
            ball_sigma=bsig,
            ball_confidence=min(1.0, bconf),
            ball_owner=owner,
            teammates=mates,
            opponents=opps,
            source="fused",
        )

    def teammates(self, t: float) -> tuple[RobotState, ...]:
        """Teammates predicted to ``t`` (s), by robot id."""
        out = []
        for rid in sorted(self.mates):
            m = self.mates[rid]
            age = max(0.0, t - m.obs.t)
            x, y, th = m.obs.pose_fcs.tolist()
            vx, vy, _ = m.obs.velocity_fcs.tolist()
            lag = min(age, 0.3)
            conf = m.obs.pose_confidence * math.exp(-age / self.params.teammate_tau)
            out.append(
                RobotState(
                    rid,
                    (x + vx * lag, y + vy * lag, th),
                    m.obs.velocity_fcs,
                    min(1.0, conf),
                    m.obs.ball_engaged,
                    m.role,
                )
            )
        return tuple(out)

    # ------------------------------------------------------------ steps
    def _update_teammates(self, ready: list[Observation], t: float, roles: dict[int, str]) -> None:
        for obs in ready:
            old = self.mates.get(obs.robot)
            if old is None or obs.t >= old.obs.t:
                self.mates[obs.robot] = _Mate(obs)
        for rid in [r for r, m in self.mates.items() if t - m.obs.t > self.params.teammate_timeout]:
            del self.mates[rid]
        for rid, m in self.mates.items():
            m.role = roles.get(rid, m.role)

    def known_from_mates(self) -> KnownRobots:
        """The teammates' latest reports as :class:`KnownRobots` (variance: pose variance plus
        ``teammate_gate`` squared)."""
        g2 = self.params.teammate_gate**2
        rows = []
        for rid, m in self.mates.items():
            o = m.obs
            c = o.pose_cov
            var = max(0.5 * (float(c[0, 0]) + float(c[1, 1])), 0.0) + g2
            rows.append(
                (
                    rid,
                    o.t,
                    float(o.pose_fcs[0]),
                    float(o.pose_fcs[1]),
                    float(o.velocity_fcs[0]),
                    float(o.velocity_fcs[1]),
                    var,
                )
            )
        return KnownRobots.build(rows)

    def _sigma_scale(self, obs: Observation) -> float:
        return 1.0 / math.sqrt(max(obs.pose_confidence, 0.05))

    def _in_field(self, x: float, y: float) -> bool:
        hx, hy = self.params.field_half
        m = self.params.field_margin
        return abs(x) <= hx + m and abs(y) <= hy + m

    def _fuse_ball(self, obs: Observation) -> None:
        p = self.params
        best = None
        for b in obs.balls:
            if b.distance > p.ball_range_max or b.confidence < p.min_confidence:
                continue
            if not self._in_field(b.pos_fcs[0], b.pos_fcs[1]):
                continue
            if best is None or b.sigma < best.sigma:
                best = b
        if best is None:
            return
        sigma, var = self._sighting_noise(obs, best)
        z = (float(best.pos_fcs[0]), float(best.pos_fcs[1]))
        u = obs.velocity_fcs.tolist()
        self.ball.update(obs.t, z, sigma, obs.robot, var, (u[0], u[1]))

    def _sighting_noise(self, obs: Observation, b: BallSighting) -> tuple[float, float]:
        """A ball sighting's white vision error (m, 1 sigma per axis) and the variance (m^2 per
        axis) of its robot's pose error carried into it.

            pose    = pose_sigma_scale^2 (var_xy + d^2 var_theta) / pose_confidence
            sigma^2 = (sigma_range(d)^2 + (d sigma_bearing)^2) / 2   (vision calibration;
                      a partly hidden ball: d times its relative range sigma)
                      + pose_white_share pose
            var     = (1 - pose_white_share) pose + pose_time_sigma^2 (vx^2 + vy^2 + d^2 w^2)

        The pose part replaces CAMBADA's sigma(d) in ``BallSighting.sigma`` (a real camera's
        errors, 10-50x this simulated one's): the station knows its robots' cameras.
        """
        cal, d = self.params.vision, b.distance
        c, (vx, vy, w) = obs.pose_cov, obs.velocity_fcs.tolist()
        var_pose = 0.5 * (float(c[0, 0]) + float(c[1, 1])) + d * d * float(c[2, 2])
        if cal is None:  # the robot's own account: its reported sigma less its pose part
            sigma = math.sqrt(max(b.sigma * b.sigma - var_pose, 0.0))
        elif b.confidence >= 0.8:
            sr = float(cal.ball_sigma(d))
            sb = d * cal.ball_bearing_sigma
            sigma = math.sqrt(0.5 * (sr * sr + sb * sb))
        else:  # the detector's flag for a partly hidden ball (confidence 0.45)
            sigma = d * cal.ball_occluded_rel_sigma
        p = self.params
        pose = var_pose * (p.pose_sigma_scale * self._sigma_scale(obs)) ** 2
        sigma = math.sqrt(sigma * sigma + p.pose_white_share * pose)
        var = (1.0 - p.pose_white_share) * pose + p.pose_time_sigma**2 * (
            vx * vx + vy * vy + d * d * w * w
        )
        return max(sigma, 1e-4), var

    def _track_obstacles(self, obs: Observation) -> None:
        """The observer's admissible obstacle sightings, assigned jointly to the other
        teammates (``self.known``: consumed) and to the opponent tracks (updated, or new
        tracks)."""
        p = self.params
        hx, hy = p.field_half[0] + p.field_margin, p.field_half[1] + p.field_margin
        z, sig, may_be_mate = [], [], []
        for o in obs.obstacles:
            x, y = o.pos_fcs.tolist()
            if (
                o.distance <= p.obstacle_range_max
                and o.confidence >= p.min_confidence
                and abs(x) <= hx
                and abs(y) <= hy
                and o.team != self.team
            ):
                z.append((x, y))
                sig.append(o.sigma)
                may_be_mate.append(o.team == -1)
        if not z:
            self.opponents.predict(obs.t)
            return
        scale = self._sigma_scale(obs)
        known, kvar = self.known.at(obs.t, exclude=obs.robot)
        self.opponents.update(
            obs.t, np.array(z), np.array(sig) * scale, known, kvar, np.array(may_be_mate)
        )

    def _exclude_teammates(self, t: float) -> None:
        """No opponent can stand where a teammate stands: drop tracks on top of one."""
        if self.mates:
            pts, _ = self.known.at(t, lag_min=0.0)
            self.opponents.exclude(pts, self.params.exclusion_radius)


def ball_owner(
    ball: np.ndarray,
    mates: tuple[RobotState, ...],
    opponents: tuple[TrackedObject, ...],
    team: int,
    owner_distance: float,
) -> int:
    """Team (0/1) in possession of the ball at ``ball`` (2,) (m), or -1 if loose.

    A teammate with the ball in a kicker's mouth owns it; otherwise the nearer of the two
    teams' nearest robots owns it if it is within ``owner_distance`` (m) of the ball.
    """
    if any(m.ball_engaged >= 0 for m in mates):
        return team
    dm = min((math.hypot(*(m.pose_fcs[:2] - ball)) for m in mates), default=math.inf)
    do = min((math.hypot(*(o.pos_fcs - ball)) for o in opponents), default=math.inf)
    if min(dm, do) > owner_distance:
        return -1
    return team if dm <= do else 1 - team
