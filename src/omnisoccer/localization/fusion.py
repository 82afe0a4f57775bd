"""The fusion filter: an EKF on the pose ``x = [x, y, theta]`` (m, rad, FCS) that predicts with
odometry increments and corrects with vision fixes (FilterPy-style ``predict``/``update``).

*Predict* with an odometry increment ``u = [dx, dy, dtheta]`` (robot frame of the previous
pose) and its covariance ``Q_u``::

    x' = x (+) u = [x + c dx - s dy, y + s dx + c dy, theta + dtheta]      (c, s of theta)
    F  = d x'/d x = [[1, 0, -s dx - c dy], [0, 1, c dx - s dy], [0, 0, 1]]
    G  = d x'/d u = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    P' = F P F^T + G Q_u G^T + Q_t dt                 # Q_t: a small random walk per second

*Update* with a pose fix ``z`` (3,) and covariance ``R`` (the measurement model is ``h(x) = x``,
``H = I``; the heading residual is wrapped)::

    y  = z - x,  y[2] = wrap(y[2])
    S  = P + R
    d2 = y^T S^-1 y                                   # Mahalanobis distance squared
    reject if d2 > chi2(3 dof)                        # 11.34 = 99 %, REFERENCES.md
    K  = P S^-1 ;  x = x + K y
    P  = (I - K) P (I - K)^T + K R K^T               # Joseph form: stays symmetric, positive

*Latency compensation.* A camera frame is captured ``~0.1 s`` before its fix reaches the
filter, so the fix belongs to an older state. The filter keeps the last ``history_s`` seconds of
odometry increments with the state after each; a fix stamped ``t_z`` rewinds to the state
nearest ``t_z``, is applied there, and the later increments are replayed on top.

*Rejected, never fused:* non-finite fixes or covariances, a fix stamped in the future (later
than the newest odometry plus a small tolerance), one older than the history, and outliers by
the gate. ``confidence`` in [0, 1] is the share of recent fixes accepted times
``1 / (1 + (sigma_x^2 + sigma_y^2) / s_ref^2)``; the world model can use it to weigh this
robot's reports.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.geometry import wrap_pi
from omnisoccer.localization.validation import LocalizationInputError, check_time


@dataclass(frozen=True)
class EkfParams:
    """Filter settings.

    Attributes:
        gate_chi2: Mahalanobis-squared gate for a 3-dof pose fix (11.34 = 99 %).
        history_s: how far back fixes can be replayed (s).
        future_tolerance_s: a fix may be stamped this much after the newest odometry (s).
        q_per_s: (3,) random-walk variances per second added on predict (m^2/s, m^2/s, rad^2/s).
        p_max: (3,) variances are capped here (m^2, m^2, rad^2) so a lost filter stays sane.
        confidence_window: fixes over which the acceptance share is taken.
        confidence_ref_m: position standard deviation at which confidence halves (m).
    """

    gate_chi2: float = 11.34
    history_s: float = 0.6
    future_tolerance_s: float = 0.02
    q_per_s: tuple[float, float, float] = (1e-4, 1e-4, 1e-5)
    p_max: tuple[float, float, float] = (25.0, 25.0, 4.0)
    confidence_window: int = 15
    confidence_ref_m: float = 0.15


@dataclass(frozen=True)
class UpdateResult:
    """What happened to one fix: ``accepted``, the Mahalanobis distance squared ``d2`` (NaN if
    not computed), the ``reason`` for a rejection (``""`` if accepted) and the replay ``lag_s``."""

    accepted: bool
    d2: float
    reason: str
    lag_s: float


@dataclass
class _Entry:
    t: float
    u: NDArray[np.float64]
    q: NDArray[np.float64]
    dt: float
    x: NDArray[np.float64]
    p: NDArray[np.float64]


def compose(x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x (+) u``: pose (3,) moved by the robot-frame increment ``u`` (3,)."""
    c, s = np.cos(x[2]), np.sin(x[2])
    return np.array([x[0] + c * u[0] - s * u[1], x[1] + s * u[0] + c * u[1], wrap_pi(x[2] + u[2])])


@numba.njit(cache=True)
def _predict(x, p, u, q, dt, q_t, p_max):  # pragma: no cover - compiled
    """One EKF prediction (see module docs); compiled, as the latency replay runs it ~20x."""
    c, s = np.cos(x[2]), np.sin(x[2])
    f = np.eye(3)
    f[0, 2] = -s * u[0] - c * u[1]
    f[1, 2] = c * u[0] - s * u[1]
    g = np.zeros((3, 3))
    g[0, 0], g[0, 1], g[1, 0], g[1, 1], g[2, 2] = c, -s, s, c, 1.0
    # P' = F P F^T + G Q_u G^T + Q_t dt
    p_new = f @ p @ f.T + g @ q @ g.T
    for i in range(3):
        p_new[i, i] += q_t[i] * dt
    d = np.empty(3)
    for i in range(3):
        d[i] = np.sqrt(min(p_new[i, i], p_max[i]) / max(p_new[i, i], 1e-300))
    for i in range(3):
        for j in range(3):
            p_new[i, j] *= d[i] * d[j]
    th = x[2] + u[2]
    th = np.pi - np.mod(np.pi - th, 2.0 * np.pi)
    x_new = np.array([x[0] + c * u[0] - s * u[1], x[1] + s * u[0] + c * u[1], th])
    return x_new, p_new


def _cap(p: NDArray[np.float64], p_max: NDArray[np.float64]) -> NDArray[np.float64]:
    """``p`` with each variance capped at ``p_max``, correlations kept."""
    d = np.sqrt(np.minimum(np.diag(p), p_max) / np.maximum(np.diag(p), 1e-300))
    return p * np.outer(d, d)


class PoseEkf:
    """EKF on ``[x, y, theta]`` with gating and latency compensation (see module docs).

    Args:
        x0: (3,) initial pose (m, rad, FCS).
        p0: (3, 3) initial covariance.
        t0: time of ``x0`` (s).
        params: filter settings.

    Attributes:
        x, P: the current estimate and covariance (after the newest odometry).
        x_prior, P_prior: before the last fix (at the fix's time).
        x_post, P_post: after the last fix (at the fix's time).
    """

    def __init__(
        self, x0: ArrayLike, p0: ArrayLike, t0: float = 0.0, params: EkfParams = EkfParams()
    ) -> None:
        self.params = params
        self._q_t = np.asarray(params.q_per_s, dtype=float)
        self._p_max = np.asarray(params.p_max, dtype=float)
        self.reset(x0, p0, t0)

    def reset(self, x0: ArrayLike, p0: ArrayLike, t0: float) -> None:
        """Restart at ``x0`` (3,) with covariance ``p0`` (3, 3) at time ``t0`` (s)."""
        x = np.asarray(x0, dtype=float).copy()
        p = np.asarray(p0, dtype=float).copy()
        if (
            x.shape != (3,)
            or p.shape != (3, 3)
            or not (np.all(np.isfinite(x)) and np.all(np.isfinite(p)))
        ):
            raise LocalizationInputError(
                f"filter reset: need finite x (3,) and P (3, 3), got {x}, {p}"
            )
        x[2] = wrap_pi(x[2])
        self.x, self.P, self.t = x, p, float(t0)
        self.x_prior, self.P_prior = x.copy(), p.copy()
        self.x_post, self.P_post = x.copy(), p.copy()
        self._base = _Entry(self.t, np.zeros(3), np.zeros((3, 3)), 0.0, x.copy(), p.copy())
        self._hist: deque[_Entry] = deque()
        self._recent: deque[bool] = deque(maxlen=self.params.confidence_window)
        self._n_recent_accepted = 0

    # ------------------------------------------------------------ predict
    def predict(self, t: float, u: ArrayLike, q: ArrayLike, dt: float | None = None) -> None:
        """Move by the odometry increment ``u`` (3,) with covariance ``q`` (3, 3), ending at ``t``.

        Raises:
            LocalizationInputError: non-finite input or ``t`` not after the last prediction.
        """
        t = check_time(t, "odometry increment", after=self.t)
        u = np.asarray(u, dtype=float)
        q = np.asarray(q, dtype=float)
        if (
            u.shape != (3,)
            or q.shape != (3, 3)
            or not (np.all(np.isfinite(u)) and np.all(np.isfinite(q)))
        ):
            raise LocalizationInputError(
                f"odometry increment at t={t}: need finite u (3,), Q (3, 3)"
            )
        step = t - self.t if dt is None else float(dt)
        self.x, self.P = _predict(self.x, self.P, u, q, step, self._q_t, self._p_max)
        self.t = t
        self._hist.append(_Entry(t, u, q, step, self.x.copy(), self.P.copy()))
        while self._hist and self._hist[0].t < t - self.params.history_s:
            self._base = self._hist.popleft()

    # ------------------------------------------------------------ update
    def gate(self, z: ArrayLike, r: ArrayLike, t_z: float | None = None) -> float:
        """Mahalanobis distance squared of fix ``z`` against the state at ``t_z`` (no update)."""
        x, p, _ = self._state_at(self.t if t_z is None else t_z)
        y = np.asarray(z, float) - x
        y[2] = wrap_pi(y[2])
        return float(y @ np.linalg.solve(p + np.asarray(r, float), y))

    def update(
        self, z: ArrayLike | None, r: ArrayLike | None = None, t_z: float | None = None
    ) -> UpdateResult:
        """Correct with the pose fix ``z`` (3,), covariance ``r`` (3, 3), captured at ``t_z`` (s).

        ``update(None)`` records that no fix came (FilterPy convention) and changes nothing.
        Malformed, future, too-old and outlying fixes are rejected (see module docs).
        """
        if z is None:
            self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
            self.x_post, self.P_post = self.x.copy(), self.P.copy()
            return UpdateResult(False, np.nan, "no measurement", 0.0)
        return self.update_all([(z, r)], t_z)[0]

    def update_all(
        self, fixes: Sequence[tuple[ArrayLike, ArrayLike | None]], t_z: float | None = None
    ) -> list[UpdateResult]:
        """Several fixes ``(z, r)`` of one camera frame captured at ``t_z`` (s), applied one
        after the other at that time (each gated against the state the previous left) with a
        single replay of the later odometry. Same results as calling :meth:`update` for each."""
        t_z = self.t if t_z is None else t_z
        try:
            t_z = check_time(
                t_z, "vision fix", now=self.t, future_tolerance_s=self.params.future_tolerance_s
            )
        except LocalizationInputError as err:
            return [UpdateResult(False, np.nan, str(err), 0.0) for _ in fixes]
        if t_z < self._base.t:
            msg = f"vision fix at t={t_z}: older than the history"
            return [UpdateResult(False, np.nan, msg, 0.0) for _ in fixes]
        x, p, k = self._state_at(t_z)
        lag = self.t - t_z
        out, changed = [], False
        for z, r in fixes:
            try:
                z = np.asarray(z, dtype=float)
                r = np.asarray(r, dtype=float)
                if z.shape != (3,) or r.shape != (3, 3):
                    raise LocalizationInputError(
                        f"vision fix: need z (3,), R (3, 3), got {z.shape}, {r.shape}"
                    )
                if not (np.all(np.isfinite(z)) and np.all(np.isfinite(r))):
                    raise LocalizationInputError(f"vision fix at t={t_z}: NaN or inf in z or R")
            except LocalizationInputError as err:
                out.append(UpdateResult(False, np.nan, str(err), 0.0))
                continue
            y = z - x
            y[2] = wrap_pi(y[2])
            s = p + r
            d2 = float(y @ np.linalg.solve(s, y))
            self.x_prior, self.P_prior = x.copy(), p.copy()
            if not d2 <= self.params.gate_chi2:
                self._record(False)
                msg = f"outlier: d2={d2:.1f} > {self.params.gate_chi2}"
                out.append(UpdateResult(False, d2, msg, lag))
                continue
            gain = np.linalg.solve(s.T, p.T).T  # K = P S^-1
            x = x + gain @ y
            x[2] = wrap_pi(x[2])
            ik = np.eye(3) - gain
            p = ik @ p @ ik.T + gain @ r @ gain.T
            self.x_post, self.P_post = x.copy(), p.copy()
            self._record(True)
            changed = True
            out.append(UpdateResult(True, d2, "", lag))
        if changed:
            self._replay(k, x, p)
        return out

    def _state_at(self, t_z: float) -> tuple[NDArray, NDArray, int]:
        """State nearest ``t_z`` in the history: (x, P, index; -1 for the base)."""
        best, k_best = abs(self._base.t - t_z), -1
        for k in range(len(self._hist) - 1, -1, -1):
            e = abs(self._hist[k].t - t_z)
            if e < best:
                best, k_best = e, k
            elif self._hist[k].t < t_z:
                break
        e = self._base if k_best < 0 else self._hist[k_best]
        return e.x.copy(), e.p.copy(), k_best

    def _replay(self, k: int, x: NDArray, p: NDArray) -> None:
        if k < 0:
            self._base.x, self._base.p = x.copy(), p.copy()
        else:
            self._hist[k].x, self._hist[k].p = x.copy(), p.copy()
        for j in range(k + 1, len(self._hist)):
            e = self._hist[j]
            x, p = _predict(x, p, e.u, e.q, e.dt, self._q_t, self._p_max)
            e.x, e.p = x.copy(), p.copy()
        self.x, self.P = x, p

    def inflate(self, factor: float) -> None:
        """Scale the covariance, now and in the replay history, by ``factor`` (>= 1), capped at
        ``p_max``: for when fixes keep failing the gate because the odometry was worse than its
        covariance said (wheel slip), before the robot is declared lost."""
        if not factor >= 1.0:
            raise ValueError(f"covariance inflation factor must be >= 1, got {factor}")
        for e in (self._base, *self._hist):
            e.p = _cap(e.p * factor, self._p_max)
        self.P = _cap(self.P * factor, self._p_max)

    def state_at(self, t_z: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Estimate (3,) and covariance (3, 3) as they were at time ``t_z`` (nearest in history)."""
        x, p, _ = self._state_at(t_z)
        return x, p

    def motion_between(self, t_a: float, t_b: float) -> NDArray[np.float64]:
        """Odometry motion (3,) from ``t_a`` to ``t_b`` (s), in the robot frame at ``t_a``:
        the composition of the remembered increments stamped in ``(t_a, t_b]``."""
        m = np.zeros(3)
        for e in self._hist:
            if t_a < e.t <= t_b:
                m = compose(m, e.u)
        return m

    def _record(self, accepted: bool) -> None:
        """Remember one gate decision for ``acceptance`` (a running count: read every tick)."""
        if len(self._recent) == self._recent.maxlen:
            self._n_recent_accepted -= self._recent[0]
        self._recent.append(accepted)
        self._n_recent_accepted += accepted

    # ------------------------------------------------------------ outputs
    @property
    def acceptance(self) -> float:
        """Share of the recent fixes that passed the gate (1 before any)."""
        n = len(self._recent)
        return self._n_recent_accepted / n if n else 1.0

    @property
    def confidence(self) -> float:
        """Confidence in [0, 1] of the current estimate (see module docs)."""
        var_xy = float(self.P[0, 0] + self.P[1, 1])
        return self.acceptance / (1.0 + var_xy / self.params.confidence_ref_m**2)
