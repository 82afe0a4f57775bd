"""Readable twin of the compiled kernel ``_frame_fix`` in
:mod:`omnisoccer.localization.frame_fix`: the localizer's common path for one camera frame,
written as the twins of its steps one after the other.

``tests/localization/test_frame_fix.py`` checks that both agree, and that the kernel gives the
localizer the same floats as the steps' own kernels called one by one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from omnisoccer.localization.line_matching_reference import fit_reference
from omnisoccer.localization.line_noise_reference import line_weights_reference
from omnisoccer.localization.mirror_calibration_reference import (
    correct_points_reference,
    line_fix_reference,
)
from omnisoccer.localization.pose_filter_reference import fixes_at_reference

Array = NDArray[np.float64]


def frame_fix_reference(
    pts: Array,
    tilt: Array,
    calibrating: bool,
    sigma_ref: float,
    min_inliers: float,
    unobservable_std_m: float,
    goal: tuple[Array, Array] | None,
    grid: Array,
    x0: float,
    y0: float,
    resolution: float,
    tilt_settings: dict[str, Any],
    fit: dict[str, Any],
    history: tuple[Array, Array, Array, int],
    t_z: float,
    k: int,
    ekf: dict[str, Any],
) -> dict[str, Any]:
    """One tracking frame's line fix and filter update.

    1. The start is the filter's state at history row ``k`` (the row nearest ``t_z``, s).
    2. With the calibration on (``calibrating``) and a tilt (2,) (rad) not zero, the points
       (k, 2) (m, RCS) are corrected by it (:func:`correct_points_reference`, the height in
       ``tilt_settings``); their weights are ``min(1, sigma_ref / sigma(d))``
       (:func:`line_weights_reference`).
    3. The line fix: :func:`line_fix_reference` (fit, frame tilt, refit) with the calibration
       on, :func:`fit_reference` alone without (``fit``: the fit's settings, its iterations
       already chosen by the number of points).
    4. A fix with at least ``min_inliers`` goes to the filter unless a direction may be left
       unconstrained: its covariance's larger absolute row sum (which bounds both position
       eigenvalues) is not below ``0.999 unobservable_std_m^2``; then the frame is *pending*
       and the filter is not touched.
    5. The goals' fix ``goal`` ``(z, R)`` (if any), then the line fix, through
       :func:`fixes_at_reference` at row ``k`` (``history``: ``(hs, hv, hm, hi)``; ``ekf``:
       ``gate_chi2``, ``q_t``, ``p_max``).

    Returns a dict: ``x_ref``, ``fit`` (pose, cov, error, inlier share, points used), ``info``
    ``(A, b)`` or None, ``lines``, ``pending``, and ``filter``, the tuple of
    :func:`fixes_at_reference` (None if pending or no fix).
    """
    hs, hv, hm, hi = history
    x_ref = hv[k, 1].copy()
    q = pts
    if calibrating and (tilt[0] or tilt[1]):
        q = correct_points_reference(pts, tilt, tilt_settings["height_m"])
    w = line_weights_reference(q, sigma_ref)
    if calibrating:
        lm, info = line_fix_reference(
            q, w, x_ref, min_inliers, grid, x0, y0, resolution, tilt_settings, fit
        )
    else:
        lm, info = fit_reference(grid, x0, y0, 1.0 / resolution, q, w, pose0=x_ref, **fit), None
    lines = lm[3] >= min_inliers
    cov = lm[1]
    bound = max(abs(cov[0, 0]) + abs(cov[1, 0]), abs(cov[1, 0]) + abs(cov[1, 1]))
    pending = bool(lines and not bound < 0.999 * unobservable_std_m**2)
    zs, rs = [], []
    if not pending:
        if goal is not None:
            zs.append(goal[0])
            rs.append(goal[1])
        if lines:
            zs.append(lm[0])
            rs.append(cov)
    out = None
    if zs:
        out = fixes_at_reference(
            hs,
            hv,
            hm,
            hi,
            k,
            t_z,
            np.array(zs),
            np.array(rs),
            ekf["gate_chi2"],
            ekf["q_t"],
            ekf["p_max"],
        )
    return dict(x_ref=x_ref, fit=lm, info=info, lines=lines, pending=pending, filter=out)
