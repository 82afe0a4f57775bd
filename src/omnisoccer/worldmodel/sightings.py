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
``MAX_OBSTACLES``) sends the nearest ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.net.messages import (
    BALL_COLUMNS,
    MAX_BALLS,
    MAX_OBSTACLES,
    OBSTACLE_COLUMNS,
    Observation,
)
from omnisoccer.worldmodel.sensor import SensorModel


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

    Returns:
        The :class:`Observation`, sightings in FCS with their covariances.
    """
    pose = np.array(pose_fcs, dtype=float)
    vel = np.array(velocity_fcs, dtype=float)  # the message's own copy
    if pose_t is not None and pose_t != detections.t:
        pose = pose - vel * (pose_t - detections.t)  # the pose at capture time
        pose[2] = math.remainder(pose[2], 2 * math.pi)
    x0, y0, th = float(pose[0]), float(pose[1]), float(pose[2])
    cov = pose_cov  # float64 kept as it is (asarray would view another float64 descriptor)
    if not (isinstance(cov, np.ndarray) and cov.dtype == np.float64):
        cov = np.asarray(pose_cov, float)
    var_xy, var_th = 0.5 * (float(cov[0, 0]) + float(cov[1, 1])), float(cov[2, 2])

    model = SensorModel.shipped() if sensor is None else sensor
    # Each row's first columns: the RCS point d (cos b, sin b) rotated by the heading and
    # moved to the robot, its distance, sigma (_sigma's formula, inline), confidence, bearing
    # (FCS) and the camera's sigmas. Scalar arithmetic in one loop per kind: a frame has a
    # handful of sightings, for which NumPy's per-call cost is more than the arithmetic.
    var_xy, var_th = max(var_xy, 0.0), max(var_th, 0.0)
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
    # Arrays made here for the message: it keeps them as they are (Observation.owned checks
    # them as the constructor does, without copying them again).
    return Observation.owned(
        robot=robot,
        team=team,
        t=detections.t,
        pose_fcs=pose,
        pose_cov=np.array(cov) if cov.flags.writeable else cov,  # read-only: as the constructor
        pose_confidence=_unit(pose_confidence),
        velocity_fcs=vel,
        balls=_rows(balls, BALL_COLUMNS),
        obstacles=_rows(obstacles, OBSTACLE_COLUMNS),
        ball_engaged=ball_engaged,
        kicker_ready=tuple(bool(k) for k in kicker_ready),
    )


def _rows(flat: list[float], columns: int) -> np.ndarray:
    """The row-major values ``flat`` as a fresh (k, columns) float64 array (NumPy converts
    a flat list faster than nested ones)."""
    a = np.array(flat, float)
    a.shape = (len(flat) // columns, columns)  # in place: the array stays its own base
    return a


def _unit(x: float) -> float:
    """``x`` clipped to [0, 1]."""
    return min(max(float(x), 0.0), 1.0)
