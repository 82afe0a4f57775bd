"""Which half am I in: the team's cues that tell a pose from its 180-degree mirror.

On a field with two goals of one colour (today's white MSL goals) the lines and the goals look
the same from a pose ``(x, y, theta)`` and from its mirror ``(-x, -y, theta + pi)``. A robot
that lost its history (kidnapped, put down after a repair) cannot tell them apart by itself;
the team can. The station's world model (:class:`~omnisoccer.net.messages.WorldModel`) carries
what the others know: every teammate's pose from its own localization, the opponent tracks it
fused from everyone's sightings (the robot itself, seen by a teammate and not matching the pose
it reports, is one of them), and the fused ball. Under the mirror every point the robot places
from its own sightings moves to minus itself, so each cue compares the two placements.

:func:`mirror_evidence` is the test, one camera frame at a time (a pure function);
:class:`HalfResolver` adds it up over frames and decides, with the rule positions (a referee
puts a robot down in its own half, after a repair at the touch line of its own half) as the
fall-back when no cue comes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from omnisoccer.hal.detections import Detections
from omnisoccer.net.messages import WorldModel
from omnisoccer.worldmodel.sensor import SensorModel


@dataclass(frozen=True)
class HalfParams:
    """Settings of the mirror test and of its decision.

    Attributes:
        mate_min_confidence: teammates reported with less pose confidence are not used.
        mate_sigma_m: a teammate's reported position error, 1 sigma (m).
        gate_sigmas: a sighting counts only if it lies within this many sigmas of a teammate
            (the ball: of the fused ball) under one of the two placements.
        max_term: each cue's log-likelihood ratio is clipped to this (an opponent that happens
            to stand on a teammate's mirror image cannot decide alone).
        ball_min_confidence: the fused ball is used from this confidence on.
        ball_min_distance_m: a ball sighting nearer than this (m) is not used (its two
            placements lie too close together).
        self_track_m: an opponent track this close (m) to the robot's mirror position, with none
            this close to its estimate, is a teammate's sighting of the robot where it really is.
        self_track_term: the log-likelihood ratio such a track adds (per frame).
        tau_s: the added evidence is forgotten with this time constant (s).
        decide_llr: an ambiguous pose is settled once the evidence passes this either way.
        overturn_llr: a pose not flagged ambiguous is mirrored once the evidence for the
            mirror passes this (a robot carried to its mirror pose sees the same lines).
        fallback_s: an ambiguous pose with no decision after this long (s) keeps the
            hypothesis in the robot's own half (the rule positions).
    """

    mate_min_confidence: float = 0.3
    mate_sigma_m: float = 0.1
    gate_sigmas: float = 3.0
    max_term: float = 3.0
    ball_min_confidence: float = 0.5
    ball_min_distance_m: float = 0.5
    self_track_m: float = 0.6
    self_track_term: float = 0.5
    tau_s: float = 1.5
    decide_llr: float = 4.0
    overturn_llr: float = 10.0
    fallback_s: float = 3.0


@dataclass(frozen=True)
class MirrorEvidence:
    """What one frame says: ``llr`` = log p(cues | mirror) - log p(cues | estimate) (> 0: the
    mirror is likelier), from ``cues`` cues (0: the frame says nothing)."""

    llr: float
    cues: int


def _to_fcs(pose: NDArray[np.float64], bearing: float, distance: float) -> tuple[float, float]:
    """A sighting at ``bearing`` (rad, RCS) and ``distance`` (m) placed on the field from
    ``pose`` (3,) (m, FCS): ``(x, y)`` (m)."""
    a = float(pose[2]) + bearing
    return float(pose[0]) + distance * math.cos(a), float(pose[1]) + distance * math.sin(a)


def _nearest_sq(refs: list[tuple[float, float]], qx: float, qy: float) -> float:
    """The squared distance (m^2) from ``(qx, qy)`` to the nearest of ``refs`` (NaN if any is
    NaN, as NumPy's minimum gives it). Plain floats: a frame has a handful of sightings and
    references, for which NumPy's per-call cost is more than the arithmetic; the operations
    are NumPy's (``x * x`` for a square, a row's two terms added), so the same bits."""
    best = math.inf
    for rx, ry in refs:
        dx, dy = rx - qx, ry - qy
        d = dx * dx + dy * dy
        if d != d:
            return math.nan
        if d < best:
            best = d
    return best


def _term(
    q: tuple[float, float], refs: list[tuple[float, float]], sigma: float, params: HalfParams
) -> float | None:
    """The log-likelihood ratio (mirror over estimate) of the point ``q`` (x, y) placed from
    the estimate (its mirror placement is ``-q``) against reference points ``refs`` ((x, y),
    m), both with a Gaussian error of ``sigma`` (m); None if neither placement is within the
    gate."""
    if len(refs) == 0:
        return None
    d_keep = _nearest_sq(refs, q[0], q[1])
    d_flip = _nearest_sq(refs, -q[0], -q[1])
    gate = (params.gate_sigmas * sigma) ** 2
    if min(d_keep, d_flip) > gate:
        return None
    llr = (d_keep - d_flip) / (2.0 * sigma * sigma)
    return max(-params.max_term, min(params.max_term, llr))


def mirror_evidence(
    pose: NDArray[np.float64],
    pose_cov: NDArray[np.float64],
    det: Detections,
    world: WorldModel | None,
    robot: int,
    team_marker: str | None,
    sensor: SensorModel,
    params: HalfParams = HalfParams(),
) -> MirrorEvidence:
    """The test: do this frame's own sightings, placed from ``pose`` (3,) (m, FCS), fit what
    the team knows better than when placed from its mirror?

    Three cues, each a clipped Gaussian log-likelihood ratio:

    1. every obstacle the robot sees (none marked as an opponent) against its teammates'
       reported positions (``world.teammates`` without ``robot``, confidence at least
       ``mate_min_confidence``): placed from the estimate at ``q``, from the mirror at
       ``-q``; ``llr += (d(q)^2 - d(-q)^2) / 2 sigma^2`` with ``d`` the distance to the
       nearest teammate and ``sigma^2`` the sighting's (``sensor``), the pose's and
       ``mate_sigma_m`` squared; only if one placement lies within ``gate_sigmas``;
    2. the robot's ball sighting against the fused ball (``ball_min_confidence``), the same
       way, with the ball's sigmas;
    3. an opponent track within ``self_track_m`` of the mirror position ``-pose[:2]`` and none
       that close to ``pose[:2]``: a teammate sees a robot where the mirror hypothesis puts
       this one, and no teammate reports a pose there (``self_track_term``).

    Args:
        pose, pose_cov: the robot's estimate (3,) and its covariance (3, 3).
        det: this frame's detections (RCS).
        world: the station's newest world model (None or ``source != "fused"``: no cue).
        robot: this robot's id (its own row of the teammates is skipped).
        team_marker: the marker colour of its team (obstacles marked otherwise are opponents).
        sensor: the robot's sensor model (sighting sigmas).
        params: settings.

    Returns:
        The evidence, ``llr > 0`` for the mirror.
    """
    if world is None or world.source != "fused":
        return MirrorEvidence(0.0, 0)
    pose = np.asarray(pose, dtype=float)
    pose_var = float(pose_cov[0, 0] + pose_cov[1, 1]) / 2.0
    llr, cues = 0.0, 0
    mates = world.teammates
    keep = [
        i
        for i, r in enumerate(mates.robot)
        if r != robot and mates.confidence[i] >= params.mate_min_confidence
    ]
    rows = mates.pose_fcs.tolist() if keep else []
    refs = [(rows[i][0], rows[i][1]) for i in keep]
    for ob in det.obstacles:
        if team_marker is not None and ob.team is not None and ob.team != team_marker:
            continue
        q = _to_fcs(pose, ob.bearing, ob.distance)
        sr, st = sensor.obstacle_sigmas(ob.distance)
        var = (sr * sr + st * st) / 2 + pose_var + params.mate_sigma_m**2
        var += (ob.distance**2) * float(pose_cov[2, 2])
        term = _term(q, refs, math.sqrt(var), params)
        if term is not None:
            llr, cues = llr + term, cues + 1
    if world.ball_confidence >= params.ball_min_confidence and det.balls:
        b = max(det.balls, key=lambda x: x.confidence)
        if b.distance >= params.ball_min_distance_m:
            q = _to_fcs(pose, b.bearing, b.distance)
            sr, st = sensor.ball_sigmas(b.distance, b.confidence)
            var = (sr * sr + st * st) / 2 + pose_var + world.ball_sigma**2
            var += (b.distance**2) * float(pose_cov[2, 2])
            ball = np.asarray(world.ball_pos_fcs, float).tolist()
            term = _term(q, [(ball[0], ball[1])], math.sqrt(var), params)
            if term is not None:
                llr, cues = llr + term, cues + 1
    opp = world.opponents
    if len(opp.pos_fcs) and math.hypot(pose[0], pose[1]) > params.self_track_m:
        conf = np.asarray(opp.confidence) >= params.mate_min_confidence
        tracks = np.asarray(opp.pos_fcs, float)[conf]
        if len(tracks):
            near_mirror = np.min(np.hypot(*(tracks + pose[:2]).T)) < params.self_track_m
            near_self = np.min(np.hypot(*(tracks - pose[:2]).T)) < params.self_track_m
            if near_mirror and not near_self:
                llr, cues = llr + params.self_track_term, cues + 1
    return MirrorEvidence(llr, cues)


class HalfResolver:
    """Adds up :func:`mirror_evidence` over frames and decides which half the robot is in.

    Call :meth:`update` once per camera frame with the frame's evidence; it returns
    ``"flip"`` (move the estimate to its mirror), ``"keep"`` (settle the estimate as it is)
    or ``""`` (no decision yet). An ambiguous estimate is settled at ``decide_llr`` either way,
    or kept after ``fallback_s`` without a decision (the localizer puts the hypothesis in the
    robot's own half first: the rule positions); a confident one is mirrored only at
    ``overturn_llr``.
    """

    def __init__(self, params: HalfParams = HalfParams()) -> None:
        self.params = params
        self.llr = 0.0
        self._t: float | None = None
        self._ambiguous_since: float | None = None
        self.decisions = 0

    def reset(self) -> None:
        """Forget the evidence (the robot is lost, or a decision was made)."""
        self.llr, self._t, self._ambiguous_since = 0.0, None, None

    def update(self, t: float, evidence: MirrorEvidence, ambiguous: bool) -> str:
        """One frame at ``t`` (s): the decision (see the class docs)."""
        p = self.params
        if self._t is not None and t > self._t:
            self.llr *= math.exp(-(t - self._t) / p.tau_s)
        self._t = t
        self.llr += evidence.llr
        decision = ""
        if ambiguous:
            if self._ambiguous_since is None:
                self._ambiguous_since = t
            if self.llr >= p.decide_llr:
                decision = "flip"
            elif self.llr <= -p.decide_llr or t - self._ambiguous_since >= p.fallback_s:
                decision = "keep"
        else:
            self._ambiguous_since = None
            if self.llr >= p.overturn_llr:
                decision = "flip"
            self.llr = min(self.llr, p.overturn_llr)
            self.llr = max(self.llr, -p.overturn_llr)
        if decision:
            self.decisions += 1
            self.reset()
        return decision


def settle_half(
    resolver: HalfResolver,
    localizer,
    det: Detections,
    world: WorldModel | None,
    robot: int,
    team_marker: str | None,
    sensor: SensorModel,
) -> str:
    """The agent's glue, once per camera frame after ``localizer.on_detections(det)``: the
    frame's :func:`mirror_evidence` at the pose of its capture time, added up by ``resolver``,
    and its decision applied (``localizer.resolve_mirror``). Nothing on a field that is not
    symmetric; the evidence is forgotten while the robot is lost. Returns the decision."""
    if not localizer.symmetric:
        return ""
    if localizer.lost:
        resolver.reset()
        return ""
    pose, cov = localizer.ekf.state_at(det.t)
    ev = mirror_evidence(pose, cov, det, world, robot, team_marker, sensor, resolver.params)
    decision = resolver.update(det.t, ev, localizer.ambiguous)
    if decision:
        localizer.resolve_mirror(decision == "flip")
    return decision
