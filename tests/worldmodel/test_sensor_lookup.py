"""The sensor model's look-ups (one search for both tables, slopes worked out once) give the
floats of the formula they replace, ``slope (d - x0) + y0`` with the slope worked out at
each call, on every segment, at the ends and beyond them."""

from __future__ import annotations

import bisect
import math

import numpy as np

from omnisoccer.worldmodel.sensor import MIN_SIGMA_M, OCCLUDED_CONFIDENCE, SensorModel


def _interp(d: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    if d <= xs[0]:
        return ys[0]
    j = bisect.bisect_right(xs, d) - 1
    if j >= len(xs) - 1:
        return ys[-1]
    slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
    return slope * (d - xs[j]) + ys[j]


def _ball(s: SensorModel, d: float, c: float) -> tuple[float, float]:
    if c < OCCLUDED_CONFIDENCE:
        r = max(d * s.ball_occluded_rel_sigma, MIN_SIGMA_M)
        return r, r
    bd, bt = s.ball_sigma_d, s.ball_tangential_m
    sr = max(_interp(d, bd, s.ball_sigma_m), 1e-3)
    st = _interp(d, bd, bt) if bt else d * s.ball_bearing_sigma
    return max(sr, MIN_SIGMA_M), max(st, MIN_SIGMA_M)


def _obstacle(s: SensorModel, d: float) -> tuple[float, float]:
    od, ot = s.obstacle_sigma_d, s.obstacle_tangential_m
    sr = max(_interp(d, od, s.obstacle_sigma_m), 1e-3)
    st = _interp(d, od, ot) if ot else d * s.obstacle_bearing_sigma
    return max(sr, MIN_SIGMA_M), max(st, MIN_SIGMA_M)


def test_lookups_are_the_formulas_floats() -> None:
    tables = SensorModel(
        ball_sigma_d=(0.5, 1.0, 1.0, 3.0, 7.5),  # a step at 1 m
        ball_sigma_m=(0.01, 0.02, 0.05, 0.11, 0.4),
        ball_bearing_sigma=0.01,
        ball_occluded_rel_sigma=0.03,
        obstacle_sigma_d=(1.0, 2.0, 6.0),
        obstacle_sigma_m=(0.03, 0.05, 0.2),
        obstacle_bearing_sigma=0.02,
        ball_tangential_m=(0.02, 0.02, 0.03, 0.05, 0.1),
        obstacle_tangential_m=(0.04, 0.06, 0.1),
    )
    models = (SensorModel.shipped(), SensorModel.from_law((0.01, -0.01, 0.039), 0.02), tables)
    rng = np.random.default_rng(5)
    ds = [0.0, 0.5, 1.0, 2.0, 3.0, 6.0, 7.5, 12.0, *rng.uniform(0.0, 11.0, 400).tolist()]
    for s in models:
        for d in [*ds, *s.ball_sigma_d, *s.obstacle_sigma_d]:
            for c in (1.0, 0.5):
                assert s.ball_sigmas(d, c) == _ball(s, d, c), (s.source, d, c)
            assert s.obstacle_sigmas(d) == _obstacle(s, d), (s.source, d)
            assert all(math.isfinite(v) for v in s.obstacle_sigmas(d))
