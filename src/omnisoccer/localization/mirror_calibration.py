"""Self-calibration of the omni camera's mirror tilt from the line matcher's residuals.

A mirror mounted a few tenths of a degree off its calibration reads every floor point through a
view ray tilted by ``tau_r = tx cos(b) + ty sin(b)`` (rad) towards its bearing ``b``: a point
at true ground distance ``r`` with the camera ``h`` above the floor is seen at elevation
``atan(h / r) + tau_r``, i.e. at ``r' = h / tan(atan(h / r) + tau_r)``. The error grows with
``(h^2 + r^2) / h`` (about 9 cm at 4 m for 0.2 deg), is fixed in the robot frame and so turns
with the robot in the field: a pose bias no fusion of fixes removes, since every fix carries it.
The camera also pitches while the robot accelerates, a tilt that changes from frame to frame.

For the points of one frame, each point's distance to the nearest line ``d_i`` is linearised
in the fix's pose ``(dx, dy, dphi)`` and in a tilt increment ``(dtx, dty)``::

    d_i + [g_i,  g_i . R'(phi) q_i,  s_i cos b_i,  s_i sin b_i] delta
    s_i = (g_i . R(phi) u_i) (h^2 + r_i^2) / h

(``g_i`` the distance map's gradient, ``u_i`` the point's unit bearing). The frame's normal
equations are reduced to the tilt by the Schur complement: the pose is free, and only the
pattern of residuals over distance and bearing, which no pose explains, tells the tilt
(:func:`tilt_information`). Two uses:

- *the frame's own tilt* (:meth:`MirrorCalibration.frame_tilt`): the increment with a prior of
  ``frame_tilt_std_deg`` around the fixed estimate, by which the localizer corrects the
  frame's points and fits them again (the tilt under acceleration, which odometry does not
  tell well enough);
- *the fixed tilt* (:meth:`MirrorCalibration.learn`), from frames the localizer trusts
  (tracking, the line fix accepted, confident): recursive least squares with a forgetting
  factor around a prior at zero, each frame's measurement with the frame tilt's spread added
  to its own noise, bounded by ``max_tilt_deg``.

Points are corrected by inverting the ray model: ``r = h / tan(atan(h / r') - tau_r)``.
At most ``max_points`` points per frame.

The localizer's whole line fix of a frame (the fit, the frame's tilt, the correction, the
refit, and the covariance of the kept one only) is one compiled call,
:meth:`MirrorCalibration.line_fix`. The 2 x 2 solves repeat the operations of LAPACK's
``dgesv`` (LU with partial pivoting), so they give ``np.linalg.solve``'s bits.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.mirror_calibration_reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.localization.line_matching import (
    _HESSIAN_STEPS,
    DistanceMap,
    LineMatch,
    LineMatchParams,
    _fit_finish,
    _fit_points,
    _kernel_constants,
    _lookup,
    _rprop,
    subsample,
)

_MIN_ELEVATION = 0.02  # (rad) rays flatter than this are not corrected further


@dataclass(frozen=True)
class MirrorCalibrationParams:
    """Settings of the mirror-tilt self-calibration.

    Attributes:
        enabled: estimate the tilt and correct the line points with it (off: points as read).
        camera_height_m: the camera's nominal height above the floor (m), for the ray model.
        forgetting: RLS forgetting factor per used frame (0.998: about 500 frames, 17 s at
            30 Hz, of memory).
        point_sigma_m: a weight-1 point's residual noise (m, 1 sigma), the scale of a frame's
            information against the prior.
        prior_std_deg: the prior on each fixed tilt component (deg, 1 sigma, at zero).
            max_tilt_deg: the fixed tilt is clipped to this magnitude (deg).
        frame_tilt_std_deg: a frame's tilt about the fixed one (deg, 1 sigma, each component;
            the camera pitching under acceleration); 0: no per-frame tilt.
        max_residual_m: points farther than this from every line are left out (m).
        min_points: frames with fewer usable points are not used.
        min_confidence: frames are used only while the filter's confidence is at least this.
        max_points: at most this many points per frame (evenly subsampled).
    """

    enabled: bool = False
    camera_height_m: float = 0.7
    forgetting: float = 0.998
    point_sigma_m: float = 0.05
    prior_std_deg: float = 0.5
    max_tilt_deg: float = 1.5
    frame_tilt_std_deg: float = 0.7
    max_residual_m: float = 0.15
    min_points: int = 30
    min_confidence: float = 0.5
    max_points: int = 100


def correct_points(
    points_rcs: NDArray[np.float64], tilt: NDArray[np.float64], height_m: float
) -> NDArray[np.float64]:
    """Line points (k, 2) (m, RCS) read through a mirror tilted by ``tilt`` (2,) (rad, robot
    frame) moved to where a level mirror would have seen them (same bearing, ground distance
    ``h / tan(atan(h / r') - tau_r)``); ``points_rcs`` itself for a level mirror."""
    if not len(points_rcs) or not (tilt[0] or tilt[1]):
        return points_rcs
    return _correct(
        kernel_array(points_rcs), float(tilt[0]), float(tilt[1]), float(height_m), _MIN_ELEVATION
    )


def tilt_information(
    points_rcs: NDArray[np.float64],
    weights: NDArray[np.float64],
    pose: NDArray[np.float64],
    dmap: DistanceMap,
    params: MirrorCalibrationParams,
) -> tuple[NDArray[np.float64], NDArray[np.float64], int] | None:
    """One frame's information about a tilt increment ``(dtx, dty)``, the pose marginalised.

    Args:
        points_rcs: (k, 2) line points (m, RCS), already corrected by the current estimate.
        weights: (k,) their matching weights.
        pose: (3,) the line fix's pose for these points (m, rad, FCS).
        dmap: the field's distance map.
        params: settings.

    Returns:
        ``(A, b, n)``: the (2, 2) information matrix and (2,) vector of the increment
        (``A delta = b`` is the frame's least-squares increment, rad) and the points used
        (at most ``max_points``, evenly subsampled, within ``max_residual_m`` of a line);
        None with fewer than ``min_points`` of them.
    """
    q = subsample(kernel_array(points_rcs), params.max_points)
    w = subsample(kernel_array(weights)[:, None], params.max_points)[:, 0]
    a, b, n = _tilt_info(
        dmap.grid,
        dmap.x0,
        dmap.y0,
        1.0 / dmap.resolution,
        kernel_array(q),
        kernel_array(w),
        kernel_array(pose),
        params.camera_height_m,
        1.0 / params.point_sigma_m**2,
        params.max_residual_m,
    )
    if n < params.min_points:
        return None
    return a, b, int(n)


# ------------------------------------------------------------------ compiled kernels
@numba.njit(cache=True)
def _correct(q, tx, ty, h, min_elev):  # pragma: no cover - compiled
    """:func:`correct_points` for a tilted mirror (readable twin:
    ``mirror_calibration_reference.correct_points_reference``)."""
    out = np.empty_like(q)
    for k in range(q.shape[0]):
        r = np.hypot(q[k, 0], q[k, 1])
        safe = max(r, 1e-9)
        c, s = q[k, 0] / safe, q[k, 1] / safe
        alpha = np.arctan2(h, r) - (tx * c + ty * s)
        r_new = h / np.tan(max(alpha, min_elev))
        out[k, 0], out[k, 1] = r_new * c, r_new * s
    return out


@numba.njit(cache=True)
def _tilt_info(grid, x0, y0, inv_res, q, w, pose, h, inv_s2, max_res):  # pragma: no cover
    """The normal equations of (pose, tilt) over the points within ``max_res`` of a line,
    reduced to the tilt (readable twin: ``mirror_calibration_reference
    .tilt_information_reference``). Returns (A (2, 2), b (2,), points used)."""
    cs, sn = np.cos(pose[2]), np.sin(pose[2])
    a = np.zeros((5, 5))
    b = np.zeros(5)
    j = np.empty(5)
    n = 0
    for k in range(q.shape[0]):
        qx, qy = q[k, 0], q[k, 1]
        wx = pose[0] + cs * qx - sn * qy
        wy = pose[1] + sn * qx + cs * qy
        d, gx, gy = _lookup(grid, x0, y0, inv_res, wx, wy)
        if not d < max_res:
            continue
        n += 1
        r = max(np.hypot(qx, qy), 1e-9)
        cb, sb = qx / r, qy / r
        g_ray = (gx * (cs * cb - sn * sb) + gy * (sn * cb + cs * sb)) * (h * h + r * r) / h
        j[0], j[1] = gx, gy
        j[2] = gx * (-sn * qx - cs * qy) + gy * (cs * qx - sn * qy)
        j[3], j[4] = g_ray * cb, g_ray * sb
        wk = w[k] * inv_s2
        for u in range(5):
            b[u] -= wk * j[u] * d
            for v in range(5):
                a[u, v] += wk * j[u] * j[v]
    # Schur complement: A_tt - A_tp A_pp^-1 A_pt, b_t - A_tp A_pp^-1 b_p (3 x 3 by cofactors).
    m = a[:3, :3].copy()
    for u in range(3):
        m[u, u] += 1e-9
    inv = np.empty((3, 3))
    inv[0, 0] = m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]
    inv[0, 1] = m[0, 2] * m[2, 1] - m[0, 1] * m[2, 2]
    inv[0, 2] = m[0, 1] * m[1, 2] - m[0, 2] * m[1, 1]
    inv[1, 0] = m[1, 2] * m[2, 0] - m[1, 0] * m[2, 2]
    inv[1, 1] = m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]
    inv[1, 2] = m[0, 2] * m[1, 0] - m[0, 0] * m[1, 2]
    inv[2, 0] = m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]
    inv[2, 1] = m[0, 1] * m[2, 0] - m[0, 0] * m[2, 1]
    inv[2, 2] = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    det = m[0, 0] * inv[0, 0] + m[0, 1] * inv[1, 0] + m[0, 2] * inv[2, 0]
    out_a = np.zeros((2, 2))
    out_b = np.zeros(2)
    if n == 0 or det == 0.0:
        return out_a, out_b, n
    for u in range(3):
        for v in range(3):
            inv[u, v] /= det
    for s in range(2):
        ks = np.zeros(3)  # row s of A_tp A_pp^-1
        for v in range(3):
            for u in range(3):
                ks[v] += a[3 + s, u] * inv[u, v]
        out_b[s] = b[3 + s]
        for v in range(3):
            out_b[s] -= ks[v] * b[v]
        for t in range(2):
            out_a[s, t] = a[3 + s, 3 + t]
            for v in range(3):
                out_a[s, t] -= ks[v] * a[v, 3 + t]
    return out_a, out_b, n


@numba.njit(cache=True)
def _lu2(m00, m01, m10, m11):  # pragma: no cover - compiled
    """LU of a 2 x 2 matrix with partial pivoting, in LAPACK's ``dgetrf`` order (the pivot's
    reciprocal times the entry below it). Returns (rows swapped, u00, u01, l10, u11)."""
    swap = abs(m10) > abs(m00)
    if swap:
        m00, m01, m10, m11 = m10, m11, m00, m01
    l10 = m10 * (1.0 / m00)
    return swap, m00, m01, l10, m11 - l10 * m01


@numba.njit(cache=True)
def _solve2(m, b, out):  # pragma: no cover - compiled
    """``out`` (2,) = ``m^-1 b`` for ``m`` (2, 2), ``b`` (2,): ``np.linalg.solve``'s LAPACK
    ``dgesv`` operations for one right-hand side (substitution by division), so the same bits
    (readable twin: ``mirror_calibration_reference.solve2_reference``)."""
    swap, u00, u01, l10, u11 = _lu2(m[0, 0], m[0, 1], m[1, 0], m[1, 1])
    b0, b1 = (b[1], b[0]) if swap else (b[0], b[1])
    x1 = (b1 - l10 * b0) / u11
    out[0] = (b0 - u01 * x1) / u00
    out[1] = x1


@numba.njit(cache=True)
def _solve2_cols(m, b, out):  # pragma: no cover - compiled
    """``out`` (2, 2) = ``m^-1 b`` for ``m``, ``b`` (2, 2): ``dgesv`` for two right-hand sides
    (substitution by the pivots' reciprocals), so the same bits as ``np.linalg.solve``."""
    swap, u00, u01, l10, u11 = _lu2(m[0, 0], m[0, 1], m[1, 0], m[1, 1])
    r00, r11 = 1.0 / u00, 1.0 / u11
    for c in range(2):
        b0, b1 = (b[1, c], b[0, c]) if swap else (b[0, c], b[1, c])
        x1 = (b1 - l10 * b0) * r11
        out[0, c] = (b0 - u01 * x1) * r00
        out[1, c] = x1


@numba.njit(cache=True)
def _frame_tilt(
    grid, x0, y0, inv_res, pts, w_all, pose, h, inv_s2, max_res, max_points, min_points, f_inv
):  # pragma: no cover
    """:meth:`MirrorCalibration.frame_tilt` after its checks: the frame's tilt information
    over at most ``max_points`` of the points (:func:`_tilt_info`) and the increment
    ``(A + f_inv)^-1 b`` (``f_inv`` (2, 2) the frame tilt's information; zeros: no increment).

    Returns (enough points, A (2, 2), b (2,), increment (2,) rad)."""
    q, w = _fit_points(pts, w_all, max_points)
    a, b, n = _tilt_info(grid, x0, y0, inv_res, q, w, pose, h, inv_s2, max_res)
    delta = np.zeros(2)
    if n < min_points:
        return False, a, b, delta
    if f_inv[0, 0] != 0.0 or f_inv[1, 1] != 0.0:
        m = np.empty((2, 2))
        for u in range(2):
            for v in range(2):
                m[u, v] = a[u, v] + f_inv[u, v]
        _solve2(m, b, delta)
    return True, a, b, delta


@numba.njit(cache=True)
def _line_fix(
    grid,
    x0,
    y0,
    inv_res,
    pts,
    w_all,
    pose0,
    min_inliers,
    h,
    inv_s2,
    max_res,
    max_points,
    min_points,
    f_inv,
    min_elev,
    fit_max_points,
    c,
    steps0,
    max_steps,
    iters,
    hess_steps,
    k,
    scale,
    sys_var,
):  # pragma: no cover
    """The localizer's line fix of one frame with the calibration on, as
    :meth:`MirrorCalibration.line_fix` states it: ``line_matching._fit`` from ``pose0``; if its
    inlier share is at least ``min_inliers``, :func:`_frame_tilt` at its pose, the points
    corrected by the increment (:func:`_correct`) and fitted again from that pose, the refit
    kept if its mean kernel error is at most the first fit's. Only the kept fit's covariance
    is made (each fit's as ``_fit`` makes it, at its pose before the heading is wrapped).

    Each fit's RPROP and Hessian take its points as columns once (``line_matching._rprop``,
    ``_hessian``: the gradient's vectorised loops, the same floats).

    Returns (the frame's information made: A (2, 2) and b (2,) hold it; A, b, and the kept
    fit's pose (3,), cov (3, 3), mean kernel error, inlier fraction, points used).
    """
    c2 = c * c
    q, w = _fit_points(pts, w_all, fit_max_points)
    wsum = w.sum()
    raw, e, n_in = _rprop(grid, x0, y0, inv_res, q, w, pose0, c2, steps0, max_steps, iters, c)
    pose = raw.copy()
    pose[2] = np.arctan2(np.sin(pose[2]), np.cos(pose[2]))
    have_info = False
    a, b = np.zeros((2, 2)), np.zeros(2)
    if n_in / q.shape[0] >= min_inliers:
        have_info, a, b, delta = _frame_tilt(
            grid,
            x0,
            y0,
            inv_res,
            pts,
            w_all,
            pose,
            h,
            inv_s2,
            max_res,
            max_points,
            min_points,
            f_inv,
        )
        if have_info and (delta[0] or delta[1]):
            q2, w2 = _fit_points(
                _correct(pts, delta[0], delta[1], h, min_elev), w_all, fit_max_points
            )
            raw2, e2, n_in2 = _rprop(
                grid, x0, y0, inv_res, q2, w2, pose, c2, steps0, max_steps, iters, c
            )
            if e2 / w2.sum() <= e / wsum:
                p2, cov2, err2, inl2, n2 = _fit_finish(
                    grid,
                    x0,
                    y0,
                    inv_res,
                    q2,
                    w2,
                    raw2,
                    e2,
                    n_in2,
                    c2,
                    hess_steps,
                    k,
                    scale,
                    sys_var,
                )
                return have_info, a, b, p2, cov2, err2, inl2, n2
    p1, cov1, err1, inl1, n1 = _fit_finish(
        grid, x0, y0, inv_res, q, w, raw, e, n_in, c2, hess_steps, k, scale, sys_var
    )
    return have_info, a, b, p1, cov1, err1, inl1, n1


@numba.njit(cache=True)
def _learn_solve(a, b, s2):  # pragma: no cover - compiled
    """The first half of :meth:`MirrorCalibration.learn`: with ``M = I + A s2`` (the frame
    tilt's covariance ``s2 I``), ``M^-1 A`` (2, 2) and ``M^-1 b`` (2,)."""
    m = np.empty((2, 2))
    for u in range(2):
        for v in range(2):
            m[u, v] = (1.0 if u == v else 0.0) + a[u, v] * s2
    info_m, vec_m = np.empty((2, 2)), np.empty(2)
    _solve2_cols(m, a, info_m)
    _solve2(m, b, vec_m)
    return info_m, vec_m


@numba.njit(cache=True)
def _learn_update(info, vec, info_m, moved, vec_m, prior, lam, cap):  # pragma: no cover
    """The second half of :meth:`MirrorCalibration.learn`, in place on ``info`` (2, 2) and
    ``vec`` (2,): ``info = lam info + info_m``, ``vec = lam vec + moved + vec_m``; returns the
    estimate ``(info + prior)^-1 vec`` (2,) (rad) clipped to the norm ``cap``."""
    for u in range(2):
        vec[u] = lam * vec[u] + moved[u] + vec_m[u]
        for v in range(2):
            info[u, v] = lam * info[u, v] + info_m[u, v]
    s = np.empty((2, 2))
    for u in range(2):
        for v in range(2):
            s[u, v] = info[u, v] + prior[u, v]
    est = np.empty(2)
    _solve2(s, vec, est)
    norm = np.hypot(est[0], est[1])
    if norm > cap:
        f = cap / norm
        est[0] *= f
        est[1] *= f
    return est


@numba.njit(cache=True)
def _learn(info, vec, tilt, a, b, s2, prior, lam, cap):  # pragma: no cover - compiled
    """:meth:`MirrorCalibration.learn` in one call: :func:`_learn_solve`, the estimate moved
    by ``M^-1 A tilt`` (``np.dot``: NumPy's BLAS product, the same bits as ``@``) and
    :func:`_learn_update` (``info``, ``vec`` in place); returns the new tilt (2,) (rad)
    (readable twin: ``mirror_calibration_reference.learn_reference``)."""
    info_m, vec_m = _learn_solve(a, b, s2)
    moved = np.dot(info_m, tilt)
    return _learn_update(info, vec, info_m, moved, vec_m, prior, lam, cap)


class MirrorCalibration:
    """The running estimate of one robot's mirror tilt (see module docs).

    Attributes:
        tilt: (2,) the fixed tilt (rad, robot frame: x forward, y left).
        frames_used: frames that updated it.
    """

    def __init__(self, params: MirrorCalibrationParams = MirrorCalibrationParams()) -> None:
        self.params = params
        self._prior = np.eye(2) / math.radians(params.prior_std_deg) ** 2
        sf = math.radians(params.frame_tilt_std_deg)
        self._frame_cov = np.eye(2) * sf * sf
        # The frame tilt's information (zeros: no frame tilt), the same bits as inverting the
        # covariance for every frame.
        self._frame_inv = np.linalg.inv(self._frame_cov) if sf > 0 else np.zeros((2, 2))
        self._info = np.zeros((2, 2))
        self._vec = np.zeros(2)
        self.tilt = np.zeros(2)
        self.frames_used = 0
        self._cap = math.radians(params.max_tilt_deg)

    def correct(self, points_rcs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``points_rcs`` (k, 2) corrected by the fixed tilt (themselves if disabled)."""
        if not self.params.enabled:
            return points_rcs
        return correct_points(points_rcs, self.tilt, self.params.camera_height_m)

    def frame_tilt(
        self,
        points_rcs: NDArray[np.float64],
        weights: NDArray[np.float64],
        pose: NDArray[np.float64],
        dmap: DistanceMap,
    ) -> tuple[NDArray[np.float64], tuple[NDArray, NDArray]] | None:
        """One frame's tilt about the fixed one: the points (k, 2) already :meth:`correct`-ed,
        their weights (k,), the line fix's pose (3,).

        Returns:
            ``(delta, info)``: the increment (2,) (rad; zero when ``frame_tilt_std_deg`` is 0)
            and the frame's information for :meth:`learn`; None if disabled or with too few
            usable points.
        """
        p = self.params
        if not p.enabled:
            return None
        ok, a, b, delta = _frame_tilt(
            dmap.grid,
            dmap.x0,
            dmap.y0,
            1.0 / dmap.resolution,
            kernel_array(points_rcs),
            kernel_array(weights),
            kernel_array(pose),
            p.camera_height_m,
            1.0 / p.point_sigma_m**2,
            p.max_residual_m,
            p.max_points,
            p.min_points,
            self._frame_inv,
        )
        if not ok:
            return None
        return delta, (a, b)

    def line_fix(
        self,
        points_rcs: NDArray[np.float64],
        weights: NDArray[np.float64],
        pose0: NDArray[np.float64],
        dmap: DistanceMap,
        lines: LineMatchParams,
        min_inliers: float,
    ) -> tuple[LineMatch, tuple[NDArray, NDArray] | None]:
        """The localizer's line fix of one frame with the frame's own tilt taken out.

        The points (k, 2, k >= 3, already :meth:`correct`-ed; weights (k,), both checked) are
        fitted from ``pose0`` (3,) (``match_checked`` with ``lines``); if the fit's inlier
        share is at least ``min_inliers``, the frame's tilt about the fixed one is estimated at
        its pose (:meth:`frame_tilt`), and the points corrected by it are fitted again from
        there: the refit is the fix if its mean kernel error is at most the first fit's.

        Returns:
            ``(fix, info)``: the fix, and the frame's information for :meth:`learn` (None
            without a tilt estimate: too few usable points, too few inliers, or disabled).
        """
        p = self.params
        n_used = min(len(points_rcs), lines.max_points)
        n_it = lines.iterations if n_used >= lines.few_points else lines.iterations_few
        steps, max_steps, scale, k = _kernel_constants(lines)
        have_info, a, b, pose, cov, err, inl, n = _line_fix(
            dmap.grid,
            dmap.x0,
            dmap.y0,
            1.0 / dmap.resolution,
            kernel_array(points_rcs),
            kernel_array(weights),
            kernel_array(pose0),
            # Enabled or not, one compiled variant; disabled: no tilt (the first fit alone).
            float(min_inliers) if p.enabled else np.inf,
            p.camera_height_m,
            1.0 / p.point_sigma_m**2,
            p.max_residual_m,
            p.max_points,
            p.min_points,
            self._frame_inv,
            _MIN_ELEVATION,
            lines.max_points,
            lines.c,
            steps,
            max_steps,
            n_it,
            _HESSIAN_STEPS,
            k,
            scale,
            lines.systematic_m**2,
        )
        fix = LineMatch(pose, cov, float(err), float(inl), int(n))
        return fix, ((a, b) if have_info else None)

    def learn(self, info: tuple[NDArray, NDArray]) -> None:
        """Update the fixed tilt with one trusted frame's ``info`` from :meth:`frame_tilt`:
        its measurement's covariance is its own (``A^-1``) plus the frame tilt's spread."""
        p = self.params
        a, b = info
        # (A^-1 + S)^-1 and its vector, without inverting A (singular on parallel lines).
        self.tilt = _learn(
            self._info,
            self._vec,
            kernel_array(self.tilt),
            kernel_array(a),
            kernel_array(b),
            self._frame_cov[0, 0],
            self._prior,
            p.forgetting,
            self._cap,
        )
        self.frames_used += 1
