"""``Localizer.on_sensor_frames``: several robots' frames of one instant, the odometry of all
in one compiled call, against each localizer fed its own frame: the same poses, covariances
and rejections, to the bit."""

from __future__ import annotations

import numpy as np

from omnisoccer.core import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.frames import SensorFrames
from omnisoccer.localization.localizer import Localizer, LocalizerParams

PRESETS = ("omni3", "omni3", "diff2", "omni3-onehead")


def _localizers():
    field = FieldGeometry(load_field("persia2003"))
    out = []
    for i, name in enumerate(PRESETS):
        robot = load_robot(name)
        wheels = "drive" if i == 2 else "free"  # robot 2 on its two drive wheels
        params = LocalizerParams(wheels=wheels, period_s=0.02)
        pose = np.array([i - 1.5, 0.5 * i, 0.3 * i])
        out.append(Localizer(field, robot, np.random.default_rng(i), pose, params=params))
    return out


def _frames(k: int, rng, glitch: bool) -> SensorFrames:
    """Robots driving steadily (a wheel jumping on robot 1 when ``glitch``); robot 3 stamped
    in the future at k = 7."""
    t = 0.02 * k
    drive = np.zeros((4, 3), np.int64)
    free = np.zeros((4, 3), np.int64)
    rate = np.array([[200, -150, 90], [80, 80, -160], [300, 280, 0], [-120, 60, 60]])
    drive[:] = (rate * k + rng.integers(-3, 4, size=(4, 3))).astype(np.int64)
    free[:] = drive
    if glitch:
        free[1, 0] += 10**7
    ready = [np.ones(3, bool)] * 4
    frames = SensorFrames(t, drive, free, (3, 3, 2, 3), (3, 3, 3, 3), ready, (-1,) * 4)
    return frames


def test_batch_equals_each_robot_alone_with_rejections():
    alone, batch = _localizers(), _localizers()
    rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
    for k in range(40):
        fa, fb = _frames(k, rng_a, k == 12), _frames(k, rng_b, k == 12)
        now = fa.t if k != 7 else fa.t - 0.1  # k = 7: every frame lies in the future
        want = [loc.on_sensor_frame(fa.frame(r), now=now) for r, loc in enumerate(alone)]
        got = Localizer.on_sensor_frames(batch, fb, range(4), now=now)
        assert got == want
        for a, b in zip(alone, batch, strict=True):
            np.testing.assert_array_equal(b.ekf.x, a.ekf.x)
            np.testing.assert_array_equal(b.ekf.P, a.ekf.P)
            assert (b.rejected_sensor_frames, b.last_rejection) == (
                a.rejected_sensor_frames,
                a.last_rejection,
            )
    assert [loc.rejected_sensor_frames for loc in alone] == [1, 2, 1, 1]
    moved = [np.hypot(*(loc.ekf.x[:2] - (i - 1.5, 0.5 * i))) for i, loc in enumerate(alone)]
    assert min(moved) > 0.1, moved
