"""Obstacle tracker: the compiled assignment against scipy's, pruning, growth, teammates."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from omnisoccer.worldmodel import ObstacleTracker, TrackerError, TrackParams
from omnisoccer.worldmodel.assignment import assign


@pytest.mark.parametrize(
    "shape",
    [(1, 1), (3, 3), (7, 4), (4, 7), (12, 5), (1, 6)],
    ids=["1x1", "3x3", "7x4", "4x7", "12x5", "1x6"],
)
def test_assign_matches_scipy(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(200):
        cost = rng.uniform(0, 10, shape)
        cost[rng.random(shape) < 0.3] = 1e6  # gated pairs, as the tracker builds them
        col = assign(cost)
        rows, cols = linear_sum_assignment(cost)
        assert (col >= 0).sum() == min(shape)
        ours = cost[np.flatnonzero(col >= 0), col[col >= 0]]
        assert len(set(col[col >= 0])) == len(ours)  # one-to-one
        assert ours.sum() == pytest.approx(cost[rows, cols].sum(), rel=1e-12)


def test_tracks_follow_two_robots_and_merge_duplicates():
    tr = ObstacleTracker(TrackParams(max_tracks=4))
    truth = np.array([[0.0, 0.0], [2.0, 1.0]])
    vel = np.array([[1.0, 0.0], [0.0, 0.5]])
    rng = np.random.default_rng(0)
    for k in range(60):
        t = k / 30
        z = truth + vel * t + rng.normal(0, 0.01, truth.shape)
        out = tr.update(t, z, 0.01)
        assert len(set(out)) == 2
    tr.prune(t)
    assert len(tr) == 2
    order = np.argsort(tr.pos[:, 1])
    assert np.allclose(tr.pos[order], truth + vel * t, atol=0.03)
    assert list(tr.hits) == [60, 60]
    # a duplicate spawned 10 cm from the first track is merged into it by prune
    tr.update(t, np.array([[-1.0, -3.0]]), 0.02)  # far from both: a new track
    tr._pos[2] = tr.pos[order[0]] + [0.1, 0.0]
    tr.prune(t)
    assert len(tr) == 2 and sorted(tr.hits) == [60, 61]


def test_tracker_grows_times_out_and_keeps_most_confident():
    tr = ObstacleTracker(TrackParams(max_tracks=3, timeout=1.0))
    far = np.column_stack([np.arange(40.0), np.zeros(40)])  # 40 > initial capacity of 16
    ids = tr.update(0.0, far, 0.05)
    assert len(tr) == 40 and list(ids) == list(range(40))
    for k in range(1, 4):  # keep seeing the first five
        tr.update(k * 0.1, far[:5], 0.05)
    tr.prune(0.3)
    assert len(tr) == 40 - 5 + 3  # confirmed tracks cut to max_tracks, tentative kept
    tr.prune(1.2)  # the tentative ones, last seen at t = 0, have timed out
    assert sorted(tr.ids) == [0, 1, 2]


def test_sighting_on_a_teammate_is_consumed():
    tr = ObstacleTracker()
    mate = np.array([[1.0, 1.0]])
    out = tr.update(0.0, np.array([[1.02, 1.0], [3.0, 0.0]]), 0.03, mate, [0.01])
    assert out[0] == -2 and out[1] >= 0 and len(tr) == 1
    # with the opponent's marker seen it cannot be the teammate
    out = tr.update(0.1, np.array([[1.02, 1.0]]), 0.03, mate, [0.01], [False])
    assert out[0] >= 0 and len(tr) == 2


def test_tracker_rejects_bad_input_unchanged():
    tr = ObstacleTracker()
    tr.update(0.0, np.array([[1.0, 1.0]]), 0.05)
    with pytest.raises(TrackerError):
        tr.update(0.1, np.array([[np.nan, 1.0]]), 0.05)
    with pytest.raises(TrackerError):
        tr.update(0.1, np.array([[1.0, 1.0]]), 0.0)
    assert len(tr) == 1 and tr.hits[0] == 1
