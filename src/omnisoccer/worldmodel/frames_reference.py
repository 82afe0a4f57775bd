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

from omnisoccer.net.messages import (
    COL_BEARING,
    COL_CONFIDENCE,
    COL_DISTANCE,
    COL_SIGMA,
    COL_SIGMA_RADIAL,
    COL_SIGMA_TANGENTIAL,
    COL_TEAM,
    COL_X,
    COL_Y,
)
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
    """Per frame ``f`` (rows ``first[f]:first[f + 1]`` of ``balls`` (k, 8)), the row of its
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
    white: float,
    time_var: float,
    isotropic: bool,
) -> NDArray[np.float64]:
    """The noise model of :func:`~omnisoccer.worldmodel.frames.ball_sightings` for each frame's
    best ball (:func:`best_balls_reference`, in the field), at distance ``d``, bearing ``b``,
    with the camera's sigmas ``sr`` and ``st`` along and across the line of sight:

    - pose variance ``var_pose = (var_x + var_y) / 2 + d^2 var_theta``; ``pose = k2 var_pose``;
    - white covariance ``R = Rot(b) diag(sr^2, st^2) Rot(b)' + white pose I``, its isotropic
      sigma ``sqrt((sr^2 + st^2) / 2 + white pose)``, at least 1e-4 (``isotropic``: ``R`` is
      ``sigma^2 I``);
    - variance ``(1 - white) pose + time_var (vx^2 + vy^2 + d^2 w^2)``.

    Returns:
        (k, 8) rows ``[frame, x, y, sigma, var, r_xx, r_xy, r_yy]`` for the frames with a ball.
    """
    best = best_balls_reference(balls, first, range_max, min_conf, hx, hy, True)
    frames = np.flatnonzero(best >= 0)
    b = balls[best[frames]]
    inf = info[frames]
    d = b[:, COL_DISTANCE]
    var_pose = 0.5 * (inf[:, INFO_VAR_X] + inf[:, INFO_VAR_Y]) + d * d * inf[:, INFO_VAR_TH]
    pose = var_pose * k2[frames]
    r2, t2 = b[:, COL_SIGMA_RADIAL] ** 2, b[:, COL_SIGMA_TANGENTIAL] ** 2
    sigma = np.maximum(np.sqrt(0.5 * (r2 + t2) + white * pose), 1e-4)
    speed2 = inf[:, INFO_VX] ** 2 + inf[:, INFO_VY] ** 2 + d * d * inf[:, INFO_W] ** 2
    var = (1.0 - white) * pose + time_var * speed2
    if isotropic:
        r = np.column_stack([sigma**2, np.zeros_like(sigma), sigma**2])
    else:
        rot = np.stack(
            [
                np.column_stack([np.cos(b[:, COL_BEARING]), -np.sin(b[:, COL_BEARING])]),
                np.column_stack([np.sin(b[:, COL_BEARING]), np.cos(b[:, COL_BEARING])]),
            ],
            axis=1,
        )  # (k, 2, 2) rotations by the bearings
        diag = np.zeros((len(b), 2, 2))
        diag[:, 0, 0], diag[:, 1, 1] = r2, t2
        full = rot @ diag @ rot.transpose(0, 2, 1) + (white * pose)[:, None, None] * np.eye(2)
        r = np.column_stack([full[:, 0, 0], full[:, 0, 1], full[:, 1, 1]])
    return np.column_stack([frames, b[:, COL_X], b[:, COL_Y], sigma, var, r])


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
