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
