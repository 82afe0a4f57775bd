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


def _random_frames(rng: np.random.Generator, m: int):
    """``m`` frames of 0-6 sightings of four walking robots (some frames empty, two at the same
    time), each with 0-3 known objects, as update_frames takes them."""
    t = np.sort(rng.uniform(0, 2, m))
    t[3] = t[2]
    counts = rng.integers(0, 7, m)
    counts[5] = 0
    first, known_first = np.r_[0, np.cumsum(counts)], np.r_[0, np.cumsum(rng.integers(0, 4, m))]
    truth = np.array([[0.0, 0.0], [2.0, 1.0], [-1.0, 2.0], [3.0, -2.0]])
    rows = [
        truth[rng.integers(0, 4)] + [t[f], 0.5 * t[f]] + rng.normal(0, 0.05, 2)
        for f in range(m)
        for _ in range(counts[f])
    ]
    z = np.array(rows).reshape(-1, 2)
    k, q = len(z), known_first[-1]
    return (
        t,
        first,
        z,
        rng.uniform(0.02, 0.1, k),
        rng.random(k) < 0.7,
        truth[rng.integers(0, 4, q)] + rng.normal(0, 0.05, (q, 2)),
        rng.uniform(0.001, 0.01, q),
        known_first,
    )


@pytest.mark.parametrize("seed", [0, 1, 2], ids=["seed0", "seed1", "seed2"])
def test_update_frames_is_update_frame_by_frame(seed):
    """One compiled call over a cycle's frames leaves the tracker exactly as one update per
    frame does (empty frames only predict), and reports the same tracks."""
    rng = np.random.default_rng(seed)
    batch, single = ObstacleTracker(), ObstacleTracker()
    for cycle in range(20):
        t, first, z, sigma, mk, kp, kv, kfirst = _random_frames(rng, 8)
        t = t + 2 * cycle
        got = batch.update_frames(t, first, z, sigma, mk, kp, kv, kfirst)
        want = []
        for f in range(len(t)):
            a, b, ka, kb = first[f], first[f + 1], kfirst[f], kfirst[f + 1]
            want += single.update(t[f], z[a:b], sigma[a:b], kp[ka:kb], kv[ka:kb], mk[a:b]).tolist()
        assert got.tolist() == want
        for name in ("ids", "pos", "vel", "vel_smooth", "p", "hits", "t_seen"):
            assert np.array_equal(getattr(batch, name), getattr(single, name)), name
        assert batch.t == single.t
        batch.prune(t[-1])
        single.prune(t[-1])
    assert len(batch) > 0
    tb, ts = batch.objects(40.1), single.objects(40.1)
    assert tb.track == ts.track and len(tb) > 0
    assert np.array_equal(tb.pos_fcs, ts.pos_fcs) and np.array_equal(tb.confidence, ts.confidence)


def test_objects_report_confirmed_tracks_most_confident_first():
    tr = ObstacleTracker(TrackParams(confirm_hits=3, confidence_tau=2.0))
    for k in range(6):  # track 0 seen 6 times, track 1 three times, track 2 once
        z = [[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]][: 1 if k < 3 else (2 if k < 5 else 3)]
        tr.update(k * 0.1, np.array(z), 0.05)
    out = tr.objects(0.5)
    assert out.track == (0, 1)  # track 2 is tentative (1 hit)
    assert out.confidence[0] == pytest.approx(1.0) and out.sigma[0] == pytest.approx(
        np.sqrt(tr.p[0, 0])
    )
    assert out.confidence[1] == pytest.approx(3 / 6)  # hits / (2 confirm_hits)
    later = tr.objects(2.5)  # decayed with the age of the last sighting: track 1 to 0.18
    assert later.track == (0,) and later.confidence[0] == pytest.approx(np.exp(-1))
    assert not out.pos_fcs.flags.writeable
