"""Ground-station fusion on synthetic noisy multi-robot observations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.net.messages import (
    COL_BEARING,
    COL_X,
    COL_Y,
    Observation,
    ball_rows,
    obstacle_rows,
)
from omnisoccer.worldmodel import BallTracker, FusionError, FusionParams, StationFusion
from omnisoccer.worldmodel.fusion import _nearest_distance
from tests.worldmodel.synthetic import make_scene, observe

WARMUP = 15  # cycles (0.5 s) before scoring


def _run(seed: int, seconds: float = 12.0):
    rng = np.random.default_rng(seed)
    scene = make_scene(rng, seconds)
    fusion = StationFusion(0, FusionParams.for_field(6.0, 4.0, 4))
    fused_err, single_err, counts, mate_as_opp = [], {r: [] for r in range(4)}, [], 0
    own = [BallTracker() for _ in range(4)]  # each robot's own filter, for comparison
    own_err: dict[int, list[float]] = {r: [] for r in range(4)}
    for i, t in enumerate(scene.t):
        obs = observe(scene, i, rng)
        for o in obs:
            fusion.add(o)
            for b in o.balls:
                single_err[o.robot].append(float(np.hypot(*(b[COL_X : COL_Y + 1] - scene.ball[i]))))
            b = o.balls[0].tolist() if len(o.balls) else None
            own[o.robot].update(o.t, None if b is None else (b[0], b[1]), b[3] if b else 0.1)
            if i >= WARMUP and own[o.robot].initialised:
                own_err[o.robot].append(float(np.hypot(*(own[o.robot].pos - scene.ball[i]))))
        w = fusion.step(float(t))
        if i < WARMUP:
            continue
        fused_err.append(float(np.hypot(*(w.ball_pos_fcs - scene.ball[i]))))
        counts.append(len(w.opponents))
        for pos in w.opponents.pos_fcs:
            if np.min(np.linalg.norm(scene.mates[i, :, :2] - pos, axis=1)) < 0.3:
                mate_as_opp += 1
    return scene, np.array(fused_err), (single_err, own_err), np.array(counts), mate_as_opp


@pytest.mark.parametrize("seed", [1, 2, 3], ids=["seed1", "seed2", "seed3"])
def test_fused_ball_beats_best_single_robot(seed):
    _, fused, (single, own_err), _, _ = _run(seed)
    best = min(np.median(v) for v in single.values() if len(v) > 50)
    # gh-5: fused error at most 0.8x the best single robot's median error (raw sightings)
    assert np.median(fused) <= 0.8 * best, (np.median(fused), best)
    # ... and also against the best robot's own Kalman-filtered ball
    best_filtered = min(np.median(v) for v in own_err.values())
    assert np.median(fused) <= 0.8 * best_filtered, (np.median(fused), best_filtered)
    assert np.percentile(fused, 95) < 0.5  # metres: no lost track


@pytest.mark.parametrize("seed", [4, 5, 6], ids=["seed4", "seed5", "seed6"])
def test_opponent_count_right(seed):
    scene, _, _, counts, mate_as_opp = _run(seed)
    n_opp = scene.opps.shape[1]
    # cycles in which every opponent is within sight range (5 m) of at least two robots
    d = np.linalg.norm(scene.mates[WARMUP:, :, None, :2] - scene.opps[WARMUP:, None], axis=-1)
    all_seen = ((d <= 5.0).sum(axis=1) >= 2).all(axis=1)
    assert all_seen.sum() >= 60
    # gh-5: the number of opponents right in at least 95% of cycles
    assert np.mean(counts[all_seen] == n_opp) >= 0.95, np.bincount(counts[all_seen])
    assert mate_as_opp == 0  # teammates never counted as opponents


def test_ignored_beyond_range_and_outside_field():
    f = StationFusion(0)
    far = ball_rows([5.0, 0.0], 9.5, 0.3)  # beyond ball_range_max_m = 9 m
    outside = ball_rows([9.0, 0.0], 2.0, 0.05)
    f.add(Observation(0, 0, 0.0, np.zeros(3), balls=far))
    f.add(Observation(1, 0, 0.0, np.array([8.0, 0.0, 0.0]), balls=outside))
    w = f.step(0.0)
    assert w.ball_confidence == 0.0


def test_confidence_decays_with_age_and_ball_times_out():
    f = StationFusion(0)
    ball = ball_rows([1.0, 1.0], 1.0, 0.05)
    f.add(Observation(0, 0, 0.0, np.zeros(3), balls=ball))
    c0 = f.step(0.0).ball_confidence
    c1 = f.step(0.5).ball_confidence
    c2 = f.step(1.0).ball_confidence
    assert c0 == pytest.approx(1.0)
    assert c0 > c1 > c2 > 0.0
    lost = f.step(2.5)
    assert lost.ball_confidence == 0.0  # 2 s time-out (Falcons)
    assert np.allclose(lost.ball_pos_fcs, [1.0, 1.0]) and lost.ball_owner == -1  # last seen


def test_teammate_with_marker_never_opponent_and_owner():
    f = StationFusion(0)
    me = Observation(0, 0, 0.0, np.zeros(3))
    seen = obstacle_rows([[1.0, 0.0], [-1.0, 0.0]], 1.0, 0.05, team=[0, 1])  # mate, opponent
    ball = ball_rows([-0.7, 0.0], 0.7, 0.04)
    for k in range(5):
        f.add(Observation(0, 0, k / 30, np.zeros(3), obstacles=seen, balls=ball))
        f.add(Observation(1, 0, k / 30, np.array([1.0, 0.0, 0.0])))
        w = f.step(k / 30)
    assert len(w.opponents) == 1
    assert np.allclose(w.opponents.pos_fcs[0], [-1.0, 0.0], atol=0.05)
    assert w.teammates.robot == (0, 1)
    assert w.ball_owner == 1  # the opponent is nearer the ball
    del me


def test_wrong_team_rejected():
    f = StationFusion(1)
    with pytest.raises(FusionError, match="team 0"):
        f.add(Observation(3, 0, 0.0, np.zeros(3)))


def test_deterministic_for_seed():
    a = _run(11, 3.0)[1]
    b = _run(11, 3.0)[1]
    assert np.array_equal(a, b)


def _mirror(o: Observation, team: int) -> Observation:
    """The point reflection of an observation about the centre spot, sent by ``team``."""
    pose = o.pose_fcs * [-1, -1, 1] + [0, 0, np.pi]
    pose[2] = np.pi - np.mod(np.pi - pose[2], 2 * np.pi)

    def rows(a: np.ndarray) -> np.ndarray:  # positions mirrored, lines of sight turned by pi
        a = a * ([-1, -1] + [1] * (a.shape[1] - 2))
        a[:, COL_BEARING] = np.pi - np.mod(np.pi - (a[:, COL_BEARING] + np.pi), 2 * np.pi)
        return a

    return Observation(
        o.robot,
        team,
        o.t,
        pose,
        o.pose_cov,
        o.pose_confidence,
        o.velocity_fcs * [-1, -1, 1],
        rows(o.balls),
        rows(o.obstacles),
    )


def test_field_flip_symmetry():
    """Mirrored observations from the other team give the mirrored world model."""
    rng = np.random.default_rng(21)
    scene = make_scene(rng, 3.0)
    a, b = StationFusion(0), StationFusion(1)
    for i, t in enumerate(scene.t):
        for o in observe(scene, i, rng):
            a.add(o)
            b.add(_mirror(o, 1))
        wa, wb = a.step(float(t)), b.step(float(t))
        assert np.allclose(wa.ball_pos_fcs, -wb.ball_pos_fcs, atol=1e-9)
        assert np.allclose(wa.ball_vel_fcs, -wb.ball_vel_fcs, atol=1e-9)
        pa = np.array(sorted(map(tuple, wa.opponents.pos_fcs))).reshape(-1, 2)
        pb = np.array(sorted(map(tuple, -wb.opponents.pos_fcs))).reshape(-1, 2)
        assert pa.shape == pb.shape and np.allclose(pa, pb, atol=1e-9)


def test_slow_ball_predicted_to_the_cycle_time():
    """Sightings arrive 2 cycles (67 ms) after capture; a ball rolling at 0.2 m/s must be
    reported where it is at the cycle, not where it was seen (1.3 cm behind). The sightings
    say what their error is (3 mm, white; exact poses reported as such): a filter told 10 cm
    pose errors (the default covariance) rightly doubts the velocity and does not extrapolate."""
    rng = np.random.default_rng(4)
    cov = np.diag([1e-8, 1e-8, 1e-10])
    f = StationFusion(0, FusionParams.for_field(6.0, 4.0, 4))
    v = np.array([0.2, -0.1])
    errs = []
    for k in range(120):
        t = k / 30
        if k >= 2:  # the frames captured two cycles ago arrive now
            tc = (k - 2) / 30
            for r, pos in enumerate(([-1.0, 0.0], [1.0, 1.0], [0.0, -1.5])):
                ball = np.array([0.5, 0.2]) + v * tc
                d = float(np.hypot(*(ball - pos)))
                z = ball + rng.normal(0, 0.003, 2)
                f.add(
                    Observation(
                        r,
                        0,
                        tc,
                        np.array([*pos, 0.0]),
                        pose_cov=cov,
                        balls=ball_rows(z, d, 0.003),
                    )
                )
        w = f.step(t)
        if k >= 60:
            errs.append(float(np.hypot(*(w.ball_pos_fcs - (np.array([0.5, 0.2]) + v * t)))))
    # metres; without the prediction 0.2 * 0.067 * 1.1 = 1.5 cm. The velocity (0.22 m/s, its
    # sigma 4 cm/s) is moved on shrunk by its significance: 4.0 mm, 3.7 mm in full.
    assert np.median(errs) < 0.0045


def test_nearest_distance_is_pythons_min() -> None:
    """The owner test's nearest robot: ``min`` of the distances to the bit, NaN first or
    later, no rows (inf)."""
    rng = np.random.default_rng(3)
    for k in range(500):
        rows = rng.uniform(-5, 5, (int(rng.integers(0, 6)), 3)).tolist()
        bx, by = (math.nan, 0.0) if k % 25 == 0 else rng.uniform(-5, 5, 2).tolist()
        if rows and k % 7 == 0:
            rows[int(rng.integers(0, len(rows)))][0] = math.nan
        want = min((math.hypot(x - bx, y - by) for x, y, _ in rows), default=math.inf)
        got = _nearest_distance(rows, bx, by)
        assert got == want or (math.isnan(got) and math.isnan(want))


def test_newest_report_per_robot_is_the_one_by_one_record() -> None:
    """The teammates' records after a cycle of several reports per robot (the newest of a
    robot offered alone) are those that offering every report in time order leaves: the
    same observation, frame row and matching row per robot, over cycles with reports late,
    repeated at one time, and older than the record."""
    from omnisoccer.worldmodel.frames import FrameBatch
    from omnisoccer.worldmodel.fusion import _TIME_ROBOT

    rng = np.random.default_rng(17)
    fusion = StationFusion(0, FusionParams.for_field(6.0, 4.0, 4))
    ref = StationFusion(0, FusionParams.for_field(6.0, 4.0, 4))
    t = 0.0
    for cycle in range(200):
        t += 1 / 30
        obs = []
        for _ in range(int(rng.integers(0, 9))):
            robot = int(rng.integers(0, 4))
            at = t - float(rng.choice([0.0, 0.0, 0.033, 0.1, 0.5]))  # late, repeated, old
            pose = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-3, 3)])
            obs.append(Observation(robot=robot, team=0, t=at, pose_fcs=pose))
        ready = sorted(obs, key=_TIME_ROBOT)
        frames = FrameBatch.of(ready) if ready else None
        fusion._update_teammates(frames, t, {})
        if frames is not None:
            for o, r in zip(frames.obs, frames.rows, strict=True):
                ref._take_report(o, r)
        ref._drop_silent(t, {})
        assert fusion.mates.keys() == ref.mates.keys(), cycle
        for rid, m in ref.mates.items():
            got = fusion.mates[rid]
            assert got.obs is m.obs and (got.info, got.known, got.role) == (m.info, m.known, m.role)
