"""Which half am I in: the team's cues (pure test), their decision, the agent holding while
both halves stand, and the scenario of a robot whose estimate is its mirror."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.agent import RobotAgent
from omnisoccer.agent.half import HalfParams, HalfResolver, MirrorEvidence, mirror_evidence
from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.localization.relocalization import mirror_pose
from omnisoccer.net.messages import Opponents, Teammates, WorldModel
from omnisoccer.worldmodel.sensor import SensorModel

SENSOR = SensorModel.shipped()
COV = np.diag([0.01, 0.01, 0.001])


def _seen(pose, points):
    """Obstacle detections (RCS) of field points (k, 2) from ``pose``."""
    out = []
    for p in points:
        d = np.asarray(p) - pose[:2]
        b = np.arctan2(d[1], d[0]) - pose[2]
        out.append(ObstacleDetection(bearing=float(b), distance=float(np.hypot(*d)), width=0.5))
    return out


def _world(mates, ball=None, opponents=()):
    mates = np.asarray(mates, float)
    k = len(mates)
    return WorldModel(
        team=0,
        t=0.0,
        ball_pos_fcs=np.zeros(2) if ball is None else np.asarray(ball, float),
        ball_sigma=0.1,
        ball_confidence=0.0 if ball is None else 0.9,
        teammates=Teammates(
            robot=tuple(range(1, k + 1)),
            pose_fcs=np.column_stack([mates, np.zeros(k)]),
            vel_fcs=np.zeros((k, 3)),
            confidence=np.full(k, 0.9),
            ball_engaged=(-1,) * k,
            role=("",) * k,
        ),
        opponents=Opponents(
            track=tuple(range(len(opponents))),
            pos_fcs=np.asarray(opponents, float).reshape(-1, 2),
            vel_fcs=np.zeros((len(opponents), 2)),
            sigma=np.full(len(opponents), 0.1),
            confidence=np.full(len(opponents), 0.9),
        ),
    )


TRUTH = np.array([4.0, -2.0, 0.5])
MATES = [[2.0, 1.0], [6.0, -4.0], [-3.0, 2.0]]


def test_teammates_seen_where_the_estimate_puts_them_favour_the_estimate():
    det = Detections(t=0.0, obstacles=tuple(_seen(TRUTH, MATES)))
    world = _world(MATES)
    right = mirror_evidence(TRUTH, COV, det, world, 0, "magenta", SENSOR)
    wrong = mirror_evidence(mirror_pose(TRUTH), COV, det, world, 0, "magenta", SENSOR)
    assert right.cues == 3 and right.llr < -5  # placed from the truth: on the teammates
    assert wrong.cues == 3 and wrong.llr > 5  # placed from the mirror: on their mirrors
    # Opponent-marked sightings and no fused model say nothing.
    opp = Detections(t=0.0, obstacles=tuple(_seen(TRUTH, MATES)[:1]))
    opp = Detections(
        t=0.0, obstacles=(ObstacleDetection(**{**opp.obstacles[0].__dict__, "team": "cyan"}),)
    )
    assert mirror_evidence(TRUTH, COV, opp, world, 0, "magenta", SENSOR).cues == 0
    local = WorldModel(team=0, t=0.0, source="local")
    assert mirror_evidence(TRUTH, COV, det, local, 0, "magenta", SENSOR) == MirrorEvidence(0.0, 0)


def _evidence_as_numpy_states_it(pose, pose_cov, det, world, robot, marker, sensor, params):
    """mirror_evidence's first two cues with NumPy arrays (the formulas as the docs state
    them): the twin the plain-float version is checked against, to the bit."""
    import math

    def term(q, refs, sigma):
        if len(refs) == 0:
            return None
        d_keep = float(np.min(np.sum((refs - q) ** 2, axis=1)))
        d_flip = float(np.min(np.sum((refs + q) ** 2, axis=1)))
        if min(d_keep, d_flip) > (params.gate_sigmas * sigma) ** 2:
            return None
        return max(-params.max_term, min(params.max_term, (d_keep - d_flip) / (2 * sigma * sigma)))

    def to_fcs(bearing, distance):
        a = float(pose[2]) + bearing
        return np.array([pose[0] + distance * math.cos(a), pose[1] + distance * math.sin(a)])

    pose_var = float(pose_cov[0, 0] + pose_cov[1, 1]) / 2.0
    llr, cues = 0.0, 0
    mates = world.teammates
    keep = [
        i
        for i, r in enumerate(mates.robot)
        if r != robot and mates.confidence[i] >= params.mate_min_confidence
    ]
    refs = mates.pose_fcs[keep, :2] if keep else np.zeros((0, 2))
    for ob in det.obstacles:
        if marker is not None and ob.team is not None and ob.team != marker:
            continue
        sr, st = sensor.obstacle_sigmas(ob.distance)
        var = (sr * sr + st * st) / 2 + pose_var + params.mate_sigma_m**2
        var += (ob.distance**2) * float(pose_cov[2, 2])
        t = term(to_fcs(ob.bearing, ob.distance), refs, math.sqrt(var))
        if t is not None:
            llr, cues = llr + t, cues + 1
    if world.ball_confidence >= params.ball_min_confidence and det.balls:
        b = max(det.balls, key=lambda x: x.confidence)
        if b.distance >= params.ball_min_distance_m:
            sr, st = sensor.ball_sigmas(b.distance, b.confidence)
            var = (sr * sr + st * st) / 2 + pose_var + world.ball_sigma**2
            var += (b.distance**2) * float(pose_cov[2, 2])
            ref = np.asarray(world.ball_pos_fcs, float)[None]
            t = term(to_fcs(b.bearing, b.distance), ref, math.sqrt(var))
            if t is not None:
                llr, cues = llr + t, cues + 1
    return llr, cues


def test_the_cues_in_plain_floats_are_numpys_to_the_bit():
    """Random frames (teammates, obstacles near them or their mirrors, a ball): the evidence
    is the NumPy formulation's, bit for bit."""
    rng = np.random.default_rng(7)
    params = HalfParams()
    cues = 0
    for _ in range(300):
        pose = np.array([*rng.uniform(-8, 8, 2), rng.uniform(-np.pi, np.pi)])
        mates = rng.uniform(-8, 8, (int(rng.integers(0, 5)), 2))
        ball = rng.uniform(-8, 8, 2)
        world = _world(mates, ball=ball)
        near = [m * rng.choice([1, -1]) + rng.normal(0, 0.3, 2) for m in mates]
        seen = _seen(pose, [*near, *rng.uniform(-8, 8, (2, 2))])
        d = ball * rng.choice([1, -1]) - pose[:2]
        b = BallDetection(float(np.arctan2(d[1], d[0]) - pose[2]), float(np.hypot(*d)))
        det = Detections(t=0.0, balls=(b,), obstacles=tuple(seen))
        cov = np.diag(rng.uniform(0.001, 0.05, 3))
        got = mirror_evidence(pose, cov, det, world, 0, None, SENSOR, params)
        want = _evidence_as_numpy_states_it(pose, cov, det, world, 0, None, SENSOR, params)
        assert (got.llr, got.cues) == want  # no opponents: the third cue is silent
        cues += got.cues
    assert cues > 300


def test_the_fused_ball_and_a_teammates_sighting_of_the_robot_count_too():
    ball = np.array([5.0, 0.0])
    d = ball - TRUTH[:2]
    seen = BallDetection(
        bearing=float(np.arctan2(d[1], d[0]) - TRUTH[2]), distance=float(np.hypot(*d))
    )
    det = Detections(t=0.0, balls=(seen,))
    world = _world(MATES, ball=ball)
    assert mirror_evidence(TRUTH, COV, det, world, 0, None, SENSOR).llr < -1
    assert mirror_evidence(mirror_pose(TRUTH), COV, det, world, 0, None, SENSOR).llr > 1
    # A track where the mirror hypothesis puts the robot, none where the estimate does.
    world = _world(MATES, opponents=[TRUTH[:2]])
    ev = mirror_evidence(mirror_pose(TRUTH), COV, Detections(t=0.0), world, 0, None, SENSOR)
    assert ev.cues == 1 and ev.llr == pytest.approx(HalfParams().self_track_term)


def test_resolver_settles_an_ambiguity_by_evidence_or_by_the_rule_positions():
    p = HalfParams()
    r = HalfResolver(p)
    assert r.update(0.0, MirrorEvidence(2.0, 1), ambiguous=True) == ""
    assert r.update(0.03, MirrorEvidence(2.5, 1), ambiguous=True) == "flip"
    assert r.llr == 0.0  # forgotten after a decision
    assert r.update(0.1, MirrorEvidence(-p.decide_llr - 1, 2), ambiguous=True) == "keep"
    # No cue at all: after fallback_s the hypothesis in the own half is kept.
    r = HalfResolver(p)
    ts = np.arange(0.0, p.fallback_s + 0.1, 1 / 30)
    out = [r.update(float(t), MirrorEvidence(0.0, 0), ambiguous=True) for t in ts]
    k = out.index("keep")
    assert ts[k] >= p.fallback_s - 1e-9 and set(out[:k]) == {""}
    # A confident estimate needs much more to be overturned, and evidence is forgotten.
    r = HalfResolver(p)
    assert r.update(0.0, MirrorEvidence(p.decide_llr + 1, 3), ambiguous=False) == ""
    assert r.update(10.0, MirrorEvidence(p.overturn_llr - 1, 3), ambiguous=False) == ""
    assert r.update(10.03, MirrorEvidence(2.0, 3), ambiguous=False) == "flip"


def test_agent_holds_position_while_both_halves_stand():
    geo = FieldGeometry(load_field("msl2024"))
    start = np.array([-3.0, 2.0, 0.0])
    agent = RobotAgent(0, 0, load_robot("omni3"), geo, start, +1, np.random.default_rng(0))
    assert agent.localizer.symmetric and agent.localizer.own_half_sign == -1
    agent.localizer.ambiguous = True
    est = agent.localizer.estimate()
    assert est.ambiguous and est.confidence <= 0.05
    m = agent.plan(0.0)
    assert np.allclose(m.target, est.pose) and m.kick is None and not m.target_twist.any()


def _runs(start, seeds):
    from omnisoccer.experiments.half import success_count

    return success_count(seeds, start=start, seconds=3.5)


def test_mirrored_estimate_is_resolved_within_3_s_with_teammates_few_seeds():
    ok, runs = _runs("mirrored", [0, 1, 2])
    assert ok == 3, runs
    ok, runs = _runs("correct", [0, 1])
    assert all(r["flips"] == 0 for r in runs), runs


@pytest.mark.slow
def test_mirrored_estimate_is_resolved_within_3_s_in_19_of_20_seeds():
    ok, runs = _runs("mirrored", range(20))
    assert ok >= 19, runs
    _, runs = _runs("correct", range(20))
    assert sum(r["flips"] for r in runs) == 0, runs  # a right estimate is never mirrored
    # No history, truth in the opponents' half: 14 of 20 resolved by the cues (the rule
    # positions alone would be wrong), 5 stay lost where they stand (neither both goals nor
    # enough lines in view), 1 relocalizes near a corner to a pose that is not the mirror
    # (neither placement fits the cues, so the rule positions keep it: the wrong half).
    _, runs = _runs("unknown", range(20))
    assert sum(r["wrong_half_at_end"] for r in runs) <= 1, runs
    assert sum(r["resolved_s"] <= 3.0 for r in runs) >= 14, runs
