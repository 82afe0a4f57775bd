"""The station's ball filter: the ball plus one sighting-offset state per reporting robot.

A robot's ball sighting in FCS is wrong by two kinds of error (measured in 1-minute matches,
worldmodel README): its camera's noise, white from frame to frame (0.1 cm at 1 m to 7 cm at
8 m), and its own pose error carried into the field frame, which lasts for many frames
(autocorrelation 0.4-0.9 after 10 frames) because the localizer's estimate drifts slowly.
A filter that treats both as white averages one robot's 30 frames a second as if each were new
information, so the robot seen most often (the nearest) decides the ball and its pose error
passes straight through. Here each robot ``j`` has an offset ``b_j`` (m, FCS), a first-order
Gauss-Markov process with the variance of its reported pose error and correlation time
``tau``; a sighting is ``z = p + b_j + w`` with white vision noise ``w``. Only several robots
together pin the ball down beyond their pose errors, which is what the fusion is for.

State per axis ``[p, v, b_1 .. b_k]`` (m, m/s, m). Every noise is isotropic, so the x and y
covariances are equal: one ``(2 + k, 2 + k)`` covariance serves both axes (as in
:class:`~omnisoccer.worldmodel.kalman.BallTracker`, which this filter equals with no robots'
offsets, i.e. zero pose variance).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from omnisoccer.worldmodel.kalman import CvParams, TrackerError, _clip_speed


class OffsetBallFilter:
    """Constant-velocity ball filter with a Gauss-Markov sighting offset per robot (FCS).

    Same outputs as :class:`~omnisoccer.worldmodel.kalman.BallTracker` (``pos``, ``vel``,
    ``vel_smooth``, ``sigma``, :meth:`position_at`, :meth:`age`), the same 3-sigma gate, speed
    limit and re-start from two consistent outliers (a kick).

    Args:
        params: process noise, gate, limits.
        tau: correlation time of a robot's pose error (s).
    """

    def __init__(self, params: CvParams, tau: float = 0.5) -> None:
        if not tau > 0:
            raise TrackerError(f"OffsetBallFilter: tau = {tau!r} must be positive (s)")
        self.params = params
        self.tau = tau
        self.t: float | None = None
        self.t_update = -math.inf
        self.x = np.zeros((2, 2))  # rows p, v, then one offset per robot; columns x, y
        self.P = np.zeros((2, 2))  # shared per-axis covariance
        self.vel_smooth = [0.0, 0.0]
        self._slot: dict[int, int] = {}  # robot id -> row
        self._var = np.zeros(2)  # per row: the offset's stationary variance (m^2)
        self._outliers: list[tuple[float, float, float, float]] = []

    # ------------------------------------------------------------ state
    @property
    def initialised(self) -> bool:
        return self.t is not None

    @property
    def pos(self) -> list[float]:
        """Ball position (m, FCS) at the filter's time ``t``."""
        return self.x[0].tolist()

    @property
    def vel(self) -> list[float]:
        """Ball velocity (m/s, FCS)."""
        return self.x[1].tolist()

    @property
    def sigma(self) -> float:
        """1-sigma ball position error (m) per axis."""
        return math.sqrt(max(float(self.P[0, 0]), 0.0))

    def offset(self, robot: int) -> tuple[float, float]:
        """Robot ``robot``'s current sighting offset estimate (m, FCS); zero if unknown."""
        j = self._slot.get(robot)
        return (0.0, 0.0) if j is None else (float(self.x[j, 0]), float(self.x[j, 1]))

    def age(self, t: float) -> float:
        """Seconds since the last accepted sighting (inf if none)."""
        return t - self.t_update

    def position_at(self, t: float) -> tuple[float, float]:
        """Predicted ball position (m) at ``t`` (s) without changing the filter."""
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        return float(self.x[0, 0] + dt * self.x[1, 0]), float(self.x[0, 1] + dt * self.x[1, 1])

    # ------------------------------------------------------------ verbs
    def predict(self, t: float) -> None:
        """Propagate to ``t`` (s); earlier times are ignored (no retrodiction)."""
        if self.t is None or t <= self.t:
            return
        dt = t - self.t
        _predict(
            self.x, self.P, self._var, dt, self.params.accel_sigma**2, math.exp(-dt / self.tau)
        )
        self.t = t

    def update(
        self, t: float, z: tuple[float, float], sigma: float, robot: int, var: float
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

        Returns:
            True if the sighting was accepted (or started the filter).
        """
        if not (sigma > 0 and var >= 0 and math.isfinite(z[0]) and math.isfinite(z[1])):
            raise TrackerError(
                f"OffsetBallFilter.update: bad sighting z={z}, sigma={sigma}, var={var}"
            )
        j = self._row(robot, var)
        if self.t is None:
            self._reset(t, z, math.sqrt(sigma * sigma + var))
            return True
        self.predict(t)
        m2 = _correct(self.x, self.P, j, float(z[0]), float(z[1]), sigma * sigma, self.params.gate)
        if m2 > self.params.gate:
            return self._outlier(
                t, z, float(self.x[j, 0]), float(self.x[j, 1]), math.sqrt(sigma * sigma + var)
            )
        self._outliers.clear()
        vx, vy = _clip_speed(float(self.x[1, 0]), float(self.x[1, 1]), self.params.speed_max)
        self.x[1] = vx, vy
        a = self.params.velocity_lowpass
        self.vel_smooth = [
            (1 - a) * self.vel_smooth[0] + a * vx,
            (1 - a) * self.vel_smooth[1] + a * vy,
        ]
        self.t_update = max(self.t_update, t)
        return True

    # ------------------------------------------------------------ internals
    def _row(self, robot: int, var: float) -> int:
        """The state row of ``robot``'s offset (added, uncorrelated, on its first sighting)."""
        j = self._slot.get(robot)
        if j is None:
            j = len(self.P)
            self._slot[robot] = j
            self.x = np.vstack([self.x, np.zeros((1, 2))])
            self.P = np.pad(self.P, ((0, 1), (0, 1)))
            self.P[j, j] = var
            self._var = np.append(self._var, var)
        self._var[j] = var
        return j

    def _reset(
        self,
        t: float,
        z: tuple[float, float],
        sigma: float,
        vel: tuple[float, float] = (0.0, 0.0),
        vel_sigma: float | None = None,
    ) -> None:
        """(Re-)start the ball at ``z`` (m); the robots' offsets keep what is known of them."""
        vs = self.params.init_vel_sigma if vel_sigma is None else vel_sigma
        self.t = self.t_update = t
        self.x[0] = z
        self.x[1] = _clip_speed(vel[0], vel[1], self.params.speed_max)
        self.vel_smooth = self.x[1].tolist()
        self.P[:2, :] = 0.0
        self.P[:, :2] = 0.0
        self.P[0, 0], self.P[1, 1] = sigma * sigma, vs * vs
        self._outliers.clear()

    def _outlier(self, t: float, z: tuple[float, float], bx: float, by: float, s: float) -> bool:
        """Remember an outlier (less its robot's offset); re-start from two consistent ones.

        As in ``BallTracker._outlier``: cleared by every accepted sighting, so a ghost ball one
        robot keeps seeing never wins while others confirm the real one.
        """
        self._outliers = [o for o in self._outliers if t - o[0] <= 0.5][-7:]
        self._outliers.append((t, float(z[0]) - bx, float(z[1]) - by, s))
        if len(self._outliers) < self.params.reset_after:
            return False
        _, x2, y2, s2 = self._outliers[-1]
        for t1, x1, y1, s1 in reversed(self._outliers[:-1]):
            dt = t - t1
            if dt <= 1e-6:
                continue
            vx, vy = (x2 - x1) / dt, (y2 - y1) / dt
            if math.hypot(vx, vy) <= self.params.speed_max + 3 * math.hypot(s1, s2) / dt:
                self._reset(t, (x2, y2), s2, (vx, vy), min(math.hypot(s1, s2) / dt, 5.0))
                return True
        return False


@njit(cache=True)
def _predict(x, P, var, dt, q, phi):  # pragma: no cover - compiled
    """In place: ``x = F x``, ``P = F P F' + Q`` with ``F = [[1, dt], [0, 1]]`` on the ball and
    ``phi I`` on the offsets; ``Q`` is white acceleration ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``
    on the ball and ``(1 - phi^2) var`` on each offset (keeps its variance stationary)."""
    n = P.shape[0]
    for c in range(2):
        x[0, c] += dt * x[1, c]
        for i in range(2, n):
            x[i, c] *= phi
    for i in range(n):
        P[0, i] += dt * P[1, i]
    for i in range(n):
        P[i, 0] += dt * P[i, 1]
    for i in range(2, n):
        for k in range(n):
            P[i, k] *= phi
            P[k, i] *= phi
    P[0, 0] += q * dt**3 / 3
    P[0, 1] += q * dt * dt / 2
    P[1, 0] += q * dt * dt / 2
    P[1, 1] += q * dt
    for i in range(2, n):
        P[i, i] += (1.0 - phi * phi) * var[i]


@njit(cache=True)
def _correct(x, P, j, zx, zy, r, gate):  # pragma: no cover - compiled
    """In place, one sighting ``(zx, zy)`` of the ball plus offset row ``j`` with white
    variance ``r``: ``h = e_0 + e_j``, ``S = h P h' + r``, ``K = P h' / S``, ``x += K e``,
    ``P -= K h P``; skipped (state unchanged) if the squared Mahalanobis distance ``e'e / S``,
    which is returned, exceeds ``gate``."""
    n = P.shape[0]
    ph = np.empty(n)
    for i in range(n):
        ph[i] = P[i, 0] + P[i, j]
    s = ph[0] + ph[j] + r
    ex = zx - x[0, 0] - x[j, 0]
    ey = zy - x[0, 1] - x[j, 1]
    m2 = (ex * ex + ey * ey) / s
    if m2 > gate:
        return m2
    for i in range(n):
        k = ph[i] / s
        x[i, 0] += k * ex
        x[i, 1] += k * ey
        for c in range(n):
            P[i, c] -= k * ph[c]
    return m2
