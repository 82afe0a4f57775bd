"""Ground-station fusion: every robot's :class:`Observation` into one team :class:`WorldModel`.

The paper's rules (section 6.2.2) as a pipeline of small named steps, run once per station
cycle by :meth:`StationFusion.step`:

1. ``_update_teammates``: teammates are known from their own pose reports (never from being
   seen); confidence = pose confidence x age decay; dropped after ``teammate_timeout_s``.
2. Admissible sightings (``ball_sightings``, ``admissible_obstacles``): a sighting is used
   only if it is within range of its robot (closer objects are more accurate: each carries its
   distance-dependent sigma; beyond ``*_range_max`` it is ignored), inside the field (plus a
   margin), and confident enough; a robot with a poor pose has its sightings' sigma grown by
   ``1 / sqrt(pose_confidence)``.
3. ``_fuse_ball``: all admissible ball sightings, in time order, into one constant-velocity
   Kalman filter with a 3-sigma gate and a speed limit (the filter is the low-pass) that also
   tracks each robot's pose error carried into its sightings (:class:`OffsetBallFilter`;
   optionally the robots' pose time-stamp error): white noise with the covariance each
   sighting carries (its robot's camera errors along and across the line of sight, from the
   robot's own sensor model) plus the white share of the pose error, the offset's variance
   the rest of the reported pose covariance scaled to the localizer's real error
   (``ball_sightings``). The station has no noise model of the cameras of its own.
   The model's ball is the filter's prediction to the cycle, its velocity shrunk by its
   significance (a resting ball's velocity estimate is noise).
4. ``_track_cycle``: each robot's obstacle sightings, in one assignment (Hungarian)
   against the other teammates' reported poses and the opponent tracks: those taken by a
   teammate are dropped, the rest update tracks or start new ones (robot by robot, so
   duplicates merge by assignment); the tracker decays confidence with age and low-passes
   velocities; any track standing on a teammate is dropped, and the tracks are pruned.
6. ``ball_owner``: which team has the ball (an engaged kicker, else the nearest robot within
   ``owner_distance_m``).

The cycle's observations are folded in together (``worldmodel.frames.FrameBatch``): their
sighting rows (``Observation.balls`` / ``.obstacles``) stacked into one array per kind, the
rules run over all rows at once (``ball_sightings``), the obstacle steps of step 4 (every
frame's admissible sightings, the teammates moved to its time, its assignment and track
update, the teammate exclusion and the pruning) one compiled call (``_track_frames``, on the
tracker's buffers in place), and the output tables built a column at a time
(``Opponents``, ``Teammates``). Only the ball filter takes its (at most one
per frame) sightings one by one. Each kernel does per row the operations a sighting-by-sighting
loop would, in the same order, so the result does not depend on the batching.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.worldmodel.fusion_reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from operator import attrgetter

import numpy as np
from numba import njit
from numpy.typing import NDArray

from omnisoccer.net.messages import OBSTACLE_COLUMNS, Observation, Opponents, Teammates, WorldModel
from omnisoccer.worldmodel.frames import (
    INFO_ROBOT,
    INFO_T,
    INFO_VAR_X,
    INFO_VAR_Y,
    INFO_VX,
    INFO_VY,
    INFO_X,
    INFO_Y,
    FrameBatch,
    _admissible_obstacles,
    _field_box,
    ball_sightings,
)
from omnisoccer.worldmodel.kalman import BallTracker, CvParams, TrackerError
from omnisoccer.worldmodel.offsets import OffsetBallFilter
from omnisoccer.worldmodel.tracks import (
    REPORT_CONFIDENCE,
    ObstacleTracker,
    TrackParams,
    _exclude,
    _prune,
    _report,
    _update_frames,
    opponents_table,
)

#: The station's ball filter. Its sightings carry their true spread (white vision noise of
#: millimetres to a few centimetres, the pose errors as per-robot offsets), so the process noise
#: is what the ball really does between frames: it rests or rolls slowly most of the time.
#: With a robot's 4 m/s^2 the velocity would follow the sightings' noise, and predicting it over
#: the ~65 ms from the newest capture to the cycle would double the error; kicks are caught by
#: the gate and the two-outlier re-start instead, so the process noise is small (0.2 m/s^2).
STATION_BALL_PARAMS = CvParams(accel_sigma=0.2)


class FusionError(ValueError):
    """An observation the station cannot use (wrong team, bad time); says which and why."""


@dataclass(frozen=True)
class FusionParams:
    """Ground-station fusion parameters (m, s).

    Attributes:
        field_half_m: (half length, half width) of the field (m), for the in-field check.
        field_margin_m: sightings further than this outside the lines are ignored (m).
        ball_range_max_m: ball sightings further from their robot are ignored (m).
        obstacle_range_max_m: obstacle sightings further from their robot are ignored (m).
        min_confidence: sightings below this detector confidence are ignored.
        teammate_timeout_s: a teammate silent this long is dropped (s; Falcons: 7 s).
        teammate_tau_s: teammate confidence decays as ``exp(-age / tau)`` (s).
        ball_timeout_s: a ball not seen this long is lost (s; Falcons: 2 s).
        ball_tau_s: ball confidence decays as ``exp(-age / tau)`` (s).
        teammate_gate_m: extra position slack (m, 1 sigma) when matching sightings to teammates.
        exclusion_radius_m: opponent tracks this close to a teammate are dropped (m).
        owner_distance_m: a robot whose centre is this close to the ball owns it (m).
        robots_per_team: opponents to expect at most.
        pose_lag_sigma_s: prior sigma (s) of the robots' common pose time-stamp error, which
            the ball filter can learn (``OffsetBallFilter.time_lag``); 0: not estimated. Off
            by default: the localizer's poses do not lag (each vision fix is moved to the
            state it is applied at), so the state would only add noise.
        pose_time_sigma_s: per-robot pose time-stamp error (s, 1 sigma): a robot moving at
            ``v`` misplaces what it sees by ``v`` times it, and turning at ``w`` by ``d w``
            times it at distance ``d`` (0: poses that do not lag).
        pose_sigma_scale: the localizer's reported pose sigmas times this are its real pose
            error: its covariance is conservative, several times the true error in matches
            (docs/measurements.md, "World model"; ``scripts/wm_analyse.py``).
        pose_white_share: the share of a sighting's pose variance that is new from frame to
            frame (white, added to the vision noise); the rest is the robot's slowly drifting
            offset (its autocorrelation one frame apart is about 0.75 in matches).
        offset_tau_s: correlation time (s) of a robot's pose error (a sighting's pose part
            stays correlated over about ten frames and not over thirty in matches).
        ball_vel_significance: the station's ball is moved on to the cycle time by its
            velocity only as far as the filter can tell that velocity from zero
            (``OffsetBallFilter.vel_significance``): a resting ball's velocity estimate is
            noise, which would move it over the ~65 ms from the newest capture to the cycle.
        isotropic_sightings: fuse each ball sighting with the isotropic equivalent of its
            camera covariance (half its trace on each axis) instead of its full covariance
            along and across the line of sight.
        ball: ball filter parameters (``STATION_BALL_PARAMS``).
        tracks: opponent tracker parameters.
    """

    field_half_m: tuple[float, float] = (6.0, 4.0)
    field_margin_m: float = 1.0
    ball_range_max_m: float = 9.0
    obstacle_range_max_m: float = 10.0
    min_confidence: float = 0.3
    teammate_timeout_s: float = 7.0
    teammate_tau_s: float = 2.0
    ball_timeout_s: float = 2.0
    ball_tau_s: float = 0.8
    teammate_gate_m: float = 0.1
    exclusion_radius_m: float = 0.35
    owner_distance_m: float = 0.5
    robots_per_team: int = 4
    pose_lag_sigma_s: float = 0.0
    pose_time_sigma_s: float = 0.0
    pose_sigma_scale: float = 0.3
    pose_white_share: float = 0.25
    offset_tau_s: float = 0.5
    ball_vel_significance: float = 4.0
    isotropic_sightings: bool = False
    ball: CvParams = STATION_BALL_PARAMS
    tracks: TrackParams = field(default_factory=TrackParams)

    @classmethod
    def for_field(
        cls, half_length: float, half_width: float, robots_per_team: int, **kw: object
    ) -> FusionParams:
        """Parameters for a field of the given half sizes (m) and team size."""
        tracks = TrackParams(max_tracks=robots_per_team)
        return cls(
            field_half_m=(half_length, half_width),
            robots_per_team=robots_per_team,
            tracks=tracks,
            **kw,
        )  # type: ignore[arg-type]


@dataclass
class _Mate:
    obs: Observation
    info: tuple[float, ...]  # its frame's row of FrameBatch.info
    known: tuple[float, ...]  # its row of KnownRobots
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
        pos, var, _ = self.at_frames(
            np.array([t], float), np.array([exclude], float), lag_min, lag_max
        )
        return pos, var

    def at_frames(
        self,
        t: NDArray[np.float64],
        exclude: NDArray[np.float64],
        lag_min: float = -0.3,
        lag_max: float = 0.3,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """:meth:`at` for ``m`` frames at once: frame ``f`` at ``t[f]`` (s) without robot
        ``exclude[f]``. Returns the positions (Q, 2) (m) and variances (Q,) (m^2) of every
        frame, frame ``f``'s in rows ``first[f]:first[f + 1]``, and ``first`` (m + 1,)."""
        return _known_at(self.rows, t, exclude, float(lag_min), float(lag_max))


@njit(cache=True)
def _known_at(rows, t, exclude, lag_min, lag_max):  # pragma: no cover - compiled
    m, q = t.shape[0], rows.shape[0]
    first = np.zeros(m + 1, np.int64)
    for f in range(m):
        c = 0
        for i in range(q):
            if rows[i, 0] != exclude[f]:
                c += 1
        first[f + 1] = first[f] + c
    pos = np.empty((first[m], 2))
    var = np.empty(first[m])
    r = 0
    for f in range(m):
        for i in range(q):
            if rows[i, 0] != exclude[f]:
                lag = min(max(t[f] - rows[i, 1], lag_min), lag_max)
                pos[r, 0] = rows[i, 2] + rows[i, 4] * lag
                pos[r, 1] = rows[i, 3] + rows[i, 5] * lag
                var[r] = rows[i, 6]
                r += 1
    return pos, var, first


#: No frames: obstacle rows (0, 10), ``first`` (1,), ``info`` (0, 12), of FrameBatch's types.
_NO_FRAMES = (np.zeros((0, OBSTACLE_COLUMNS)), np.zeros(1, np.int64), np.zeros((0, 12)))


@njit(cache=True)
def _track_frames(
    obstacles,
    obstacle_first,
    info,
    range_max,
    min_conf,
    hx,
    hy,
    team,
    known_rows,
    t,
    exclude_mates,
    radius,
    bufs,
    n,
    next_id,
    t_now,
    rules,
    report_confidence,
):  # pragma: no cover - compiled
    """A station cycle's obstacle steps at ``t`` (s), the tracks (``bufs``, ``n``, ``next_id``,
    ``t_now``, ``rules``: ``ObstacleTracker.buffers``, its state and ``.rules``) updated in
    place: every
    frame's admissible sightings (``frames._admissible_obstacles``) assigned frame by frame
    to the other teammates (``known_rows``, ``_known_at``) and the tracks
    (``tracks._update_frames``); then, if ``exclude_mates``, the tracks within ``radius``
    (m) of a teammate at ``t`` dropped (``tracks._exclude``), and the tracks pruned
    (``tracks._prune``). Returns ``(track count, next id, tracker time, report)``, a count
    of -1 for non-finite sightings (then the tracks are as they were, nothing excluded or
    pruned, and the report empty); ``report``: the tracks then as
    ``ObstacleTracker.objects(t, report_confidence)`` reports them (``tracks._report``)."""
    z, sigma, mk, first = _admissible_obstacles(
        obstacles, obstacle_first, info, range_max, min_conf, hx, hy, team
    )
    tf = info[:, INFO_T].copy()
    known, kvar, kfirst = _known_at(known_rows, tf, info[:, INFO_ROBOT].copy(), -0.3, 0.3)
    out = np.empty(z.shape[0], np.int64)
    n, next_id, t_now = _update_frames(
        bufs, n, next_id, t_now, tf, first, z, sigma, mk, known, kvar, kfirst, rules, out
    )
    if n < 0:
        return n, next_id, t_now, _report(bufs, 0, t, 0.0, rules, report_confidence)
    if exclude_mates:
        at = np.empty(1)
        at[0] = t
        nobody = np.empty(1)
        nobody[0] = -1.0
        pts, _, _ = _known_at(known_rows, at, nobody, 0.0, 0.3)
        if n and pts.shape[0]:
            n = _exclude(bufs, n, pts, radius)
    n = _prune(bufs, n, t, rules)
    dt = 0.0 if math.isnan(t_now) else max(0.0, t - t_now)  # as ObstacleTracker.objects
    return n, next_id, t_now, _report(bufs, n, t, dt, rules, report_confidence)


#: A ball at rest, or none: zero (m, m/s) on both axes.
_STILL = (0.0, 0.0)

_TIME_ROBOT = attrgetter("t", "robot")  # an observation's order in a cycle: (time, robot)


class StationFusion:
    """The ground station's world model for one team.

    Usage per cycle: :meth:`add` every observation that arrived, then :meth:`step`.

    Args:
        team: the team whose robots report here (0 home, 1 away).
        params: fusion parameters.
        ball: the ball filter; by default the station's :class:`OffsetBallFilter`. A robot's
            own model (``LocalWorldModel``) passes a plain ``BallTracker``: one robot's pose
            offset cannot be told from the ball.

    Attributes:
        ball_accepted: ball sightings the station's filter took (or re-started from).
        ball_gated: ball sightings its gate refused (the share of true sightings it keeps
            says whether the sightings' covariances are right).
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
                params.offset_tau_s,
                params.pose_lag_sigma_s,
                vel_significance=params.ball_vel_significance,
            )
            if ball is None
            else ball
        )
        self.opponents = ObstacleTracker(params.tracks)
        self._box = _field_box(params)  # the field plus its margin (m), for the kernels
        self._team_f = float(team)
        self._gate2 = params.teammate_gate_m**2  # m^2, added to a teammate's variance
        self.mates: dict[int, _Mate] = {}
        self._pending: list[Observation] = []
        self.known = KnownRobots.build([])  # the teammates the obstacle sightings may be
        self.t = -math.inf
        self.ball_accepted = 0  # ball sightings the filter took (or re-started from)
        self.ball_gated = 0  # ... and those its gate refused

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
        ready = sorted((o for o in self._pending if o.t <= t), key=_TIME_ROBOT)
        self._pending = [o for o in self._pending if o.t > t]
        self.t = t
        frames = FrameBatch.of(ready) if ready else None
        self._update_teammates(frames, t, roles or {})
        self.known = self.known_from_mates()
        if frames is not None:
            self._fuse_ball(frames)
        opps = self._track_cycle(frames, t)
        # The filters stay at their last measurement's time: observations still in flight
        # (camera latency) are older than t and must not arrive "out of sequence". The model
        # is extrapolated to t only for output (world()).
        return self.world(t, opps)

    # ------------------------------------------------------------ output
    def world(self, t: float, opponents: Opponents | None = None) -> WorldModel:
        """The current model at ``t`` (s) without folding in anything new (``opponents``:
        the tracks' table at ``t`` if made already, ``self.opponents.objects(t)``)."""
        p = self.params
        mates = self.teammates(t)
        opps = self.opponents.objects(t) if opponents is None else opponents
        ball = self.ball
        age = ball.age(t)
        if ball.initialised and age <= p.ball_timeout_s:
            pos, vel = ball.position_at(t), ball.vel_smooth  # the filter's prediction to t
            bconf = math.exp(-max(0.0, age) / p.ball_tau_s)
            bsig = ball.sigma
        elif ball.initialised:  # lost: its last estimate, with zero confidence
            pos, vel, bconf, bsig = ball.pos, _STILL, 0.0, 10.0
        else:
            pos, vel, bconf, bsig = _STILL, _STILL, 0.0, 10.0
        bpos, bvel = np.array(pos, float), np.array(vel, float)
        owner = ball_owner(bpos, mates, opps, self.team, p.owner_distance_m) if bconf > 0 else -1
        # Fresh arrays of ours: the model keeps them, finite (else the constructor's checks).
        finite = math.isfinite(pos[0] + pos[1] + vel[0] + vel[1])
        return (WorldModel._sealed_arrays if finite else WorldModel.owned)(
            team=self.team,
            t=t,
            ball_pos_fcs=bpos,
            ball_vel_fcs=bvel,
            ball_sigma=bsig,
            ball_confidence=min(1.0, bconf),
            ball_owner=owner,
            teammates=mates,
            opponents=opps,
            play_state="",
            source="fused",
        )

    def teammates(self, t: float) -> Teammates:
        """Teammates predicted to ``t`` (s), by robot id."""
        robots = sorted(self.mates)
        poses: list[float] = []  # flat lists: NumPy converts them faster than nested
        vels: list[float] = []
        conf, engaged, roles = [], [], []
        tau = self.params.teammate_tau_s
        for rid in robots:
            m = self.mates[rid]
            t0, _, _, _, _, _, vx, vy, w, x, y, theta = m.info  # columns INFO_*
            age = max(0.0, t - t0)
            lag = min(age, 0.3)
            poses += (x + vx * lag, y + vy * lag, theta)
            vels += (vx, vy, w)
            obs = m.obs
            conf.append(min(1.0, obs.pose_confidence * math.exp(-age / tau)))
            engaged.append(obs.ball_engaged)
            roles.append(m.role)
        pose, vel = np.array(poses, float), np.array(vels, float)
        pose.shape = vel.shape = (len(robots), 3)  # in place: each array stays its own base
        # Fresh arrays of ours: the table keeps them, finite (else the constructor's checks).
        finite = math.isfinite(sum(poses) + sum(vels) + sum(conf))
        return (Teammates._sealed_arrays if finite else Teammates.owned)(
            robot=tuple(robots),
            pose_fcs=pose,
            vel_fcs=vel,
            confidence=np.array(conf, float),
            ball_engaged=tuple(engaged),
            role=tuple(roles),
        )

    # ------------------------------------------------------------ steps
    def _update_teammates(self, frames: FrameBatch | None, t: float, roles: dict[int, str]) -> None:
        """Each frame's robot as reported (its newest report), teammates silent too long
        dropped, roles updated. The frames come in time order, so a robot's last frame is
        its newest: only that one is offered to :meth:`_take_report` (the record the
        frames one by one would leave: each later report of a robot renews what an earlier
        one set, and one older than the record renews nothing, so neither does any before
        it)."""
        if frames is not None:
            seen: set[int] = set()
            for obs, r in zip(reversed(frames.obs), reversed(frames.rows), strict=True):
                if obs.robot not in seen:
                    seen.add(obs.robot)
                    self._take_report(obs, r)
        self._drop_silent(t, roles)

    def _take_report(self, obs: Observation, r: tuple[float, ...]) -> None:
        """``obs``'s robot as reported (``r``: its frame's row of ``FrameBatch.info``), if
        this is its newest report."""
        old = self.mates.get(obs.robot)
        if old is None or obs.t >= old.obs.t:
            var = max(0.5 * (r[INFO_VAR_X] + r[INFO_VAR_Y]), 0.0) + self._gate2
            known = (obs.robot, obs.t, r[INFO_X], r[INFO_Y], r[INFO_VX], r[INFO_VY], var)
            if old is None:
                self.mates[obs.robot] = _Mate(obs, r, known)
            else:  # the robot's record renewed in place (a fresh one's role: unknown)
                old.obs, old.info, old.known, old.role = obs, r, known, ""

    def _drop_silent(self, t: float, roles: dict[int, str]) -> None:
        """Teammates silent for longer than ``teammate_timeout_s`` at ``t`` (s) dropped,
        the others' roles updated from ``roles``."""
        timeout = self.params.teammate_timeout_s
        for rid, m in list(self.mates.items()):
            if t - m.obs.t > timeout:
                del self.mates[rid]
            else:
                m.role = roles.get(rid, m.role)

    def known_from_mates(self) -> KnownRobots:
        """The teammates' latest reports as :class:`KnownRobots` (variance: pose variance plus
        ``teammate_gate_m`` squared)."""
        flat: list[float] = []  # NumPy converts a flat list faster than nested tuples
        for m in self.mates.values():
            flat += m.known
        return KnownRobots(np.array(flat, float).reshape(-1, 7))

    def _fuse_ball(self, frames: FrameBatch) -> None:
        """Each frame's best admissible ball sighting, with its noise (``ball_sightings``),
        into the ball filter, frame by frame."""
        seen = ball_sightings(frames, self.params)
        if not len(seen):
            return
        ball = self.ball
        assert isinstance(ball, OffsetBallFilter)  # a local model's own filter: local.py
        for f, x, y, sigma, var, rxx, rxy, ryy in seen.tolist():
            r = frames.rows[int(f)]
            robot = frames.obs[int(f)].robot
            vel = (r[INFO_VX], r[INFO_VY])
            if ball.update(r[INFO_T], (x, y), sigma, robot, var, vel, (rxx, rxy, ryy)):
                self.ball_accepted += 1
            else:
                self.ball_gated += 1

    def _track_cycle(self, frames: FrameBatch | None, t: float) -> Opponents:
        """Every frame's admissible obstacle sightings, frame by frame assigned jointly to
        the other teammates (``self.known``: consumed) and to the opponent tracks (updated,
        or new tracks; a frame without any only moves the tracks on to its time), then the
        tracks on a teammate dropped and the tracks pruned at ``t`` (s): one compiled call
        (``_track_frames``); without frames only the last two. Returns the tracks' table at
        ``t`` (``ObstacleTracker.objects``), which the same call reports."""
        p, tracker = self.params, self.opponents
        if frames is None:
            rows, first, info = _NO_FRAMES
        else:
            rows, first, info = frames.obstacles, frames.obstacle_first, frames.info
        tracker.reserve(len(rows))
        hx, hy = self._box
        n, next_id, t_now, report = _track_frames(
            rows,
            first,
            info,
            p.obstacle_range_max_m,
            p.min_confidence,
            hx,
            hy,
            self._team_f,
            self.known.rows,
            float(t),
            bool(self.mates),
            p.exclusion_radius_m,
            tracker.buffers(),
            len(tracker),
            tracker.next_id,
            math.nan if tracker.t is None else tracker.t,
            tracker.rules,
            REPORT_CONFIDENCE,
        )
        if n < 0:
            raise TrackerError("ObstacleTracker.update: non-finite positions or sigma <= 0")
        tracker.set_state(n, next_id, t_now)
        return opponents_table(report)


def ball_owner(
    ball: np.ndarray, mates: Teammates, opponents: Opponents, team: int, owner_distance: float
) -> int:
    """Team (0/1) in possession of the ball at ``ball`` (2,) (m), or -1 if loose.

    A teammate with the ball in a kicker's mouth owns it; otherwise the nearer of the two
    teams' nearest robots owns it if it is within ``owner_distance`` (m) of the ball.
    """
    if max(mates.ball_engaged, default=-1) >= 0:
        return team
    bx, by = float(ball[0]), float(ball[1])
    dm = _nearest_distance(mates.pose_fcs.tolist(), bx, by)
    do = _nearest_distance(opponents.pos_fcs.tolist(), bx, by)
    if min(dm, do) > owner_distance:
        return -1
    return team if dm <= do else 1 - team


def _nearest_distance(rows: list[list[float]], bx: float, by: float) -> float:
    """The smallest distance (m) from ``(bx, by)`` of the rows' first two numbers (inf if
    none), as Python's ``min`` of them takes it: the first, replaced by any smaller one.
    A plain loop: a generator and ``min`` cost more than the few rows' arithmetic."""
    hypot = math.hypot
    best = math.inf
    for i, row in enumerate(rows):
        d = hypot(row[0] - bx, row[1] - by)
        if i == 0 or d < best:
            best = d
    return best
