"""Odometry from encoder ticks (paper section 6.1): the differential and the direct method.

Either set of encoder wheels can be used: the free, spring-loaded odometry wheels (which do not
slip) or, for comparison, the drive wheels (which slip under hard acceleration).

Wheel i with radius r and ``cpr`` counts per revolution has rolled the rim distance
``s_i = 2 pi r ticks_i / cpr`` (m). The kinematics (``omnisoccer.robot.kinematics``) relate rim
speeds to the body twist, ``v = W twist_rcs``; its pseudo-inverse ``W+`` (3, n) goes back.

*Differential method.* Differentiate over the measured step, then integrate::

    s_dot = (s_k - s_{k-1}) / (t_k - t_{k-1})          # wheel speeds from the stamped interval
    twist = W+ s_dot                                    # (vx, vy, omega), RCS
    theta += omega T ;  p += R(theta_mid) (vx, vy) T    # integrated on the loop period T

The loop integrates on its own period ``T`` (a whole number of periods if frames were dropped),
as a velocity-based odometry does. When the stamp of a sample interval jitters, ``s_dot T`` is
not the rolled distance: heading and position take a random walk, and since
``E[T / (T + e)] > 1`` a small scale bias too.

*Direct method.* No differentiation in time. The heading comes straight from the total encoder
angles, and the position from the increments rotated by that heading::

    theta_k = theta_0 + W+[2] . (s_k - s_0)             # = theta_0 + r sum(phi_i) / (3 L)
    dp_k    = R(theta_mid) W+[:2] (s_k - s_{k-1})        # for three symmetric wheels

so quantisation of the counts bounds the heading error instead of accumulating, and timing
jitter does not enter at all.

Each step also returns the increment ``delta_rcs`` (3,) in the frame of the previous pose and
its covariance, which the fusion filter uses to predict.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.odometry_reference``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization.validation import (
    LocalizationInputError,
    all_finite,
    check_time,
    check_vector,
)
from omnisoccer.robot.kinematics import WheelGeometry

WheelSet = Literal["free", "drive"]
Method = Literal["differential", "direct"]


@dataclass(frozen=True)
class EncoderWheels:
    """A set of encoder wheels as odometry sees them.

    Attributes:
        geometry: positions and rolling directions (RCS) and radius (m).
        cpr: counts per wheel revolution.
        source: which ticks of a :class:`SensorFrame` they are (``"free"`` or ``"drive"``).
        rel_noise: relative rolling-distance noise, 1 sigma (slip for drive wheels).
        max_rim_speed: rim speeds above this (m/s) are an encoder glitch, not motion.
    """

    geometry: WheelGeometry
    cpr: int
    source: WheelSet
    rel_noise: float = 0.002
    max_rim_speed: float = 12.0

    @classmethod
    def from_robot(cls, robot: RobotConfig, source: WheelSet = "free") -> EncoderWheels:
        """The free odometry wheels or the drive wheels of a robot preset.

        Raises:
            LocalizationInputError: ``source="free"`` for a robot without free wheels.
        """
        if source == "free":
            if robot.free_wheels is None:
                raise LocalizationInputError(f"robot {robot.name!r} has no free encoder wheels")
            fw = robot.free_wheels
            return cls(WheelGeometry.from_config(fw), fw.encoder_cpr, "free", max(fw.noise, 1e-4))
        # Drive wheels slip under hard acceleration and in collisions, and the error is biased,
        # not white: 30 % of each increment as 1 sigma keeps the filter from trusting them.
        return cls(WheelGeometry.from_config(robot.wheels), robot.wheels.encoder_cpr, "drive", 0.3)

    @functools.cached_property
    def n(self) -> int:
        """Number of wheels."""
        return self.geometry.n

    @functools.cached_property
    def metres_per_tick(self) -> float:
        """Rim distance of one count (m)."""
        return 2.0 * np.pi * self.geometry.radius / self.cpr

    def rim_distances(self, frame: SensorFrame) -> NDArray[np.float64]:
        """(n,) total rim distances (m) of this wheel set in ``frame``.

        Raises:
            LocalizationInputError: missing, mis-shaped or non-finite ticks.
        """
        ticks = frame.free_ticks if self.source == "free" else frame.drive_ticks
        try:
            a = np.asarray(ticks, dtype=np.float64)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (self.n,) or not all_finite(a):
            # Malformed: let check_vector say what is wrong (the message is only built then).
            where = f"sensor frame of robot {frame.robot} at t={frame.t}"
            check_vector(ticks, self.n, where, f"{self.source}_ticks")
        return a * self.metres_per_tick


class OdometryState(NamedTuple):
    """Odometry memory (explicit, so a run can be replayed). A named tuple: one is made per
    robot at every odometry step.

    Attributes:
        t: stamp of the last accepted frame (s), or NaN before the first.
        pose: (3,) integrated pose ``[x, y, theta]`` (m, rad, FCS).
        rim: (n,) rim distances at the last accepted frame (m).
        rim0: (n,) rim distances when the heading was ``theta0`` (direct method).
        theta0: heading at ``rim0`` (rad).
    """

    t: float
    pose: NDArray[np.float64]
    rim: NDArray[np.float64]
    rim0: NDArray[np.float64]
    theta0: float


@dataclass(frozen=True)
class OdometryStep:
    """One accepted frame's result.

    Attributes:
        state: the new state.
        delta_rcs: (3,) motion ``[dx, dy, dtheta]`` since the previous frame, in the robot
            frame of the previous pose (m, rad).
        cov: (3, 3) covariance of ``delta_rcs``.
        dt: stamped interval to the previous frame (s); 0 for the first frame.
    """

    state: OdometryState
    delta_rcs: NDArray[np.float64]
    cov: NDArray[np.float64]
    dt: float


def initial_state(pose: ArrayLike = (0.0, 0.0, 0.0)) -> OdometryState:
    """The state before the first frame, at ``pose`` (3,) (m, rad, FCS)."""
    p = np.asarray(pose, dtype=float).copy()
    p[2] = wrap_pi(p[2])
    nan = np.full(0, np.nan)
    return OdometryState(np.nan, p, nan, nan, float(p[2]))


def _increment_cov(
    ds: NDArray[np.float64], wheels: EncoderWheels, half_turn: float, scale: float = 1.0
) -> NDArray[np.float64]:
    """Covariance (3, 3) of an increment from per-wheel rolling noise and quantisation."""
    q = wheels.metres_per_tick
    var_s = (wheels.rel_noise * np.abs(ds)) ** 2 + q * q / 6.0
    inv = wheels.geometry.inverse * scale
    c, s = np.cos(half_turn), np.sin(half_turn)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    j = rot @ inv
    return (j * var_s) @ j.T


def _first(state: OdometryState, rim: NDArray[np.float64], t: float) -> OdometryStep:
    new = OdometryState(t, state.pose, rim, rim, float(state.pose[2]))
    return OdometryStep(new, np.zeros(3), np.zeros((3, 3)), 0.0)


@numba.njit(cache=True)
def _max_speed(rim, prev_rim, dt):  # pragma: no cover - compiled
    """Largest rim speed (m/s) of any wheel over the interval ``dt`` (s)."""
    v = 0.0
    for i in range(rim.shape[0]):
        v = max(v, abs(rim[i] - prev_rim[i]) / dt)
    return v


@numba.njit(cache=True)
def _direct(rim, prev_rim, rim0, theta0, pose, inv, rel_noise, q_tick, dt):  # pragma: no cover
    """The direct method's arithmetic (see module docs): new pose, increment, its covariance,
    and the fastest rim speed (m/s) over ``dt`` (s) for the glitch check.

    Compiled: it runs for every sensor frame of every robot, on 3-vectors.
    """
    n = rim.shape[0]
    # theta_k = theta_0 + W+[2] . (s_k - s_0): totals, so quantisation does not accumulate.
    turned = 0.0
    for i in range(n):
        turned += inv[2, i] * (rim[i] - rim0[i])
    theta = np.pi - np.mod(np.pi - (theta0 + turned), 2.0 * np.pi)
    dtheta = np.pi - np.mod(np.pi - (theta - pose[2]), 2.0 * np.pi)
    ds = rim - prev_rim
    dx, dy = 0.0, 0.0
    for i in range(n):
        dx += inv[0, i] * ds[i]
        dy += inv[1, i] * ds[i]
    # Rotate the increment by half the turn: exact for a constant-curvature arc to O(dtheta^3).
    c, s = np.cos(dtheta / 2), np.sin(dtheta / 2)
    delta = np.array([c * dx - s * dy, s * dx + c * dy, dtheta])
    cp, sp = np.cos(pose[2]), np.sin(pose[2])
    new_pose = np.array(
        [pose[0] + cp * delta[0] - sp * delta[1], pose[1] + sp * delta[0] + cp * delta[1], theta]
    )
    # Covariance J diag(var_s) J^T with J = R(dtheta / 2) W+ (see _increment_cov).
    j = np.empty((3, n))
    for i in range(n):
        j[0, i] = c * inv[0, i] - s * inv[1, i]
        j[1, i] = s * inv[0, i] + c * inv[1, i]
        j[2, i] = inv[2, i]
    cov = np.zeros((3, 3))
    for i in range(n):
        var = (rel_noise * abs(ds[i])) ** 2 + q_tick * q_tick / 6.0
        for a in range(3):
            for b in range(3):
                cov[a, b] += j[a, i] * var * j[b, i]
    return new_pose, delta, cov, _max_speed(rim, prev_rim, dt)


@numba.njit(cache=True)
def _direct_rows(
    rim, prev_rim, rim0, theta0, pose, inv, rel_noise, q_tick, dt, poses, deltas, covs, speeds
):  # pragma: no cover - compiled
    """:func:`_direct` for ``k`` robots in one call: row ``r`` of every argument is robot
    ``r``'s (rim distances (k, n) (m), headings (k,), poses (k, 3), ``W+`` (k, 3, n), noise,
    tick length and interval (k,)); writes their new poses (k, 3), increments (k, 3),
    covariances (k, 3, 3) and fastest rim speeds (k,) (m/s) into ``poses``, ``deltas``,
    ``covs``, ``speeds`` (the caller's new arrays: a compiled call boxes every array it
    returns), each row what :func:`_direct` gives that robot."""
    for r in range(rim.shape[0]):
        p, d, c, v = _direct(
            rim[r], prev_rim[r], rim0[r], theta0[r], pose[r], inv[r], rel_noise[r], q_tick[r], dt[r]
        )
        poses[r], deltas[r], covs[r], speeds[r] = p, d, c, v


def _check(
    state: OdometryState, frame: SensorFrame, wheels: EncoderWheels
) -> tuple[float, NDArray]:
    """The frame's time (s) and rim distances (n,) (m), checked (the speed is checked by the
    caller, see :func:`_check_speed`)."""
    prev = None if math.isnan(state.t) else state.t
    t = check_time(frame.t, f"sensor frame of robot {frame.robot}", after=prev)
    return t, wheels.rim_distances(frame)


def _check_speed(speed: float, frame: SensorFrame, t: float, wheels: EncoderWheels) -> None:
    """Raise if the fastest rim speed (m/s) since the previous frame is an encoder glitch."""
    if speed > wheels.max_rim_speed:
        raise LocalizationInputError(
            f"sensor frame of robot {frame.robot} at t={t}: {wheels.source} encoders jumped "
            f"({speed:.1f} m/s > {wheels.max_rim_speed} m/s): glitch, not motion"
        )


def direct_step(state: OdometryState, frame: SensorFrame, wheels: EncoderWheels) -> OdometryStep:
    """Advance odometry by one frame with the direct method (no time derivative).

    Args:
        state: the previous state.
        frame: the new sensor frame.
        wheels: which encoders to use and their geometry.

    Returns:
        The new state and the increment.

    Raises:
        LocalizationInputError: malformed frame (the state is not changed).
    """
    t, rim = _check(state, frame, wheels)
    if math.isnan(state.t):
        return _first(state, rim, t)
    pose, delta, cov, speed = _direct(
        rim,
        state.rim,
        state.rim0,
        state.theta0,
        state.pose,
        wheels.geometry.inverse,
        wheels.rel_noise,
        wheels.metres_per_tick,
        t - state.t,
    )
    _check_speed(speed, frame, t, wheels)
    new = OdometryState(t, pose, rim, state.rim0, state.theta0)
    return OdometryStep(new, delta, cov, t - state.t)


def differential_step(
    state: OdometryState, frame: SensorFrame, wheels: EncoderWheels, period_s: float
) -> OdometryStep:
    """Advance odometry by one frame with the differential method.

    Args:
        state: the previous state.
        frame: the new sensor frame.
        wheels: which encoders to use and their geometry.
        period_s: the loop period ``T`` the velocity is integrated over (s).

    Returns:
        The new state and the increment.

    Raises:
        LocalizationInputError: malformed frame (the state is not changed).
    """
    t, rim = _check(state, frame, wheels)
    if math.isnan(state.t):
        return _first(state, rim, t)
    _check_speed(_max_speed(rim, state.rim, t - state.t), frame, t, wheels)
    dt_meas = t - state.t
    ds = rim - state.rim
    # s_dot = ds / dt_meas ; twist = W+ s_dot ; integrated over whole loop periods.
    twist = wheels.geometry.inverse @ (ds / dt_meas)
    n_periods = max(1, round(dt_meas / period_s))
    dt_int = n_periods * period_s
    dtheta = twist[2] * dt_int
    c, s = np.cos(dtheta / 2), np.sin(dtheta / 2)
    v = twist[:2] * dt_int
    delta = np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], dtheta])
    pose = _compose(state.pose, delta)
    new = OdometryState(t, pose, rim, state.rim0, state.theta0)
    cov = _increment_cov(ds, wheels, dtheta / 2, dt_int / dt_meas)
    return OdometryStep(new, delta, cov, dt_meas)


def _compose(pose: NDArray[np.float64], delta_rcs: NDArray[np.float64]) -> NDArray[np.float64]:
    """``pose`` (3,) moved by ``delta_rcs`` (3,) given in its own robot frame."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.array(
        [
            pose[0] + c * delta_rcs[0] - s * delta_rcs[1],
            pose[1] + s * delta_rcs[0] + c * delta_rcs[1],
            wrap_pi(pose[2] + delta_rcs[2]),
        ]
    )


compose_pose = _compose


class Odometry:
    """A running odometry: one wheel set, one method, the state kept between frames.

    Args:
        wheels: the encoder wheels to use.
        method: ``"direct"`` or ``"differential"``.
        pose: starting pose (3,) (m, rad, FCS).
        period_s: loop period for the differential method's integration (s).

    Example:
        >>> odo = Odometry(EncoderWheels.from_robot(load_robot("omni3")), "direct")
        >>> step = odo.update(frame)  # raises LocalizationInputError on a bad frame
        >>> odo.pose                   # (3,) [x, y, theta]
    """

    def __init__(
        self,
        wheels: EncoderWheels,
        method: Method = "direct",
        pose: ArrayLike = (0.0, 0.0, 0.0),
        period_s: float = 0.005,
    ) -> None:
        if method not in ("direct", "differential"):
            raise ValueError(f"odometry method must be 'direct' or 'differential', got {method!r}")
        if not period_s > 0:
            raise ValueError(f"odometry period_s must be > 0, got {period_s}")
        self.wheels = wheels
        self.method: Method = method
        self.period_s = float(period_s)
        self.state = initial_state(pose)
        self.rejected = 0

    @property
    def pose(self) -> NDArray[np.float64]:
        """(3,) current pose estimate ``[x, y, theta]`` (m, rad, FCS)."""
        return self.state.pose.copy()

    def reset(self, pose: ArrayLike) -> None:
        """Restart from ``pose`` (3,); the next frame becomes the new reference."""
        self.state = initial_state(pose)

    def update(self, frame: SensorFrame) -> OdometryStep:
        """Fuse one sensor frame.

        Raises:
            LocalizationInputError: malformed frame; it is counted in ``rejected`` and ignored.
        """
        try:
            if self.method == "direct":
                step = direct_step(self.state, frame, self.wheels)
            else:
                step = differential_step(self.state, frame, self.wheels, self.period_s)
        except LocalizationInputError:
            self.rejected += 1
            raise
        self.state = step.state
        return step
