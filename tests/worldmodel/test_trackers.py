"""Ball Kalman filter and local world model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.net.messages import (
    COL_BEARING,
    COL_SIGMA,
    COL_SIGMA_RADIAL,
    COL_SIGMA_TANGENTIAL,
    COL_TEAM,
    Observation,
    WorldModel,
    ball_rows,
)
from omnisoccer.worldmodel import (
    BallTracker,
    LocalWorldModel,
    SensorModel,
    SensorModelError,
    TrackerError,
    cambada_sigma,
    observation_from_detections,
)


def test_cambada_sigma_values():
    # REFERENCES.md: about 4 cm at 1 m, 10 cm at 3 m, 24 cm at 5 m
    assert cambada_sigma(1.0) == pytest.approx(0.039, abs=1e-9)
    assert cambada_sigma(3.0) == pytest.approx(0.099, abs=1e-9)
    assert cambada_sigma(5.0) == pytest.approx(0.239, abs=1e-9)


def _rolling(seed: int, n: int = 300, sigma: float = 0.1):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30
    truth = np.column_stack([-3 + 2.0 * t, 1 - 0.5 * t])
    z = truth + rng.normal(0, sigma, truth.shape)
    return t, truth, z


def test_cv_filter_beats_raw_and_estimates_velocity():
    t, truth, z = _rolling(1)
    f = BallTracker()
    est = []
    for ti, zi in zip(t, z, strict=True):
        f.update(float(ti), (zi[0], zi[1]), 0.1)
        est.append(f.pos)
    err = np.linalg.norm(np.array(est) - truth, axis=1)[30:]
    raw = np.linalg.norm(z - truth, axis=1)[30:]
    assert np.median(err) < 0.7 * np.median(raw)  # tuned to follow kicks (4 m/s^2)
    assert np.allclose(f.vel_smooth, [2.0, -0.5], atol=0.3)


def test_cv_filter_matches_4x4_kalman():
    """The shared-covariance filter equals a textbook 4-state Kalman filter."""
    t, _, z = _rolling(2, 60)
    f = BallTracker()
    q = f.params.accel_sigma**2
    x = P = None
    for ti, zi in zip(t, z, strict=True):
        f.update(float(ti), (zi[0], zi[1]), 0.1)
        if x is None:
            x = np.array([zi[0], zi[1], 0.0, 0.0])
            P = np.diag([0.01, 0.01, f.params.init_vel_sigma**2, f.params.init_vel_sigma**2])
            last = ti
            continue
        dt = ti - last
        last = ti
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        Q1 = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = Q1
        Q[np.ix_([1, 3], [1, 3])] = Q1
        x, P = F @ x, F @ P @ F.T + Q
        H = np.eye(2, 4)
        S = H @ P @ H.T + 0.01 * np.eye(2)
        K = P @ H.T @ np.linalg.inv(S)
        x, P = x + K @ (zi - H @ x), (np.eye(4) - K @ H) @ P
    assert np.allclose(f.x, x, atol=1e-9)
    assert np.isclose(f.P[0, 0], P[0, 0]) and np.isclose(f.P[1, 1], P[2, 2])


def test_gate_rejects_single_outlier_and_restarts_after_kick():
    f = BallTracker()
    for k in range(30):
        f.update(k / 30, (0.0, 0.0), 0.05)
    assert not f.update(30 / 30, (3.0, 0.0), 0.05)  # 3 m jump in one frame: outlier
    assert np.hypot(*f.pos) < 0.05
    # a kick: the ball leaves at 6 m/s; two consistent outliers restart the filter
    accepted = [f.update((31 + k) / 30, (0.2 * (k + 1), 0.0), 0.05) for k in range(4)]
    assert any(accepted)
    assert f.vel[0] == pytest.approx(6.0, abs=1.5)


def test_source_change_resets():
    f = BallTracker()
    for k in range(10):
        f.update(k / 30, (float(k) * 0.1, 0.0), 0.05, "own")
    f.update(10 / 30, (2.0, 2.0), 0.2, "team")
    assert f.source == "team" and f.pos == [2.0, 2.0] and f.vel == [0.0, 0.0]


def test_bad_measurement_raises():
    with pytest.raises(TrackerError, match="sigma"):
        BallTracker().update(0.0, (0.0, 0.0), -1.0)


def test_observation_from_detections_frames():
    det = Detections(
        t=1.0,
        balls=(BallDetection(bearing=0.0, distance=1.0),),
        obstacles=(ObstacleDetection(np.pi / 2, 2.0, 0.5, team="magenta"),),
    )
    obs = observation_from_detections(3, 0, det, [1.0, 2.0, np.pi / 2], np.eye(3) * 1e-4)
    assert np.allclose(obs.balls[0, :2], [1.0, 3.0])  # 1 m ahead, facing +y
    assert np.allclose(obs.obstacles[0, :2], [-1.0, 2.0])
    assert obs.obstacles[0, COL_TEAM] == 1
    # the camera's sigmas from the robot's sensor model (the shipped calibration), the line
    # of sight's bearing in the field frame, and the isotropic sigma with the pose error
    shipped = SensorModel.shipped()
    sr, st = shipped.ball_sigmas(1.0)
    ball, obst = obs.balls[0], obs.obstacles[0]
    assert (ball[COL_SIGMA_RADIAL], ball[COL_SIGMA_TANGENTIAL]) == (sr, st)
    assert ball[COL_BEARING] == pytest.approx(np.pi / 2) and obst[COL_BEARING] == pytest.approx(
        np.pi
    )
    assert ball[COL_SIGMA] == pytest.approx(np.sqrt((sr**2 + st**2) / 2 + 1e-4 + 1e-4))
    assert (obst[COL_SIGMA_RADIAL], obst[COL_SIGMA_TANGENTIAL]) == shipped.obstacle_sigmas(2.0)
    # another robot's belief: CAMBADA's law and 1 deg bearings, 12.6 cm and 6.1 cm at 3.5 m
    law = SensorModel.from_law((0.01, -0.01, 0.039), np.radians(1.0))
    far = Detections(t=1.0, balls=(BallDetection(bearing=0.0, distance=3.5),))
    row = observation_from_detections(3, 0, far, [0, 0, 0], np.eye(3) * 1e-4, sensor=law).balls[0]
    assert row[COL_SIGMA_RADIAL] == pytest.approx(cambada_sigma(3.5), rel=1e-3)
    assert row[COL_SIGMA_TANGENTIAL] == pytest.approx(3.5 * np.radians(1.0))


def test_sensor_model_refuses_bad_tables():
    """A malformed sensor model is refused with the field, its value and the reason."""
    good = SensorModel.shipped()
    with pytest.raises(SensorModelError, match=r"ball_sigma_d .* equal, non-empty"):
        dataclasses.replace(good, ball_sigma_d=(1.0,))
    with pytest.raises(SensorModelError, match=r"ball_bearing_sigma = -0\.1: must be finite"):
        dataclasses.replace(good, ball_bearing_sigma=-0.1)
    with pytest.raises(SensorModelError, match=r"obstacle_sigma_d = .*must not decrease"):
        dataclasses.replace(good, obstacle_sigma_d=good.obstacle_sigma_d[::-1])
    with pytest.raises(SensorModelError, match=r"ball_sigma_m = .*must be > 0"):
        dataclasses.replace(good, ball_sigma_m=(0.0,) * len(good.ball_sigma_m))
    with pytest.raises(SensorModelError, match=r"ball_tangential_m = \(0.1,\): empty, or one"):
        dataclasses.replace(good, ball_tangential_m=(0.1,))


def test_the_shipped_belief():
    """The shipped calibration for the ball; an obstacle's centre 1.5x CAMBADA's law in
    every direction (the calibration's robot sigma leaves out merges and half-hidden bodies)."""
    shipped, cal = SensorModel.shipped(), SensorModel.load()
    assert shipped.ball_sigmas(3.5) == cal.ball_sigmas(3.5)
    assert shipped.obstacle_sigmas(3.5) == pytest.approx((1.5 * cambada_sigma(3.5),) * 2)
    assert cal.obstacle_sigmas(3.5)[0] < 0.05  # the calibration's: a lone robot, 3.4 cm


def test_observation_pose_moved_back_to_capture_time():
    """A frame captured at t = 1.0 and placed with the pose of t = 1.04: the robot drove
    +x at 2 m/s and turned at 2 rad/s meanwhile."""
    det = Detections(t=1.0, balls=(BallDetection(bearing=0.0, distance=3.0),))
    vel = (2.0, 0.0, 2.0)
    now = observation_from_detections(
        0, 0, det, [0.08, 0.0, 0.08], np.eye(3) * 1e-4, velocity_fcs=vel
    )
    fixed = observation_from_detections(
        0, 0, det, [0.08, 0.0, 0.08], np.eye(3) * 1e-4, velocity_fcs=vel, pose_t=1.04
    )
    assert np.allclose(fixed.balls[0, :2], [3.0, 0.0], atol=1e-9)  # where it really was
    assert np.hypot(*(now.balls[0, :2] - [3.0, 0.0])) > 0.24  # 8 cm along, 24 cm across
    assert np.allclose(fixed.pose_fcs, [0.0, 0.0, 0.0], atol=1e-9)


def _world(t: float, ball=(1.0, 0.0)) -> WorldModel:
    return WorldModel(
        team=0,
        t=t,
        ball_pos_fcs=np.array(ball),
        ball_confidence=1.0,
        ball_sigma=0.05,
        source="fused",
    )


def test_local_model_uses_fused_when_fresh_and_local_when_stale():
    lw = LocalWorldModel(robot=0, team=0)
    lw.receive(_world(0.0, ball=(1.0, 0.0)))
    obs = Observation(0, 0, 0.1, np.zeros(3))
    lw.observe(obs)
    w = lw.current(0.2)
    assert w.source == "fused" and np.allclose(w.ball_pos_fcs, [1.0, 0.0])
    # the station falls silent; the robot keeps tracking the ball itself
    for k in range(10):
        b = ball_rows([-2.0, 1.0], 2.2, 0.06)
        lw.observe(Observation(0, 0, 1.0 + k / 30, np.zeros(3), balls=b))
    w = lw.current(1.3)
    assert w.source == "local"
    assert np.allclose(w.ball_pos_fcs, [-2.0, 1.0], atol=0.05)
    assert w.teammates.robot == (0,)


def test_local_model_prefers_own_ball_within_5m():
    lw = LocalWorldModel(robot=0, team=0)
    lw.receive(_world(1.0, ball=(3.0, 0.0)))
    b = ball_rows([2.0, 0.0], 2.0, 0.05)
    lw.observe(Observation(0, 0, 1.0, np.zeros(3), balls=b))
    w = lw.current(1.05)
    assert w.source == "fused" and np.allclose(w.ball_pos_fcs, [2.0, 0.0], atol=0.01)
