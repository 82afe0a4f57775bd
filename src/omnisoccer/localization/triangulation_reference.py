"""Readable twins of the compiled kernels in :mod:`omnisoccer.localization.triangulation`.

Each function here computes what its kernel computes, with vectors and matrices, so a reader
can check the geometry of the module doc; the kernels stay the ones that run.
``tests/localization/test_triangulation_reference.py`` checks that both agree.

Twins: ``_refine`` :func:`refine_reference`; ``_triangulate`` :func:`triangulate_reference`;
``_triangulate_fix`` :func:`triangulate_fix_reference`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.localization.triangulation import _AMBIGUOUS_RMS_RAD


def _wrap(a):
    """Angles ``a`` (rad) wrapped into (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _bearing_jacobian(pose: NDArray[np.float64], posts: NDArray[np.float64]) -> NDArray:
    """(n, 3) derivatives of the bearings ``atan2(post - p) - theta`` by ``(x, y, theta)``,
    ``(dy / r^2, -dx / r^2, -1)`` with ``r^2`` at least 1e-6 m^2."""
    d = posts - pose[:2]
    r2 = np.maximum((d * d).sum(axis=1), 1e-6)
    return np.column_stack([d[:, 1] / r2, -d[:, 0] / r2, -np.ones(len(posts))])


def refine_reference(
    pose: NDArray[np.float64],
    bearings: NDArray[np.float64],
    posts: NDArray[np.float64],
    iters: int = 4,
) -> tuple[NDArray[np.float64], float]:
    """Gauss-Newton on the bearing residuals ``e = wrap(beta - (atan2(post - p) - theta))``:
    at most ``iters`` steps ``(J'J + 1e-9 I)^-1 J'e`` (stopping before a non-finite step or
    one longer than 3 m), the heading wrapped after each.

    Returns:
        The pose and the RMS residual (rad) there.
    """
    p = pose.copy()
    for it in range(iters + 1):
        d = posts - p[:2]
        res = _wrap(bearings - (np.arctan2(d[:, 1], d[:, 0]) - p[2]))
        jac = _bearing_jacobian(p, posts)
        if it == iters:
            break
        step = np.linalg.solve(jac.T @ jac + np.eye(3) * 1e-9, jac.T @ res)
        if not np.all(np.isfinite(step)) or np.hypot(step[0], step[1]) > 3.0:
            break
        p += step
        p[2] = _wrap(p[2])
    return p, float(np.sqrt(np.mean(res * res)))


def triangulate_reference(
    b: NDArray[np.float64],
    posts: NDArray[np.float64],
    prior: NDArray[np.float64],
    has_prior: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, bool]:
    """The pose from the bearings ``b`` (4,) (rad, RCS) of ``posts`` (4, 2) (right and left
    post of goal 0, then of goal 1; m, FCS).

    1. Per goal, the circle on which its chord ``A B`` (length ``w``) subtends
       ``alpha = clip(wrap(b_left - b_right), 1e-4, pi - 1e-4)``: centre ``M + n w /
       (2 tan alpha)`` (``n`` the left normal of ``A -> B``), radius ``w / (2 |sin alpha|)``.
    2. Their two intersections ``B0 +- h u_perp`` (``u`` from centre 0 to centre 1,
       ``a = (R0^2 - R1^2 + d^2) / 2d`` along it, ``h = sqrt(max(R0^2 - a^2, 0))``); for each
       the heading is the circular mean of ``atan2(post - p) - b``, then
       :func:`refine_reference`.
    3. The smaller RMS residual wins; if the two are more than 0.1 m apart and their residuals
       within ``_AMBIGUOUS_RMS_RAD`` (ambiguous) and there is a prior, the one nearer the
       prior (``|dp| + |dtheta| / 2``) wins.

    Returns:
        (pose (3,), ``(J'J + 1e-8 I)^-1`` (3, 3) at it, its RMS residual (rad), ambiguous).
    """
    centres, radii = [], []
    for g in range(2):
        right, left = posts[2 * g], posts[2 * g + 1]
        alpha = np.clip(_wrap(b[2 * g + 1] - b[2 * g]), 1e-4, np.pi - 1e-4)
        chord = left - right
        w = np.hypot(chord[0], chord[1])
        normal = np.array([-chord[1], chord[0]]) / w
        centres.append((right + left) / 2 + normal * (w / (2.0 * np.tan(alpha))))
        radii.append(w / (2.0 * abs(np.sin(alpha))))
    between = centres[1] - centres[0]
    d = np.hypot(between[0], between[1])
    u = between / d
    a = (radii[0] ** 2 - radii[1] ** 2 + d * d) / (2.0 * d)
    h2 = radii[0] ** 2 - a * a
    h = np.sqrt(h2) if h2 > 0 else 0.0
    base = centres[0] + a * u
    poses, res = [], []
    for sign in (1.0, -1.0):
        p = base + sign * h * np.array([-u[1], u[0]])
        diff = np.arctan2(posts[:, 1] - p[1], posts[:, 0] - p[0]) - b
        guess = np.array([p[0], p[1], np.arctan2(np.sin(diff).sum(), np.cos(diff).sum())])
        refined, r = refine_reference(guess, b, posts)
        poses.append(refined)
        res.append(r)
    apart = np.hypot(*(poses[0][:2] - poses[1][:2])) > 0.1
    ambiguous = bool(apart and abs(res[0] - res[1]) < _AMBIGUOUS_RMS_RAD)
    if ambiguous and has_prior:
        dist = [np.hypot(*(p[:2] - prior[:2])) + 0.5 * abs(_wrap(p[2] - prior[2])) for p in poses]
        best = 0 if dist[0] <= dist[1] else 1
    else:
        best = 0 if res[0] <= res[1] else 1
    jac = _bearing_jacobian(poses[best], posts)
    cov = np.linalg.inv(jac.T @ jac + 1e-8 * np.eye(3))
    return poses[best], cov, res[best], ambiguous


def triangulate_fix_reference(
    b: NDArray[np.float64],
    posts: NDArray[np.float64],
    prior: NDArray[np.float64],
    has_prior: bool,
    var_b: float,
    floor: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, bool]:
    """:func:`triangulate_reference` with the fix's covariance: ``C = var_b (J'J + 1e-8 I)^-1
    + floor`` (``var_b`` the bearing variance, rad^2; ``floor`` (3, 3)), symmetrised
    ``(C + C^T) / 2``.

    Returns:
        (pose (3,), covariance (3, 3), RMS residual (rad), ambiguous).
    """
    pose, inv_jtj, res, ambiguous = triangulate_reference(b, posts, prior, has_prior)
    cov = var_b * inv_jtj + floor
    return pose, 0.5 * (cov + cov.T), res, ambiguous
