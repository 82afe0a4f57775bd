"""The compiled obstacle-tracker kernels agree with their NumPy twins in
worldmodel/tracks_reference.py."""

import math

import numpy as np
import pytest

from omnisoccer.net.messages import MessageError, Opponents
from omnisoccer.worldmodel.tracks import (
    _confidence,
    _exclude,
    _predict,
    _prune,
    _report,
    _update_frames,
    opponents_table,
)
from omnisoccer.worldmodel.tracks_reference import (
    TrackRows,
    confidence_reference,
    exclude_reference,
    predict_reference,
    prune_reference,
    report_reference,
    update_frames_reference,
)

TIGHT = {"rtol": 1e-12, "atol": 1e-12}


def _tracks(rng, n, t=1.0):
    return TrackRows(
        ids=rng.permutation(50)[:n].astype(np.int64),
        pos=rng.uniform(-3, 3, (n, 2)),
        vel=rng.normal(0, 1, (n, 2)),
        vel_smooth=rng.normal(0, 1, (n, 2)),
        p=np.column_stack(
            [rng.uniform(0.01, 0.2, n), rng.normal(0, 0.01, n), rng.uniform(0.5, 2, n)]
        ),
        hits=rng.integers(1, 8, n).astype(np.int64),
        t_seen=t - rng.uniform(0, 4, n),
    )


def _buffers(tracks, spare):
    """The kernels' preallocated buffers (one tuple, as ``ObstacleTracker.buffers``): the
    live rows, then ``spare`` rows of rubbish."""
    return tuple(np.concatenate([a, np.full((spare, *a.shape[1:]), 7, a.dtype)]) for a in tracks)


def _rules(q=9.0, gate=16.0, speed_max=5.0, lowpass=0.3, init_vs=2.25, max_tracks=8):
    """A kernels' rules tuple (``tracks.track_rules``): timeout 3 s, merge distance 0.35 m,
    3 hits to confirm, tau 2 s."""
    return (q, gate, speed_max, lowpass, init_vs, 3.0, 0.35, 3, max_tracks, 2.0)


def _assert_live_rows(buffers, n, want):
    assert n == len(want.ids)
    for got, w in zip(buffers, want, strict=True):
        np.testing.assert_allclose(got[:n], w, **TIGHT)


def test_predict_equals_its_twin():
    rng = np.random.default_rng(51)
    tr = _tracks(rng, 6)
    want = predict_reference(tr, 0.05, 9.0)
    buf = _buffers(tr, 2)
    _predict(buf[1], buf[2], buf[4], 6, 0.05, 9.0)
    _assert_live_rows(buf, 6, want)


def test_update_frames_equals_its_twin_on_random_frames():
    """Several frames of sightings near the tracks and the known teammates (some gated out,
    some new): the same tracks, ids per sighting, next id and time."""
    rng = np.random.default_rng(52)
    seen = {"matched": 0, "consumed": 0, "new": 0}
    for trial in range(40):
        n = int(rng.integers(0, 6))
        tr = _tracks(rng, n)
        m = int(rng.integers(1, 4))
        counts = rng.integers(0, 5, m)
        first = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        k = int(first[-1])
        near = tr.pos[rng.integers(0, n, k)] if n else np.zeros((k, 2))
        z = near + rng.normal(0, 0.3, (k, 2)) + (rng.random((k, 1)) < 0.3) * 3.0
        sigma = rng.uniform(0.05, 0.3, k)
        mk = rng.random(k) < 0.7
        kcounts = rng.integers(0, 3, m)
        kfirst = np.concatenate([[0], np.cumsum(kcounts)]).astype(np.int64)
        nk = int(kfirst[-1])
        known = z[rng.integers(0, k, nk)] if k else rng.uniform(-3, 3, (nk, 2))
        known = known + rng.normal(0, 0.1, (nk, 2))
        kvar = rng.uniform(0.01, 0.05, int(kfirst[-1]))
        t = 1.0 + np.sort(rng.uniform(-0.1, 0.2, m))
        t_now = math.nan if trial % 5 == 0 else 1.0
        args = (t, first, z, sigma, mk, known, kvar, kfirst)
        want = update_frames_reference(tr, 60, t_now, 9.0, *args, 16.0, 5.0, 0.3, 2.25)
        buf = _buffers(tr, k)
        out = np.empty(k, np.int64)
        n_new, next_id, t_new = _update_frames(buf, n, 60, t_now, *args, _rules(), out)
        want_tracks, want_next, want_t, want_out = want
        _assert_live_rows(buf, n_new, want_tracks)
        assert (next_id, t_new) == (want_next, want_t)
        np.testing.assert_array_equal(out, want_out)
        seen["consumed"] += int((out == -2).sum())
        seen["new"] += int((out >= 60).sum())
        seen["matched"] += int(((out >= 0) & (out < 60)).sum())
    assert min(seen.values()) > 5, seen


def test_update_frames_refuses_non_finite_sightings_as_its_twin():
    rng = np.random.default_rng(53)
    tr = _tracks(rng, 2)
    z = np.array([[0.0, np.nan]])
    args = (
        np.array([1.0]),
        np.array([0, 1]),
        z,
        np.ones(1),
        np.ones(1, bool),
        np.zeros((0, 2)),
        np.zeros(0),
        np.array([0, 0]),
    )
    assert update_frames_reference(tr, 60, 1.0, 9.0, *args, 16.0, 5.0, 0.3, 2.25) is None
    n, _, _ = _update_frames(_buffers(tr, 1), 2, 60, 1.0, *args, _rules(), np.empty(1, np.int64))
    assert n == -1


def test_confidence_and_report_equal_their_twins():
    rng = np.random.default_rng(54)
    for _ in range(30):
        tr = _tracks(rng, int(rng.integers(0, 8)))
        for h, s in zip(tr.hits, tr.t_seen, strict=True):
            assert _confidence(h, s, 1.0, 3, 2.0) == confidence_reference(h, s, 1.0, 3, 2.0)
        got = _report(tuple(tr), len(tr.ids), 1.0, 0.1, _rules(), 0.2)
        want = report_reference(tr, 1.0, 0.1, 3, 2.0, 0.2)
        for g, w in zip(got[:5], want[:5], strict=True):
            np.testing.assert_allclose(g, w, **TIGHT)
        assert got[5] is want[5] is True


def test_report_says_whether_it_is_finite_as_its_twin():
    rng = np.random.default_rng(55)
    tr = _tracks(rng, 6)
    tr.hits[:] = 6  # all confirmed and seen recently: every track reported
    tr.t_seen[:] = 1.0
    tr.vel[2, 1] = np.inf  # its predicted position: not finite
    got = _report(tuple(tr), len(tr.ids), 1.0, 0.1, _rules(), 0.2)
    want = report_reference(tr, 1.0, 0.1, 3, 2.0, 0.2)
    assert len(got[0]) == 6 and got[5] is want[5] is False
    # its table: the constructor's error for the constructor's arrays
    with pytest.raises(MessageError) as seen:
        opponents_table(got)
    with pytest.raises(MessageError) as constructed:
        Opponents(tuple(got[0].tolist()), *(a.copy() for a in got[1:5]))
    assert str(seen.value) == str(constructed.value)


def test_a_finite_reports_table_is_the_constructed_one_and_keeps_its_arrays():
    rng = np.random.default_rng(56)
    tr = _tracks(rng, 6)
    tr.hits[:] = 6
    report = _report(tuple(tr), len(tr.ids), 1.0, 0.1, _rules(), 0.2)
    table = opponents_table(report)
    want = Opponents(tuple(report[0].tolist()), *(a.copy() for a in report[1:5]))
    assert table.track == want.track
    for name, kept in zip(("pos_fcs", "vel_fcs", "sigma", "confidence"), report[1:5], strict=True):
        got = getattr(table, name)
        assert got is kept and not got.flags.writeable
        assert np.array_equal(got, getattr(want, name))


@pytest.mark.parametrize("max_tracks", [2, 8], ids=["over_max", "within_max"])
def test_prune_and_exclude_equal_their_twins(max_tracks):
    rng = np.random.default_rng(55)
    for _ in range(30):
        n = int(rng.integers(0, 10))
        tr = _tracks(rng, n)
        tr.pos[:] = rng.uniform(-1, 1, (n, 2))  # crowded: pairs to merge
        want = prune_reference(tr, 1.0, 3.0, 0.35, 3, max_tracks, 2.0)
        buf = _buffers(tr, 1)
        got = _prune(buf, n, 1.0, _rules(max_tracks=max_tracks))
        _assert_live_rows(buf, got, want)
        pts = rng.uniform(-1, 1, (3, 2))
        want = exclude_reference(tr, pts, 0.3)
        buf = _buffers(tr, 1)
        _assert_live_rows(buf, _exclude(buf, n, pts, 0.3), want)
