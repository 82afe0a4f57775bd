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
    reject if d2 > chi2(3 dof)                        # 11.34 = 99 %, docs/references.md
    K  = P S^-1 ;  x = x + K y
    P  = (I - K) P (I - K)^T + K R K^T               # Joseph form: stays symmetric, positive

*Latency compensation.* A camera frame is captured ``~0.1 s`` before its fix reaches the
filter, so the fix belongs to an older state. The filter keeps the last ``history_s`` seconds of
odometry increments with the state after each; a fix stamped ``t_z`` rewinds to the state
nearest ``t_z``, is moved along the odometry step between the two times (the steps come every
few sensor frames, the camera in between), applied there, and the later increments are replayed
on top.

*Rejected, never fused:* non-finite fixes or covariances, a fix stamped in the future (later
than the newest odometry plus a small tolerance), one older than the history, and outliers by
the gate. ``confidence`` in [0, 1] is the share of recent fixes accepted times
``1 / (1 + (sigma_x^2 + sigma_y^2) / s_ref^2)``; the world model can use it to weigh this
robot's reports.

A camera frame's fixes are applied at their history row and replayed in one compiled call as
well (:func:`_fixes_at`, what :meth:`PoseEkf.update_all` does after its checks); the
localizer's one-call frame (:mod:`omnisoccer.localization.frame_fix`) runs it inside its own
kernel and hands the outcome to :meth:`PoseEkf.commit`.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.pose_filter_reference``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.geometry import wrap_pi
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.localization.validation import LocalizationInputError, all_finite, check_time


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


class UpdateResult(NamedTuple):
    """What happened to one fix: ``accepted``, the Mahalanobis distance squared ``d2`` (NaN if
    not computed), the ``reason`` for a rejection (``""`` if accepted) and the replay ``lag_s``
    (s). A named tuple: one or two are made every camera frame."""

    accepted: bool
    d2: float
    reason: str
    lag_s: float


def compose(x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``x (+) u``: pose (3,) moved by the robot-frame increment ``u`` (3,)."""
    th = float(x[2])
    c, s = math.cos(th), math.sin(th)
    u0, u1 = float(u[0]), float(u[1])
    return np.array([x[0] + c * u0 - s * u1, x[1] + s * u0 + c * u1, wrap_pi(th + float(u[2]))])


@numba.njit(cache=True)
def _wrap(a):  # pragma: no cover - compiled
    """``wrap_pi`` for the compiled kernels: angle (rad) to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


@numba.njit(cache=True)
def _predict(x, p, u, q, dt, q_t, p_max):  # pragma: no cover - compiled
    """One EKF prediction (see module docs); compiled, as the latency replay runs it ~20x, and
    written out for 3 x 3 (no BLAS call, few temporaries)."""
    c, s = np.cos(x[2]), np.sin(x[2])
    f = np.eye(3)
    f[0, 2] = -s * u[0] - c * u[1]
    f[1, 2] = c * u[0] - s * u[1]
    g = np.zeros((3, 3))
    g[0, 0], g[0, 1], g[1, 0], g[1, 1], g[2, 2] = c, -s, s, c, 1.0
    # P' = F P F^T + G Q_u G^T + Q_t dt ; A = F P and B = G Q first.
    a = np.empty((3, 3))
    b = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            a[i, j] = f[i, 0] * p[0, j] + f[i, 1] * p[1, j] + f[i, 2] * p[2, j]
            b[i, j] = g[i, 0] * q[0, j] + g[i, 1] * q[1, j] + g[i, 2] * q[2, j]
    p_new = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            p_new[i, j] = (a[i, 0] * f[j, 0] + a[i, 1] * f[j, 1] + a[i, 2] * f[j, 2]) + (
                b[i, 0] * g[j, 0] + b[i, 1] * g[j, 1] + b[i, 2] * g[j, 2]
            )
    for i in range(3):
        p_new[i, i] += q_t[i] * dt
    # Cap each variance at p_max, keeping the correlations.
    d = np.empty(3)
    for i in range(3):
        d[i] = np.sqrt(min(p_new[i, i], p_max[i]) / max(p_new[i, i], 1e-300))
    for i in range(3):
        for j in range(3):
            p_new[i, j] *= d[i] * d[j]
    th = _wrap(x[2] + u[2])
    x_new = np.array([x[0] + c * u[0] - s * u[1], x[1] + s * u[0] + c * u[1], th])
    return x_new, p_new


@numba.njit(cache=True)
def _correct(x, p, z, r, gate_chi2):  # pragma: no cover - compiled
    """One gated fix (see module docs): ``(True, d2, x', P')``, or ``(True, d2, x, P)`` if it
    is gated, or ``(False, NaN, x, P)`` if ``z`` or ``r`` is not finite.

    Written out for 3 x 3 (S^-1 by its adjugate; NaN, hence gated, if S is singular): a
    LAPACK solve and a dozen temporaries cost far more than the arithmetic.
    """
    for v in z:
        if not np.isfinite(v):
            return False, np.nan, x, p
    for v in r.flat:
        if not np.isfinite(v):
            return False, np.nan, x, p
    y0, y1 = z[0] - x[0], z[1] - x[1]
    y2 = _wrap(z[2] - x[2])
    s = p + r
    c00 = s[1, 1] * s[2, 2] - s[1, 2] * s[2, 1]
    c01 = s[1, 2] * s[2, 0] - s[1, 0] * s[2, 2]
    c02 = s[1, 0] * s[2, 1] - s[1, 1] * s[2, 0]
    det = s[0, 0] * c00 + s[0, 1] * c01 + s[0, 2] * c02
    si = np.empty((3, 3))  # S^-1
    si[0, 0], si[1, 0], si[2, 0] = c00 / det, c01 / det, c02 / det
    si[0, 1] = (s[0, 2] * s[2, 1] - s[0, 1] * s[2, 2]) / det
    si[0, 2] = (s[0, 1] * s[1, 2] - s[0, 2] * s[1, 1]) / det
    si[1, 1] = (s[0, 0] * s[2, 2] - s[0, 2] * s[2, 0]) / det
    si[1, 2] = (s[0, 2] * s[1, 0] - s[0, 0] * s[1, 2]) / det
    si[2, 1] = (s[0, 1] * s[2, 0] - s[0, 0] * s[2, 1]) / det
    si[2, 2] = (s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]) / det
    # d2 = y^T S^-1 y
    d2 = (
        y0 * (si[0, 0] * y0 + si[0, 1] * y1 + si[0, 2] * y2)
        + y1 * (si[1, 0] * y0 + si[1, 1] * y1 + si[1, 2] * y2)
        + y2 * (si[2, 0] * y0 + si[2, 1] * y1 + si[2, 2] * y2)
    )
    if not d2 <= gate_chi2:
        return True, d2, x, p
    # K = P S^-1 ;  x = x + K y
    k = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            k[i, j] = p[i, 0] * si[0, j] + p[i, 1] * si[1, j] + p[i, 2] * si[2, j]
    x_new = np.empty(3)
    for i in range(3):
        x_new[i] = x[i] + (k[i, 0] * y0 + k[i, 1] * y1 + k[i, 2] * y2)
    x_new[2] = _wrap(x_new[2])
    # Joseph form: P = (I - K) P (I - K)^T + K R K^T ; A = (I - K) P and B = K R in ``s``, ``si``.
    for i in range(3):
        for j in range(3):
            s[i, j] = p[i, j] - (k[i, 0] * p[0, j] + k[i, 1] * p[1, j] + k[i, 2] * p[2, j])
            si[i, j] = k[i, 0] * r[0, j] + k[i, 1] * r[1, j] + k[i, 2] * r[2, j]
    p_new = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            # (A (I - K)^T)_ij = A_ij - sum_m A_im K_jm
            p_new[i, j] = (
                s[i, j]
                - (s[i, 0] * k[j, 0] + s[i, 1] * k[j, 1] + s[i, 2] * k[j, 2])
                + (si[i, 0] * k[j, 0] + si[i, 1] * k[j, 1] + si[i, 2] * k[j, 2])
            )
    return True, d2, x_new, p_new


# The replay history is three arrays, row k one remembered odometry step:
#   hs[k] = (t, dt)   stamp (s) and integration interval (s)
#   hv[k] = (u, x)    increment (3,) (RCS of the previous pose) and the state after it (3,)
#   hm[k] = (Q, P)    their covariances (3, 3)
# Row ``lo - 1`` is the base (the state before the remembered steps), rows ``lo .. hi - 1``
# the steps. Arrays, so that the replay is one compiled loop.


# The filter's constants, one float array for the kernels: where each part starts in it.
C_Q_T = 0  # (3,) process noise per second of time (variances, m^2/s, m^2/s, rad^2/s)
C_P_MAX = 3  # (3,) the covariance diagonal's cap (m^2, m^2, rad^2)
C_HISTORY_S = 6  # () how long the replay history reaches back (s)


def pack_consts(params: EkfParams) -> NDArray[np.float64]:
    """``params``' constants as the kernels take them (laid out by the ``C_*`` offsets)."""
    return np.array([*params.q_per_s, *params.p_max, params.history_s], dtype=float)


@numba.njit(cache=True)
def _predict_push(
    x, p, u, q, dt, t, consts, hs, hv, hm, lo, hi, x_out, p_out
):  # pragma: no cover - compiled
    """:func:`_predict` stored in history row ``hi``; the rows older than ``history_s`` are
    dropped (the last dropped becomes the base). ``consts``: :func:`pack_consts`. Writes x'
    into ``x_out`` (3,) and P' into ``p_out`` (3, 3) (the caller's new arrays: a compiled
    call boxes every array it returns) and returns (ok, new ``lo``); not ok, and nothing
    written, if ``u`` or ``q`` is not finite."""
    for v in u:
        if not np.isfinite(v):
            return False, lo
    for v in q.flat:
        if not np.isfinite(v):
            return False, lo
    q_t, p_max = consts[C_Q_T : C_Q_T + 3], consts[C_P_MAX : C_P_MAX + 3]
    x_new, p_new = _predict(x, p, u, q, dt, q_t, p_max)
    hs[hi, 0], hs[hi, 1] = t, dt
    hv[hi, 0], hv[hi, 1], hm[hi, 0], hm[hi, 1] = u, x_new, q, p_new
    x_out[:] = x_new
    p_out[:, :] = p_new
    cutoff = t - consts[C_HISTORY_S]
    while lo <= hi and hs[lo, 0] < cutoff:
        lo += 1
    return True, lo


@numba.njit(cache=True)
def _replay(hs, hv, hm, k, hi, x, p, consts):  # pragma: no cover - compiled
    """Store the corrected state in history row ``k`` and re-predict rows ``k+1 .. hi-1`` on
    top; returns the newest state."""
    hv[k, 1] = x
    hm[k, 1] = p
    q_t, p_max = consts[C_Q_T : C_Q_T + 3], consts[C_P_MAX : C_P_MAX + 3]
    for j in range(k + 1, hi):
        x, p = _predict(x, p, hv[j, 0], hm[j, 0], hs[j, 1], q_t, p_max)
        hv[j, 1] = x
        hm[j, 1] = p
    return x.copy(), p.copy()


@numba.njit(cache=True)
def _nearest(hs, lo, hi, t_z):  # pragma: no cover - compiled
    """History row nearest ``t_z`` among the base ``lo - 1`` and rows ``lo .. hi-1``, searched
    from the newest (the camera latency is short)."""
    best, k_best = abs(hs[lo - 1, 0] - t_z), lo - 1
    for k in range(hi - 1, lo - 1, -1):
        e = abs(hs[k, 0] - t_z)
        if e < best:
            best, k_best = e, k
        elif hs[k, 0] < t_z:
            break
    return k_best


@numba.njit(cache=True)
def _motion(hs, hv, lo, hi, t_a, t_b):  # pragma: no cover - compiled
    """Composition of the increments of rows ``lo .. hi-1`` stamped in ``(t_a, t_b]``."""
    m0, m1, m2 = 0.0, 0.0, 0.0
    for j in range(lo, hi):
        if t_a < hs[j, 0] <= t_b:
            u = hv[j, 0]
            c, s = np.cos(m2), np.sin(m2)
            m0, m1, m2 = m0 + c * u[0] - s * u[1], m1 + s * u[0] + c * u[1], _wrap(m2 + u[2])
    return np.array([m0, m1, m2])


@numba.njit(cache=True)
def _moved(hs, hv, hm, hi, k, t_z, z, r):  # pragma: no cover - compiled
    """:meth:`PoseEkf._moved_to_row` compiled: the fix ``z`` (3,), covariance ``r`` (3, 3),
    captured at ``t_z`` (s), moved along the odometry to the time of history row ``k``; new
    arrays (readable twin: ``pose_filter_reference.moved_reference``). The step's covariance
    is turned by ``np.dot``, NumPy's BLAS product (the same bits as ``g @ Q @ g.T``)."""
    t_k = hs[k, 0]
    if t_k > t_z:  # row k's step ends after the capture: the fix lacks its last part
        j, ahead = k, True
    elif t_k < t_z and k + 1 < hi:  # the next step began before the capture
        j, ahead = k + 1, False
    else:
        return z.copy(), r.copy()
    step_dt = hs[j, 1]
    if not step_dt > 0.0:
        return z.copy(), r.copy()
    f = min(abs(t_k - t_z) / step_dt, 1.0)
    u0, u1, u2 = f * hv[j, 0, 0], f * hv[j, 0, 1], f * hv[j, 0, 2]
    if ahead:
        th_from, th_to = z[2], z[2] + u2
    else:
        th_from = z[2] - u2
        th_to = th_from
        u0, u1 = -u0, -u1
    c, s = np.cos(th_from), np.sin(th_from)
    moved = np.array([z[0] + c * u0 - s * u1, z[1] + s * u0 + c * u1, _wrap(th_to)])
    g = np.zeros((3, 3))
    g[0, 0], g[0, 1], g[1, 0], g[1, 1], g[2, 2] = c, -s, s, c, 1.0
    return moved, r + f * np.dot(np.dot(g, hm[j, 0]), g.T)


@numba.njit(cache=True)
def _fixes_at(hs, hv, hm, hi, k, t_z, zs, rs, n, gate_chi2, consts):  # pragma: no cover
    """:meth:`PoseEkf.update_all` compiled, after its checks of the stamp: the fixes
    ``zs[:n]`` (3,), ``rs[:n]`` (3, 3), captured at ``t_z`` (s), each moved to history row
    ``k`` (the row nearest ``t_z``, :func:`_moved`) and applied there (:func:`_correct`) in
    order, then one replay of the later rows (:func:`_replay`, the history changed in place)
    if any was accepted (readable twin: ``pose_filter_reference.fixes_at_reference``).

    Returns (status (n,) int: 0 not finite, 1 outlier, 2 accepted; d2 (n,), NaN if not
    finite; the state before the last finite fix x (3,), P (3, 3), and after the last accepted
    one (row ``k``'s if none); any accepted; the newest state x, P: the replay's, row ``k``'s
    if none was accepted).
    """
    x, p = hv[k, 1].copy(), hm[k, 1].copy()
    status = np.zeros(n, dtype=np.int64)
    d2s = np.full(n, np.nan)
    x_prior, p_prior = x.copy(), p.copy()
    x_post, p_post = x.copy(), p.copy()
    changed = False
    for i in range(n):
        z, r = _moved(hs, hv, hm, hi, k, t_z, zs[i], rs[i])
        finite, d2, x_new, p_new = _correct(x, p, z, r, gate_chi2)
        if not finite:
            continue
        x_prior, p_prior = x.copy(), p.copy()
        x, p = x_new, p_new
        d2s[i] = d2
        if not d2 <= gate_chi2:
            status[i] = 1
            continue
        status[i] = 2
        x_post, p_post = x.copy(), p.copy()
        changed = True
    if changed:
        x, p = _replay(hs, hv, hm, k, hi, x, p, consts)
    return status, d2s, x_prior, p_prior, x_post, p_post, changed, x, p


@numba.njit(cache=True)
def _cap(m, factor, p_max):  # pragma: no cover - compiled
    """Scale the covariance ``m`` (3, 3) by ``factor`` in place, each variance capped at
    ``p_max``, correlations kept."""
    d = np.empty(3)
    for i in range(3):
        v = m[i, i] * factor
        d[i] = np.sqrt(min(v, p_max[i]) / max(v, 1e-300))
    for i in range(3):
        for j in range(3):
            m[i, j] = m[i, j] * factor * (d[i] * d[j])


@numba.njit(cache=True)
def _inflate(hm, lo, hi, p, factor, p_max):  # pragma: no cover - compiled
    """:func:`_cap` on the states' covariances ``hm[lo:hi, 1]`` of the history and on ``p``:
    one call with one argument layout (the history's covariances alone are a strided view, a
    second compiled variant)."""
    for k in range(lo, hi):
        _cap(hm[k, 1], factor, p_max)
    _cap(p, factor, p_max)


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
        revision: incremented whenever ``x``, ``P``, ``t`` or the acceptance record change
            through a method, so a caller can cache what it derives from them.
    """

    # Rows of the replay history allocated at a time: 0.6 s of 200 Hz odometry is 120.
    _CHUNK = 256

    def __init__(
        self, x0: ArrayLike, p0: ArrayLike, t0: float = 0.0, params: EkfParams = EkfParams()
    ) -> None:
        self.params = params
        self._p_max = np.asarray(params.p_max, dtype=float)
        self._consts = pack_consts(params)
        self.revision = 0
        self.reset(x0, p0, t0)

    def reset(self, x0: ArrayLike, p0: ArrayLike, t0: float) -> None:
        """Restart at ``x0`` (3,) with covariance ``p0`` (3, 3) at time ``t0`` (s)."""
        x = np.array(x0, dtype=float)
        p = np.array(p0, dtype=float)
        if x.shape != (3,) or p.shape != (3, 3) or not (all_finite(x) and all_finite(p)):
            raise LocalizationInputError(
                f"filter reset: need finite x (3,) and P (3, 3), got {x}, {p}"
            )
        x[2] = wrap_pi(float(x[2]))
        self.x, self.P, self.t = x, p, float(t0)
        self.x_prior, self.P_prior = x.copy(), p.copy()
        self.x_post, self.P_post = x.copy(), p.copy()
        n = self._CHUNK  # the replay history, see _predict_push
        self._hs, self._hv, self._hm = np.zeros((n, 2)), np.zeros((n, 2, 3)), np.zeros((n, 2, 3, 3))
        self._hs[0, 0], self._hv[0, 1], self._hm[0, 1] = self.t, x, p
        self._lo = self._hi = 1
        self._recent: deque[bool] = deque(maxlen=self.params.confidence_window)
        self._n_recent_accepted = 0
        self.revision += 1

    def _make_room(self) -> None:
        """Move the live rows (base included) to the front, growing the arrays if they are
        more than half full."""
        lo, hi = self._lo - 1, self._hi
        live = hi - lo
        size = len(self._hs) * (2 if live > len(self._hs) // 2 else 1)
        for name in ("_hs", "_hv", "_hm"):
            old = getattr(self, name)
            new = np.zeros((size, *old.shape[1:]))
            new[:live] = old[lo:hi]
            setattr(self, name, new)
        self._lo, self._hi = 1, live

    # ------------------------------------------------------------ predict
    def predict(self, t: float, u: ArrayLike, q: ArrayLike, dt: float | None = None) -> None:
        """Move by the odometry increment ``u`` (3,) with covariance ``q`` (3, 3), ending at ``t``.

        Raises:
            LocalizationInputError: non-finite input or ``t`` not after the last prediction.
        """
        t = check_time(t, "odometry increment", after=self.t)
        u = np.asarray(u, dtype=float)
        q = np.asarray(q, dtype=float)
        if u.shape != (3,) or q.shape != (3, 3):
            raise LocalizationInputError(
                f"odometry increment at t={t}: need finite u (3,), Q (3, 3)"
            )
        self._push(t, u, q, t - self.t if dt is None else float(dt))

    def _push(self, t: float, u: NDArray, q: NDArray, dt: float) -> None:
        """:meth:`predict` after its checks: ``t`` (s) a float after the last prediction,
        ``u`` (3,) and ``q`` (3, 3) float arrays, ``dt`` (s) a float. For a caller that has
        checked these already (the localizers' batched odometry step).

        Raises:
            LocalizationInputError: ``u`` or ``q`` not finite (nothing changed).
        """
        if self._hi == len(self._hs):
            self._make_room()
        x, p = np.empty(3), np.empty((3, 3))
        ok, lo = _predict_push(
            self.x,
            self.P,
            u,
            q,
            dt,
            t,
            self._consts,
            self._hs,
            self._hv,
            self._hm,
            self._lo,
            self._hi,
            x,
            p,
        )
        if not ok:
            raise LocalizationInputError(
                f"odometry increment at t={t}: need finite u (3,), Q (3, 3)"
            )
        self.x, self.P, self._lo = x, p, lo
        self._hi += 1
        self.t = t
        self.revision += 1

    # ------------------------------------------------------------ update
    def gate(self, z: ArrayLike, r: ArrayLike, t_z: float | None = None) -> float:
        """Mahalanobis distance squared of fix ``z`` against the state at ``t_z`` (no update)."""
        x, p, _ = self._state_at(self.t if t_z is None else t_z)
        y = np.asarray(z, float) - x
        y[2] = wrap_pi(float(y[2]))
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
        if t_z < self._hs[self._lo - 1, 0]:
            msg = f"vision fix at t={t_z}: older than the history"
            return [UpdateResult(False, np.nan, msg, 0.0) for _ in fixes]
        x, p, k = self._state_at(t_z)
        lag = self.t - t_z
        gate_chi2 = self.params.gate_chi2
        out, changed = [], False
        for z, r in fixes:
            try:
                z = np.asarray(z, dtype=float)
                r = np.asarray(r, dtype=float)
                if z.shape != (3,) or r.shape != (3, 3):
                    raise LocalizationInputError(
                        f"vision fix: need z (3,), R (3, 3), got {z.shape}, {r.shape}"
                    )
                z, r = self._moved_to_row(z, r, t_z, k)
                finite, d2, x_new, p_new = _correct(
                    kernel_array(x), kernel_array(p), z, r, gate_chi2
                )
                if not finite:
                    raise LocalizationInputError(f"vision fix at t={t_z}: NaN or inf in z or R")
            except LocalizationInputError as err:
                out.append(UpdateResult(False, np.nan, str(err), 0.0))
                continue
            self.x_prior, self.P_prior = x.copy(), p.copy()
            x, p = x_new, p_new
            self.revision += 1
            if not d2 <= gate_chi2:
                self._record(False)
                out.append(UpdateResult(False, d2, f"outlier: d2={d2:.1f} > {gate_chi2}", lag))
                continue
            self.x_post, self.P_post = x.copy(), p.copy()
            self._record(True)
            changed = True
            out.append(UpdateResult(True, d2, "", lag))
        if changed:
            # Plain ints and kernel arrays: one compiled variant (see core.kernel_args).
            x, p = kernel_array(x), kernel_array(p)
            self.x, self.P = _replay(
                self._hs, self._hv, self._hm, int(k), int(self._hi), x, p, self._consts
            )
        return out

    def fix_row(self, t_z: float) -> int | None:
        """The history row a fix captured at ``t_z`` (s, already checked: finite, not after
        the newest odometry plus ``future_tolerance_s``) is applied at, for the compiled
        per-frame path (:func:`_fixes_at` and the kernels built on it); None if ``t_z`` is
        older than the history (:meth:`update_all` rejects such fixes)."""
        if t_z < self._hs[self._lo - 1, 0]:
            return None
        return _nearest(self._hs, self._lo, self._hi, t_z)

    def commit(
        self,
        t_z: float,
        status: Sequence[int],
        d2s: Sequence[float],
        prior: tuple[NDArray[np.float64], NDArray[np.float64]],
        post: tuple[NDArray[np.float64], NDArray[np.float64]],
        newest: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    ) -> list[UpdateResult]:
        """What :func:`_fixes_at` did to the fixes of a frame captured at ``t_z`` (s), taken
        into the filter as :meth:`update_all` takes its own: the gate decisions recorded, the
        prior and posterior states (``(x, P)`` before the last finite fix, after the last
        accepted one) and the ``newest`` state (None: no fix accepted, the state stays) kept;
        the history was replayed in place by the kernel. ``status`` and ``d2s`` are per fix
        (Python numbers: 0 not finite, 1 outlier, 2 accepted; the Mahalanobis distance squared).
        Returns the results per fix."""
        out = []
        lag = self.t - t_z
        finite = False
        for st, d2 in zip(status, d2s, strict=True):
            if st == 2:  # accepted (the common case first)
                finite = True
                self.revision += 1
                self._record(True)
                out.append(UpdateResult(True, d2, "", lag))
            elif st == 1:
                finite = True
                self.revision += 1
                self._record(False)
                msg = f"outlier: d2={d2:.1f} > {self.params.gate_chi2}"
                out.append(UpdateResult(False, d2, msg, lag))
            else:
                msg = f"vision fix at t={t_z}: NaN or inf in z or R"
                out.append(UpdateResult(False, np.nan, msg, 0.0))
        if finite:
            self.x_prior, self.P_prior = prior
        if newest is not None:
            self.x_post, self.P_post = post
            self.x, self.P = newest
        return out

    def _moved_to_row(
        self, z: NDArray[np.float64], r: NDArray[np.float64], t_z: float, k: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The fix ``z`` (covariance ``r``) captured at ``t_z`` (s), moved along the odometry to
        the time of history row ``k`` (the row nearest ``t_z``).

        Rows are odometry steps, a few sensor frames apart, and a camera frame is captured in
        between: applied to the row as it is, a fix would pull the estimate back (or forward)
        by the motion between the two times, a lag of a few milliseconds times the speed. The
        step that spans both times is taken as uniform over its interval: its share between
        them is added to the fix (or taken back from it), and that share of the step's
        covariance is added to ``r``."""
        t_k = float(self._hs[k, 0])
        if t_k > t_z:  # row k's step ends after the capture: the fix lacks its last part
            j, ahead = k, True
        elif t_k < t_z and k + 1 < self._hi:  # the next step began before the capture
            j, ahead = k + 1, False
        else:
            return z, r
        step_dt = float(self._hs[j, 1])
        if not step_dt > 0.0:
            return z, r
        f = min(abs(t_k - t_z) / step_dt, 1.0)
        v0, v1, v2 = self._hv[j, 0].tolist()
        u0, u1, u2 = f * v0, f * v1, f * v2  # the step's share (float products: NumPy's bits)
        z0, z1, z2 = z.tolist()
        # The step's share starts from the earlier pose: the fix going ahead, the row going back.
        if ahead:
            th_from, th_to = z2, z2 + u2
        else:
            th_from = th_to = z2 - u2
            u0, u1 = -u0, -u1
        c, s = math.cos(th_from), math.sin(th_from)
        moved = np.array([z0 + c * u0 - s * u1, z1 + s * u0 + c * u1, wrap_pi(th_to)])
        g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return moved, r + f * (g @ self._hm[j, 0] @ g.T)

    def _state_at(self, t_z: float) -> tuple[NDArray, NDArray, int]:
        """State nearest ``t_z`` in the history: (x, P, history row)."""
        k = _nearest(self._hs, self._lo, self._hi, float(t_z))
        return self._hv[k, 1].copy(), self._hm[k, 1].copy(), k

    def inflate(self, factor: float) -> None:
        """Scale the covariance, now and in the replay history, by ``factor`` (>= 1), capped at
        ``p_max``: for when fixes keep failing the gate because the odometry was worse than its
        covariance said (wheel slip), before the robot is declared lost."""
        if not factor >= 1.0:
            raise ValueError(f"covariance inflation factor must be >= 1, got {factor}")
        p = np.array(self.P, dtype=float)  # a fresh, writable C array: one kernel variant
        _inflate(self._hm, self._lo - 1, self._hi, p, float(factor), self._p_max)
        self.P = p
        self.revision += 1

    def state_at(self, t_z: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Estimate (3,) and covariance (3, 3) as they were at time ``t_z`` (nearest in history)."""
        x, p, _ = self._state_at(t_z)
        return x, p

    def motion_between(self, t_a: float, t_b: float) -> NDArray[np.float64]:
        """Odometry motion (3,) from ``t_a`` to ``t_b`` (s), in the robot frame at ``t_a``:
        the composition of the remembered increments stamped in ``(t_a, t_b]``."""
        return _motion(self._hs, self._hv, self._lo, self._hi, float(t_a), float(t_b))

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
        n = len(self._recent)  # the acceptance, inline: this is read for every estimate
        acceptance = self._n_recent_accepted / n if n else 1.0
        var_xy = float(self.P[0, 0] + self.P[1, 1])
        return acceptance / (1.0 + var_xy / self.params.confidence_ref_m**2)
