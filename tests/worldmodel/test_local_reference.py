"""The compiled frame step of a robot's own world model agrees with its NumPy twin in
worldmodel/local_reference.py."""

import math

import numpy as np

from omnisoccer.net.messages import (
    BALL_COLUMNS,
    COL_CONFIDENCE,
    COL_DISTANCE,
    COL_RADIUS,
    COL_SIGMA,
    COL_SIGMA_RADIAL,
    COL_SIGMA_TANGENTIAL,
    COL_TEAM,
    OBSTACLE_COLUMNS,
)
from omnisoccer.worldmodel.local import _observe_frame
from omnisoccer.worldmodel.local_reference import observe_frame_reference
from tests.worldmodel.test_frames_reference import _batch
from tests.worldmodel.test_tracks_reference import _assert_live_rows, _buffers, _tracks

#: The kernels' rules tuple (``tracks.track_rules``): q, gate, speed_max, lowpass,
#: init_vel_var, timeout, merge_distance, confirm_hits, max_tracks, tau
TRACK_RULES = (9.0, 16.0, 5.0, 0.3, 2.25, 3.0, 0.35, 3, 4, 2.0)


def _frozen(a):
    a = np.ascontiguousarray(a, float)
    a.setflags(write=False)  # as a message's arrays are
    return a


def test_observe_frame_equals_its_twin():
    """Random frames (balls and obstacles in and out of range, field and confidence, some
    near the tracks, fused teammates with one of them the robot itself): the same ball row,
    tracks, next id and time."""
    rng = np.random.default_rng(61)
    seen_best = seen_tracks = 0
    for trial in range(60):
        n = int(rng.integers(0, 6))
        tr = _tracks(rng, n)
        balls = _frozen(_batch(rng, BALL_COLUMNS)[0])
        obstacles, _, _ = _batch(rng, OBSTACLE_COLUMNS)
        if n and len(obstacles):
            near = tr.pos[rng.integers(0, n, len(obstacles))]
            obstacles[:, :2] = near + rng.normal(0, 0.2, near.shape)
        obstacles = _frozen(obstacles)
        q = int(rng.integers(0, 5))
        pose, vel = _frozen(rng.uniform(-4, 4, (q, 3))), _frozen(rng.normal(0, 1, (q, 3)))
        skip = int(rng.integers(-1, q)) if q else -1
        t_now = math.nan if trial % 7 == 0 else 1.0
        t, scale = 1.0 + float(rng.uniform(0.0, 0.1)), float(rng.uniform(1, 3))
        args = (balls, obstacles, t, scale, pose, vel, skip, 0.95, 0.02)
        rules = (6.0, 8.0, 0.3, 6.5, 4.5, 0.0)
        best, want, want_next, want_t = observe_frame_reference(
            *args, *rules, tr, 60, t_now, *TRACK_RULES
        )
        buf = _buffers(tr, len(obstacles))
        got = _observe_frame(*args, *rules, buf, n, 60, t_now, TRACK_RULES)
        assert got[0] == best
        _assert_live_rows(buf, got[1], want)
        assert got[2:] == (want_next, want_t)
        seen_best += best >= 0
        seen_tracks += got[1]
    assert seen_best > 10 and seen_tracks > 30


def test_observe_frame_refuses_a_zero_sigma_and_changes_nothing():
    rng = np.random.default_rng(62)
    tr = _tracks(rng, 3)
    obstacles = np.zeros((2, OBSTACLE_COLUMNS))
    obstacles[:, [COL_DISTANCE, COL_SIGMA, COL_CONFIDENCE]] = (1.0, 0.1, 0.9)
    obstacles[:, [COL_SIGMA_RADIAL, COL_SIGMA_TANGENTIAL, COL_RADIUS, COL_TEAM]] = 0.1, 0.1, 0.2, 1
    obstacles[0, COL_SIGMA] = 0.0  # (a non-finite position is outside the field)
    balls = _frozen(np.zeros((0, BALL_COLUMNS)))
    buf = _buffers(tr, len(obstacles))
    before = [a.copy() for a in buf]
    no_mates = _frozen(np.zeros((0, 3)))
    args = (balls, _frozen(obstacles), 1.0, 1.0, no_mates, no_mates, -1, 0.0, 0.02)
    got = _observe_frame(*args, 6.0, 8.0, 0.3, 6.5, 4.5, 0.0, buf, 3, 60, 1.0, TRACK_RULES)
    assert got[1] == -1
    for a, b in zip(buf, before, strict=True):
        np.testing.assert_array_equal(a, b)
