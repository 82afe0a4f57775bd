"""The batched twist estimator: every row to the bit what one robot's estimator gives, and
both what the formula of ``agent.twist`` gives written out in scalars."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from omnisoccer.agent.twist import TwistEstimator, _twist_rows, twist_step
from omnisoccer.core.config import load_robot
from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization.odometry import EncoderWheels


def scalar_twists(wheels: EncoderWheels, frames, headings, tau=0.02):
    """The module's formula for one robot, in Python floats (the inverse by ndarray.dot)."""
    q, inv = wheels.metres_per_tick, wheels.geometry.inverse
    tw, last, out = [0.0, 0.0, 0.0], None, []
    for f, h in zip(frames, headings, strict=True):
        rim = [n * q for n in f.free_ticks.tolist()]
        if last is not None and f.t - last[0] > 1e-6:
            dt = f.t - last[0]
            rates = np.array([(a - b) / dt for a, b in zip(rim, last[1], strict=True)])
            u, v, w = inv.dot(rates).tolist()
            c, s = math.cos(h), math.sin(h)
            a = dt / (tau + dt)
            tw = [
                tw[0] + a * (c * u - s * v - tw[0]),
                tw[1] + a * (s * u + c * v - tw[1]),
                tw[2] + a * (w - tw[2]),
            ]
        last = (f.t, rim)
        out.append(tw)
    return np.array(out)


def _streams(n: int, k: int, seed: int):
    """``n`` robots' ``k`` frames of free-wheel counts at 200 Hz (a repeated stamp now and
    then) and headings."""
    rng = np.random.default_rng(seed)
    rates = rng.normal(0.0, 300.0, size=(n, 1, 3)) + rng.normal(0.0, 40.0, size=(n, k, 3))
    ticks = np.cumsum(rates, axis=1).astype(np.int64)
    t = np.arange(k) * 0.005
    t[7] = t[6]  # a repeated stamp: no update, the reference moves on
    headings = rng.uniform(-np.pi, np.pi, size=(n, k))
    return t, ticks, headings


def _frame(t, robot, free):
    z = np.zeros(3, np.int64)
    return SensorFrame(float(t), robot, z, free, np.ones(3, bool), -1)


@pytest.mark.parametrize("n", [1, 8])
def test_batch_rows_equal_single_robots_and_the_formula(n):
    wheels = EncoderWheels.from_robot(load_robot("omni3"), "free")
    t, ticks, headings = _streams(n, 200, seed=n)
    batch = TwistEstimator(wheels, n=n)
    singles = [TwistEstimator(wheels) for _ in range(n)]
    got_batch, got_single = [], []
    for k in range(len(t)):
        batch.update_rows(float(t[k]), ticks[:, k], headings[:, k].tolist())
        got_batch.append(batch.twists_fcs)
        got_single.append(
            [
                singles[i].update(_frame(t[k], i, ticks[i, k]), float(headings[i, k])).copy()
                for i in range(n)
            ]
        )
    got_batch, got_single = np.array(got_batch), np.array(got_single)
    for i in range(n):
        frames = [_frame(t[k], i, ticks[i, k]) for k in range(len(t))]
        ref = scalar_twists(wheels, frames, headings[i].tolist())
        assert np.array_equal(got_single[:, i], ref)
        assert np.array_equal(got_batch[:, i], ref)
    # The numbers are real velocities, not zeros: ~300 counts per 5 ms of rim speed.
    assert np.abs(got_batch[-1]).max() > 0.5


def test_rows_subset_and_shared_rows():
    """An update of some rows leaves the others; a shared estimator's row views give each
    robot's own numbers; arrays handed out are never changed afterwards."""
    wheels = EncoderWheels.from_robot(load_robot("omni3"), "free")
    t, ticks, headings = _streams(3, 50, seed=5)
    singles = [TwistEstimator(wheels) for _ in range(3)]
    for i in range(3):  # a few frames alone first, then shared
        for k in range(5):
            singles[i].update(_frame(t[k], i, ticks[i, k]), float(headings[i, k]))
    refs = [TwistEstimator(wheels) for _ in range(3)]
    for i in range(3):
        for k in range(5):
            refs[i].update(_frame(t[k], i, ticks[i, k]), float(headings[i, k]))
    batch = TwistEstimator.sharing(singles)
    rows = [batch.row(i) for i in range(3)]
    held = rows[0].twist_fcs
    before = held.copy()
    for k in range(5, 50):
        if k % 2:
            batch.update_rows(float(t[k]), ticks[[0, 2], k], headings[[0, 2], k].tolist(), [0, 2])
            rows[1].update(_frame(t[k], 1, ticks[1, k]), float(headings[1, k]))
        else:
            batch.update_rows(float(t[k]), ticks[:, k], headings[:, k].tolist())
        for i in range(3):
            want = refs[i].update(_frame(t[k], i, ticks[i, k]), float(headings[i, k]))
            assert np.array_equal(rows[i].twist_fcs, want)
    assert np.array_equal(held, before)


def test_mixed_wheel_sets_are_refused():
    a = EncoderWheels.from_robot(load_robot("omni3"), "free")
    b = EncoderWheels.from_robot(load_robot("diff2"), "drive")
    with pytest.raises(ValueError, match="differ in size"):
        TwistEstimator([a, b])


@numba.njit(cache=False)
def _nb_dot(a, x):  # pragma: no cover - compiled
    return np.dot(a, x)


@pytest.mark.parametrize("m", [3, 4])
def test_compiled_dot_is_ndarray_dot_to_the_bit(m):
    """The kernel's ``np.dot`` (BLAS) gives NumPy's ``ndarray.dot`` floats, the product one
    robot's estimator has always used, on many random inputs of every magnitude."""
    rng = np.random.default_rng(m)
    for _ in range(3000):
        a = rng.normal(size=(3, m)) * 10 ** rng.uniform(-3, 3)
        x = rng.normal(size=m) * 10 ** rng.uniform(-3, 3)
        assert np.array_equal(_nb_dot(a, x), a.dot(x))


def test_kernel_equals_its_numpy_twin():
    """``_twist_rows`` on random rows (some without an earlier frame, some too close in time)
    gives ``twist_step``'s twists for the rows that step and keeps the others."""
    rng = np.random.default_rng(11)
    n, m, tau = 6, 3, 0.02
    inv = rng.normal(size=(n, 3, m))
    q = rng.uniform(1e-5, 1e-4, n)
    for _ in range(50):
        twists = rng.normal(size=(n, 3))
        t_last = rng.uniform(0.0, 0.01, n)
        t_last[0] = np.nan  # no frame yet
        t = 0.01 + rng.uniform(0.0, 0.01)
        t_last[1] = t - 1e-7  # too close: no step
        rim_last = rng.normal(0.0, 1.0, (n, m))
        ticks = rng.integers(-(10**6), 10**6, (n + 2, m + 1))
        robots = rng.permutation(n + 2)[:n].astype(np.int64)
        rows = np.arange(n, dtype=np.int64)
        heading = rng.uniform(-np.pi, np.pi, n)
        tl, rl = t_last.copy(), rim_last.copy()
        got = np.full((n, 3), np.nan)
        _twist_rows(t, ticks, robots, rows, heading, twists, tl, rl, q, inv, tau, got)
        rim = ticks[robots, :m] * q[:, None]
        go = np.flatnonzero(t - t_last > 1e-6)
        want = twists.copy()
        want[go] = twist_step(
            twists[go], t - t_last[go], rim[go] - rim_last[go], inv[go], heading[go], tau
        )
        assert np.array_equal(got, want)
        assert np.array_equal(tl, np.full(n, t)) and np.array_equal(rl, rim)
        assert set(go.tolist()) == set(range(2, n))
