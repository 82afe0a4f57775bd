"""The station's ball filter with one pose-error offset per robot (accuracy in matches)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.typing import NDArray

from omnisoccer.net.messages import Observation, ball_rows
from omnisoccer.worldmodel import BallTracker, CvParams, FusionParams, StationFusion
from omnisoccer.worldmodel.frames import FrameBatch, ball_sightings
from omnisoccer.worldmodel.kalman import TrackerError
from omnisoccer.worldmodel.offsets import OffsetBallFilter


def test_without_pose_variance_it_is_the_plain_filter():
    """Zero offset variance: exactly BallTracker on the same sightings (a rolling ball, a kick)."""
    rng = np.random.default_rng(3)
    params = CvParams(accel_sigma=0.5)
    a, b = OffsetBallFilter(params), BallTracker(params)
    for k in range(300):
        t = k / 30
        truth = (0.5 * t, 0.2) if t < 5 else (2.5 + 3.0 * (t - 5), 0.2 - 1.0 * (t - 5))
        z = (truth[0] + rng.normal(0, 0.01), truth[1] + rng.normal(0, 0.01))
        assert a.update(t, z, 0.01, robot=k % 3, var=0.0) == b.update(t, z, 0.01, "own")
        assert a.pos == pytest.approx(b.pos, abs=1e-9)
        assert a.vel == pytest.approx(b.vel, abs=1e-9)
        assert a.sigma == pytest.approx(b.sigma, rel=1e-9)
    assert a.position_at(10.1) == pytest.approx(b.position_at(10.1), abs=1e-9)


def test_a_robots_steady_offset_is_told_from_the_ball():
    """Three robots see a resting ball; robot 0's pose is 2 cm off in x all along. The filter
    puts that on robot 0's offset: the ball ends up where the robots' offsets (equal prior
    variance) average out, a third of the 2 cm, not wherever robot 0's frames pull it."""
    f = OffsetBallFilter(CvParams(accel_sigma=0.2), tau=5.0)
    rng = np.random.default_rng(4)
    for k in range(900):
        t = k / 90
        r = k % 3
        z = (1.0 + (0.02 if r == 0 else 0.0) + rng.normal(0, 0.001), 2.0 + rng.normal(0, 0.001))
        f.update(t, z, 0.001, robot=r, var=0.01**2)
    assert f.pos[0] - 1.0 == pytest.approx(0.02 / 3, abs=0.002)
    assert f.pos[1] - 2.0 == pytest.approx(0.0, abs=0.002)
    assert f.offset(0)[0] - f.offset(1)[0] == pytest.approx(0.02, abs=0.002)
    assert f.offset(1)[0] == pytest.approx(f.offset(2)[0], abs=0.001)
    assert f.offset(7) == (0.0, 0.0)  # never seen


def test_offsets_beat_a_white_noise_filter_on_correlated_pose_errors():
    """Four robots, pose errors that drift (AR(1), 5 mm, 0.5 s) and white vision noise of
    1 mm: tracking the offsets beats treating each robot's error as white, on the same
    sightings, and beats the best single robot's own filter."""
    rng = np.random.default_rng(5)
    dt, tau, s_pose, s_vis = 1 / 30, 0.5, 0.005, 0.001
    phi = math.exp(-dt / tau)
    off = rng.normal(0, s_pose, (4, 2))
    params = CvParams(accel_sigma=0.2)
    fused, white = OffsetBallFilter(params, tau), BallTracker(params)
    own = [BallTracker(params) for _ in range(4)]
    err_f, err_w, err_own = [], [], [[] for _ in range(4)]
    for k in range(1800):
        t = k * dt
        off = phi * off + rng.normal(0, s_pose * math.sqrt(1 - phi * phi), (4, 2))
        for r in range(4):
            z = tuple(np.array([1.0, -1.0]) + off[r] + rng.normal(0, s_vis, 2))
            fused.update(t, z, s_vis, robot=r, var=s_pose**2)
            white.update(t, z, math.hypot(s_vis, s_pose), "own")
            own[r].update(t, z, math.hypot(s_vis, s_pose), "own")
        if k >= 60:
            err_f.append(math.hypot(fused.pos[0] - 1.0, fused.pos[1] + 1.0))
            err_w.append(math.hypot(white.pos[0] - 1.0, white.pos[1] + 1.0))
            for r in range(4):
                err_own[r].append(math.hypot(own[r].pos[0] - 1.0, own[r].pos[1] + 1.0))
    best_own = min(np.median(e) for e in err_own)
    assert np.median(err_f) <= 0.8 * best_own, (np.median(err_f), best_own)
    assert np.median(err_f) <= np.median(err_w) + 1e-4, (np.median(err_f), np.median(err_w))
    assert np.median(err_f) == pytest.approx(s_pose * 1.18 / 2, rel=0.35)  # ~ 4 robots' mean


def test_bad_sightings_raise():
    f = OffsetBallFilter(CvParams())
    with pytest.raises(TrackerError, match="bad sighting"):
        f.update(0.0, (math.nan, 0.0), 0.01, robot=0, var=0.0)
    with pytest.raises(TrackerError, match="bad sighting"):
        f.update(0.0, (0.0, 0.0), 0.01, robot=0, var=-1.0)
    with pytest.raises(TrackerError, match="tau"):
        OffsetBallFilter(CvParams(), tau=0.0)


def test_sighting_noise_from_its_own_covariance_pose_and_motion():
    """The white part is the covariance the sighting carries (its camera's sigmas along and
    across the line of sight, rotated into the field frame) plus the white share of the pose
    variance; the offset variance the rest of it (the reported pose covariance scaled to the
    localizer's real error) plus the robot's motion over a pose time-stamp error. The station
    has no camera noise model of its own."""
    params = FusionParams(pose_sigma_scale=0.5, pose_white_share=0.2, pose_time_sigma_s=0.002)
    f = StationFusion(0, params)
    cov = np.diag([0.004**2, 0.003**2, 0.002**2])
    sr, st, b = 0.03, 0.01, math.pi / 3  # seen along 60 deg
    ball = ball_rows([1.5, 2.6], 3.0, 0.1, 0.9, bearing=b, sigma_radial=sr, sigma_tangential=st)
    still = Observation(0, 0, 0.0, np.zeros(3), pose_cov=cov, balls=ball)
    moving = Observation(
        0, 0, 0.0, np.zeros(3), pose_cov=cov, velocity_fcs=np.array([2.0, 0.0, 1.0]), balls=ball
    )

    def noise(params: FusionParams, obs: Observation) -> NDArray[np.float64]:
        (row,) = ball_sightings(FrameBatch.of([obs]), params)  # [frame, x, y, sigma, var, R]
        return row

    row = noise(params, still)
    var_pose = 0.5 * (0.004**2 + 0.003**2) + 9.0 * 0.002**2  # reported, m^2
    pose = 0.25 * var_pose  # scaled by 0.5^2 to the real error
    assert row[3] == pytest.approx(math.sqrt((sr * sr + st * st) / 2 + 0.2 * pose), rel=1e-9)
    assert row[4] == pytest.approx(0.8 * pose, rel=1e-9)
    rot = np.array([[math.cos(b), -math.sin(b)], [math.sin(b), math.cos(b)]])
    want = rot @ np.diag([sr * sr, st * st]) @ rot.T + 0.2 * pose * np.eye(2)
    np.testing.assert_allclose(row[5:], [want[0, 0], want[0, 1], want[1, 1]], rtol=1e-9)
    assert noise(params, moving)[4] - row[4] == pytest.approx(
        0.002**2 * (4.0 + 9.0 * 1.0), rel=1e-9
    )
    iso = noise(dataclasses.replace(params, isotropic_sightings=True), still)
    assert iso[3] == row[3] and iso[5:].tolist() == [row[3] ** 2, 0.0, row[3] ** 2]
    assert f.params is params


def test_learns_the_pose_time_stamp_error_from_a_moving_robot():
    """Two robots stand, one drives a circle at 1.5 m/s; every pose lags by 4 ms, so the
    driving robot sees the resting ball 4 ms x its velocity off. The filter learns the lag
    and keeps the ball where the standing robots put it."""
    rng = np.random.default_rng(6)
    lag, s_vis = 0.004, 0.0005
    learn = OffsetBallFilter(CvParams(accel_sigma=0.2), tau=0.5, lag_sigma=0.005)
    blind = OffsetBallFilter(CvParams(accel_sigma=0.2), tau=0.5)  # no lag state
    err_l, err_b = [], []
    for k in range(900):
        t = k / 30
        u = (1.5 * math.cos(t), 1.5 * math.sin(t))
        for r, (ux, uy) in enumerate([(0.0, 0.0), (0.0, 0.0), u]):
            z = (2.0 - lag * ux + rng.normal(0, s_vis), 1.0 - lag * uy + rng.normal(0, s_vis))
            learn.update(t, z, s_vis, robot=r, var=0.002**2, robot_vel=(ux, uy))
            blind.update(t, z, s_vis, robot=r, var=0.002**2, robot_vel=(ux, uy))
        if t > 10:
            err_l.append(math.hypot(learn.pos[0] - 2.0, learn.pos[1] - 1.0))
            err_b.append(math.hypot(blind.pos[0] - 2.0, blind.pos[1] - 1.0))
    assert learn.time_lag == pytest.approx(lag, abs=0.0005)
    assert blind.time_lag == 0.0
    assert np.median(err_l) < 0.5 * np.median(err_b), (np.median(err_l), np.median(err_b))
    assert np.median(err_l) < 0.001  # m


def _rest_then_roll(vel_significance: float) -> tuple[float, float]:
    """Three robots see a ball resting for 4 s, then rolling at 1 m/s for 2 s (white noise
    2 mm, 90 sightings a second); each cycle the filter is read 65 ms after its newest
    sighting, as at the station. Median error (m) at the read time while resting, rolling."""
    rng = np.random.default_rng(8)
    f = OffsetBallFilter(CvParams(accel_sigma=0.2), vel_significance=vel_significance)
    rest, roll = [], []
    for k in range(180):
        t = k / 30
        p = np.array([1.0 + max(0.0, t - 4.0), 0.5])
        for r in range(3):
            f.update(t, tuple(p + rng.normal(0, 0.002, 2)), 0.002, robot=r, var=0.0)
        tr = t + 0.065
        truth = np.array([1.0 + max(0.0, tr - 4.0), 0.5])
        e = float(np.hypot(*(np.array(f.position_at(tr)) - truth)))
        if 1.0 <= t < 4.0:
            rest.append(e)
        elif t >= 4.5:
            roll.append(e)
    return float(np.median(rest)), float(np.median(roll))


def test_insignificant_velocity_is_not_extrapolated():
    """A resting ball's velocity estimate is noise: read 65 ms on, the plain prediction moves
    the ball by it (2.6 mm), the significance-shrunk one much less (1.4 mm); a ball rolling at
    1 m/s (its velocity many sigmas from zero) is moved on nearly in full (2.7 against
    2.4 mm, not 6.5 cm behind)."""
    rest_plain, roll_plain = _rest_then_roll(0.0)
    rest_shrunk, roll_shrunk = _rest_then_roll(4.0)
    assert rest_shrunk < 0.6 * rest_plain, (rest_shrunk, rest_plain)
    assert roll_shrunk < 1.15 * roll_plain, (roll_shrunk, roll_plain)
    assert roll_shrunk < 0.004  # m
    with pytest.raises(TrackerError, match="vel_significance"):
        OffsetBallFilter(CvParams(), vel_significance=-1.0)
