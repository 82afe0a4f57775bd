"""The compiled odometry kernels agree with their NumPy twins in
localization/odometry_reference.py."""

import numpy as np

from omnisoccer.core import load_robot
from omnisoccer.localization.odometry import _direct, _max_speed
from omnisoccer.localization.odometry_reference import direct_reference, max_speed_reference
from omnisoccer.robot.kinematics import WheelGeometry


def test_direct_method_equals_its_twin():
    """Random wheel travels on the robot's free wheels, large turns included: pose, increment,
    covariance and fastest rim speed agree."""
    cfg = load_robot("omni3")
    inv = WheelGeometry.from_config(cfg.free_wheels or cfg.wheels).inverse
    n = inv.shape[1]
    rng = np.random.default_rng(71)
    for _ in range(200):
        rim0 = rng.normal(0, 5, n)
        prev = rim0 + rng.normal(0, 3, n)
        rim = prev + rng.normal(0, 0.05 if rng.random() < 0.8 else 1.0, n)
        pose = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi)])
        args = (rim, prev, rim0, rng.uniform(-np.pi, np.pi), pose, inv, 0.02, 1e-4, 0.005)
        got, want = _direct(*args), direct_reference(*args)
        for g, w in zip(got[:3], want[:3], strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12)
        assert got[3] == want[3] == _max_speed(rim, prev, 0.005)
        assert max_speed_reference(rim, prev, 0.005) == want[3]


def test_direct_rows_equal_direct_per_robot_and_their_twin():
    """Eight robots' steps in one call: each row to the bit what ``_direct`` gives that robot,
    and close to the readable twin."""
    from omnisoccer.localization.odometry import _direct_rows
    from omnisoccer.localization.odometry_reference import direct_rows_reference

    cfg = load_robot("omni3")
    inv = WheelGeometry.from_config(cfg.free_wheels or cfg.wheels).inverse
    rng = np.random.default_rng(72)
    k, n = 8, inv.shape[1]
    for _ in range(50):
        rim0 = rng.normal(0, 5, (k, n))
        prev = rim0 + rng.normal(0, 3, (k, n))
        rim = prev + rng.normal(0, 0.05, (k, n))
        pose = np.column_stack([rng.uniform(-5, 5, (k, 2)), rng.uniform(-np.pi, np.pi, k)])
        args = (
            rim,
            prev,
            rim0,
            rng.uniform(-np.pi, np.pi, k),
            pose,
            np.stack([inv] * k),
            np.full(k, 0.02),
            np.full(k, 1e-4),
            np.full(k, 0.005),
        )
        got = np.empty((k, 3)), np.empty((k, 3)), np.empty((k, 3, 3)), np.empty(k)
        _direct_rows(*args, *got)
        for r in range(k):
            one = _direct(*(a[r] for a in args))
            for g, w in zip(got, one, strict=True):
                np.testing.assert_array_equal(g[r], w)
        for g, w in zip(got, direct_rows_reference(*args), strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12)
        assert got[0][:, :2].std() > 1.0  # real poses, not a degenerate case
