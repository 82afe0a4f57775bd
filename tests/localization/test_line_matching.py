"""Field-line matching after Lauer et al. 2005: convergence, curvature variance, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import Pose, wrap_pi
from omnisoccer.localization import (
    LineMatchParams,
    LocalizationInputError,
    distance_map_for,
    line_point_weights,
    match_lines,
)
from omnisoccer.localization.line_matching import covariance_from_hessian, subsample
from omnisoccer.sim.camera.synthetic import DetectionNoise, SyntheticDetector

FIELDS = {n: FieldGeometry(load_field(n)) for n in ("persia2003", "msl2024")}


def test_distance_map_matches_the_geometry():
    geo = FIELDS["msl2024"]
    dmap = distance_map_for(geo.config)
    pts = np.random.default_rng(0).uniform([-12, -8], [12, 8], (500, 2))
    assert np.max(np.abs(dmap.distance(pts) - geo.distance_to_lines(pts))) < 0.02


@pytest.mark.parametrize("name", ["persia2003", "msl2024"])
@pytest.mark.parametrize("offset", [(0.3, -0.2, 0.1), (-0.25, 0.25, -0.08), (0.05, 0.05, 0.02)])
def test_converges_from_the_predicted_pose(name, offset):
    """Within 5 cm / 1 deg where the seen lines fix the pose, and within 3 sigma of the
    reported curvature variance where they do not (e.g. mostly one arc and parallel lines)."""
    geo = FIELDS[name]
    dmap = distance_map_for(geo.config)
    det = SyntheticDetector(geo, np.random.default_rng(1))
    for pose in ([1.0, 1.5, 0.7], [-3.0, -2.0, 2.5], [4.0, 0.5, -1.2]):
        pts = det.detect(pose, 0.0).line_points_rcs
        fit = match_lines(
            pts, np.add(pose, offset), dmap, weights=line_point_weights(pts), iterations=40
        )
        assert fit.inlier_fraction > 0.7
        std = np.sqrt(np.diag(fit.cov))
        e = np.abs(fit.pose - pose)
        e[2] = abs(wrap_pi(e[2]))
        assert e[0] < max(0.05, 3 * std[0]) and e[1] < max(0.05, 3 * std[1])
        assert e[2] < max(np.radians(1.0), 3 * std[2])
        if std[:2].max() < 0.05:  # well conditioned
            assert np.hypot(e[0], e[1]) < 0.05


def test_parallel_lines_only_give_a_large_variance_along_them():
    """Points on the side line alone do not fix x (Lauer et al.'s known failure)."""
    geo = FIELDS["msl2024"]
    dmap = distance_map_for(geo.config)
    pose = Pose(5.5, -6.0, 0.0)
    xs = np.linspace(3.5, 7.5, 60)
    line = np.column_stack([xs, np.full_like(xs, -7.0)])
    pts = pose.point_to_rcs(line) + np.random.default_rng(2).normal(0, 0.02, line.shape)
    fit = match_lines(pts, np.add(pose.as_array(), [0.02, 0.05, 0.0]), dmap)
    assert abs(fit.pose[1] - pose.y) < 0.03
    assert fit.cov[0, 0] > 100 * fit.cov[1, 1]


def test_covariance_is_consistent_with_the_scatter():
    geo = FIELDS["msl2024"]
    dmap = distance_map_for(geo.config)
    det = SyntheticDetector(geo, np.random.default_rng(3))
    pose = np.array([2.0, 1.0, 0.4])
    d2 = []
    for _ in range(40):
        pts = det.detect(pose, 0.0).line_points_rcs
        fit = match_lines(
            pts, np.add(pose, [0.05, -0.05, 0.02]), dmap, weights=line_point_weights(pts)
        )
        e = fit.pose - pose
        e[2] = wrap_pi(e[2])
        d2.append(e @ np.linalg.solve(fit.cov, e))
    # Conservative but not absurd: a consistent estimate would average 3.
    assert 0.1 < np.mean(d2) < 6.0


def test_malformed_points_are_rejected():
    dmap = distance_map_for(FIELDS["persia2003"].config)
    with pytest.raises(LocalizationInputError, match="NaN"):
        match_lines(np.array([[1.0, 0.0], [np.nan, 1.0], [2.0, 2.0]]), [0, 0, 0], dmap)
    with pytest.raises(LocalizationInputError, match="shape"):
        match_lines(np.zeros((5, 3)), [0, 0, 0], dmap)
    with pytest.raises(ValueError, match="at least 3"):
        match_lines(np.zeros((2, 2)), [0, 0, 0], dmap)


@pytest.mark.parametrize("n", [101, 137, 250, 1000])
def test_more_points_than_max_points_are_subsampled_evenly(n):
    """The compiled subsampling keeps the same points as ``np.linspace(...).round()``, and a
    fit of many points is the fit of those 100."""
    geo = FieldGeometry(load_field("msl2024"))
    det = SyntheticDetector(geo, np.random.default_rng(n), DetectionNoise(n_line_points=n))
    pose = np.array([2.0, -1.0, 0.4])
    pts = det.detect(pose, 0.0).line_points_rcs
    idx = np.linspace(0, len(pts) - 1, 100).round().astype(np.int64)
    assert np.array_equal(subsample(pts, 100), pts[idx])
    w = line_point_weights(pts)
    dmap = distance_map_for(geo.config)
    start = pose + np.array([0.05, -0.03, 0.02])
    many = match_lines(pts, start, dmap, weights=w)
    few = match_lines(pts[idx], start, dmap, weights=w[idx])
    assert many.n_points == few.n_points == 100
    assert np.array_equal(many.pose, few.pose) and np.array_equal(many.cov, few.cov)
    assert many.error == few.error and many.inlier_fraction == few.inlier_fraction
    assert np.hypot(*(many.pose[:2] - pose[:2])) < 0.05


def test_covariance_from_hessian_matches_the_numpy_formula():
    rng = np.random.default_rng(3)
    params = LineMatchParams()
    k = params.cov_inflation * 2.0 * params.point_sigma**2 / params.c**2
    scale = np.array(params.max_std)
    for _ in range(50):
        a = rng.normal(size=(3, 3))
        hess = a @ a.T * rng.uniform(0.01, 100.0)
        hs = hess * np.outer(scale, scale)
        vals, vecs = np.linalg.eigh(hs)
        ref = (vecs / np.maximum(vals, k)) @ vecs.T * k * np.outer(scale, scale)
        assert np.allclose(covariance_from_hessian(hess, params), ref, rtol=1e-9, atol=1e-15)
