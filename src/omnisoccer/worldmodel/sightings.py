"""From a robot's detections (RCS) and pose estimate to an :class:`Observation` (FCS).

Each sighting carries its covariance (``net.messages``, the module's table): the camera's
1-sigma errors along and across the line of sight from the robot's own sensor model
(:class:`~omnisoccer.worldmodel.sensor.SensorModel`, its belief: by default its shipped
calibration) at the sighting's distance, the line of sight's bearing in the field frame, and
the isotropic summary with the robot's own pose error carried to the point (a heading error
``sigma_theta`` moves a point ``d`` metres away by ``d * sigma_theta`` across the line of
sight):

    sigma^2 = (sigma_radial(d)^2 + sigma_tangential(d)^2) / 2 + sigma_xy^2 + (d sigma_theta)^2

A frame with more sightings of a kind than a message carries (``MAX_BALLS``,
``MAX_OBSTACLES``) sends the nearest ones. Given the field, the balls and obstacles that would
lie outside it are dropped first (:func:`~omnisoccer.vision.filters.reject_outside_field`'s
test, with the pose as given).

The message's arrays are one compiled pass over the detections' arrays
(``Detections.ball_array``, ``.obstacle_array``, ``.team_codes``) and the pose, velocity and
covariance: the field test's numbers, the pose moved to the capture time, the rows, and the
message's own checks of what it made (``Observation._sealed`` then keeps the arrays as they
are). A frame has a handful of sightings, and per object Python (attribute reads, the sigma
look-ups, the list of values) and per message checks cost more than the arithmetic. Its
readable twin, :func:`observation_python` (``field_box``, the pose's move, the rejection, then
scalar arithmetic per object in :func:`sighting_rows_python`, then ``Observation.owned``),
states the maths, is tested equal to it, and builds the message of a frame the kernel
declines (a number not finite, a row out of its range, arguments not plain arrays: the
twin's errors and the message's checks then speak).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.net.messages import (
    BALL_COLUMNS,
    MAX_BALLS,
    MAX_OBSTACLES,
    OBSTACLE_COLUMNS,
    Observation,
)
from omnisoccer.vision.filters import FIELD_MARGIN_M, field_box, reject_outside_field
from omnisoccer.worldmodel.sensor import MIN_SIGMA_M, OCCLUDED_CONFIDENCE, SensorModel

_F64 = np.dtype(np.float64)


def sighting_sigma(
    distance: float, pose_cov: ArrayLike, sigma_radial: float, sigma_tangential: float
) -> float:
    """Isotropic 1-sigma error (m) of a point seen at ``distance`` (m) with the camera's
    ``sigma_radial`` and ``sigma_tangential`` (m) by a robot with ``pose_cov`` (3, 3)."""
    c = np.asarray(pose_cov, float)
    var_xy = 0.5 * (float(c[0, 0]) + float(c[1, 1]))
    return _sigma(distance, var_xy, float(c[2, 2]), sigma_radial, sigma_tangential)


def _sigma(d: float, var_xy: float, var_theta: float, sr: float, st: float) -> float:
    """``sighting_sigma`` from the pose's mean position variance (m^2) and heading variance
    (rad^2), in scalar arithmetic (``observation_from_detections`` has it inline)."""
    cam = 0.5 * (sr * sr + st * st)
    return math.sqrt(cam + max(var_xy, 0.0) + d * d * max(var_theta, 0.0))


def _nearest(dets: Sequence[BallDetection | ObstacleDetection], n: int) -> Sequence:
    """The ``n`` nearest of ``dets`` (all if no more), in their order."""
    if len(dets) <= n:
        return dets
    near = sorted(range(len(dets)), key=lambda i: dets[i].distance)[:n]
    return [dets[i] for i in sorted(near)]


def observation_from_detections(
    robot: int,
    team: int,
    detections: Detections,
    pose_fcs: ArrayLike,
    pose_cov: ArrayLike,
    pose_confidence: float = 1.0,
    velocity_fcs: ArrayLike = (0.0, 0.0, 0.0),
    ball_engaged: int = -1,
    kicker_ready: tuple[bool, ...] = (),
    team_colours: tuple[str, str] = ("cyan", "magenta"),
    pose_t: float | None = None,
    sensor: SensorModel | None = None,
    field: FieldGeometry | None = None,
) -> Observation:
    """Build the message a robot sends for one camera frame.

    Args:
        robot: the robot's id.
        team: its team (0 home, 1 away).
        detections: the frame's detections (RCS, time ``detections.t``).
        pose_fcs: (3,) own pose estimate at the frame's time (m, rad).
        pose_cov: (3, 3) its covariance.
        pose_confidence: localization confidence in [0, 1].
        velocity_fcs: (3,) own velocity (m/s, rad/s).
        ball_engaged: kicker holding the ball, -1 none.
        kicker_ready: per kicker, charged.
        team_colours: marker colour of team 0 and team 1, to turn an obstacle's ``team``
            colour into a team index.
        pose_t: time (s) ``pose_fcs`` refers to, if not the frame's capture time: the pose is
            moved back by ``velocity_fcs`` to ``detections.t`` before the detections are
            placed with it. A frame delivered 40 ms late to a robot driving 2 m/s and turning
            2 rad/s is otherwise misplaced by 8 cm plus 8 cm per metre of distance.
        sensor: the robot's sensor model (default: its shipped calibration,
            :meth:`SensorModel.shipped`).
        field: if given, the balls and obstacles that would lie outside this field seen
            from ``pose_fcs`` are left out, as :func:`~omnisoccer.vision.filters.
            reject_outside_field` (its default margin) would drop them (an orange shirt in
            the crowd is not a ball).

    Returns:
        The :class:`Observation`, sightings in FCS with their covariances.

    Raises:
        PoseError: ``field`` given and ``pose_fcs`` not a finite (3,).
    """
    model = SensorModel.shipped() if sensor is None else sensor
    pose, vel = _kernel_array(pose_fcs, (3,)), _kernel_array(velocity_fcs, (3,))
    try:
        move = pose_t is not None and pose_t != detections.t
        lag = float(pose_t - detections.t) if move else 0.0  # type: ignore[operator]
    except (TypeError, ValueError, ArithmeticError):  # not a time: the twin's own error
        move, lag, pose = False, 0.0, None
    cov = pose_cov  # kept if read-only and its own memory, else the message's own copy
    if type(cov) is np.ndarray and cov.dtype == _F64 and not cov.flags.writeable:
        if not (cov.base is None and cov.flags.c_contiguous):
            cov = None  # a read-only view: the twin's way (Observation.owned's)
    elif isinstance(cov, np.ndarray) and not cov.flags.c_contiguous:
        cov = None  # its copy would keep its layout: the twin's way
    else:
        try:
            cov = np.array(cov, dtype=np.float64, order="C")
        except (TypeError, ValueError):
            cov = None
    if pose is not None and vel is not None and cov is not None and cov.shape == (3, 3):
        try:
            ball_array, obstacle_array = detections.ball_array, detections.obstacle_array
            teams = detections.team_codes(team_colours)  # each one's team index, -1 unknown
        except (TypeError, ValueError):  # not numbers: the twin's own error, below
            pass
        else:
            box = (0.0, 0.0, 0.0)
            if field is not None:
                box = (1.0, field.half_length + FIELD_MARGIN_M, field.half_width + FIELD_MARGIN_M)
            tables, scalars = model.tables
            # The message's pose and velocity, filled by the kernel: arrays made here cost
            # less than a kernel's returned ones (numba boxes each it returns).
            pose_out, vel_out = np.empty(3), np.empty(3)
            ok, balls, obstacles = _sighting_rows(
                ball_array,
                obstacle_array,
                teams,
                pose,
                vel,
                move,
                lag,
                kernel_array(cov),  # the kernel reads it; the message keeps ``cov`` itself
                box,
                tables,
                scalars,
                MAX_BALLS,
                MAX_OBSTACLES,
                pose_out,
                vel_out,
            )
            if ok:  # every array fresh (cov: read-only and its own) and checked
                return Observation._sealed(
                    robot,
                    team,
                    detections.t,
                    pose_out,
                    cov,
                    _unit(pose_confidence),
                    vel_out,
                    balls,
                    obstacles,
                    ball_engaged,
                    tuple(map(bool, kicker_ready)),
                )
    return observation_python(
        robot,
        team,
        detections,
        pose_fcs,
        pose_cov,
        pose_confidence,
        velocity_fcs,
        ball_engaged,
        kicker_ready,
        team_colours,
        pose_t,
        model,
        field,
    )


def observation_python(
    robot: int,
    team: int,
    detections: Detections,
    pose_fcs: ArrayLike,
    pose_cov: ArrayLike,
    pose_confidence: float,
    velocity_fcs: ArrayLike,
    ball_engaged: int,
    kicker_ready: tuple[bool, ...],
    team_colours: tuple[str, str],
    pose_t: float | None,
    model: SensorModel,
    field: FieldGeometry | None,
) -> Observation:
    """The readable twin of :func:`observation_from_detections`' compiled path (the same
    arguments, ``model`` given), in plain Python and NumPy; it builds the observations the
    compiled path declines (a number not finite, a sighting row out of its range, arguments
    not of the plain types), so their errors are these steps' and the message's own.

    The steps: the field test's numbers from the pose as given (``field_box``, which refuses
    a pose that is not finite); the pose moved back to the capture time by the velocity,
    its heading wrapped; the detections outside the field dropped; the rows
    (:func:`sighting_rows_python`); the message (:meth:`Observation.owned`, its checks).
    """
    if field is not None:
        field_box(pose_fcs, field)  # a pose that is not a finite (3,): PoseError
    pose = np.array(pose_fcs, dtype=float)
    vel = np.array(velocity_fcs, dtype=float)  # the message's own copy
    if pose_t is not None and pose_t != detections.t:
        pose = pose - vel * (pose_t - detections.t)  # the pose at capture time
        pose[2] = math.remainder(pose[2], 2 * math.pi)
    if pose.shape == (3,):
        x0, y0, th = pose.tolist()
    else:  # the message says what is wrong with it
        x0, y0, th = float(pose[0]), float(pose[1]), float(pose[2])
    cov = pose_cov  # float64 kept as it is (asarray would view another float64 descriptor)
    if not (isinstance(cov, np.ndarray) and cov.dtype == np.float64):
        cov = np.asarray(pose_cov, float)
    var_xy, var_th = 0.5 * (float(cov[0, 0]) + float(cov[1, 1])), float(cov[2, 2])
    var_xy, var_th = max(var_xy, 0.0), max(var_th, 0.0)
    kept = (
        detections
        if field is None
        else reject_outside_field(detections, pose_fcs, field, lines=False)
    )
    balls, obstacles = sighting_rows_python(kept, x0, y0, th, var_xy, var_th, model, team_colours)
    # Arrays made here for the message: it keeps them as they are (Observation.owned checks
    # them as the constructor does, without copying them).
    return Observation.owned(
        robot=robot,
        team=team,
        t=detections.t,
        pose_fcs=pose,
        pose_cov=np.array(cov) if cov.flags.writeable else cov,  # read-only: as the constructor
        pose_confidence=_unit(pose_confidence),
        velocity_fcs=vel,
        balls=balls,
        obstacles=obstacles,
        ball_engaged=ball_engaged,
        kicker_ready=tuple(bool(k) for k in kicker_ready),
    )


def _kernel_array(x: object, shape: tuple[int, ...]) -> NDArray[np.float64] | None:
    """``x`` as the compiled path takes it (:func:`~omnisoccer.core.kernel_args.kernel_array`:
    C-contiguous, writable float64, so the kernel has one variant whoever calls), or None if
    it has another shape or is not numbers (the twin's way then)."""
    try:
        x = kernel_array(x)
    except (TypeError, ValueError):
        return None
    return x if x.shape == shape else None


def sighting_rows_python(
    detections: Detections,
    x0: float,
    y0: float,
    th: float,
    var_xy: float,
    var_th: float,
    model: SensorModel,
    team_colours: tuple[str, str],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The readable twin of the compiled rows: the ball rows (k, 8) and obstacle rows (k, 10)
    (``net.messages`` columns) of ``detections``' nearest ``MAX_BALLS`` balls and
    ``MAX_OBSTACLES`` obstacles, seen from the pose ``(x0, y0, th)`` (m, rad, FCS) with mean
    position variance ``var_xy`` (m^2) and heading variance ``var_th`` (rad^2), both >= 0.

    Each row's first columns: the RCS point d (cos b, sin b) rotated by the heading and
    moved to the robot, its distance, sigma (``_sigma``'s formula, inline), confidence,
    bearing (FCS) and the camera's sigmas; an obstacle's then its radius (half its width, at
    least 5 cm) and team (-1 unknown).
    """
    cos, sin, rem, sqrt, tau = math.cos, math.sin, math.remainder, math.sqrt, 2 * math.pi
    balls: list[float] = []
    ball_sigmas = model.ball_sigmas
    for b in _nearest(detections.balls, MAX_BALLS):
        d, c = b.distance, b.confidence
        sr, st = ball_sigmas(d, c)
        a = th + b.bearing
        balls += (
            x0 + d * cos(a),
            y0 + d * sin(a),
            d,
            sqrt(0.5 * (sr * sr + st * st) + var_xy + d * d * var_th),
            min(max(float(c), 0.0), 1.0),
            rem(a, tau),
            sr,
            st,
        )
    obstacles: list[float] = []
    obstacle_sigmas, index = model.obstacle_sigmas, team_colours.index
    for o in _nearest(detections.obstacles, MAX_OBSTACLES):
        d = o.distance
        sr, st = obstacle_sigmas(d)
        a = th + o.bearing
        obstacles += (
            x0 + d * cos(a),
            y0 + d * sin(a),
            d,
            sqrt(0.5 * (sr * sr + st * st) + var_xy + d * d * var_th),
            min(max(float(o.confidence), 0.0), 1.0),
            rem(a, tau),
            sr,
            st,
            max(o.width / 2, 0.05),
            index(o.team) if o.team in team_colours else -1,
        )
    return _rows(balls, BALL_COLUMNS), _rows(obstacles, OBSTACLE_COLUMNS)


# ------------------------------------------------------------------ compiled rows
@njit(cache=True)
def _sighting_rows(
    balls,
    obstacles,
    teams,
    pose,
    vel,
    move,
    lag,
    cov,
    box,
    tables,
    scalars,
    max_balls,
    max_obstacles,
    p,
    v,
):  # pragma: no cover - compiled
    """:func:`observation_python`'s arrays in one compiled pass: from ``balls`` (kb, 3)
    ``[bearing, distance, confidence]`` and ``obstacles`` (ko, 4) ``[bearing, distance,
    width, confidence]`` (RCS, ``Detections.ball_array`` / ``.obstacle_array``) with
    ``teams`` (ko,) the obstacles' team indices (-1 unknown), seen from ``pose`` (3,) (m,
    rad, FCS) moving at ``vel`` (3,) (m/s, rad/s), moved back by ``vel * lag`` (``lag`` in
    s) and its heading wrapped if ``move``, with covariance ``cov`` (3, 3); the detections
    outside the field dropped first if ``box`` ``(1, lx, ly)`` (the field's half length
    and half width plus the margin (m); a first number 0: no field) with ``field_box``'s
    numbers from ``pose`` as given; the sensor model's ``tables`` and ``scalars``
    (``SensorModel.tables``): the same operations in the same order (Python's ``max``,
    ``min``, ``bisect_right`` and ``math.remainder`` exactly).

    Fills ``p`` (3,) with the pose (moved) and ``v`` (3,) with the velocity; returns ``(ok,
    ball rows, obstacle rows)``, the arrays fresh; ``ok`` only if every input number used
    and every output is finite and the rows hold the message's rules (``_rows_valid``); else
    the twin's way.
    """
    empty_b, empty_o = np.empty((0, 8)), np.empty((0, 10))
    x, y, th = pose[0], pose[1], pose[2]
    for i in range(3):
        v[i] = vel[i]
        p[i] = pose[i] - vel[i] * lag if move else pose[i]
    tau = 2.0 * math.pi
    if not (math.isfinite(x + y + th) and math.isfinite(p[2]) and _finite(cov)):
        return False, empty_b, empty_o
    if move:
        p[2] = _remainder(p[2], tau)
    # field_box's numbers (an object nearer than ``near`` lies inside whatever its bearing)
    on, lx, ly = box
    near = _min(lx / (1.0 + 1e-9) - abs(x), ly / (1.0 + 1e-9) - abs(y))
    kbox = (on, x, y, math.cos(th), math.sin(th), lx, ly, near)
    x0, y0, t0 = p[0], p[1], p[2]
    var_xy = _max(0.5 * (cov[0, 0] + cov[1, 1]), 0.0)
    var_th = _max(cov[2, 2], 0.0)
    if not (
        math.isfinite(x0 + y0 + t0 + var_xy + var_th)
        and _finite(balls)
        and _finite(obstacles)
        and math.isfinite(v[0] + v[1] + v[2])
    ):
        return False, empty_b, empty_o
    bxs, brad, bslope, btan, btslope, oxs, orad, oslope, otan, otslope = tables
    bearing_sigma, occluded_rel, obstacle_bearing_sigma = scalars
    kb = _kept(balls, kbox, max_balls)
    out_b = np.empty((kb.shape[0], 8))
    for r in range(kb.shape[0]):
        i = kb[r]
        d, c = balls[i, 1], balls[i, 2]
        if c < OCCLUDED_CONFIDENCE:
            sr = _max(d * occluded_rel, MIN_SIGMA_M)
            st = sr
        else:
            j = _segment(bxs, d)
            sr = _max(_at(bxs, brad, bslope, d, j), 1e-3)
            st = _at(bxs, btan, btslope, d, j) if btan.shape[0] else d * bearing_sigma
            sr, st = _max(sr, MIN_SIGMA_M), _max(st, MIN_SIGMA_M)
        _fill(out_b, r, x0, y0, t0 + balls[i, 0], d, c, sr, st, var_xy, var_th, tau)
    ko = _kept(obstacles, kbox, max_obstacles)
    out_o = np.empty((ko.shape[0], 10))
    for r in range(ko.shape[0]):
        i = ko[r]
        d = obstacles[i, 1]
        j = _segment(oxs, d)
        sr = _max(_at(oxs, orad, oslope, d, j), 1e-3)
        st = _at(oxs, otan, otslope, d, j) if otan.shape[0] else d * obstacle_bearing_sigma
        sr, st = _max(sr, MIN_SIGMA_M), _max(st, MIN_SIGMA_M)
        _fill(
            out_o, r, x0, y0, t0 + obstacles[i, 0], d, obstacles[i, 3], sr, st, var_xy, var_th, tau
        )
        out_o[r, 8] = _max(obstacles[i, 2] / 2, 0.05)
        out_o[r, 9] = teams[i]
    ok = _rows_valid(out_b, max_balls) and _rows_valid(out_o, max_obstacles)
    return ok, out_b, out_o


@njit(cache=True)
def _rows_valid(rows, n_max):  # pragma: no cover - compiled
    """Whether the sighting rows ``rows`` (k, 8) or (k, 10) hold what the message checks
    (``net.messages._check_rows``, and every value finite): at most ``n_max`` rows,
    distance >= 0, sigma > 0, confidence in [0, 1], bearing in [-pi, pi], radial and
    tangential sigma > 0; an obstacle's radius > 0 and team -1, 0 or 1."""
    if rows.shape[0] > n_max or not _finite(rows):
        return False
    pi = math.pi
    for i in range(rows.shape[0]):
        d, s, c, b, sr, st = rows[i, 2], rows[i, 3], rows[i, 4], rows[i, 5], rows[i, 6], rows[i, 7]
        if not (
            d >= 0.0 and s > 0.0 and 0.0 <= c <= 1.0 and -pi <= b <= pi and sr > 0.0 and st > 0.0
        ):
            return False
        if rows.shape[1] > 8:
            r, team = rows[i, 8], rows[i, 9]
            if not (r > 0.0 and (team == -1.0 or team == 0.0 or team == 1.0)):
                return False
    return True


@njit(cache=True)
def _fill(out, r, x0, y0, a, d, c, sr, st, var_xy, var_th, tau):  # pragma: no cover - compiled
    """Row ``r``'s first eight columns: a sighting at ``d`` (m) along the FCS bearing ``a``
    (rad) from ``(x0, y0)`` with confidence ``c`` and the camera's sigmas ``sr``, ``st``."""
    out[r, 0] = x0 + d * math.cos(a)
    out[r, 1] = y0 + d * math.sin(a)
    out[r, 2] = d
    out[r, 3] = math.sqrt(0.5 * (sr * sr + st * st) + var_xy + d * d * var_th)
    out[r, 4] = _min(_max(c, 0.0), 1.0)
    out[r, 5] = _remainder(a, tau)
    out[r, 6] = sr
    out[r, 7] = st


@njit(cache=True)
def _kept(rows, box, n_max):  # pragma: no cover - compiled
    """Indices of the rows (bearing, distance first) inside ``box`` (``reject_outside_field``'s
    test), then of those the ``n_max`` nearest (``_nearest``: a stable sort by distance), in
    their order."""
    n = rows.shape[0]
    keep = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        b, d = rows[i, 0], rows[i, 1]
        if box[0] > 0.0 and not abs(d) <= box[7]:
            u, v = d * math.cos(b), d * math.sin(b)
            x, y, c, s, lx, ly = box[1], box[2], box[3], box[4], box[5], box[6]
            if not (abs(x + c * u - s * v) <= lx and abs(y + s * u + c * v) <= ly):
                continue
        keep[m] = i
        m += 1
    if m <= n_max:
        return keep[:m]
    near = np.empty(n_max, np.int64)
    k = 0
    for p in range(m):
        i, rank = keep[p], 0
        for q in range(m):
            j = keep[q]
            if rows[j, 1] < rows[i, 1] or (rows[j, 1] == rows[i, 1] and j < i):
                rank += 1
        if rank < n_max:
            near[k] = i
            k += 1
    return near


@njit(cache=True)
def _segment(xs, d):  # pragma: no cover - compiled
    """``_Lookup.at``'s segment of ``d`` in ``xs``: -1 at or before the first distance, else
    ``bisect_right(xs, d) - 1`` (``len(xs) - 1`` at or beyond the last)."""
    if d <= xs[0]:
        return -1
    lo, hi = 0, xs.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if d < xs[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1


@njit(cache=True)
def _at(xs, ys, slope, d, j):  # pragma: no cover - compiled
    """``_Lookup.at``'s value of the table ``ys`` at ``d`` on segment ``j`` (``_segment``)."""
    if j < 0:
        return ys[0]
    if j >= xs.shape[0] - 1:
        return ys[ys.shape[0] - 1]
    return slope[j] * (d - xs[j]) + ys[j]


@njit(cache=True)
def _remainder(x, y):  # pragma: no cover - compiled
    """``math.remainder(x, y)`` for finite ``x`` and ``y > 0``, exactly: ``fmod`` is exact,
    and moving its result by ``y`` when it is over ``y / 2`` is exact too (Sterbenz); a
    result of exactly ``y / 2`` goes to the even multiple, read from ``fmod(x, 2 y)``."""
    r = np.fmod(x, y)
    h = 0.5 * y
    if abs(r) > h:
        r -= math.copysign(y, r)
    elif abs(r) == h:
        r2 = np.fmod(x, 2.0 * y)
        r = r2 if abs(r2) == h else -math.copysign(h, r2)
    return r


@njit(cache=True)
def _max(a, b):  # pragma: no cover - compiled
    """Python's ``max(a, b)``: ``a`` unless ``b`` is greater."""
    return b if b > a else a


@njit(cache=True)
def _min(a, b):  # pragma: no cover - compiled
    """Python's ``min(a, b)``: ``a`` unless ``b`` is smaller."""
    return b if b < a else a


@njit(cache=True)
def _finite(a):  # pragma: no cover - compiled
    """Whether every value of the 2-D ``a`` is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


def _rows(flat: list[float], columns: int) -> np.ndarray:
    """The row-major values ``flat`` as a fresh (k, columns) float64 array (NumPy converts
    a flat list faster than nested ones)."""
    a = np.array(flat, float)
    a.shape = (len(flat) // columns, columns)  # in place: the array stays its own base
    return a


def _unit(x: float) -> float:
    """``x`` clipped to [0, 1]."""
    return min(max(float(x), 0.0), 1.0)
