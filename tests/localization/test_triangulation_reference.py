"""The compiled triangulation kernels agree with their NumPy twins in
localization/triangulation_reference.py."""

import numpy as np

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.localization.triangulation import (
    _COV_FLOOR,
    _refine,
    _triangulate,
    _triangulate_fix,
    goal_posts_seen,
)
from omnisoccer.localization.triangulation_reference import (
    refine_reference,
    triangulate_fix_reference,
    triangulate_reference,
)

TIGHT = {"rtol": 1e-9, "atol": 1e-9}


def _bearings(pose, posts, rng, noise):
    d = posts - pose[:2]
    return np.arctan2(d[:, 1], d[:, 0]) - pose[2] + rng.normal(0, noise, len(posts))


def test_refine_and_triangulate_equal_their_twins():
    """Robots all over the field, near the long axis too, with and without a prior, with
    small and with large bearing noise."""
    posts = goal_posts_seen(FieldGeometry(load_field("persia2003")))
    rng = np.random.default_rng(73)
    for trial in range(100):
        y = rng.uniform(-0.05, 0.05) if trial % 4 == 0 else rng.uniform(-4, 4)
        pose = np.array([rng.uniform(-4.5, 4.5), y, rng.uniform(-np.pi, np.pi)])
        b = _bearings(pose, posts, rng, 0.005 if trial % 3 else 0.3)
        start = pose + rng.normal(0, 0.2, 3)
        got_p, got_r = _refine(start, b, posts)
        want_p, want_r = refine_reference(start, b, posts)
        np.testing.assert_allclose(got_p, want_p, **TIGHT)
        assert np.isclose(got_r, want_r, rtol=1e-9, atol=1e-12)
        prior = pose + rng.normal(0, 0.1, 3)
        has_prior = trial % 2 == 0
        got = _triangulate(b, posts, prior, has_prior)
        want = triangulate_reference(b, posts, prior, has_prior)
        np.testing.assert_allclose(got[0], want[0], **TIGHT)
        scale = np.abs(want[1]).max()  # ill-conditioned fixes: entries up to ~1e8
        np.testing.assert_allclose(got[1], want[1], rtol=1e-7, atol=1e-12 * scale)
        assert np.isclose(got[2], want[2], rtol=1e-9, atol=1e-12)
        assert got[3] == want[3]


def test_triangulate_fix_equals_its_twin_and_numpy_bit_for_bit():
    """The one-call fix agrees with its twin, and its covariance step gives NumPy's bits
    (``var_b * inv + floor``, then ``0.5 * (C + C.T)``) on ``_triangulate``'s output."""
    posts = goal_posts_seen(FieldGeometry(load_field("persia2003")))
    rng = np.random.default_rng(74)
    var_b = 0.0087**2
    for trial in range(100):
        y = rng.uniform(-0.05, 0.05) if trial % 4 == 0 else rng.uniform(-4, 4)
        pose = np.array([rng.uniform(-4.5, 4.5), y, rng.uniform(-np.pi, np.pi)])
        b = _bearings(pose, posts, rng, 0.005 if trial % 3 else 0.3)
        prior = pose + rng.normal(0, 0.1, 3)
        has_prior = trial % 2 == 1
        out = np.empty((4, 3))
        res, ambiguous = _triangulate_fix(b, posts, prior, has_prior, var_b, _COV_FLOOR, out)
        p, inv, r, amb = _triangulate(b, posts, prior, has_prior)
        cov = var_b * inv + _COV_FLOOR
        np.testing.assert_array_equal(out[0], p)
        np.testing.assert_array_equal(out[1:], 0.5 * (cov + cov.T))
        assert (res, ambiguous) == (r, amb)
        want = triangulate_fix_reference(b, posts, prior, has_prior, var_b, _COV_FLOOR)
        np.testing.assert_allclose(out[0], want[0], **TIGHT)
        scale = np.abs(want[1]).max()
        np.testing.assert_allclose(out[1:], want[1], rtol=1e-7, atol=1e-12 * scale)
        assert np.isclose(res, want[2], rtol=1e-9, atol=1e-12)
        assert ambiguous == want[3]
