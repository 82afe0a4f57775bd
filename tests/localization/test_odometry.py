"""Odometry: direct vs differential, free vs drive wheels, malformed frames."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omnisoccer.core.config import load_robot
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.localization import EncoderWheels, LocalizationInputError, Odometry
from tests.localization.loc_synth import sensor_run

ROBOT = load_robot("omni3")


def _errors(run, source, method):
    odo = Odometry(EncoderWheels.from_robot(ROBOT, source), method, run.poses[0])
    est = np.array([odo.update(f).state.pose for f in run.frames])
    pos = np.hypot(*(est[:, :2] - run.poses[:, :2]).T)
    head = np.degrees(np.abs(wrap_pi(est[:, 2] - run.poses[:, 2])))
    return pos, head


@pytest.fixture(scope="module")
def jittered():
    return sensor_run(ROBOT, 20.0, np.random.default_rng(1), stamp_jitter_s=0.0005, drive_slip=0.02)


def test_direct_free_wheels_follow_a_known_trajectory(jittered):
    pos, head = _errors(jittered, "free", "direct")
    assert pos.max() < 0.01  # m over 20 s and ~25 m of driving
    assert head.max() < 0.05  # deg: only quantisation


def test_direct_heading_is_r_sum_phi_over_3l(jittered):
    """theta = theta0 + r sum(phi_i) / (3 L) for three symmetric wheels (paper 6.1)."""
    fw = ROBOT.free_wheels
    odo = Odometry(EncoderWheels.from_robot(ROBOT, "free"), "direct", jittered.poses[0])
    for f in jittered.frames[:2001]:
        odo.update(f)
    phi = 2 * np.pi * jittered.frames[2000].free_ticks / fw.encoder_cpr
    expected = wrap_pi(jittered.poses[0, 2] + fw.radius * phi.sum() / (3 * fw.distance))
    assert abs(wrap_pi(odo.pose[2] - expected)) < 1e-9


def test_direct_heading_beats_differential_under_timing_jitter(jittered):
    _, head_direct = _errors(jittered, "free", "direct")
    _, head_diff = _errors(jittered, "free", "differential")
    rms = lambda a: float(np.sqrt(np.mean(a * a)))  # noqa: E731
    assert rms(head_diff) > 10 * rms(head_direct)
    assert head_diff.max() > 1.0  # deg: 0.5 ms stamp jitter at 200 Hz is a 2 % scale error


def test_without_jitter_the_two_methods_agree():
    run = sensor_run(ROBOT, 10.0, np.random.default_rng(2))
    p_direct, h_direct = _errors(run, "free", "direct")
    p_diff, h_diff = _errors(run, "free", "differential")
    assert np.max(np.abs(p_diff - p_direct)) < 0.002
    assert np.max(np.abs(h_diff - h_direct)) < 0.01


def test_free_wheels_drift_at_least_3x_less_than_slipping_drive_wheels(jittered):
    p_free, _ = _errors(jittered, "free", "direct")
    p_drive, _ = _errors(jittered, "drive", "direct")
    assert p_drive[-1] > 3 * p_free[-1]
    assert np.sqrt(np.mean(p_drive**2)) > 3 * np.sqrt(np.mean(p_free**2))


@pytest.mark.parametrize("method", ["direct", "differential"])
@pytest.mark.parametrize(
    ("name", "corrupt"),
    [
        ("nan_ticks", lambda f: replace(f, free_ticks=np.array([1.0, np.nan, 3.0]))),
        ("inf_ticks", lambda f: replace(f, free_ticks=np.array([np.inf, 0.0, 0.0]))),
        ("short_ticks", lambda f: replace(f, free_ticks=np.array([1, 2]))),
        ("time_backwards", lambda f: replace(f, t=f.t - 1.0)),
        ("nan_time", lambda f: replace(f, t=float("nan"))),
        ("encoder_glitch", lambda f: replace(f, free_ticks=f.free_ticks + 10**7)),
    ],
)
def test_malformed_frames_are_rejected_and_change_nothing(jittered, method, name, corrupt):
    odo = Odometry(EncoderWheels.from_robot(ROBOT, "free"), method, jittered.poses[0])
    for f in jittered.frames[:100]:
        odo.update(f)
    before = odo.state
    with pytest.raises(LocalizationInputError):
        odo.update(corrupt(jittered.frames[100]))
    assert odo.state is before
    assert odo.rejected == 1
    odo.update(jittered.frames[100])  # the next good frame is fused normally
    assert odo.state.t == jittered.frames[100].t


def test_drive_wheel_set_and_bad_method():
    wheels = EncoderWheels.from_robot(ROBOT, "drive")
    assert wheels.source == "drive" and wheels.n == 3
    with pytest.raises(ValueError, match="method"):
        Odometry(wheels, "midpoint")  # type: ignore[arg-type]
