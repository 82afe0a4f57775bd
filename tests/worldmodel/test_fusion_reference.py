"""The compiled teammate look-up agrees with its NumPy twin in worldmodel/fusion_reference.py."""

import math

import numpy as np

from omnisoccer.worldmodel.fusion import _known_at
from omnisoccer.worldmodel.fusion_reference import known_at_reference


def test_known_at_equals_its_twin():
    rng = np.random.default_rng(42)
    for _ in range(50):
        q, m = int(rng.integers(0, 6)), int(rng.integers(1, 5))
        rows = np.column_stack(
            [
                rng.permutation(8)[:q],
                rng.uniform(0, 1, q),
                rng.normal(0, 3, (q, 2)),
                rng.normal(0, 1, (q, 2)),
                rng.uniform(0.01, 0.1, q),
            ]
        ).reshape(-1, 7)
        t = rng.uniform(-0.5, 1.5, m)
        exclude = rng.integers(-1, 8, m).astype(float)
        got = _known_at(rows, t, exclude, -0.3, 0.3)
        want = known_at_reference(rows, t, exclude, -0.3, 0.3)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g, w)


def test_track_frames_equals_its_twin():
    """Random cycles of several frames (obstacles in and out of range, field, confidence and
    team, some near the tracks or on a teammate): the same tracks, next id and time."""
    from omnisoccer.net.messages import OBSTACLE_COLUMNS
    from omnisoccer.worldmodel.fusion import _track_frames
    from omnisoccer.worldmodel.fusion_reference import track_frames_reference
    from omnisoccer.worldmodel.tracks import _report
    from tests.worldmodel.test_frames_reference import _batch
    from tests.worldmodel.test_local_reference import TRACK_RULES
    from tests.worldmodel.test_tracks_reference import _assert_live_rows, _buffers, _tracks

    rng = np.random.default_rng(63)
    seen = 0
    for trial in range(60):
        n = int(rng.integers(0, 6))
        tr = _tracks(rng, n)
        obstacles, first, info = _batch(rng, OBSTACLE_COLUMNS)
        if n and len(obstacles):
            near = tr.pos[rng.integers(0, n, len(obstacles))]
            obstacles[:, :2] = near + rng.normal(0, 0.2, near.shape)
        m = len(info)
        info[:, 0] = 1.0 + np.sort(rng.uniform(-0.1, 0.1, m))  # capture times
        info[:, 1] = rng.integers(0, 4, m)  # robots
        q = int(rng.integers(0, 5))
        rows = np.column_stack(
            [
                rng.permutation(4)[:q],
                rng.uniform(0.8, 1.1, q),
                tr.pos[rng.integers(0, n, q)] if n else rng.normal(0, 3, (q, 2)),
                rng.normal(0, 1, (q, 2)),
                rng.uniform(0.01, 0.1, q),
            ]
        ).reshape(-1, 7)
        t_now = math.nan if trial % 7 == 0 else 1.0
        args = (obstacles, first, info, 8.0, 0.3, 6.5, 4.5, 0.0, rows, 1.15, q > 0, 0.35)
        want = track_frames_reference(*args, tr, 60, t_now, *TRACK_RULES)
        buf = _buffers(tr, len(obstacles))
        got = _track_frames(*args, buf, n, 60, t_now, TRACK_RULES, 0.2)
        assert want is not None
        want_tracks, want_next, want_t = want
        _assert_live_rows(buf, got[0], want_tracks)
        assert got[1:3] == (want_next, want_t)
        # the report: the tracks as ObstacleTracker.objects(t) then gives them
        dt = 0.0 if math.isnan(want_t) else max(0.0, 1.15 - want_t)
        report = _report(buf, got[0], 1.15, dt, TRACK_RULES, 0.2)
        for a, b in zip(got[3][:5], report[:5], strict=True):
            assert a.shape == b.shape and np.array_equal(a, b)
        assert got[3][5] is report[5] is True
        seen += got[0]
    assert seen > 30
