"""The station's ball filter: the ball plus one sighting-offset state per reporting robot.

A robot's ball sighting in FCS is wrong by two kinds of error: its camera's noise, white from
frame to frame (millimetres near the robot, centimetres at the far end of the field), and its
own pose error carried into the field frame, which lasts for many frames because the
localizer's estimate drifts slowly (docs/measurements.md, "World model").
A filter that treats both as white averages one robot's 30 frames a second as if each were new
information, so the robot seen most often (the nearest) decides the ball and its pose error
passes straight through. Here each robot ``j`` has an offset ``b_j`` (m, FCS), a first-order
Gauss-Markov process with the variance of its reported pose error and correlation time
``tau``; a sighting is ``z = p + b_j + w`` with white vision noise ``w``. Only several robots
together pin the ball down beyond their pose errors, which is what the fusion is for.

One more state is shared by all robots: the error ``lam`` (s) of the time their poses are
stamped with. A robot driving at ``u`` whose pose lags by ``lam`` sees everything ``lam u``
behind where it is (a lag of 4 ms is 0.4 cm at 1 m/s, common to teammates driving the same
way, so averaging cannot remove it). The sighting
model is ``z = p - lam u_j + b_j + w``; ``lam`` is learnt from robots moving differently that
see the same ball (online time-offset calibration), and is 0 for a robot standing still.
The localizer moves each vision fix to the state it is applied at, so its poses do not lag and
the station leaves this state off (``lag_sigma`` 0).

State ``[px, py, vx, vy, lam, b_1x, b_1y, .., b_kx, b_ky]`` (m, m/s, s, m), FCS. With no robot
moving and no pose variance this is :class:`~omnisoccer.worldmodel.kalman.BallTracker` (tested).

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.worldmodel.offsets_reference``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from omnisoccer.worldmodel.kalman import (
    CvParams,
    TrackerError,
    _clip_speed,
    restart_from_outliers,
)


class OffsetBallFilter:
    """Constant-velocity ball filter with a Gauss-Markov sighting offset per robot and a
    shared pose time-stamp error (FCS).

    Same outputs as :class:`~omnisoccer.worldmodel.kalman.BallTracker` (``pos``, ``vel``,
    ``vel_smooth``, ``sigma``, :meth:`position_at`, :meth:`age`), the same 3-sigma gate, speed
    limit and re-start from two consistent outliers (a kick).

    Args:
        params: process noise, gate, limits.
        tau: correlation time of a robot's pose error (s).
        lag_sigma: prior sigma (s) of the pose time-stamp error ``lam``.
        lag_drift: its random walk (s^2 per s).
        vel_significance: :meth:`position_at` moves the ball on by its velocity times
            ``|v|^2 / (|v|^2 + vel_significance sigma_v^2)`` (``sigma_v``: the filter's
            velocity sigma per axis): a velocity the filter cannot tell from zero (a resting
            ball's estimate is noise) is not extrapolated, a clear one fully. 0: always fully.
    """

    def __init__(
        self,
        params: CvParams,
        tau: float = 0.5,
        lag_sigma: float = 0.0,
        lag_drift: float = 1e-7,
        vel_significance: float = 0.0,
    ) -> None:
        if not (tau > 0 and lag_sigma >= 0 and lag_drift >= 0 and vel_significance >= 0):
            raise TrackerError(
                f"OffsetBallFilter: tau = {tau!r} must be positive (s), lag_sigma = "
                f"{lag_sigma!r}, lag_drift = {lag_drift!r} and vel_significance = "
                f"{vel_significance!r} not negative"
            )
        self.params = params
        self.tau = tau
        self.vel_significance = vel_significance
        self.lag_drift = lag_drift if lag_sigma > 0 else 0.0
        self.t: float | None = None
        self.t_update = -math.inf
        self.x = np.zeros(_B)  # [px, py, vx, vy, lam, then (bx, by) per robot]
        self.P = np.zeros((_B, _B))
        self.P[_LAM, _LAM] = lag_sigma * lag_sigma
        self.vel_smooth = [0.0, 0.0]
        self._slot: dict[int, int] = {}  # robot id -> row of its bx
        self._var = np.zeros(_B)  # per row: the offset's stationary variance (m^2)
        self._outliers: list[tuple[float, float, float, float]] = []

    # ------------------------------------------------------------ state
    @property
    def initialised(self) -> bool:
        return self.t is not None

    @property
    def pos(self) -> list[float]:
        """Ball position (m, FCS) at the filter's time ``t``."""
        return self.x[0:2].tolist()

    @property
    def vel(self) -> list[float]:
        """Ball velocity (m/s, FCS)."""
        return self.x[2:4].tolist()

    @property
    def sigma(self) -> float:
        """1-sigma ball position error (m) per axis (the mean of the two)."""
        return math.sqrt(max(0.5 * float(self.P[0, 0] + self.P[1, 1]), 0.0))

    @property
    def time_lag(self) -> float:
        """Estimated lag (s) of the robots' pose time stamps (``lam``)."""
        return float(self.x[_LAM])

    def offset(self, robot: int) -> tuple[float, float]:
        """Robot ``robot``'s current sighting offset estimate (m, FCS); zero if unknown."""
        j = self._slot.get(robot)
        return (0.0, 0.0) if j is None else (float(self.x[j]), float(self.x[j + 1]))

    def age(self, t: float) -> float:
        """Seconds since the last accepted sighting (inf if none)."""
        return t - self.t_update

    def position_at(self, t: float) -> tuple[float, float]:
        """Predicted ball position (m) at ``t`` (s) without changing the filter; the velocity
        shrunk by its significance (``vel_significance``)."""
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        px, py, vx, vy = self.x[:4].tolist()
        if self.vel_significance > 0:
            v2 = vx * vx + vy * vy
            noise = self.vel_significance * 0.5 * (self.P.item(2, 2) + self.P.item(3, 3))
            dt *= v2 / (v2 + noise) if v2 + noise > 0 else 1.0
        return px + dt * vx, py + dt * vy

    # ------------------------------------------------------------ verbs
    def predict(self, t: float) -> None:
        """Propagate to ``t`` (s); earlier times are ignored (no retrodiction)."""
        if self.t is None or t <= self.t:
            return
        dt = t - self.t
        q = self.params.accel_sigma**2
        _predict(self.x, self.P, self._var, dt, q, math.exp(-dt / self.tau), self.lag_drift)
        self.t = t

    def update(
        self,
        t: float,
        z: tuple[float, float],
        sigma: float,
        robot: int,
        var: float,
        robot_vel: tuple[float, float] = (0.0, 0.0),
        cov: tuple[float, float, float] | None = None,
    ) -> bool:
        """Fold in robot ``robot``'s sighting ``z`` (m, FCS) captured at ``t`` (s).

        Args:
            t: capture time (s); sightings older than the filter's time are predicted from
                the filter's state as if taken now (a frame in flight; at most one cycle).
            z: the sighting (m, FCS).
            sigma: its white (vision) error, 1 sigma per axis (m).
            robot: the robot that saw it.
            var: the variance per axis (m^2) of that robot's pose error carried into the
                sighting, the stationary variance of its offset.
            robot_vel: the robot's own velocity (m/s, FCS) then, for the time-stamp error.
            cov: the white error's full covariance ``(var_x, cov_xy, var_y)`` (m^2, FCS),
                in the update and its gate; None: ``sigma^2`` on each axis. ``sigma``
                stays its isotropic summary (a re-start's sigma).

        Returns:
            True if the sighting was accepted (or started the filter).
        """
        ux, uy = float(robot_vel[0]), float(robot_vel[1])
        ok = math.isfinite(z[0] + z[1] + ux + uy)
        s2 = sigma * sigma
        r00, r01, r11 = (s2, 0.0, s2) if cov is None else (cov[0], cov[1], cov[2])
        pd = r00 > 0 and r11 > 0 and r00 * r11 > r01 * r01  # positive definite
        if not (sigma > 0 and var >= 0 and ok and pd):
            raise TrackerError(
                f"OffsetBallFilter.update: bad sighting z={z}, sigma={sigma}, var={var}, "
                f"robot_vel={robot_vel}, cov={cov}"
            )
        j = self._row(robot, var)
        if self.t is None:
            self._reset(t, z, math.sqrt(sigma * sigma + var))
            return True
        # predict(t) and the correction in one compiled call
        ahead = not t <= self.t  # as predict(t): earlier times are not predicted to
        dt = t - self.t if ahead else 0.0
        phi = math.exp(-dt / self.tau) if ahead else 0.0
        if ahead:
            self.t = t
        zx, zy = float(z[0]), float(z[1])
        p = self.params
        m2 = _predict_correct(
            ahead,
            self.x,
            self.P,
            self._var,
            dt,
            p.accel_sigma**2,
            phi,
            self.lag_drift,
            j,
            zx,
            zy,
            ux,
            uy,
            r00,
            r01,
            r11,
            p.gate,
        )
        if m2 > self.params.gate:
            # the outlier without this robot's offset and time-stamp error, for a re-start
            lam = float(self.x[_LAM])
            bx, by = float(self.x[j]) - lam * ux, float(self.x[j + 1]) - lam * uy
            return self._outlier(t, (zx - bx, zy - by), math.sqrt(sigma * sigma + var))
        self._outliers.clear()
        vx, vy = _clip_speed(float(self.x[2]), float(self.x[3]), self.params.speed_max)
        self.x[2], self.x[3] = vx, vy
        a = self.params.velocity_lowpass
        self.vel_smooth = [
            (1 - a) * self.vel_smooth[0] + a * vx,
            (1 - a) * self.vel_smooth[1] + a * vy,
        ]
        self.t_update = max(self.t_update, t)
        return True

    # ------------------------------------------------------------ internals
    def _row(self, robot: int, var: float) -> int:
        """The state row of ``robot``'s offset x (added, uncorrelated, on its first sighting)."""
        j = self._slot.get(robot)
        if j is None:
            j = len(self.x)
            self._slot[robot] = j
            self.x = np.append(self.x, (0.0, 0.0))
            self.P = np.pad(self.P, ((0, 2), (0, 2)))
            self.P[j, j] = self.P[j + 1, j + 1] = var
            self._var = np.append(self._var, (var, var))
        self._var[j] = self._var[j + 1] = var
        return j

    def _reset(
        self,
        t: float,
        z: tuple[float, float],
        sigma: float,
        vel: tuple[float, float] = (0.0, 0.0),
        vel_sigma: float | None = None,
    ) -> None:
        """(Re-)start the ball at ``z`` (m); the offsets and the lag keep what is known."""
        vs = self.params.init_vel_sigma if vel_sigma is None else vel_sigma
        self.t = self.t_update = t
        self.x[0:2] = z
        self.x[2:4] = _clip_speed(vel[0], vel[1], self.params.speed_max)
        self.vel_smooth = self.x[2:4].tolist()
        self.P[:4, :] = 0.0
        self.P[:, :4] = 0.0
        self.P[0, 0] = self.P[1, 1] = sigma * sigma
        self.P[2, 2] = self.P[3, 3] = vs * vs
        self._outliers.clear()

    def _outlier(self, t: float, z: tuple[float, float], s: float) -> bool:
        """Remember an outlier ``z`` (m, less its robot's errors, sigma ``s``); re-start from
        two consistent ones.

        As in ``BallTracker._outlier``: cleared by every accepted sighting, so a ghost ball one
        robot keeps seeing never wins while others confirm the real one.
        """
        p = self.params
        self._outliers, found = restart_from_outliers(
            self._outliers, t, z, s, p.reset_after, p.speed_max
        )
        if found is None:
            return False
        pos, pos_sigma, vel, vel_sigma = found
        self._reset(t, pos, pos_sigma, vel, vel_sigma)
        return True


_LAM = 4  # row of the pose time-stamp error
_B = 5  # rows before the first robot's offset


@njit(cache=True)
def _predict(x, P, var, dt, q, phi, q_lam):  # pragma: no cover - compiled
    """In place: ``x = F x``, ``P = F P F' + Q``. ``F``: ``p += dt v`` per axis, ``lam``
    constant, offsets times ``phi``; ``Q``: white acceleration ``q [[dt^3/3, dt^2/2],
    [dt^2/2, dt]]`` per axis, ``q_lam dt`` on ``lam``, ``(1 - phi^2) var`` on each offset
    (keeps its variance stationary)."""
    n = P.shape[0]
    x[0] += dt * x[2]
    x[1] += dt * x[3]
    for i in range(5, n):
        x[i] *= phi
    for a in range(2):
        for i in range(n):
            P[a, i] += dt * P[a + 2, i]
        for i in range(n):
            P[i, a] += dt * P[i, a + 2]
    for i in range(5, n):
        for k in range(n):
            P[i, k] *= phi
            P[k, i] *= phi
    for a in range(2):
        P[a, a] += q * dt**3 / 3
        P[a, a + 2] += q * dt * dt / 2
        P[a + 2, a] += q * dt * dt / 2
        P[a + 2, a + 2] += q * dt
    P[4, 4] += q_lam * dt
    for i in range(5, n):
        P[i, i] += (1.0 - phi * phi) * var[i]


@njit(cache=True)
def _predict_correct(
    ahead, x, P, var, dt, q, phi, q_lam, j, zx, zy, ux, uy, r00, r01, r11, gate
):  # pragma: no cover - compiled
    """``_predict`` over ``dt`` (s) if ``ahead``, then ``_correct``, in place; returns
    ``_correct``'s squared Mahalanobis distance (what ``OffsetBallFilter.update`` did in
    two calls, in one)."""
    if ahead:
        _predict(x, P, var, dt, q, phi, q_lam)
    return _correct(x, P, j, zx, zy, ux, uy, r00, r01, r11, gate)


@njit(cache=True)
def _correct(x, P, j, zx, zy, ux, uy, r00, r01, r11, gate):  # pragma: no cover - compiled
    """In place, one sighting ``(zx, zy)`` by a robot moving at ``(ux, uy)`` with offset rows
    ``j, j + 1`` and white covariance ``R = [[r00, r01], [r01, r11]]``: ``H = [[1, 0, 0, 0,
    -ux, .., 1, 0, ..], [0, 1, 0, 0, -uy, .., 0, 1, ..]]``, ``S = H P H' + R``,
    ``K = P H' S^-1``, ``x += K e``, ``P -= K H P``; skipped (state unchanged) if the squared
    Mahalanobis distance ``e' S^-1 e``, which is returned, exceeds ``gate``."""
    n = P.shape[0]
    a = np.empty(n)  # P H' column for the x row of H
    b = np.empty(n)  # ... for the y row
    for i in range(n):
        a[i] = P[i, 0] + P[i, j] - ux * P[i, 4]
        b[i] = P[i, 1] + P[i, j + 1] - uy * P[i, 4]
    s00 = a[0] + a[j] - ux * a[4] + r00
    s01 = a[1] + a[j + 1] - uy * a[4] + r01
    s11 = b[1] + b[j + 1] - uy * b[4] + r11
    ex = zx - (x[0] + x[j] - ux * x[4])
    ey = zy - (x[1] + x[j + 1] - uy * x[4])
    det = s00 * s11 - s01 * s01
    i00, i01, i11 = s11 / det, -s01 / det, s00 / det
    m2 = ex * (i00 * ex + i01 * ey) + ey * (i01 * ex + i11 * ey)
    if m2 > gate:
        return m2
    wx = i00 * ex + i01 * ey  # S^-1 e
    wy = i01 * ex + i11 * ey
    for i in range(n):
        x[i] += a[i] * wx + b[i] * wy
    for i in range(n):  # P -= (P H') S^-1 (H P)
        ki0 = a[i] * i00 + b[i] * i01
        ki1 = a[i] * i01 + b[i] * i11
        for c in range(n):
            P[i, c] -= ki0 * a[c] + ki1 * b[c]
    return m2
