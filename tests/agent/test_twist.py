"""The batched twist estimator: every row to the bit what one robot's estimator gives, and
both what the formula of ``agent.twist`` gives written out in scalars."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.agent.twist import TwistEstimator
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
