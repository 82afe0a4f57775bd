"""Readable twins of the compiled kernels in :mod:`omnisoccer.worldmodel.frames`.

Each function here computes what its kernel computes, in NumPy over a frame's rows, so a reader
can check the rules; the kernels stay the ones that run. ``tests/worldmodel/
test_frames_reference.py`` checks that both agree.

Twins: ``_best_balls`` :func:`best_balls_reference`; ``_ball_sightings``
:func:`ball_sightings_reference`; ``_admissible_obstacles``
:func:`admissible_obstacles_reference`.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from omnisoccer.net.messages import COL_CONFIDENCE, COL_DISTANCE, COL_SIGMA, COL_TEAM, COL_X, COL_Y
from omnisoccer.worldmodel.frames import (
    INFO_SCALE,
    INFO_VAR_TH,
    INFO_VAR_X,
    INFO_VAR_Y,
    INFO_VX,
    INFO_VY,
    INFO_W,
)


def best_balls_reference(
    balls: NDArray[np.float64],
    first: NDArray[np.int64],
    range_max: float,
    min_conf: float,
    hx: float,
    hy: float,
    in_field: bool,
) -> NDArray[np.int64]:
    """Per frame ``f`` (rows ``first[f]:first[f + 1]`` of ``balls`` (k, 5)), the row of its
    admissible sighting with the smallest sigma (the first of equals), -1 if none. Admissible:
    distance <= ``range_max`` (m), confidence >= ``min_conf`` and, if ``in_field``,
    ``|x| <= hx`` and ``|y| <= hy`` (m)."""
    ok = (balls[:, COL_DISTANCE] <= range_max) & (balls[:, COL_CONFIDENCE] >= min_conf)
    if in_field:
        ok &= (np.abs(balls[:, COL_X]) <= hx) & (np.abs(balls[:, COL_Y]) <= hy)
    best = np.full(len(first) - 1, -1, np.int64)
    for f in range(len(best)):
        rows = np.arange(first[f], first[f + 1])[ok[first[f] : first[f + 1]]]
        if len(rows):
            best[f] = rows[np.argmin(balls[rows, COL_SIGMA])]
    return best


def ball_sightings_reference(
    balls: NDArray[np.float64],
    first: NDArray[np.int64],
    info: NDArray[np.float64],
    k2: NDArray[np.float64],
    range_max: float,
    min_conf: float,
    hx: float,
    hy: float,
    calibrated: bool,
    table_d: NDArray[np.float64],
    table_sigma: NDArray[np.float64],
    bearing_sigma: float,
    occluded_rel: float,
    white: float,
    time_var: float,
) -> NDArray[np.float64]:
    """The noise model of :func:`~omnisoccer.worldmodel.frames.ball_sightings` for each frame's
    best ball (:func:`best_balls_reference`, in the field), at distance ``d``:

    - pose variance ``var_pose = (var_x + var_y) / 2 + d^2 var_theta``; ``pose = k2 var_pose``;
    - white sigma: uncalibrated ``sqrt(max(sigma^2 - var_pose, 0))``; a full ball
      (confidence >= 0.8) ``sqrt((max(interp(d, table), 1e-3)^2 + (d bearing_sigma)^2) / 2)``;
      a partly hidden one ``d occluded_rel``; then ``sqrt(white_sigma^2 + white pose)``,
      at least 1e-4;
    - variance ``(1 - white) pose + time_var (vx^2 + vy^2 + d^2 w^2)``.

    Returns:
        (k, 5) rows ``[frame, x, y, sigma, var]`` for the frames with a ball.
    """
    best = best_balls_reference(balls, first, range_max, min_conf, hx, hy, True)
    frames = np.flatnonzero(best >= 0)
    b = balls[best[frames]]
    inf = info[frames]
    d = b[:, COL_DISTANCE]
    var_pose = 0.5 * (inf[:, INFO_VAR_X] + inf[:, INFO_VAR_Y]) + d * d * inf[:, INFO_VAR_TH]
    if not calibrated:
        sigma = np.sqrt(np.maximum(b[:, COL_SIGMA] ** 2 - var_pose, 0.0))
    else:
        sr = np.maximum(np.interp(d, table_d, table_sigma), 1e-3)
        full = np.sqrt(0.5 * (sr * sr + (d * bearing_sigma) ** 2))
        sigma = np.where(b[:, COL_CONFIDENCE] >= 0.8, full, d * occluded_rel)
    pose = var_pose * k2[frames]
    sigma = np.maximum(np.sqrt(sigma * sigma + white * pose), 1e-4)
    speed2 = inf[:, INFO_VX] ** 2 + inf[:, INFO_VY] ** 2 + d * d * inf[:, INFO_W] ** 2
    var = (1.0 - white) * pose + time_var * speed2
    return np.column_stack([frames, b[:, COL_X], b[:, COL_Y], sigma, var])


def admissible_obstacles_reference(
    rows: NDArray[np.float64],
    first: NDArray[np.int64],
    info: NDArray[np.float64],
    range_max: float,
    min_conf: float,
    hx: float,
    hy: float,
    team: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
    """The obstacle rows with distance <= ``range_max``, confidence >= ``min_conf``, inside
    ``|x| <= hx``, ``|y| <= hy`` and not of ``team``: their positions (m), sigmas times their
    frame's pose scale, whether each may be a teammate (team -1: no marker seen), and the new
    ``first`` (m + 1,)."""
    ok = (
        (rows[:, COL_DISTANCE] <= range_max)
        & (rows[:, COL_CONFIDENCE] >= min_conf)
        & (np.abs(rows[:, COL_X]) <= hx)
        & (np.abs(rows[:, COL_Y]) <= hy)
        & (rows[:, COL_TEAM] != team)
    )
    frame = np.repeat(np.arange(len(first) - 1), np.diff(first))
    kept = rows[ok]
    sigma = kept[:, COL_SIGMA] * info[frame[ok], INFO_SCALE]
    per_frame = [int(ok[a:b].sum()) for a, b in itertools.pairwise(first)]
    out_first = np.concatenate([[0], np.cumsum(per_frame)]).astype(np.int64)
    return kept[:, [COL_X, COL_Y]], sigma, kept[:, COL_TEAM] == -1.0, out_first
