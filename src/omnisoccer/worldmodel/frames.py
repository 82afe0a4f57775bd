"""A batch of robot frames (the observations a station cycle folds in) as arrays, and the
fusion's per-sighting rules over all of their rows at once.

An :class:`~omnisoccer.net.messages.Observation` carries its sightings as rows
(``Observation.balls`` (k, 8), ``.obstacles`` (k, 10); columns ``COL_*``, FCS, m). A
:class:`FrameBatch` stacks the rows of ``m`` frames per kind (frame ``f``'s rows are
``first[f]:first[f + 1]``) beside one row of numbers per frame (capture time, robot, pose
variances, velocity). The rules (``worldmodel.fusion``: range, confidence, field, team; the
ball sighting noise model) then run as one compiled loop over every row of the cycle: with
~10 frames of ~6 rows, per-column array expressions would spend their time in NumPy's per-call
overhead (microseconds a call), not in arithmetic.

Each kernel does, per row, the same floating-point operations in the same order as a
sighting-by-sighting loop would, so the fused models do not depend on how rows are batched.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.worldmodel.frames_reference``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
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
    Observation,
)

if TYPE_CHECKING:
    from omnisoccer.worldmodel.fusion import FusionParams

#: Columns of :attr:`FrameBatch.info` (see there).
(
    INFO_T,
    INFO_ROBOT,
    INFO_SCALE,
    INFO_VAR_X,
    INFO_VAR_Y,
    INFO_VAR_TH,
    INFO_VX,
    INFO_VY,
    INFO_W,
    INFO_X,
    INFO_Y,
    INFO_THETA,
) = range(12)


@dataclass(frozen=True)
class FrameBatch:
    """``m`` robot frames folded in together, in order, as arrays.

    Attributes:
        obs: the observations.
        rows: ``info``'s rows as tuples of Python numbers (for per-frame Python code).
        info: (m, 12) per frame ``[t, robot, scale, var_x, var_y, var_theta, vx, vy, w, x,
            y, theta]`` (columns ``INFO_*``): capture time (s), robot id, the factor on its
            sightings' sigmas for a poor pose ``1 / sqrt(max(pose_confidence, 0.05))``, the
            pose covariance's diagonal (m^2, m^2, rad^2), the robot's velocity (m/s, m/s,
            rad/s) and its pose (m, m, rad; FCS).
        balls: (kb, 8) every frame's ball rows, frame after frame.
        ball_first: (m + 1,) frame ``f``'s ball rows are ``ball_first[f]:ball_first[f + 1]``.
        obstacles: (ko, 10) every frame's obstacle rows, frame after frame.
        obstacle_first: (m + 1,) as ``ball_first``, for ``obstacles``.
    """

    obs: Sequence[Observation]
    rows: list[tuple[float, ...]]
    info: NDArray[np.float64]
    balls: NDArray[np.float64]
    ball_first: NDArray[np.int64]
    obstacles: NDArray[np.float64]
    obstacle_first: NDArray[np.int64]

    @classmethod
    def of(cls, obs: Sequence[Observation]) -> FrameBatch:
        """The batch of ``obs`` (at least one), in the given order."""
        rows, flat, nb, no = [], [], [0], [0]
        for o in obs:
            row = frame_row(o)
            rows.append(row)
            flat += row  # NumPy converts a flat list of floats twice as fast as nested ones
            nb.append(nb[-1] + len(o.balls))
            no.append(no[-1] + len(o.obstacles))
        # Always fresh (writeable) arrays, even for one frame: the compiled kernels then see
        # one array type, and no cycle of a single robot compiles a variant while playing.
        # The instance's dict filled directly: the frozen constructor sets each field through
        # object.__setattr__, several times the cost (a station builds one batch a cycle).
        if len(obs) == 1:  # one frame (a cycle of a one-robot team): its rows' copies
            balls, obstacles = obs[0].balls.copy(), obs[0].obstacles.copy()
        else:
            balls = np.concatenate([o.balls for o in obs])
            obstacles = np.concatenate([o.obstacles for o in obs])
        batch = object.__new__(cls)
        batch.__dict__.update(
            obs=obs,
            rows=rows,
            info=np.array(flat, float).reshape(len(obs), 12),
            balls=balls,
            ball_first=np.array(nb),
            obstacles=obstacles,
            obstacle_first=np.array(no),
        )
        return batch

    @property
    def t(self) -> NDArray[np.float64]:
        """(m,) capture times (s), a contiguous copy."""
        return self.info[:, INFO_T].copy()

    @property
    def robot(self) -> NDArray[np.float64]:
        """(m,) robot ids (as floats), a contiguous copy."""
        return self.info[:, INFO_ROBOT].copy()

    @property
    def velocity_xy(self) -> NDArray[np.float64]:
        """(m, 2) the robots' velocities (m/s, FCS)."""
        return self.info[:, INFO_VX : INFO_VY + 1]


def frame_row(o: Observation) -> tuple[float, ...]:
    """``o``'s row of :attr:`FrameBatch.info` as a tuple of Python numbers (see there)."""
    c, v = o.pose_cov.tolist(), o.velocity_fcs.tolist()
    scale = 1.0 / math.sqrt(max(o.pose_confidence, 0.05))
    return (o.t, o.robot, scale, c[0][0], c[1][1], c[2][2], *v, *o.pose_fcs.tolist())


def _field_box(params: FusionParams) -> tuple[float, float]:
    """Half length and half width (m) of the field plus its margin."""
    return (
        params.field_half_m[0] + params.field_margin_m,
        params.field_half_m[1] + params.field_margin_m,
    )


def best_balls(
    frames: FrameBatch, params: FusionParams, in_field: bool = True
) -> NDArray[np.int64]:
    """Which ball sighting each frame contributes: of its admissible ones (within
    ``ball_range_max_m``, at least ``min_confidence``, and, if ``in_field``, inside the field
    plus its margin) the one with the smallest sigma (the first of equals).

    Returns:
        (m,) per frame, its row of ``frames.balls``, -1 if none.
    """
    hx, hy = _field_box(params)
    return _best_balls(
        frames.balls,
        frames.ball_first,
        params.ball_range_max_m,
        params.min_confidence,
        hx,
        hy,
        in_field,
    )


@njit(cache=True)
def _best_balls(balls, first, range_max, min_conf, hx, hy, in_field):  # pragma: no cover
    m = first.shape[0] - 1
    best = np.full(m, -1, np.int64)
    for f in range(m):
        for i in range(first[f], first[f + 1]):
            if balls[i, COL_DISTANCE] > range_max or balls[i, COL_CONFIDENCE] < min_conf:
                continue
            if in_field and not (abs(balls[i, COL_X]) <= hx and abs(balls[i, COL_Y]) <= hy):
                continue
            b = best[f]
            if b < 0 or balls[i, COL_SIGMA] < balls[b, COL_SIGMA]:
                best[f] = i
    return best


def ball_sightings(frames: FrameBatch, params: FusionParams) -> NDArray[np.float64]:
    """The ball sighting each frame gives the station's ball filter (``best_balls``, in the
    field), with its noise: its white error's covariance (m^2, FCS) and isotropic sigma (m,
    1 sigma per axis), and the variance (m^2 per axis) of its robot's pose error carried into
    it, from the sighting's own camera sigmas (``COL_SIGMA_RADIAL``, ``COL_SIGMA_TANGENTIAL``,
    the robot's sensor model) along and across its line of sight (``COL_BEARING``, ``b``):

        pose    = pose_sigma_scale^2 (var_xy + d^2 var_theta) / pose_confidence
        R       = R(b) diag(sr^2, st^2) R(b)' + pose_white_share pose I
        sigma^2 = (sr^2 + st^2) / 2 + pose_white_share pose           (half R's trace)
        var     = (1 - pose_white_share) pose + pose_time_sigma_s^2 (vx^2 + vy^2 + d^2 w^2)

    ``var_xy`` is the mean of the pose's x and y variances; the reported pose covariance is
    scaled to the localizer's real error (``pose_sigma_scale``). With
    ``params.isotropic_sightings`` ``R`` is ``sigma^2 I``.

    Returns:
        (k, 8) one row per frame with a sighting, in frame order: ``[frame, x, y, sigma,
        var, r_xx, r_xy, r_yy]`` (frame index, position (m, FCS), sigma (m), var (m^2), R's
        terms (m^2)).
    """
    hx, hy = _field_box(params)
    # (pose_sigma_scale x scale)^2 with Python's float power, as the per-sighting model had
    # it (libm's pow and x * x differ in the last bit for ~0.1% of values)
    pss = params.pose_sigma_scale
    k2 = np.array([(pss * r[INFO_SCALE]) ** 2 for r in frames.rows])  # info's, as floats
    return _ball_sightings(
        frames.balls,
        frames.ball_first,
        frames.info,
        k2,
        params.ball_range_max_m,
        params.min_confidence,
        hx,
        hy,
        params.pose_white_share,
        params.pose_time_sigma_s**2,
        params.isotropic_sightings,
    )


@njit(cache=True)
def _ball_sightings(
    balls,
    first,
    info,
    k2,
    range_max,
    min_conf,
    hx,
    hy,
    white,
    time_var,
    isotropic,
):  # pragma: no cover - compiled
    best = _best_balls(balls, first, range_max, min_conf, hx, hy, True)
    out = np.empty((best.shape[0], 8))
    k = 0
    for f in range(best.shape[0]):
        b = best[f]
        if b < 0:
            continue
        d = balls[b, COL_DISTANCE]
        var_pose = 0.5 * (info[f, INFO_VAR_X] + info[f, INFO_VAR_Y]) + d * d * info[f, INFO_VAR_TH]
        sr, st = balls[b, COL_SIGMA_RADIAL], balls[b, COL_SIGMA_TANGENTIAL]
        r2, t2 = sr * sr, st * st
        pose = var_pose * k2[f]
        sigma = max(math.sqrt(0.5 * (r2 + t2) + white * pose), 1e-4)
        vx, vy, w = info[f, INFO_VX], info[f, INFO_VY], info[f, INFO_W]
        out[k, 0], out[k, 1], out[k, 2] = f, balls[b, COL_X], balls[b, COL_Y]
        out[k, 3] = sigma
        out[k, 4] = (1.0 - white) * pose + time_var * (vx * vx + vy * vy + d * d * w * w)
        if isotropic:
            out[k, 5], out[k, 6], out[k, 7] = sigma * sigma, 0.0, sigma * sigma
        else:
            c, s = math.cos(balls[b, COL_BEARING]), math.sin(balls[b, COL_BEARING])
            out[k, 5] = c * c * r2 + s * s * t2 + white * pose
            out[k, 6] = c * s * (r2 - t2)
            out[k, 7] = s * s * r2 + c * c * t2 + white * pose
        k += 1
    return out[:k]


def admissible_obstacles(
    frames: FrameBatch, params: FusionParams, team: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
    """The obstacle sightings the fusion uses: within ``obstacle_range_max_m``, at least
    ``min_confidence``, inside the field plus its margin, and not marked as ``team``'s.

    Returns:
        Their positions (k, 2) (m, FCS), sigmas (k,) (m, times their frame's pose
        confidence scale), whether each may be a teammate (k,) (no marker seen), and
        ``first`` (m + 1,): frame ``f``'s are rows ``first[f]:first[f + 1]``.
    """
    hx, hy = _field_box(params)
    return _admissible_obstacles(
        frames.obstacles,
        frames.obstacle_first,
        frames.info,
        params.obstacle_range_max_m,
        params.min_confidence,
        hx,
        hy,
        float(team),
    )


@njit(cache=True)
def _admissible_obstacles(
    rows, first, info, range_max, min_conf, hx, hy, team
):  # pragma: no cover - compiled
    m, n = first.shape[0] - 1, rows.shape[0]
    z = np.empty((n, 2))
    sigma = np.empty(n)
    may_be_mate = np.empty(n, np.bool_)
    out_first = np.zeros(m + 1, np.int64)
    k = 0
    for f in range(m):
        for i in range(first[f], first[f + 1]):
            x, y = rows[i, COL_X], rows[i, COL_Y]
            if (
                rows[i, COL_DISTANCE] <= range_max
                and rows[i, COL_CONFIDENCE] >= min_conf
                and abs(x) <= hx
                and abs(y) <= hy
                and rows[i, COL_TEAM] != team
            ):
                z[k, 0], z[k, 1] = x, y
                sigma[k] = rows[i, COL_SIGMA] * info[f, INFO_SCALE]
                may_be_mate[k] = rows[i, COL_TEAM] == -1.0
                k += 1
        out_first[f + 1] = k
    return z[:k], sigma[:k], may_be_mate[:k], out_first
