"""``Localizer.on_sensor_frames``: several robots' frames of one instant, the odometry of all
in one compiled call, against each localizer fed its own frame: the same poses, covariances
and rejections, to the bit."""

from __future__ import annotations

import operator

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


def test_kept_rows_feed_the_next_step_and_a_state_set_elsewhere_restacks():
    """A step leaves its stacked rows on the first localizer of the encoder set (robots 0, 1
    and 3 share one) and the next step reads them; a state replaced in between (a copy with
    its own arrays, its pose nudged) is stacked anew: the same numbers as each robot alone
    throughout, the future-stamped frames at k = 7 included."""
    alone, batch = _localizers(), _localizers()
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    hits = []
    for k in range(20):
        fa, fb = _frames(k, rng_a, False), _frames(k, rng_b, False)
        now = fa.t if k != 7 else fa.t - 0.1
        if k == 9:
            for locs in (alone, batch):
                st = locs[1].odometry.state
                locs[1].odometry.state = st._replace(pose=st.pose + np.array([0.01, -0.02, 0.0]))
        kept = batch[0]._odometry_rows
        states = [batch[r].odometry.state for r in (0, 1, 3)]
        hits.append(kept is not None and all(map(operator.is_, kept.states, states)))
        want = [loc.on_sensor_frame(fa.frame(r), now=now) for r, loc in enumerate(alone)]
        got = Localizer.on_sensor_frames(batch, fb, range(4), now=now)
        assert got == want
        for a, b in zip(alone, batch, strict=True):
            np.testing.assert_array_equal(b.odometry.state.pose, a.odometry.state.pose)
            np.testing.assert_array_equal(b.ekf.x, a.ekf.x)
            np.testing.assert_array_equal(b.ekf.P, a.ekf.P)
    # k = 0 starts each robot, k = 1 is the first batched step; k = 9 replaced a state.
    assert hits == [k >= 2 and k != 9 for k in range(20)]
