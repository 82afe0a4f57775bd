"""The Localizer on synthetic streams: accuracy, kidnapping, outliers, malformed input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.localization import Localizer
from omnisoccer.localization.pose_filter import compose
from omnisoccer.sim.camera.synthetic import SyntheticDetector
from tests.localization.loc_synth import sensor_run

ROBOT = load_robot("omni3")


def _rigid(poses, pivot_pose, target_pose):
    """Move a trajectory so that ``pivot_pose`` lands on ``target_pose`` (a kidnapping)."""
    d = wrap_pi(target_pose[2] - pivot_pose[2])
    c, s = np.cos(d), np.sin(d)
    rel = poses[:, :2] - pivot_pose[:2]
    xy = np.column_stack([c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]])
    return np.column_stack([xy + target_pose[:2], wrap_pi(poses[:, 2] + d)])


def _run(preset, seconds=12.0, kidnap_at=None, kidnap_to=None, outliers=0.0, seed=0):
    geo = FieldGeometry(load_field(preset))
    rng = np.random.default_rng(seed)
    run = sensor_run(ROBOT, seconds, rng, stamp_jitter_s=0.0005, start=(-1.0, -0.5, 0.3))
    truth = run.poses.copy()
    if kidnap_at is not None:
        # Carried to ``kidnap_to`` (x, y) with its heading turned by at most 0.1 rad.
        k0 = round(kidnap_at / 0.005)
        to = np.array([kidnap_to[0], kidnap_to[1], truth[k0, 2] + 0.08])
        truth[k0:] = _rigid(truth[k0:], truth[k0], to)
    det = SyntheticDetector(geo, np.random.default_rng(seed + 1))
    bad = SyntheticDetector(geo, np.random.default_rng(seed + 2))
    r_out = np.random.default_rng(seed + 3)
    clean = Localizer(geo, ROBOT, np.random.default_rng(seed + 4), truth[0])
    dirty = Localizer(geo, ROBOT, np.random.default_rng(seed + 5), truth[0])
    queue, est, shift = [], [], []
    for k, frame in enumerate(run.frames):
        now = run.t[k]
        assert clean.on_sensor_frame(frame, now=now) and dirty.on_sensor_frame(frame, now=now)
        if k % 7 == 0:
            d = det.detect(truth[k], now)
            d_bad = d
            if r_out.random() < outliers:
                a, r = r_out.uniform(-np.pi, np.pi), r_out.uniform(0.5, 3.0)
                d_bad = bad.detect(truth[k] + [r * np.cos(a), r * np.sin(a), 0.0], now)
            queue.append((d, d_bad))
        while queue and queue[0][0].t <= now - 0.1 + 1e-9:
            d, d_bad = queue.pop(0)
            clean.on_detections(d, now=now)
            dirty.on_detections(d_bad, now=now)
        est.append(clean.estimate().pose)
        shift.append(np.hypot(*(dirty.estimate().pose[:2] - est[-1][:2])))
    est = np.array(est)
    err = np.hypot(*(est[:, :2] - truth[:, :2]).T)
    herr = np.degrees(np.abs(wrap_pi(est[:, 2] - truth[:, 2])))
    return run.t, err, herr, np.array(shift), clean


@pytest.mark.parametrize("preset", ["persia2003", "msl2024"])
def test_fused_accuracy_on_a_synthetic_course(preset):
    _, err, herr, _, loc = _run(preset)
    assert np.sqrt(np.mean(err**2)) < 0.05
    assert np.sqrt(np.mean(herr**2)) < 1.5
    assert err.max() < 0.25
    assert not loc.lost and loc.estimate().confidence > 0.5


@pytest.mark.parametrize("preset", ["persia2003", "msl2024"])
def test_kidnapped_robot_relocalizes_within_2_s(preset):
    t, err, _, _, loc = _run(preset, seconds=9.0, kidnap_at=5.0, kidnap_to=(3.5, 2.0))
    k0 = round(5.0 / 0.005)
    assert err[k0] > 3.0  # moved 3 m or more
    back = np.flatnonzero(err[k0:] < 0.2)
    assert len(back) and (t[k0 + back[0]] - t[k0]) < 2.0
    assert np.all(err[k0 + back[0] :] < 0.25)
    assert loc.relocalizations == 1


@pytest.mark.parametrize("preset", ["persia2003", "msl2024"])
def test_twenty_percent_wrong_fixes_move_the_estimate_less_than_10_cm(preset):
    """Once the filter has converged (after 1 s; before, its 10 cm start-up uncertainty lets
    a 0.5 m outlier through the gate, which nothing can tell from a true fix)."""
    t, err, _, shift, _ = _run(preset, outliers=0.2)
    assert shift[t >= 1.0].max() < 0.10
    assert np.sqrt(np.mean(err**2)) < 0.05


def _started(preset="persia2003"):
    geo = FieldGeometry(load_field(preset))
    run = sensor_run(ROBOT, 1.0, np.random.default_rng(0))
    loc = Localizer(geo, ROBOT, np.random.default_rng(1), run.poses[0])
    for f in run.frames[:150]:
        assert loc.on_sensor_frame(f, now=f.t)
    return geo, run, loc


@pytest.mark.parametrize(
    ("name", "corrupt"),
    [
        ("nan_ticks", lambda f: replace(f, free_ticks=np.array([1.0, np.nan, 3.0]))),
        ("future_frame", lambda f: replace(f, t=f.t + 10.0)),
        ("stale_frame", lambda f: replace(f, t=f.t - 0.5)),
    ],
)
def test_malformed_sensor_frames_are_rejected_not_fused(name, corrupt):
    _, run, loc = _started()
    before = loc.estimate()
    frame = run.frames[150]
    assert not loc.on_sensor_frame(corrupt(frame), now=frame.t)
    after = loc.estimate()
    assert np.array_equal(before.pose, after.pose) and before.t == after.t
    assert loc.rejected_sensor_frames == 1 and loc.last_rejection
    assert loc.on_sensor_frame(frame, now=frame.t)  # the real frame still goes in


def test_a_future_frame_without_a_clock_is_dropped_but_a_real_pause_is_accepted():
    _, run, loc = _started()
    frames = run.frames
    assert not loc.on_sensor_frame(replace(frames[150], t=frames[150].t + 100.0))
    assert "held" in loc.last_rejection
    for f in frames[150:160]:  # the stream goes on as if nothing happened
        assert loc.on_sensor_frame(f)
    assert loc.estimate().t == frames[159].t
    # A real 2 s pause: the first frame after it is held, the second confirms it.
    later = [replace(f, t=f.t + 2.0) for f in frames[160:170]]
    assert not loc.on_sensor_frame(later[0])
    assert loc.on_sensor_frame(later[1])
    assert loc.estimate().t == later[1].t
    assert all(loc.on_sensor_frame(f) for f in later[2:])


def test_malformed_detections_are_rejected_not_fused():
    geo, run, loc = _started()
    det = SyntheticDetector(geo, np.random.default_rng(2)).detect(run.poses[140], run.t[140])
    before = loc.estimate().pose
    future = replace(det, t=run.t[149] + 1.0)
    assert loc.on_detections(future, now=run.t[149]).rejected
    nan_pts = det.line_points_rcs.copy()
    nan_pts[3, 0] = np.nan
    assert "NaN" in loc.on_detections(replace(det, line_points_rcs=nan_pts)).rejected
    assert np.array_equal(loc.estimate().pose, before)
    assert loc.rejected_detections == 2
    report = loc.on_detections(det, now=run.t[149])
    assert not report.rejected and any(r.accepted for r in report.results.values())


def test_global_localization_from_an_unknown_start():
    geo = FieldGeometry(load_field("persia2003"))
    run = sensor_run(ROBOT, 2.0, np.random.default_rng(0), start=(2.0, 1.0, 0.5))
    det = SyntheticDetector(geo, np.random.default_rng(3))
    loc = Localizer(geo, ROBOT, np.random.default_rng(4), pose=None)
    assert loc.lost and loc.estimate().confidence == 0.0
    for k, f in enumerate(run.frames):
        loc.on_sensor_frame(f)
        if k % 7 == 0:
            loc.on_detections(det.detect(run.poses[k], run.t[k]))
    est = loc.estimate()
    assert not est.lost
    assert np.hypot(*(est.pose[:2] - run.poses[-1, :2])) < 0.1
    assert compose(np.zeros(3), np.zeros(3)).shape == (3,)


def test_estimate_is_made_once_per_change_and_read_only():
    geo, run, loc = _started()
    first = loc.estimate()
    assert loc.estimate() is first  # nothing changed: the same object
    assert np.array_equal(first.pose, loc.ekf.x) and np.array_equal(first.cov, loc.ekf.P)
    with pytest.raises(ValueError, match="read-only"):
        first.pose[0] = 1.0
    assert loc.on_sensor_frame(run.frames[150], now=run.t[150])
    second = loc.estimate()
    assert second is not first and second.t == run.t[150] and first.t == run.t[149]
    assert np.array_equal(second.pose, loc.ekf.x)
    assert second.confidence == pytest.approx(loc.ekf.confidence)
    det = SyntheticDetector(geo, np.random.default_rng(2)).detect(run.poses[145], run.t[145])
    assert any(r.accepted for r in loc.on_detections(det, now=run.t[150]).results.values())
    third = loc.estimate()
    assert third is not second and not np.array_equal(third.pose, second.pose)
    loc.lost = True  # the lost flag alone changes the estimate too
    assert loc.estimate().lost and loc.estimate().confidence == 0.0


def test_warm_up_loads_each_kernel_of_play_in_its_one_variant():
    """warm_up_localizer reaches the kernels play reaches only later (accepted fixes and their
    replay, triangulation, inflation, relocalization and its candidates' motion), and calls on
    read-only inputs, as decoded messages bring, add no second compiled variant."""
    from omnisoccer.localization import line_matching, pose_filter, triangulation
    from omnisoccer.localization.relocalization import global_hypotheses
    from omnisoccer.runtime.warm import warm_up_localizer

    geo = FieldGeometry(load_field("persia2003"))
    warm_up_localizer(geo, ROBOT)
    kernels = [
        *(pose_filter._correct, pose_filter._replay, pose_filter._inflate, pose_filter._motion),
        *(triangulation._triangulate_fix, line_matching._fit, line_matching.batch_errors),
    ]
    assert [len(k.signatures) for k in kernels] == [1] * len(kernels)
    pts = SyntheticDetector(geo, np.random.default_rng(1)).detect([1.0, 0.5, 0.2], 0.0)
    q = pts.line_points_rcs[:40].copy()
    q.setflags(write=False)
    loc = Localizer(geo, ROBOT, np.random.default_rng(2), np.array([1.0, 0.5, 0.2]))
    ekf = loc.ekf
    for k in range(1, 5):
        ekf.predict(0.005 * k, np.array([0.01, 0.0, 0.0]), np.eye(3) * 1e-6)
    ekf.P.setflags(write=False)
    ekf.inflate(4.0)
    assert ekf.motion_between(0.0, 0.02)[0] == pytest.approx(0.04)
    assert global_hypotheses(q, geo, loc.dmap, np.random.default_rng(3))
    assert [len(k.signatures) for k in kernels] == [1] * len(kernels)
