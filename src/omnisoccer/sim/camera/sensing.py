"""The compiled sensing stage: every robot's camera frame of one instant in one call.

:func:`sense_frames` is the fast detection model (``model.DetectionModel``, whose readable
per-robot twin is ``model_reference.detect_reference``) and the realism profile's per-frame
camera errors (``sim.realism.CameraDistortion.apply`` and ``latency_s``) for ``m`` observers at
once, on arrays: the truth (every robot's pose, the ball) once, the observers' indices, their
mirrors' tilts and turns and accelerations stacked (N, 2) / (N,), and the calibration packed
once into :class:`ModelTables`. It draws from the camera's generator and the distortion's
generator exactly what the per-robot path draws, robot after robot in the observers' order,
so the two give the same numbers to the bit (the tests hold them to it).

Its output is struct-of-arrays: the observers' balls, goals, obstacles and line points as rows
of four arrays in observer order, with each observer's row count, and each frame's latency.

The line candidates, most of its work, go through :func:`kept_floor_points`: the field's line
points in boxes of ``LINE_BLOCK`` consecutive ones (:func:`line_boxes`, FCS, m), so that only
boxes within range are visited; each candidate's distance from ``sqrt`` (``np.hypot`` where a
bound ties with it), and its keep draw held first against the bounds of the share in its range
bin (:func:`keep_bounds`: (B, 2) shares per ``KEEP_BIN_M`` m of range, packed once in
:class:`ModelTables`), so the share itself is computed only for a draw that falls between them.
The floats and draws stay those of the per-point arithmetic (the readable twin
``model_reference.kept_floor_points_reference``; the tests hold them to it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from omnisoccer.sim.camera.kernels import angular_view, sample_line_points
from omnisoccer.vision.kernels import interp_scalar

#: Goal colour codes of :attr:`ModelTables.goal_colour` (index into this tuple; 3: any other).
GOAL_COLOURS = ("yellow", "blue", "white", "other")
#: Columns of the goal rows: colour code, left bearing, right bearing, confidence, left
#: occluded, right occluded.
GOAL_COLUMNS = 6
#: Columns of the obstacle rows: bearing, distance, width, confidence, team (0, 1; -1 none).
OBSTACLE_COLUMNS = 5
# Nothing below this elevation (rad) is on the floor the camera maps (~30 m at 0.7 m height).
_MIN_ELEVATION = 0.02


class ModelTables(NamedTuple):
    """One calibration and field, packed for :func:`sense_frames` (SI units, bearings rad).

    ``scalars`` holds, in this order: ball range max, ball bearing sigma, ball occluded detect,
    ball occluded relative sigma, false balls in field per frame, post miss, post occluded
    report, post occluded sigma, robot bearing sigma, robot miss, robot occluded detect, white
    post occluded report, white post occluded sigma, line range max, half length, half width,
    false-ball margin, body mask distance, occlusion margin, near-line range, far spacing
    ratio. The ``*_d`` / ``*_v`` pairs are the distance tables; ``near_lines`` and
    ``far_lines`` the field's line points (FCS, (P, 2), m) at the two candidate spacings,
    ``near_boxes`` and ``far_boxes`` their boxes (:func:`line_boxes`); ``near_keep_bounds``
    and ``far_keep_bounds`` the bounds of the keep share per range bin (:func:`keep_bounds` of
    ``line_keep_*``, near: up to the near-line range, unscaled; far: up to the line range,
    scaled by the far spacing ratio, as :func:`sense_frames` draws them).
    """

    scalars: NDArray[np.float64]
    ball_sigma_d: NDArray[np.float64]
    ball_sigma_v: NDArray[np.float64]
    ball_miss_d: NDArray[np.float64]
    ball_miss_v: NDArray[np.float64]
    post_sigma_d: NDArray[np.float64]
    post_sigma_v: NDArray[np.float64]
    white_post_sigma_d: NDArray[np.float64]
    white_post_sigma_v: NDArray[np.float64]
    white_miss_d: NDArray[np.float64]
    white_miss_v: NDArray[np.float64]
    robot_sigma_d: NDArray[np.float64]
    robot_sigma_v: NDArray[np.float64]
    line_sigma_d: NDArray[np.float64]
    line_sigma_v: NDArray[np.float64]
    line_keep_d: NDArray[np.float64]
    line_keep_v: NDArray[np.float64]
    false_out_cum: NDArray[np.float64]
    false_out_edges: NDArray[np.float64]
    posts: NDArray[np.float64]
    post_radii: NDArray[np.float64]
    goal_colour: NDArray[np.int64]
    near_lines: NDArray[np.float64]
    far_lines: NDArray[np.float64]
    near_boxes: NDArray[np.float64]
    far_boxes: NDArray[np.float64]
    line_points_max: int
    near_keep_bounds: NDArray[np.float64]
    far_keep_bounds: NDArray[np.float64]


class DistortionTables(NamedTuple):
    """A realism profile's camera errors packed for :func:`sense_frames`.

    ``tilt`` (N, 2) and ``rotation`` (N,) each robot's mirror as built (rad, robot frame);
    ``scalars``: camera height (m), tilt per acceleration (rad per m/s^2), obstacle merge gap
    (m), wild frame rate, wild frame sigma (rad), latency (s; NaN: the nominal one), latency
    jitter (s). ``on`` False: no distortion (nothing is drawn from its generator).
    """

    on: bool
    tilt: NDArray[np.float64]
    rotation: NDArray[np.float64]
    scalars: NDArray[np.float64]


class SensedFrames(NamedTuple):
    """What :func:`sense_frames` returns: rows of each kind in observer order, and per
    observer (m,) its number of rows of each kind (``*_count``), its latency (s) and the
    wild frames drawn."""

    balls: NDArray[np.float64]  # (B, 3): bearing (rad), distance (m), confidence
    ball_count: NDArray[np.int64]
    goals: NDArray[np.float64]  # (G, GOAL_COLUMNS)
    goal_count: NDArray[np.int64]
    obstacles: NDArray[np.float64]  # (O, OBSTACLE_COLUMNS)
    obstacle_count: NDArray[np.int64]
    lines: NDArray[np.float64]  # (L, 2) RCS (m)
    line_count: NDArray[np.int64]
    latency: NDArray[np.float64]
    wild: int


@numba.njit(cache=True, nogil=True)
def _wrap(a: float) -> float:
    """An angle (rad) wrapped to (-pi, pi], Python's float ``%`` semantics."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@numba.njit(cache=True, nogil=True)
def python_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` as CPython computes it (its ``vector_norm``: lossless scaling and
    squaring, a compensated sum and one correction step), which the C library's ``hypot``
    does not always match in the last bit."""
    ax, ay = abs(x), abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return math.inf
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    mx = max(ax, ay)
    if mx == 0.0:
        return mx
    _, e = math.frexp(mx)
    if e < -1023:  # subnormal: CPython rescales first (never on a field)
        return math.hypot(x, y)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (ax, ay):
        v = v * scale
        hi, lo = _dl_mul(v, v)
        s_hi = csum + hi
        s_lo = hi - (s_hi - csum)
        csum = s_hi
        frac1 += lo
        frac2 += s_lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _dl_mul(-h, h)
    s_hi = csum + hi
    s_lo = hi - (s_hi - csum)
    csum = s_hi
    frac1 += lo
    frac2 += s_lo
    v = csum - 1.0 + (frac1 + frac2)
    h += v / (2.0 * h)
    return h / scale


@numba.njit(cache=True, nogil=True)
def _dl_mul(x: float, y: float) -> tuple[float, float]:
    """``x * y`` as an exact (hi, lo) pair (Dekker's product)."""
    c = 134217729.0  # 2^27 + 1
    cx = c * x
    hx = cx - (cx - x)
    tx = x - hx
    cy = c * y
    hy = cy - (cy - y)
    ty = y - hy
    hi = x * y
    lo = (((hx * hy - hi) + hx * ty) + tx * hy) + tx * ty
    return hi, lo


@numba.njit(cache=True, nogil=True)
def _grow(a: NDArray[np.float64], need: int) -> NDArray[np.float64]:
    """``a`` with at least ``need`` rows (a copy twice as large when it has fewer)."""
    if need <= a.shape[0]:
        return a
    out = np.empty((max(need, 2 * a.shape[0]), a.shape[1]))
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, nogil=True)
def _radial(bearing: float, dist: float, t0: float, t1: float, height: float) -> float:
    """A floor distance (m) read through a mirror tilted by ``(t0, t1)`` (rad); NaN where
    the point leaves the floor (the formula: ``CameraDistortion._radial``)."""
    tau_r = t0 * np.cos(bearing) + t1 * np.sin(bearing)
    alpha = np.arctan2(height, dist) + tau_r
    if alpha > _MIN_ELEVATION:
        return height / np.tan(alpha)
    return np.nan


# The per-robot path (CameraDistortion.apply) and the batched kernel share the two below: the
# C library's scalar functions give the same floats on every CPU, where NumPy's array
# functions pick SIMD versions by the CPU's features (np.tan and np.arctan2 on AVX-512 differ
# from the scalar ones in the last bit).
@numba.njit(cache=True, nogil=True)
def radial_many(
    bearing: NDArray[np.float64], dist: NDArray[np.float64], t0: float, t1: float, height: float
) -> NDArray[np.float64]:
    """:func:`_radial` of each sighting: bearings (k,) (rad, RCS) and floor distances (k,)
    (m) read through the mirror tilted by ``(t0, t1)`` (rad) at ``height`` (m): (k,) m, NaN
    where a sighting leaves the floor."""
    out = np.empty(bearing.shape[0])
    for i in range(bearing.shape[0]):
        out[i] = _radial(bearing[i], dist[i], t0, t1, height)
    return out


@numba.njit(cache=True, nogil=True)
def _distort_lines(
    pts: NDArray[np.float64],
    t0: float,
    t1: float,
    height: float,
    turn: float,
    out: NDArray[np.float64],
    at: int,
) -> int:
    """Line points (k, 2) (m, RCS) read through the mirror tilted by ``(t0, t1)`` (rad) and
    turned by ``turn`` (rad), written from row ``at`` of ``out`` (room for k rows) in their
    order, those that leave the floor dropped; returns how many were written."""
    n = 0
    for i in range(pts.shape[0]):
        px, py = pts[i, 0], pts[i, 1]
        b = np.arctan2(py, px)
        rr = _radial(b, np.hypot(px, py), t0, t1, height)
        if math.isfinite(rr):
            b = b + turn
            out[at + n, 0] = rr * np.cos(b)
            out[at + n, 1] = rr * np.sin(b)
            n += 1
    return n


def distorted_line_points(
    pts: NDArray[np.float64], t0: float, t1: float, height: float, turn: float
) -> NDArray[np.float64]:
    """(m, 2) line points (k, 2) (m, RCS) as the camera of a mirror tilted by ``(t0, t1)``
    (rad) and turned by ``turn`` (rad) reads them, those that leave the floor dropped."""
    pts = np.ascontiguousarray(pts, dtype=float)
    out = np.empty((pts.shape[0], 2))
    return out[: _distort_lines(pts, float(t0), float(t1), float(height), float(turn), out, 0)]


#: Consecutive line points per box of :func:`line_boxes`.
LINE_BLOCK = 16
# A box is skipped only when it lies this far (m) beyond the range square, so rounding never
# skips a point the per-point test would keep.
_BOX_MARGIN = 1e-6


def line_boxes(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """(ceil(P / LINE_BLOCK), 4) the bounding box ``x_min, x_max, y_min, y_max`` (m, FCS) of
    each run of ``LINE_BLOCK`` consecutive floor points of ``points`` (P, 2)."""
    n = (len(points) + LINE_BLOCK - 1) // LINE_BLOCK
    if n == 0:
        return np.empty((0, 4))
    # Every box at once: the last run filled up with its own last point (no new extremes).
    pad = n * LINE_BLOCK - len(points)
    full = np.concatenate([points, np.repeat(points[-1:], pad, axis=0)]) if pad else points
    runs = np.asarray(full, dtype=float).reshape(n, LINE_BLOCK, 2)
    lo, hi = runs.min(axis=1), runs.max(axis=1)
    return np.column_stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]])


# A candidate's distance (m) is taken as ``sqrt(dx^2 + dy^2)``, within a few units in the last
# place of ``np.hypot``'s; where it lies within this share of itself of a bound it is compared
# against, the exact ``np.hypot`` decides.
_NEAR_TIE = 1e-12
# Squared distances (m^2) outside which ``sqrt(dx^2 + dy^2)`` may lose precision: ``np.hypot``.
_D2_MIN, _D2_MAX = 1e-200, 1e200
#: Width (m) of the range bins of :func:`keep_bounds`.
KEEP_BIN_M = 0.01
# How far (m) each bin of :func:`keep_bounds` reaches beyond its edges: far more than the
# distance's rounding (a few ulps of at most 1 km) and the bin index's.
_KEEP_BIN_REACH = 1e-9


def keep_bounds(
    keep_d: NDArray[np.float64],
    keep_v: NDArray[np.float64],
    scale: float | None,
    range_max: float,
) -> NDArray[np.float64]:
    """(B, 2) the least and the greatest share (0..1) a line candidate at a range in bin ``b``
    (``b * KEEP_BIN_M .. (b + 1) * KEEP_BIN_M`` m, reached ``_KEEP_BIN_REACH`` beyond) can
    draw against in :func:`kept_floor_points`, for ranges up to ``range_max`` (m): the share is
    ``np.interp(range, keep_d, keep_v)`` (``scale`` not None: times ``scale``, at most 1), which
    is piecewise linear, so its extremes over a bin are among its values at the bin's ends and
    the knots within; each bound is widened by ``1e-12`` (the interpolation's rounding is a few
    ulps). No rows (every share then computed) for a non-finite table, a ``scale`` not above
    0, or a range beyond 1 km.
    """
    d, v = np.asarray(keep_d, float), np.asarray(keep_v, float)
    if (
        len(d) == 0
        or not (np.all(np.isfinite(d)) and np.all(np.isfinite(v)))
        or not np.all(np.diff(d) >= 0.0)
        or (scale is not None and not (math.isfinite(scale) and scale > 0.0))
        or not 0.0 <= range_max <= 1e3
    ):
        return np.empty((0, 2))
    b = np.arange(math.ceil(range_max / KEEP_BIN_M) + 1)
    lo, hi = b * KEEP_BIN_M - _KEEP_BIN_REACH, (b + 1) * KEEP_BIN_M + _KEEP_BIN_REACH
    # Every bin at once (a match builds these per robot model): the share at the bin's ends,
    # and its knots within the bin (a bin x knot mask; none: no bound from them).
    at_lo, at_hi = np.interp(lo, d, v), np.interp(hi, d, v)
    within = (d[None, :] >= lo[:, None]) & (d[None, :] <= hi[:, None])
    low = np.minimum(np.minimum(at_lo, at_hi), np.where(within, v, math.inf).min(axis=1))
    high = np.maximum(np.maximum(at_lo, at_hi), np.where(within, v, -math.inf).max(axis=1))
    low, high = low - 1e-12, high + 1e-12
    if scale is not None:
        low, high = np.minimum(low * scale, 1.0) - 1e-12, np.minimum(high * scale, 1.0) + 1e-12
    return np.stack([low, high], axis=1)


@numba.njit(cache=True, nogil=True)
def kept_floor_points(
    points_fcs: NDArray[np.float64],
    boxes: NDArray[np.float64],
    camera_pose: NDArray[np.float64],
    range_min: float,
    range_max: float,
    robots_xy: NDArray[np.float64],
    robot_radius: NDArray[np.float64],
    keep_d: NDArray[np.float64],
    keep_v: NDArray[np.float64],
    scaled: bool,
    scale: float,
    bounds: NDArray[np.float64],
    rng: np.random.Generator,
    out: NDArray[np.float64],
    k: int,
) -> int:
    """The line candidates a frame keeps: the points of ``points_fcs`` (FCS, m) that
    ``kernels.visible_floor_points`` sees (RCS, m), in its order, each drawing one uniform
    ``u`` from ``rng`` and kept when ``u`` is below its share
    ``interp_scalar(|q|, keep_d, keep_v)`` at its range ``|q| = np.hypot(q)`` (m; ``scaled``:
    that share times ``scale``, at most 1), written to ``out[k:]``; returns the new row count.
    ``boxes`` are the points' boxes (:func:`line_boxes`).

    The same points, draws and floats as the visibility kernel followed by the share test
    (``model_reference.kept_floor_points_reference``), for less:

    - it skips each run of ``LINE_BLOCK`` points whose box lies outside the square of
      ``range_max`` around the camera;
    - a candidate's distance is ``sqrt(dx^2 + dy^2)`` (``np.hypot`` only where it ties with a
      range bound or a robot's near edge within ``_NEAR_TIE`` of itself);
    - it decides most points' occlusion without angles: robot ``j`` (centre at ``r_j`` from the
      camera, radius ``rho_j``) hides a point at ``p`` (distance ``d`` beyond its near edge)
      when the angle between ``p`` and ``r_j`` is under ``asin(rho_j / |r_j|)``; with
      ``p . r_j > 0`` that angle's sine is ``|p x r_j| / (d |r_j|)``, so
      ``|p x r_j| > rho_j d (1 + 1e-9)`` clears the point (and ``p . r_j <= 0`` clears it
      unless the camera stands within the robot); the same bound on the disc around a box's
      points (and its far side against the near edge) leaves out the robots that cannot hide
      any of them. Only the points these tests leave open get the kernel's own test on
      bearings, at the kernel's arithmetic;
    - ``u`` is first held against the bounds of the share in the candidate's range bin
      (``bounds``, :func:`keep_bounds`): only a ``u`` between them gets the share itself.
    """
    x, y, th = camera_pose[0], camera_pose[1], camera_pose[2]
    c, s = np.cos(th), np.sin(th)
    nr = robots_xy.shape[0]
    rb = np.empty(nr)
    near_edge = np.empty(nr)
    half = np.empty(nr)
    rdx = np.empty(nr)
    rdy = np.empty(nr)
    wide = np.empty(nr, np.bool_)  # the camera is (about) inside the robot: no shortcut
    rn = np.empty(nr)
    for j in range(nr):
        dx, dy = robots_xy[j, 0] - x, robots_xy[j, 1] - y
        d = np.hypot(dx, dy)
        rb[j] = np.arctan2(dy, dx)
        near_edge[j] = d - robot_radius[j]
        half[j] = np.arcsin(min(max(robot_radius[j] / max(d, 1e-6), 0.0), 1.0))
        rdx[j], rdy[j] = dx, dy
        rn[j] = d
        wide[j] = half[j] > 0.5 * np.pi - 1e-6
    reach = range_max + _BOX_MARGIN
    n = points_fcs.shape[0]
    n_bins = bounds.shape[0]
    per_bin = 1.0 / KEEP_BIN_M
    near = np.empty(nr, np.int64)  # the robots that may hide a point of the box
    for b in range(boxes.shape[0]):
        if boxes[b, 1] < x - reach or boxes[b, 0] > x + reach:
            continue
        if boxes[b, 3] < y - reach or boxes[b, 2] > y + reach:
            continue
        # The box's points lie within ``e`` of its centre ``(mx, my)`` from the camera (m): a
        # robot whose near edge is beyond ``|m| + e``, or whose shadow's sine bound clears
        # the whole disc, cannot hide any of them (each test with the shortcut's margins).
        mx = 0.5 * (boxes[b, 0] + boxes[b, 1]) - x
        my = 0.5 * (boxes[b, 2] + boxes[b, 3]) - y
        ex, ey = boxes[b, 1] - boxes[b, 0], boxes[b, 3] - boxes[b, 2]
        e = 0.5 * math.sqrt(ex * ex + ey * ey) * (1.0 + 1e-9) + 1e-9
        far_side = math.sqrt(mx * mx + my * my) * (1.0 + 1e-9) + e
        n_near = 0
        for j in range(nr):
            if not wide[j]:
                if far_side < near_edge[j] - 1e-9 * (1.0 + abs(near_edge[j])):
                    continue
                cross = abs(mx * rdy[j] - my * rdx[j]) - e * rn[j] * (1.0 + 1e-9)
                if cross > robot_radius[j] * far_side * (1.0 + 1e-9) + 1e-9:
                    continue
            near[n_near] = j
            n_near += 1
        for i in range(b * LINE_BLOCK, min((b + 1) * LINE_BLOCK, n)):
            dx, dy = points_fcs[i, 0] - x, points_fcs[i, 1] - y
            if abs(dx) > range_max or abs(dy) > range_max:
                continue
            d2 = dx * dx + dy * dy
            d = math.sqrt(d2)
            exact = False
            if (
                not (_D2_MIN < d2 < _D2_MAX)
                or abs(d - range_max) <= _NEAR_TIE * d
                or abs(d - range_min) <= _NEAR_TIE * d
            ):
                d = np.hypot(dx, dy)
                exact = True
            if d > range_max or d <= range_min:
                continue
            hidden = False
            have_bearing = False
            bb = 0.0
            for jj in range(n_near):
                j = near[jj]
                if not exact and abs(d - near_edge[j]) <= _NEAR_TIE * d:
                    d = np.hypot(dx, dy)
                    exact = True
                if d <= near_edge[j]:
                    continue
                if not wide[j]:
                    dot = dx * rdx[j] + dy * rdy[j]
                    if dot <= 0.0:
                        continue
                    cross = abs(dx * rdy[j] - dy * rdx[j])
                    if cross > robot_radius[j] * d * (1.0 + 1e-9) + 1e-12:
                        continue
                if not have_bearing:
                    bb = np.arctan2(dy, dx)
                    have_bearing = True
                diff = abs(np.pi - (np.pi - (bb - rb[j])) % (2 * np.pi))
                if diff < half[j]:
                    hidden = True
                    break
            if hidden:
                continue
            u = rng.random()
            at = int(d * per_bin) if d < n_bins * KEEP_BIN_M else n_bins
            if at < n_bins and u >= bounds[at, 1]:
                continue
            px, py = c * dx + s * dy, -s * dx + c * dy
            if at >= n_bins or u >= bounds[at, 0]:  # between the bounds: the share itself
                share = interp_scalar(np.hypot(px, py), keep_d, keep_v)
                if scaled:
                    share = min(share * scale, 1.0)
                if not u < share:
                    continue
            out[k, 0], out[k, 1] = px, py
            k += 1
    return k


@numba.njit(cache=True, nogil=True)
def sense_frames(
    poses: NDArray[np.float64],
    ball: NDArray[np.float64],
    has_ball: bool,
    observers: NDArray[np.int64],
    team_of: NDArray[np.int64],
    radius: NDArray[np.float64],
    ball_radius: float,
    tab: ModelTables,
    rng: np.random.Generator,
    dis: DistortionTables,
    accel: NDArray[np.float64],
    drng: np.random.Generator,
    latency_s: float,
) -> SensedFrames:
    """Every observer's frame of one instant (see the module docstring).

    Args:
        poses: (N, 3) every robot's pose (m, rad, FCS).
        ball: (3,) the ball's centre (m, FCS); ``has_ball`` False: no ball.
        observers: (m,) the robots whose frames to take, in draw order.
        team_of, radius: (N,) each robot's team (0, 1) and footprint radius (m).
        ball_radius: the ball's radius (m).
        tab: the calibration and field (:class:`ModelTables`).
        rng: the camera's generator (the model's draws).
        dis: the camera errors (:class:`DistortionTables`); ``accel`` (N, 2) each robot's
            acceleration (m/s^2, its own frame) at capture.
        drng: the distortion's generator (its wild frames and latency jitter).
        latency_s: the nominal capture-to-delivery latency (s).
    """
    sc = tab.scalars
    ball_range, ball_bsig, ball_occ_det, ball_occ_rel = sc[0], sc[1], sc[2], sc[3]
    false_in, post_miss, post_occ_rep, post_occ_sig = sc[4], sc[5], sc[6], sc[7]
    robot_bsig, robot_miss, robot_occ_det = sc[8], sc[9], sc[10]
    white_occ_rep, white_occ_sig, line_range = sc[11], sc[12], sc[13]
    hx, hy, margin, body_mask, occ_margin = sc[14], sc[15], sc[16], sc[17], sc[18]
    near_m, far_m = sc[19], sc[20]
    ds = dis.scalars
    height, tilt_per_accel, merge_gap, wild_rate, wild_sigma = ds[0], ds[1], ds[2], ds[3], ds[4]
    jitter = ds[6]
    base_latency = latency_s if np.isnan(ds[5]) else ds[5]
    cum, edges = tab.false_out_cum, tab.false_out_edges
    n_cum = cum.shape[0]
    lam_out = cum[n_cum - 1]

    n = poses.shape[0]
    m = observers.shape[0]
    k = n - 1
    balls = np.empty((4 * m, 3))
    goals = np.empty((2 * m, GOAL_COLUMNS))
    obst = np.empty((max(k * m, 1), OBSTACLE_COLUMNS))
    lines = np.empty((64 * m, 2))
    nb = np.zeros(m, np.int64)
    ng = np.zeros(m, np.int64)
    no = np.zeros(m, np.int64)
    nl = np.zeros(m, np.int64)
    latency = np.empty(m)
    wild = 0
    b_at = g_at = o_at = l_at = 0
    n_obj = 4 + k + (1 if has_ball else 0)
    centres = np.empty((n_obj, 2))
    radii = np.empty(n_obj)
    centres[:4] = tab.posts
    radii[:4] = tab.post_radii
    if has_ball:
        centres[n_obj - 1, 0], centres[n_obj - 1, 1] = ball[0], ball[1]
        radii[n_obj - 1] = ball_radius
    others_xy = np.empty((k, 2))
    others_r = np.empty(k)
    others_team = np.empty(k, np.int64)
    sigma_post = np.empty(4)
    row = np.empty(OBSTACLE_COLUMNS)
    kept = np.empty((tab.near_lines.shape[0] + tab.far_lines.shape[0], 2))

    for q in range(m):
        me = observers[q]
        pose = poses[me]
        x, y, th = pose[0], pose[1], pose[2]
        j = 0
        for r in range(n):
            if r != me:
                others_xy[j, 0], others_xy[j, 1] = poses[r, 0], poses[r, 1]
                others_r[j] = radius[r]
                others_team[j] = team_of[r]
                centres[4 + j, 0], centres[4 + j, 1] = poses[r, 0], poses[r, 1]
                radii[4 + j] = radius[r]
                j += 1
        bearing, dist, _, visible = angular_view(pose, centres, radii, 4, k, body_mask, occ_margin)
        # One block of draws per frame: uniforms for the ball, the two goals and the k
        # robots; normals for ball distance and bearing, the four posts, each robot's two.
        u = np.empty(3 + k)
        for i in range(3 + k):
            u[i] = rng.random()
        z = np.empty(6 + 2 * k)
        for i in range(6 + 2 * k):
            z[i] = rng.standard_normal()

        # ---- balls: the true one, then the false ones
        b0 = b_at
        balls = _grow(balls, b_at + 1)
        if has_ball and dist[n_obj - 1] <= ball_range:
            d0, seen = dist[n_obj - 1], visible[n_obj - 1]
            miss = min(max(interp_scalar(d0, tab.ball_miss_d, tab.ball_miss_v), 0.0), 1.0)
            p_seen = (1.0 - miss) * (1.0 if seen else ball_occ_det)
            if u[0] < p_seen:
                if seen:
                    sig = max(interp_scalar(d0, tab.ball_sigma_d, tab.ball_sigma_v), 1e-5)
                    d, conf = d0 + z[0] * sig, 0.9
                else:
                    d, conf = d0 * (1.0 + z[0] * ball_occ_rel), 0.45
                b = bearing[n_obj - 1] + z[1] * ball_bsig
                balls[b_at, 0], balls[b_at, 1], balls[b_at, 2] = _wrap(b), max(d, 0.05), conf
                b_at += 1
        n_in = rng.poisson(false_in)
        n_out = rng.poisson(lam_out)
        if n_in + n_out > 0:
            fu = np.empty(2 * n_in + 3 * n_out)
            for i in range(fu.shape[0]):
                fu[i] = rng.random()
            balls = _grow(balls, b_at + n_in + n_out)
            for i in range(n_in):
                px, py = (2 * fu[2 * i] - 1) * hx, (2 * fu[2 * i + 1] - 1) * hy
                balls[b_at, 0] = _wrap(math.atan2(py - y, px - x) - th)
                balls[b_at, 1] = python_hypot(px - x, py - y)
                balls[b_at, 2] = 0.3
                b_at += 1
            lx, ly = hx + margin, hy + margin
            for i in range(n_out):
                at = 2 * n_in + 3 * i
                v = fu[at] * lam_out
                jb = 0  # bisect_right: the first cumulative count above v
                while jb < n_cum and cum[jb] <= v:
                    jb += 1
                jb = min(jb, n_cum - 1)
                d = edges[jb] + fu[at + 1] * (edges[jb + 1] - edges[jb])
                a = 2.0 * math.pi * fu[at + 2]
                if abs(x + d * math.cos(a)) > lx or abs(y + d * math.sin(a)) > ly:
                    balls[b_at, 0], balls[b_at, 1], balls[b_at, 2] = _wrap(a - th), d, 0.5
                    b_at += 1

        # ---- goals
        g0 = g_at
        goals = _grow(goals, g_at + 2)
        for i in range(4):
            sigma_post[i] = max(
                max(interp_scalar(dist[i], tab.post_sigma_d, tab.post_sigma_v), 1e-5), 1e-4
            )
        for goal in range(2):
            i, jj = 2 * goal, 2 * goal + 1
            if _wrap(bearing[jj] - bearing[i]) > 0:
                i, jj = jj, i
            colour = tab.goal_colour[goal]
            left, right = visible[i], visible[jj]
            if not (left or right):
                continue
            both = left and right
            if colour == 2:  # white: found by shape, its own misses and noise
                if both:
                    far = max(dist[i], dist[jj])
                    p_miss = min(
                        max(interp_scalar(far, tab.white_miss_d, tab.white_miss_v), 0.0), 1.0
                    )
                else:
                    p_miss = 1.0 - white_occ_rep
                if u[1 + goal] < p_miss:
                    continue
                sl = white_occ_sig
                sr = white_occ_sig
                if left:
                    s = interp_scalar(dist[i], tab.white_post_sigma_d, tab.white_post_sigma_v)
                    sl = max(max(s, 1e-5), 1e-4)
                if right:
                    s = interp_scalar(dist[jj], tab.white_post_sigma_d, tab.white_post_sigma_v)
                    sr = max(max(s, 1e-5), 1e-4)
            elif colour == 3:
                continue
            else:
                if u[1 + goal] < (post_miss if both else 1.0 - post_occ_rep):
                    continue
                sl = sigma_post[i] if left else post_occ_sig
                sr = sigma_post[jj] if right else post_occ_sig
            goals[g_at, 0] = colour
            goals[g_at, 1] = _wrap(bearing[i] + z[2 + i] * sl)
            goals[g_at, 2] = _wrap(bearing[jj] + z[2 + jj] * sr)
            goals[g_at, 3] = 1.0 if both else 0.5
            goals[g_at, 4] = 0.0 if left else 1.0
            goals[g_at, 5] = 0.0 if right else 1.0
            g_at += 1

        # ---- obstacles
        o0 = o_at
        obst = _grow(obst, o_at + k)
        for r in range(k):
            if visible[4 + r]:
                if u[3 + r] < robot_miss:
                    continue
            elif u[3 + r] >= robot_occ_det:
                continue
            d = dist[4 + r]
            sig = max(interp_scalar(d, tab.robot_sigma_d, tab.robot_sigma_v), 1e-3)
            obst[o_at, 0] = _wrap(bearing[4 + r] + z[6 + 2 * r] * robot_bsig)
            obst[o_at, 1] = max(d + z[7 + 2 * r] * sig, 0.1)
            obst[o_at, 2] = 2 * others_r[r]
            obst[o_at, 3] = 1.0
            obst[o_at, 4] = others_team[r]
            o_at += 1

        # ---- line points: near candidates, then the far ones, kept by the share at range
        n_kept = kept_floor_points(
            tab.near_lines,
            tab.near_boxes,
            pose,
            body_mask,
            min(near_m, line_range),
            others_xy,
            others_r,
            tab.line_keep_d,
            tab.line_keep_v,
            False,
            1.0,
            tab.near_keep_bounds,
            rng,
            kept,
            0,
        )
        n_kept = kept_floor_points(
            tab.far_lines,
            tab.far_boxes,
            pose,
            max(near_m, body_mask),
            line_range,
            others_xy,
            others_r,
            tab.line_keep_d,
            tab.line_keep_v,
            True,
            far_m,
            tab.far_keep_bounds,
            rng,
            kept,
            n_kept,
        )
        pts = sample_line_points(
            kept[:n_kept], rng, 1.0, tab.line_sigma_d, tab.line_sigma_v, tab.line_points_max
        )

        if not dis.on:
            lines = _grow(lines, l_at + pts.shape[0])
            lines[l_at : l_at + pts.shape[0]] = pts
            l_at += pts.shape[0]
            nb[q], ng[q], no[q], nl[q] = b_at - b0, g_at - g0, o_at - o0, pts.shape[0]
            latency[q] = latency_s
            continue

        # ---- the camera's errors (CameraDistortion.apply), then the frame's latency
        t0 = dis.tilt[me, 0] + tilt_per_accel * accel[me, 0]
        t1 = dis.tilt[me, 1] + tilt_per_accel * accel[me, 1]
        turn = dis.rotation[me]
        if wild_rate != 0.0 and drng.random() < wild_rate:
            turn += wild_sigma * drng.standard_normal()
            wild += 1
        w = b0
        for i in range(b0, b_at):
            rr = _radial(balls[i, 0], balls[i, 1], t0, t1, height)
            if math.isfinite(rr):
                conf = balls[i, 2]
                balls[w, 0], balls[w, 1], balls[w, 2] = _wrap(balls[i, 0] + turn), rr, conf
                w += 1
        b_at = w
        for i in range(g0, g_at):
            goals[i, 1] = _wrap(goals[i, 1] + turn)
            goals[i, 2] = _wrap(goals[i, 2] + turn)
        # Obstacles: through the mirror, in order of their bearing (a stable sort), each one
        # closer than the merge gap to the one before merged into it.
        w = o0
        for i in range(o0, o_at):
            rr = _radial(obst[i, 0], obst[i, 1], t0, t1, height)
            if math.isfinite(rr):
                obst[w] = obst[i]
                obst[w, 1] = rr
                w += 1
        for i in range(o0 + 1, w):  # insertion sort on the bearing before the turn
            row[:] = obst[i]
            jj = i - 1
            while jj >= o0 and obst[jj, 0] > row[0]:
                obst[jj + 1] = obst[jj]
                jj -= 1
            obst[jj + 1] = row
        o_out = o0
        for i in range(o0, w):
            ob, od = _wrap(obst[i, 0] + turn), obst[i, 1]
            ow, oc, ot = obst[i, 2], obst[i, 3], obst[i, 4]
            if o_out > o0 and merge_gap > 0:
                pb, pd, pw = obst[o_out - 1, 0], obst[o_out - 1, 1], obst[o_out - 1, 2]
                ax, ay = pd * np.cos(pb), pd * np.sin(pb)
                bx, by = od * np.cos(ob), od * np.sin(ob)
                if np.hypot(ax - bx, ay - by) - 0.5 * (pw + ow) < merge_gap:
                    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
                    span = np.hypot(ax - bx, ay - by)
                    obst[o_out - 1, 0] = math.atan2(my, mx)
                    obst[o_out - 1, 1] = np.hypot(mx, my)
                    obst[o_out - 1, 2] = span + 0.5 * (pw + ow)
                    obst[o_out - 1, 3] = min(obst[o_out - 1, 3], oc)
                    if obst[o_out - 1, 4] != ot:
                        obst[o_out - 1, 4] = -1.0
                    continue
            obst[o_out, 0], obst[o_out, 1], obst[o_out, 2] = ob, od, ow
            obst[o_out, 3], obst[o_out, 4] = oc, ot
            o_out += 1
        o_at = o_out
        lines = _grow(lines, l_at + pts.shape[0])
        n_line = _distort_lines(pts, t0, t1, height, turn, lines, l_at)
        l_at += n_line
        nb[q], ng[q], no[q], nl[q] = b_at - b0, g_at - g0, o_at - o0, n_line
        latency[q] = base_latency
        if jitter != 0.0:
            latency[q] = base_latency + jitter * (2.0 * drng.random() - 1.0)
    return SensedFrames(
        balls[:b_at], nb, goals[:g_at], ng, obst[:o_at], no, lines[:l_at], nl, latency, wild
    )
