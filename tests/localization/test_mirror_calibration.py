"""The mirror-tilt self-calibration: the ray model inverted, a known tilt learnt from synthetic
line points, nothing learnt from a level mirror, and the realistic tuning switching it on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.agent.tuning import load_tuning
from omnisoccer.core import FieldGeometry, Pose, load_field
from omnisoccer.localization import LocalizerParams, distance_map_for, line_point_weights
from omnisoccer.localization.line_matching import match_lines
from omnisoccer.localization.mirror_calibration import (
    MirrorCalibration,
    MirrorCalibrationParams,
    correct_points,
)

H = 0.7  # camera height (m)


def _tilted(points_rcs: np.ndarray, tilt, height: float = H) -> np.ndarray:
    """Points as a mirror tilted by ``tilt`` (rad, robot frame) reads them (the camera model:
    elevation ``atan(h / r) + tau_r``)."""
    b = np.arctan2(points_rcs[:, 1], points_rcs[:, 0])
    r = np.hypot(points_rcs[:, 0], points_rcs[:, 1])
    alpha = np.arctan2(height, r) + tilt[0] * np.cos(b) + tilt[1] * np.sin(b)
    r2 = height / np.tan(alpha)
    return np.column_stack([r2 * np.cos(b), r2 * np.sin(b)])


def test_correct_points_inverts_the_tilted_ray():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-4.0, 4.0, (200, 2))
    pts = pts[np.hypot(*pts.T) > 0.3]
    tilt = np.radians([0.3, -0.4])
    back = correct_points(_tilted(pts, tilt), tilt, H)
    np.testing.assert_allclose(back, pts, atol=1e-9)
    same = correct_points(pts, np.zeros(2), H)
    assert same is pts  # a level mirror leaves the points as read


def _learn(tilt_deg, frames: int = 150, seed: int = 0) -> MirrorCalibration:
    """Frames of line points within 4.5 m of random poses on msl2024, read through a mirror
    tilted by ``tilt_deg``; each fitted from near the truth, as tracking does."""
    field = FieldGeometry(load_field("msl2024"))
    dmap = distance_map_for(field.config)
    rng = np.random.default_rng(seed)
    tilt = np.radians(tilt_deg)
    cal = MirrorCalibration(MirrorCalibrationParams(enabled=True))
    line_pts = field.line_points(spacing=0.08)
    for _ in range(frames):
        truth = np.array([rng.uniform(-9, 9), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
        near = line_pts[np.hypot(*(line_pts - truth[:2]).T) < 4.5]
        if len(near) < 40:
            continue
        read = _tilted(Pose(*truth).point_to_rcs(near), tilt)
        read = read + rng.normal(0.0, 0.01, read.shape)
        pts = cal.correct(read)
        w = line_point_weights(pts)
        start = truth + np.array([0.03, -0.02, 0.01])
        fit = match_lines(pts, start, dmap, LocalizerParams().lines, weights=w)
        got = cal.frame_tilt(pts, w, fit.pose, dmap)
        if got is not None:
            cal.learn(got[1])
    return cal


@pytest.mark.parametrize("tilt_deg", [(0.3, -0.2), (-0.1, 0.45)])
def test_a_known_tilt_is_learnt(tilt_deg):
    cal = _learn(tilt_deg)
    assert cal.frames_used >= 100
    err = np.degrees(cal.tilt) - np.array(tilt_deg)
    assert np.all(np.abs(err) < 0.06), (np.degrees(cal.tilt), tilt_deg)


def test_a_level_mirror_learns_nothing():
    cal = _learn((0.0, 0.0), frames=80, seed=3)
    assert np.all(np.abs(np.degrees(cal.tilt)) < 0.03)


def test_the_estimate_is_bounded_and_off_by_default():
    cal = MirrorCalibration(MirrorCalibrationParams(enabled=True, max_tilt_deg=0.2))
    cal._vec = np.array([1e9, 0.0])  # an absurd accumulation
    cal._info = np.eye(2)
    cal.learn((np.zeros((2, 2)), np.zeros(2)))
    assert math.isclose(float(np.hypot(*cal.tilt)), math.radians(0.2))
    off = MirrorCalibration()
    pts = np.array([[1.0, 0.0], [3.0, 1.0]])
    assert off.correct(pts) is pts
    assert off.frame_tilt(pts, np.ones(2), np.zeros(3), None) is None


def test_the_realistic_tuning_calibrates_and_the_default_does_not():
    base = LocalizerParams()
    assert not base.calibration.enabled
    assert load_tuning("realistic").localizer_params(base).calibration.enabled
    assert not load_tuning("default").localizer_params(base).calibration.enabled


def test_the_compiled_kernels_equal_their_twins():
    from omnisoccer.localization.mirror_calibration import _correct, _tilt_info
    from omnisoccer.localization.mirror_calibration_reference import (
        correct_points_reference,
        tilt_information_reference,
    )

    rng = np.random.default_rng(5)
    q = rng.uniform(-5.0, 5.0, (300, 2))
    tilt = np.radians([0.4, -0.25])
    np.testing.assert_allclose(
        _correct(q, tilt[0], tilt[1], H, 0.02), correct_points_reference(q, tilt, H), rtol=1e-12
    )
    field = FieldGeometry(load_field("msl2024"))
    dmap = distance_map_for(field.config)
    truth = np.array([2.0, -1.5, 0.7])
    lp = field.line_points(spacing=0.1)
    pts = Pose(*truth).point_to_rcs(lp[np.hypot(*(lp - truth[:2]).T) < 5.0])
    pts = _tilted(pts, tilt) + rng.normal(0.0, 0.02, pts.shape)
    w = line_point_weights(pts)
    pose = truth + np.array([0.02, 0.01, 0.003])
    a, b, n = _tilt_info(
        dmap.grid, dmap.x0, dmap.y0, 1 / dmap.resolution, pts, w, pose, H, 400.0, 0.15
    )
    ar, br, nr = tilt_information_reference(
        pts, w, pose, dmap.grid, dmap.x0, dmap.y0, dmap.resolution, H, 0.05, 0.15
    )
    assert n == nr > 50
    np.testing.assert_allclose(a, ar, rtol=1e-7)
    np.testing.assert_allclose(b, br, rtol=1e-7, atol=1e-9 * np.abs(br).max())


def test_the_2x2_solves_are_numpys():
    """The closed forms repeat LAPACK's operation order, so on this machine they give NumPy's
    bits; another CPU's BLAS may round inside its own kernels, so the test allows that."""
    from omnisoccer.localization.mirror_calibration import _solve2, _solve2_cols
    from omnisoccer.localization.mirror_calibration_reference import solve2_reference

    rng = np.random.default_rng(7)
    x, xs = np.empty(2), np.empty((2, 2))
    for _ in range(3000):
        j = rng.normal(size=(20, 2)) * 10 ** rng.uniform(-1, 3)
        m = j.T @ j + np.eye(2) * 10 ** rng.uniform(-2, 5)
        if rng.random() < 0.3:
            m = rng.normal(size=(2, 2)) * 10 ** rng.uniform(-2, 5)  # general, pivoting
        b = rng.normal(size=2) * 10 ** rng.uniform(-3, 4)
        rhs = rng.normal(size=(2, 2)) * 10 ** rng.uniform(-3, 4)
        _solve2(m, b, x)
        _solve2_cols(m, rhs, xs)
        np.testing.assert_allclose(x, solve2_reference(m, b), rtol=1e-9, atol=0)
        np.testing.assert_allclose(xs, solve2_reference(m, rhs), rtol=1e-9, atol=0)


def test_learning_is_its_reference():
    from omnisoccer.localization.mirror_calibration_reference import learn_reference

    rng = np.random.default_rng(8)
    p = MirrorCalibrationParams(enabled=True, max_tilt_deg=0.3)
    cal = MirrorCalibration(p)
    info, vec, tilt = np.zeros((2, 2)), np.zeros(2), np.zeros(2)
    true = np.radians([0.2, -0.25])
    for _ in range(400):
        j = rng.normal(size=(60, 2)) * 10 ** rng.uniform(0, 1.5)
        a = j.T @ j * 400.0 + rng.normal(size=(2, 2)) * 1e-6  # not exactly symmetric
        b = a @ (true + rng.normal(size=2) * 0.003)
        cal.learn((a, b))
        info, vec, tilt = learn_reference(
            info, vec, tilt, a, b, cal._frame_cov, cal._prior, p.forgetting, math.radians(0.3)
        )
        np.testing.assert_allclose(cal._info, info, rtol=1e-9)
        np.testing.assert_allclose(cal._vec, vec, rtol=1e-9)
        np.testing.assert_allclose(cal.tilt, tilt, rtol=1e-9, atol=1e-15)
    assert math.isclose(float(np.hypot(*tilt)), math.radians(0.3))  # the cap was reached


def _frames(n: int, seed: int):
    """Line points (k, 2) of ``n`` frames on msl2024 read through a tilted mirror (a fixed
    and a per-frame tilt), with noise and some outliers, and a start near the truth."""
    field = FieldGeometry(load_field("msl2024"))
    rng = np.random.default_rng(seed)
    line_pts = field.line_points(spacing=0.08)
    out = []
    while len(out) < n:
        truth = np.array([rng.uniform(-9, 9), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)])
        near = line_pts[np.hypot(*(line_pts - truth[:2]).T) < rng.uniform(2.0, 5.0)]
        if len(near) < 12:
            continue
        near = near[rng.random(len(near)) < rng.uniform(0.15, 1.0)]
        if len(near) < 10:
            continue
        tilt = np.radians([0.3, -0.2]) + rng.normal(0.0, np.radians(0.5), 2)
        read = _tilted(Pose(*truth).point_to_rcs(near), tilt) + rng.normal(0, 0.02, (len(near), 2))
        bad = rng.random(len(read)) < rng.uniform(0.0, 0.6)  # outliers: anywhere near
        read[bad] = rng.uniform(-4, 4, (int(bad.sum()), 2))
        start = truth + rng.normal(0.0, [0.1, 0.1, 0.05])
        out.append((np.ascontiguousarray(read), start))
    return out


def test_the_line_fix_is_the_fit_then_the_refit():
    """The one compiled call gives what the fit, the frame tilt (NumPy's solve), the
    correction and the refit give one after the other (to the bit on this machine; within
    rounding where another BLAS rounds NumPy's solve otherwise), and agrees with its NumPy
    twin."""
    from omnisoccer.localization.line_matching import (
        _HESSIAN_STEPS,
        _kernel_constants,
        match_checked,
    )
    from omnisoccer.localization.mirror_calibration import tilt_information
    from omnisoccer.localization.mirror_calibration_reference import line_fix_reference

    field = FieldGeometry(load_field("msl2024"))
    dmap = distance_map_for(field.config)
    lines = LocalizerParams().lines
    p = MirrorCalibrationParams(enabled=True)
    cal = MirrorCalibration(p)
    steps, max_steps, scale, k = _kernel_constants(lines)
    kinds = set()
    for pts, start in _frames(60, seed=11):
        w = line_point_weights(pts)
        got, got_info = cal.line_fix(pts, w, start, dmap, lines, 0.55)
        # The path as it is written without the fused kernel.
        lm, info = match_checked(pts, w, start, dmap, lines), None
        kind = "few inliers"
        if lm.inlier_fraction >= 0.55:
            tilt = tilt_information(pts, w, lm.pose, dmap, p)
            kind = "no tilt"
            if tilt is not None:
                info = tilt[:2]
                delta = np.linalg.solve(tilt[0] + np.linalg.inv(cal._frame_cov), tilt[1])
                refit = match_checked(correct_points(pts, delta, H), w, lm.pose, dmap, lines)
                kind = "refit kept" if refit.error <= lm.error else "refit dropped"
                lm = refit if refit.error <= lm.error else lm
        kinds.add(kind)
        np.testing.assert_allclose(got.pose, lm.pose, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.cov, lm.cov, rtol=1e-6, atol=1e-15)
        assert math.isclose(got.error, lm.error, rel_tol=1e-9, abs_tol=1e-12)
        assert (got.inlier_fraction, got.n_points) == (lm.inlier_fraction, lm.n_points)
        assert (got_info is None) == (info is None)
        if info is not None:
            np.testing.assert_allclose(got_info[0], info[0], rtol=1e-9)
            np.testing.assert_allclose(got_info[1], info[1], rtol=1e-9, atol=1e-12)
        n_it = lines.iterations if min(len(pts), 100) >= lines.few_points else lines.iterations_few
        want, want_info = line_fix_reference(
            pts,
            w,
            start,
            0.55,
            dmap.grid,
            dmap.x0,
            dmap.y0,
            dmap.resolution,
            dict(
                height_m=H,
                point_sigma_m=p.point_sigma_m,
                max_residual_m=p.max_residual_m,
                max_points=p.max_points,
                min_points=p.min_points,
                frame_tilt_std_rad=math.radians(p.frame_tilt_std_deg),
            ),
            dict(
                max_points=lines.max_points,
                c=lines.c,
                steps0=steps,
                max_steps=max_steps,
                iters=n_it,
                h=_HESSIAN_STEPS,
                k=k,
                scale=scale,
                sys_var=lines.systematic_m**2,
            ),
        )
        np.testing.assert_allclose(got.pose, want[0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(got.cov, want[1], rtol=1e-6, atol=1e-12)
        assert math.isclose(got.error, want[2], rel_tol=1e-9, abs_tol=1e-12)
        assert (want_info is None) == (got_info is None)
        if want_info is not None:
            np.testing.assert_allclose(got_info[0], want_info[0], rtol=1e-7)
    assert kinds >= {"few inliers", "refit kept", "refit dropped"}, kinds
