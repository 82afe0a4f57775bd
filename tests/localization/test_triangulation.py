"""Goal triangulation (paper 6.2): exact solutions, mirror choice, noise consistency."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.hal.detections import GoalDetection
from omnisoccer.localization import triangulate, triangulate_goals
from omnisoccer.localization.triangulation import goal_posts_seen

FIELD = FieldGeometry(load_field("persia2003"))
POSTS = goal_posts_seen(FIELD)


def _bearings(pose, noise=0.0, rng=None):
    d = POSTS - np.asarray(pose[:2])
    b = np.arctan2(d[:, 1], d[:, 0]) - pose[2]
    if noise:
        b = b + rng.normal(0, noise, 4)
    return wrap_pi(b)


def _poses(n, rng, min_abs_y=0.3):
    out = []
    while len(out) < n:
        p = np.array([rng.uniform(-5.5, 5.5), rng.uniform(-3.8, 3.8), rng.uniform(-np.pi, np.pi)])
        if abs(p[1]) >= min_abs_y:
            out.append(p)
    return out


def test_exact_bearings_give_the_exact_pose_without_a_prior():
    rng = np.random.default_rng(0)
    for pose in _poses(60, rng):
        fix = triangulate(_bearings(pose), FIELD)
        assert np.hypot(*(fix.pose[:2] - pose[:2])) < 1e-6
        assert abs(wrap_pi(fix.pose[2] - pose[2])) < 1e-6
        assert not fix.ambiguous


def test_left_right_order_beats_a_misleading_prior():
    """The mirror (x, -y) sees the same post angles; the bearings' order must win."""
    pose = np.array([1.0, 2.0, 0.3])
    prior = np.array([1.0, -2.0, 0.3])
    fix = triangulate(_bearings(pose), FIELD, prior=prior)
    assert np.hypot(*(fix.pose[:2] - pose[:2])) < 1e-6


def test_near_the_goal_axis_the_prior_breaks_the_tie_and_the_fix_stays_accurate():
    """On the line through both goals' centres the two circles become tangent (REFERENCES.md);
    the Gauss-Newton refinement on all four bearings still pins the pose down."""
    for pose in ([2.0, 0.01, 0.5], [-4.0, -0.02, 2.0], [0.0, 0.0, -1.0]):
        pose = np.array(pose)
        fix = triangulate(_bearings(pose), FIELD, prior=np.add(pose, [0.1, 0.05, 0.0]))
        assert np.hypot(*(fix.pose[:2] - pose[:2])) < 0.01
        assert np.all(np.sqrt(np.diag(fix.cov))[:2] < 0.5)


def test_covariance_matches_the_scatter_under_bearing_noise():
    rng = np.random.default_rng(1)
    sigma = np.radians(0.5)
    d2 = []
    for pose in _poses(40, rng, min_abs_y=1.0):
        fix = triangulate(_bearings(pose, sigma, rng), FIELD, prior=pose, sigma_bearing=sigma)
        e = fix.pose - pose
        e[2] = wrap_pi(e[2])
        d2.append(e @ np.linalg.solve(fix.cov, e))
    # Mahalanobis distances of a consistent 3-dof estimate average 3.
    assert 1.5 < np.mean(d2) < 6.0


def test_detections_need_both_coloured_goals():
    pose = np.array([-1.0, 1.0, 0.2])
    b = _bearings(pose)
    both = [GoalDetection("yellow", b[1], b[0]), GoalDetection("blue", b[3], b[2])]
    fix = triangulate_goals(both, FIELD)
    assert fix is not None and np.hypot(*(fix.pose[:2] - pose[:2])) < 1e-6
    assert triangulate_goals(both[:1], FIELD) is None
    assert triangulate_goals([GoalDetection("yellow", np.nan, b[0]), both[1]], FIELD) is None
    msl = FieldGeometry(load_field("msl2024"))
    white = [GoalDetection("white", 0.1, -0.1), GoalDetection("white", 3.0, 2.9)]
    assert triangulate_goals(white, msl) is None


@pytest.mark.parametrize("pose", [(-5.0, -3.0, 2.0), (5.2, 3.5, -2.9), (0.0, 3.9, 1.0)])
def test_corners_and_edges(pose):
    pose = np.array(pose)
    fix = triangulate(_bearings(pose), FIELD)
    assert np.hypot(*(fix.pose[:2] - pose[:2])) < 1e-6
