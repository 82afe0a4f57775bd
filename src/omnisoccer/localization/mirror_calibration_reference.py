"""Readable twins of the compiled kernels of :mod:`omnisoccer.localization.mirror_calibration`:
``_correct``, ``_tilt_info``, the 2 x 2 solves ``_solve2`` / ``_solve2_cols``, the frame's tilt
``_frame_tilt``, the localizer's line fix ``_line_fix`` and the fixed tilt's update
``_learn_solve`` / ``_learn_update``.

``tests/localization/test_mirror_calibration.py`` checks that both agree (the solves and the
update to the bit).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from omnisoccer.localization.line_matching_reference import (
    fit_reference,
    subsample_index_reference,
)

_MIN_ELEVATION = 0.02  # (rad) rays flatter than this are not corrected further


def correct_points_reference(
    points_rcs: NDArray[np.float64], tilt: NDArray[np.float64], height_m: float
) -> NDArray[np.float64]:
    """Line points (k, 2) (m, RCS) read through a mirror tilted by ``tilt`` (2,) (rad) moved
    to where a level mirror would have seen them: ``r = h / tan(atan(h / r') - tau_r)``,
    ``tau_r = tx cos(b) + ty sin(b)``, the bearing ``b`` kept."""
    x, y = points_rcs[:, 0], points_rcs[:, 1]
    r = np.hypot(x, y)
    safe = np.maximum(r, 1e-9)
    c, s = x / safe, y / safe
    alpha = np.arctan2(height_m, r) - (tilt[0] * c + tilt[1] * s)
    r_new = height_m / np.tan(np.maximum(alpha, _MIN_ELEVATION))
    return np.column_stack([r_new * c, r_new * s])


def _lookup(grid, x0, y0, resolution, p):
    """Bilinear distance (k,) and its gradient (k,), (k,) at field points ``p`` (k, 2)."""
    ny, nx = grid.shape
    inv = 1.0 / resolution
    gx, gy = (p[:, 0] - x0) * inv, (p[:, 1] - y0) * inv
    i = np.clip(np.floor(gx).astype(np.int64), 0, nx - 2)
    j = np.clip(np.floor(gy).astype(np.int64), 0, ny - 2)
    fx, fy = np.clip(gx - i, 0.0, 1.0), np.clip(gy - j, 0.0, 1.0)
    d00, d10, d01, d11 = grid[j, i], grid[j, i + 1], grid[j + 1, i], grid[j + 1, i + 1]
    d = (d00 * (1 - fx) + d10 * fx) * (1 - fy) + (d01 * (1 - fx) + d11 * fx) * fy
    ddx = ((d10 - d00) * (1 - fy) + (d11 - d01) * fy) * inv
    ddy = ((d01 - d00) * (1 - fx) + (d11 - d10) * fx) * inv
    return d, ddx, ddy


def tilt_information_reference(
    q: NDArray[np.float64],
    w: NDArray[np.float64],
    pose: NDArray[np.float64],
    grid: NDArray[np.float64],
    x0: float,
    y0: float,
    resolution: float,
    height_m: float,
    point_sigma_m: float,
    max_residual_m: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """The weighted least-squares normal equations of the points' line distances in the pose
    ``(dx, dy, dphi)`` and the tilt ``(dtx, dty)``, over the points (k, 2) within
    ``max_residual_m`` of a line, reduced to the tilt by the Schur complement.

    Returns ``(A (2, 2), b (2,), points used)``."""
    cs, sn = np.cos(pose[2]), np.sin(pose[2])
    p = np.column_stack(
        [pose[0] + cs * q[:, 0] - sn * q[:, 1], pose[1] + sn * q[:, 0] + cs * q[:, 1]]
    )
    d, gx, gy = _lookup(grid, x0, y0, resolution, p)
    use = d < max_residual_m
    n = int(use.sum())
    if n == 0:
        return np.zeros((2, 2)), np.zeros(2), 0
    q, w, d, gx, gy = q[use], w[use], d[use], gx[use], gy[use]
    r = np.maximum(np.hypot(q[:, 0], q[:, 1]), 1e-9)
    cb, sb = q[:, 0] / r, q[:, 1] / r
    h = height_m
    # d(distance)/d(ray elevation) along the point's ray, in the field frame.
    g_ray = (gx * (cs * cb - sn * sb) + gy * (sn * cb + cs * sb)) * (h * h + r * r) / h
    jac = np.column_stack(
        [
            gx,
            gy,
            gx * (-sn * q[:, 0] - cs * q[:, 1]) + gy * (cs * q[:, 0] - sn * q[:, 1]),
            g_ray * cb,
            g_ray * sb,
        ]
    )
    wj = jac * (w / point_sigma_m**2)[:, None]
    a = wj.T @ jac
    b = -(wj.T @ d)
    k = np.linalg.solve(a[:3, :3] + np.eye(3) * 1e-9, a[:3, 3:]).T  # (2, 3): A_tp A_pp^-1
    return a[3:, 3:] - k @ a[:3, 3:], b[3:] - k @ b[:3], n


def solve2_reference(m: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``m^-1 b`` for ``m`` (2, 2) and ``b`` (2,) or (2, 2): LAPACK's ``dgesv``, LU with
    partial pivoting (the compiled twin repeats its operations, so it gives the same bits)."""
    return np.linalg.solve(m, b)


def frame_tilt_reference(
    q: NDArray[np.float64],
    w: NDArray[np.float64],
    pose: NDArray[np.float64],
    grid: NDArray[np.float64],
    x0: float,
    y0: float,
    resolution: float,
    height_m: float,
    point_sigma_m: float,
    max_residual_m: float,
    max_points: int,
    min_points: int,
    frame_tilt_std_rad: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
    """One frame's tilt information ``(A, b)`` over at most ``max_points`` of the points
    (k, 2) (evenly subsampled; :func:`tilt_information_reference`) at the line fix's ``pose``,
    and its tilt increment about the fixed tilt: the least-squares increment with a prior of
    ``frame_tilt_std_rad`` (rad, each component) at zero, ``(A + I / s^2)^-1 b`` (zero when
    the std is 0). Returns ``(A, b, increment)``, None with fewer than ``min_points`` used."""
    if len(q) > max_points:
        idx = subsample_index_reference(len(q), max_points)
        q, w = q[idx], w[idx]
    a, b, n = tilt_information_reference(
        q, w, pose, grid, x0, y0, resolution, height_m, point_sigma_m, max_residual_m
    )
    if n < min_points:
        return None
    if frame_tilt_std_rad > 0:
        delta = np.linalg.solve(a + np.eye(2) / frame_tilt_std_rad**2, b)
    else:
        delta = np.zeros(2)
    return a, b, delta


def line_fix_reference(
    pts: NDArray[np.float64],
    w: NDArray[np.float64],
    pose0: NDArray[np.float64],
    min_inliers: float,
    grid: NDArray[np.float64],
    x0: float,
    y0: float,
    resolution: float,
    tilt: dict[str, Any],
    fit: dict[str, Any],
) -> tuple[tuple, tuple | None]:
    """The localizer's line fix of one frame with the calibration on: the points (k, 2)
    fitted from ``pose0`` (:func:`fit_reference` with the settings ``fit``: ``max_points``,
    ``c``, ``steps0``, ``max_steps``, ``iters``, ``h``, ``k``, ``scale``, ``sys_var``); with an
    inlier share of at least ``min_inliers``, the frame's tilt at that pose
    (:func:`frame_tilt_reference` with the settings ``tilt``), the points corrected by it
    (:func:`correct_points_reference`) and fitted again from the first fit's pose, the refit
    taken if its mean kernel error is at most the first fit's.

    Returns ``(fit, info)``: ``fit`` as :func:`fit_reference` returns it, ``info`` ``(A, b)``
    or None (no tilt estimate)."""
    inv_res = 1.0 / resolution
    first = fit_reference(grid, x0, y0, inv_res, pts, w, pose0=pose0, **fit)
    if not first[3] >= min_inliers:
        return first, None
    got = frame_tilt_reference(pts, w, first[0], grid, x0, y0, resolution, **tilt)
    if got is None:
        return first, None
    a, b, delta = got
    if not (delta[0] or delta[1]):
        return first, (a, b)
    q = correct_points_reference(pts, delta, tilt["height_m"])
    refit = fit_reference(grid, x0, y0, inv_res, q, w, pose0=first[0], **fit)
    return (refit if refit[2] <= first[2] else first), (a, b)


def learn_reference(
    info: NDArray[np.float64],
    vec: NDArray[np.float64],
    tilt: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    frame_cov: NDArray[np.float64],
    prior: NDArray[np.float64],
    forgetting: float,
    cap_rad: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One trusted frame's ``(A, b)`` into the recursive least squares of the fixed tilt:
    the frame's measurement ``A^-1 b`` with covariance ``A^-1 + S`` (``S`` (2, 2) the frame
    tilt's spread) is the information ``(A^-1 + S)^-1 = (I + A S)^-1 A`` and vector
    ``(I + A S)^-1 (b + A tilt)`` about the increment (no inverse of ``A``, singular on
    parallel lines), both accumulated with the forgetting factor; the estimate is
    ``(info + prior)^-1 vec``, clipped to the norm ``cap_rad``.

    Returns the new ``(info (2, 2), vec (2,), tilt (2,))``."""
    m = np.eye(2) + a @ frame_cov
    info_m, vec_m = np.linalg.solve(m, a), np.linalg.solve(m, b)
    info = forgetting * info + info_m
    vec = forgetting * vec + info_m @ tilt + vec_m
    est = np.linalg.solve(info + prior, vec)
    norm = float(np.hypot(est[0], est[1]))
    if norm > cap_rad:
        est = est * (cap_rad / norm)
    return info, vec, est
