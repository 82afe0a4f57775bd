"""Constant-velocity Kalman filter for one point object (the ball), with gating and resets.

State per axis ``[p, v]`` (m, m/s), FCS. Because every measurement here is isotropic (one
sigma for x and y) and the process noise is the same on both axes, the x and y covariances
stay equal: one 2x2 covariance ``P = [[p00, p01], [p01, p11]]`` serves both axes. This is the
exact Kalman filter for that case, at a fraction of the cost of a 4x4 one.

Measurement noise is CAMBADA's (docs/references.md): ``sigma(d) = 0.01 d^2 - 0.01 d + 0.039`` m at
ground distance ``d``. Measurements beyond the 3-sigma gate are dropped; two consecutive
outliers that agree with each other (the ball was kicked) re-start the filter from them.
A change of measurement *source* (own camera / team-mates' fused ball) re-starts it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class TrackerError(ValueError):
    """Bad input to a tracker (negative sigma, time going backwards, non-finite values)."""


def cambada_sigma(distance: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """Ball position error (m, 1 sigma) at ground ``distance`` (m): 4 cm at 1 m, 24 cm at 5 m."""
    d = np.asarray(distance, float)
    s = 0.01 * d * d - 0.01 * d + 0.039
    return float(s) if s.ndim == 0 else s


@dataclass(frozen=True)
class CvParams:
    """Constant-velocity tracker parameters.

    Attributes:
        accel_sigma: white-noise acceleration (m/s^2, 1 sigma) of the process model.
        speed_max: speed limit (m/s); the velocity estimate is clipped to it.
        gate: Mahalanobis gate on the squared innovation (2 dof); 9.0 is the 3-sigma gate.
        init_vel_sigma: velocity sigma (m/s) of a freshly started track.
        reset_after: consecutive mutually consistent outliers that re-start the filter.
        velocity_lowpass: weight of each new estimate in the reported velocity ``vel_smooth``.
    """

    accel_sigma: float = 4.0
    speed_max: float = 10.0
    gate: float = 9.0
    init_vel_sigma: float = 2.0
    reset_after: int = 2
    velocity_lowpass: float = 0.15


BALL_PARAMS = CvParams()


class BallTracker:
    """A constant-velocity Kalman filter for the ball (FCS).

    Verbs as in filterpy: :meth:`predict`, :meth:`update` (``update(None)`` for a cycle with no
    measurement). ``x_prior/P_prior`` and ``x_post/P_post`` are kept for the monitor; ``x`` is
    ``(4,)`` ``[px, py, vx, vy]``, ``P`` is the shared per-axis ``(2, 2)`` covariance.

    Args:
        params: filter parameters.
    """

    def __init__(self, params: CvParams = BALL_PARAMS) -> None:
        self.params = params
        self.t: float | None = None
        self.t_update: float = -math.inf
        self.source: str = ""
        self.pos = [0.0, 0.0]
        self.vel = [0.0, 0.0]
        self.vel_smooth = [0.0, 0.0]
        self.p00 = self.p01 = self.p11 = 0.0
        self._outliers: list[Outlier] = []
        # (px, py, vx, vy, p00, p01, p11) before / after the last update, as plain floats:
        # arrays are built only when the monitor asks (x_prior, P_prior, x_post, P_post)
        self._prior = self._post = (0.0,) * 7

    # ------------------------------------------------------------ state
    @property
    def initialised(self) -> bool:
        return self.t is not None

    @property
    def x(self) -> NDArray[np.float64]:
        return np.array([*self.pos, *self.vel])

    @property
    def P(self) -> NDArray[np.float64]:  # noqa: N802 - filterpy's name
        return np.array([[self.p00, self.p01], [self.p01, self.p11]])

    @property
    def x_prior(self) -> NDArray[np.float64]:
        """(4,) state before the last update (m, m/s)."""
        return np.array(self._prior[:4])

    @property
    def P_prior(self) -> NDArray[np.float64]:  # noqa: N802 - filterpy's name
        """(2, 2) per-axis covariance before the last update."""
        return _cov(self._prior)

    @property
    def x_post(self) -> NDArray[np.float64]:
        """(4,) state after the last update (m, m/s)."""
        return np.array(self._post[:4])

    @property
    def P_post(self) -> NDArray[np.float64]:  # noqa: N802 - filterpy's name
        """(2, 2) per-axis covariance after the last update."""
        return _cov(self._post)

    @property
    def sigma(self) -> float:
        """1-sigma position error (m) per axis."""
        return math.sqrt(max(self.p00, 0.0))

    def age(self, t: float) -> float:
        """Seconds since the last accepted measurement (inf if none)."""
        return t - self.t_update

    def reset(
        self,
        t: float,
        z: tuple[float, float],
        sigma: float,
        source: str,
        vel: tuple[float, float] = (0.0, 0.0),
        vel_sigma: float | None = None,
    ) -> None:
        """(Re-)start the filter at measurement ``z`` (m) with ``sigma`` (m) at time ``t`` (s)."""
        vs = self.params.init_vel_sigma if vel_sigma is None else vel_sigma
        self.t, self.t_update, self.source = t, t, source
        self.pos = [float(z[0]), float(z[1])]
        self.vel = list(_clip_speed(vel[0], vel[1], self.params.speed_max))
        self.vel_smooth = list(self.vel)
        self.p00, self.p01, self.p11 = sigma * sigma, 0.0, vs * vs
        self._outliers.clear()
        self._keep("post")

    # ------------------------------------------------------------ verbs
    def predict(self, t: float) -> None:
        """Propagate to time ``t`` (s). Earlier times are ignored (no retrodiction)."""
        if self.t is None or t <= self.t:
            return
        dt = t - self.t
        q = self.params.accel_sigma**2
        # x = F x,   F = [[1, dt], [0, 1]]
        self.pos = [self.pos[0] + dt * self.vel[0], self.pos[1] + dt * self.vel[1]]
        # P = F P F' + Q,   Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]
        p00, p01, p11 = self.p00, self.p01, self.p11
        self.p00 = p00 + 2 * dt * p01 + dt * dt * p11 + q * dt**3 / 3
        self.p01 = p01 + dt * p11 + q * dt * dt / 2
        self.p11 = p11 + q * dt
        self.t = t
        self._keep("prior")

    def mahalanobis2(self, z: tuple[float, float], sigma: float) -> float:
        """Squared Mahalanobis distance of measurement ``z`` (m) from the prediction."""
        dx, dy = z[0] - self.pos[0], z[1] - self.pos[1]
        return (dx * dx + dy * dy) / (self.p00 + sigma * sigma)

    def update(
        self, t: float, z: tuple[float, float] | None, sigma: float = 0.1, source: str = "own"
    ) -> bool:
        """Fold in measurement ``z`` (m, FCS) taken at ``t`` (s) with isotropic ``sigma`` (m).

        ``z=None`` only predicts. A measurement from a new ``source`` re-starts the filter.
        A measurement older than the filter's time is used with its sigma grown by the
        distance the ball could have moved since.

        Returns:
            True if the measurement was accepted (or started the filter).
        """
        if z is None:
            self.predict(t)
            return False
        if not (sigma > 0 and math.isfinite(z[0]) and math.isfinite(z[1])):
            raise TrackerError(f"BallTracker.update: bad measurement z={z}, sigma={sigma}")
        if self.t is None or source != self.source:
            self.reset(t, z, sigma, source)
            return True
        if t < self.t:  # out of sequence: inflate by the motion since
            sigma = math.hypot(sigma, math.hypot(*self.vel) * (self.t - t))
        else:
            self.predict(t)
        p = self.params
        (px, py), (vx, vy) = self.pos, self.vel
        p00, p01, p11 = self.p00, self.p01, self.p11
        dx, dy = z[0] - px, z[1] - py
        # S = H P H' + R;  K = P H' / S   (H = [1, 0] per axis); the gate: mahalanobis2
        s = p00 + sigma * sigma
        if (dx * dx + dy * dy) / s > p.gate:
            return self._outlier(t, z, sigma, source)
        self._outliers.clear()
        k0, k1 = p00 / s, p01 / s
        self.pos = [px + k0 * dx, py + k0 * dy]
        vx, vy = _clip_speed(vx + k1 * dx, vy + k1 * dy, p.speed_max)
        self.vel = [vx, vy]
        a = p.velocity_lowpass  # low-pass of the reported velocity
        sx, sy = self.vel_smooth
        self.vel_smooth = [(1 - a) * sx + a * vx, (1 - a) * sy + a * vy]
        # P = (I - K H) P
        self.p00, self.p01, self.p11 = (1 - k0) * p00, (1 - k0) * p01, p11 - k1 * p01
        self.t_update = max(self.t_update, t)
        self._keep("post")
        return True

    def extrapolate(self, t: float, min_speed: float = 0.0) -> tuple[float, float]:
        """Position (m) to report at ``t``: moved on by the low-passed velocity, or not at all
        when that is slower than ``min_speed`` (m/s) — a resting ball's velocity estimate is
        noise, and extrapolating it over the camera latency only adds error."""
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        vx, vy = self.vel_smooth
        if math.hypot(vx, vy) < min_speed:
            return self.pos[0], self.pos[1]
        return self.pos[0] + dt * vx, self.pos[1] + dt * vy

    def position_at(self, t: float) -> tuple[float, float]:
        """Predicted position (m) at ``t`` without changing the filter."""
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        return self.pos[0] + dt * self.vel[0], self.pos[1] + dt * self.vel[1]

    # ------------------------------------------------------------ internals
    def _outlier(self, t: float, z: tuple[float, float], sigma: float, source: str) -> bool:
        """Remember an outlier; re-start from consistent consecutive ones (a kick).

        The memory is cleared by every accepted measurement, so a ghost ball that one robot
        keeps seeing never wins while others keep confirming the real one.
        """
        p = self.params
        self._outliers, found = restart_from_outliers(
            self._outliers, t, z, sigma, p.reset_after, p.speed_max
        )
        if found is None:
            return False
        pos, pos_sigma, vel, vel_sigma = found
        self.reset(t, pos, pos_sigma, source, vel, vel_sigma=vel_sigma)
        return True

    def _keep(self, which: str) -> None:
        snap = (*self.pos, *self.vel, self.p00, self.p01, self.p11)
        if which == "prior":
            self._prior = snap
        else:
            self._post = snap


#: An outlier remembered for a restart: (t (s), x (m), y (m), sigma (m)).
Outlier = tuple[float, float, float, float]


def restart_from_outliers(
    outliers: list[Outlier],
    t: float,
    z: tuple[float, float],
    sigma: float,
    reset_after: int,
    speed_max: float,
) -> tuple[list[Outlier], tuple[tuple[float, float], float, tuple[float, float], float] | None]:
    """Remember the outlier ``z`` (m, sigma m) seen at ``t`` (s) among those of the last 0.5 s
    (at most 8) and say whether a ball filter should restart from them: once ``reset_after``
    are remembered, from the newest one, with the velocity from an older one that a ball no
    faster than ``speed_max`` (m/s, plus 3 sigma of slack) joins to it.

    Returns:
        The outliers to remember, and (position (m), its sigma (m), velocity (m/s), its sigma
        (m/s, at most 5)) to restart from, or None (too few, or a ghost rather than a kick).
    """
    kept = [o for o in outliers if t - o[0] <= 0.5][-7:]
    kept.append((t, float(z[0]), float(z[1]), sigma))
    if len(kept) < reset_after:
        return kept, None
    _, x2, y2, s2 = kept[-1]
    for t1, x1, y1, s1 in reversed(kept[:-1]):
        dt = t - t1
        if dt <= 1e-6:
            continue
        vx, vy = (x2 - x1) / dt, (y2 - y1) / dt
        if math.hypot(vx, vy) <= speed_max + 3 * math.hypot(s1, s2) / dt:
            return kept, ((x2, y2), s2, (vx, vy), min(math.hypot(s1, s2) / dt, 5.0))
    return kept, None


def _cov(snap: tuple[float, ...]) -> NDArray[np.float64]:
    return np.array([[snap[4], snap[5]], [snap[5], snap[6]]])


def _clip_speed(vx: float, vy: float, vmax: float) -> tuple[float, float]:
    s = math.hypot(vx, vy)
    if s <= vmax:
        return vx, vy
    k = vmax / s
    return vx * k, vy * k
