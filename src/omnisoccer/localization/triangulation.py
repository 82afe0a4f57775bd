"""Goal triangulation (paper section 6.2): the robot's pose from the bearings of four goal posts.

Posts A (right) and B (left) of a goal, ``w`` apart, seen under the angle
``alpha = wrap(beta_left - beta_right)`` in (0, pi), put the robot on the arc of the circle
through A and B on which the chord subtends ``alpha`` (inscribed-angle theorem)::

    radius  R = w / (2 sin alpha)
    centre  C = M + n w / (2 tan alpha)

with M the midpoint of AB and n the unit normal of A->B pointing into the field (to its left).
Two goals give two circles; both pass through the robot, so it is one of their (at most) two
intersections. For the MSL layout both centres lie on the field's long axis and the two
intersections are mirror images ``(x, +y)`` and ``(x, -y)``: they see the same post angles but
the posts in a different left-right order across the goals, which the absolute bearings
reveal. For each candidate the heading is the circular mean of
``atan2(post - p) - beta_measured`` over the four posts, and the candidate with the smaller
bearing residual wins; when the two are equally good (robot near the line through both goals'
centres, where the circles become tangent and the problem ill-conditioned) the prior pose
decides.

Both candidates are then refined by Gauss-Newton on the four bearing residuals (the
closed form uses only the two subtended angles; the refinement uses all four bearings, which is
the maximum-likelihood pose for Gaussian bearing noise). The covariance of the fix is
``sigma_b^2 (J^T J)^-1`` with ``J`` (4, 3) the Jacobian of the predicted bearings
``atan2(post - p) - theta``; it becomes large exactly in the ill-conditioned cases, so the
filter then leans on odometry.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.vision.detections import GoalDetection

# Bearing residual (rad, RMS over the four posts) below which two candidates count as equally good.
_AMBIGUOUS_RMS_RAD = 0.02


@dataclass(frozen=True)
class TriangulationFix:
    """A pose from goal triangulation.

    Attributes:
        pose: (3,) ``[x, y, theta]`` (m, rad, FCS).
        cov: (3, 3) covariance (m^2, rad^2).
        residual_rad: RMS bearing residual of the chosen solution (rad).
        ambiguous: the mirror solution fit as well and the prior chose.
    """

    pose: NDArray[np.float64]
    cov: NDArray[np.float64]
    residual_rad: float
    ambiguous: bool


def _circle(right: NDArray, left: NDArray, alpha: float) -> tuple[NDArray, float]:
    """Centre (2,) and radius (m) of the circle on which chord right->left subtends ``alpha``."""
    chord = left - right
    w = float(np.hypot(*chord))
    normal = np.array([-chord[1], chord[0]]) / w
    centre = (right + left) / 2 + normal * (w / (2.0 * np.tan(alpha)))
    return centre, w / (2.0 * abs(np.sin(alpha)))


def _intersections(c0: NDArray, r0: float, c1: NDArray, r1: float) -> NDArray[np.float64]:
    """(2, 2) the two intersections of two circles; the closest-approach point twice if none."""
    d_vec = c1 - c0
    d = float(np.hypot(*d_vec))
    u = d_vec / d
    a = (r0 * r0 - r1 * r1 + d * d) / (2.0 * d)
    h2 = r0 * r0 - a * a
    h = np.sqrt(h2) if h2 > 0 else 0.0
    base = c0 + a * u
    perp = np.array([-u[1], u[0]])
    return np.array([base + h * perp, base - h * perp])


def _heading_and_residual(p: NDArray, posts: NDArray, bearings: NDArray) -> tuple[float, float]:
    """Heading (rad) best explaining ``bearings`` (4,) of ``posts`` (4, 2) from ``p``, and the
    RMS bearing residual (rad)."""
    d = posts - p
    diff = np.arctan2(d[:, 1], d[:, 0]) - bearings
    theta = float(np.arctan2(np.sin(diff).sum(), np.cos(diff).sum()))
    res = wrap_pi(diff - theta)
    return theta, float(np.sqrt(np.mean(res * res)))


def _candidates(bearings: NDArray, posts: NDArray) -> tuple[NDArray, NDArray]:
    """Both candidate poses (2, 3) and their residuals (2,) for bearings ``[r0, l0, r1, l1]``."""
    circles = []
    for g in range(2):
        right, left = posts[2 * g], posts[2 * g + 1]
        alpha = float(wrap_pi(bearings[2 * g + 1] - bearings[2 * g]))
        alpha = float(np.clip(alpha, 1e-4, np.pi - 1e-4))
        circles.append(_circle(right, left, alpha))
    pts = _intersections(circles[0][0], circles[0][1], circles[1][0], circles[1][1])
    poses, res = np.zeros((2, 3)), np.zeros(2)
    for k in range(2):
        theta, res[k] = _heading_and_residual(pts[k], posts, bearings)
        poses[k] = (pts[k, 0], pts[k, 1], theta)
    return poses, res


def _pick(poses: NDArray, res: NDArray, prior: NDArray | None) -> tuple[int, bool]:
    apart = np.hypot(*(poses[0, :2] - poses[1, :2])) > 0.1
    ambiguous = bool(apart and abs(res[0] - res[1]) < _AMBIGUOUS_RMS_RAD)
    if ambiguous and prior is not None:
        dist = np.hypot(poses[:, 0] - prior[0], poses[:, 1] - prior[1])
        dist = dist + 0.5 * np.abs(wrap_pi(poses[:, 2] - prior[2]))
        return int(np.argmin(dist)), True
    return int(np.argmin(res)), bool(ambiguous)


def _bearing_jacobian(pose: NDArray, posts: NDArray) -> tuple[NDArray, NDArray]:
    """Predicted bearings (4,) from ``pose`` and their Jacobian (4, 3) w.r.t. (x, y, theta)."""
    d = posts - pose[:2]
    r2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-6)
    pred = np.arctan2(d[:, 1], d[:, 0]) - pose[2]
    jac = np.column_stack([d[:, 1] / r2, -d[:, 0] / r2, -np.ones(len(d))])
    return pred, jac


@numba.njit(cache=True)
def _refine(pose, bearings, posts, iters=4):  # pragma: no cover - compiled
    """Gauss-Newton on the four bearing residuals; returns the pose and the RMS residual (rad).

    Compiled: it runs twice per camera frame (once per candidate).
    """
    p = pose.copy()
    n = posts.shape[0]
    jac = np.empty((n, 3))
    res = np.empty(n)
    for it in range(iters + 1):
        for i in range(n):
            dx, dy = posts[i, 0] - p[0], posts[i, 1] - p[1]
            r2 = max(dx * dx + dy * dy, 1e-6)
            e = bearings[i] - (np.arctan2(dy, dx) - p[2])
            res[i] = np.pi - np.mod(np.pi - e, 2.0 * np.pi)
            jac[i, 0], jac[i, 1], jac[i, 2] = dy / r2, -dx / r2, -1.0
        if it == iters:
            break
        jtj = jac.T @ jac + np.eye(3) * 1e-9
        step = np.linalg.solve(jtj, jac.T @ res)
        if not np.all(np.isfinite(step)) or np.hypot(step[0], step[1]) > 3.0:
            break
        p += step
        p[2] = np.pi - np.mod(np.pi - p[2], 2.0 * np.pi)
    return p, np.sqrt(np.mean(res * res))


def goal_posts_seen(field: FieldGeometry) -> NDArray[np.float64]:
    """(4, 2) posts in the order of :func:`triangulate` bearings: right/left of goal 0, of goal 1.

    "Right" and "left" are as a robot on the field sees them (the right post is
    :meth:`FieldGeometry.goal_posts`' first).
    """
    return np.concatenate([field.goal_posts(0), field.goal_posts(1)])


def triangulate(
    bearings: ArrayLike,
    field: FieldGeometry,
    prior: ArrayLike | None = None,
    sigma_bearing: float = 0.01,
) -> TriangulationFix:
    """Pose from the robot-frame bearings (rad) of both goals' posts.

    Args:
        bearings: (4,) ``[right0, left0, right1, left1]``: right and left post of goal 0 (the -x
            goal), then of goal 1 (rad, RCS).
        field: the field (goal posts).
        prior: (3,) a pose to break the mirror ambiguity (odometry or the previous pose).
        sigma_bearing: bearing noise, 1 sigma (rad), for the covariance.

    Returns:
        The fix with its covariance.
    """
    b = np.asarray(bearings, dtype=float)
    posts = goal_posts_seen(field)
    pr = None if prior is None else np.asarray(prior, dtype=float)
    cands, _ = _candidates(b, posts)
    refined = [_refine(c, b, posts) for c in cands]
    refined = [(r[0], float(r[1])) for r in refined]
    poses = np.array([r[0] for r in refined])
    res = np.array([r[1] for r in refined])
    k, ambiguous = _pick(poses, res, pr)
    pose = poses[k]
    # Gauss-Newton covariance: sigma_b^2 (J^T J)^-1, large where the geometry is ill-conditioned.
    _, jac = _bearing_jacobian(pose, posts)
    jtj = jac.T @ jac + np.diag([1e-8, 1e-8, 1e-8])
    cov = sigma_bearing**2 * np.linalg.inv(jtj) + np.diag([1e-6, 1e-6, 1e-7])
    return TriangulationFix(pose, 0.5 * (cov + cov.T), float(res[k]), ambiguous)


def bearings_from_goals(goals: Sequence[GoalDetection], field: FieldGeometry) -> NDArray | None:
    """The four post bearings ``[r0, l0, r1, l1]`` from goal detections, or None.

    A goal is recognised by its colour (``field.goal_colour``); None unless both goals are seen
    and their colours differ (white MSL goals cannot be told apart: use the lines).
    """
    c0, c1 = field.goal_colour(0), field.goal_colour(1)
    if c0 == c1:
        return None
    found: dict[int, GoalDetection] = {}
    for g in goals:
        idx = 0 if g.colour == c0 else 1 if g.colour == c1 else None
        if idx is not None and (idx not in found or g.confidence > found[idx].confidence):
            found[idx] = g
    if len(found) < 2:
        return None
    b = [
        found[0].right_bearing,
        found[0].left_bearing,
        found[1].right_bearing,
        found[1].left_bearing,
    ]
    return np.asarray(b, dtype=float)


def triangulate_goals(
    goals: Sequence[GoalDetection],
    field: FieldGeometry,
    prior: ArrayLike | None = None,
    sigma_bearing: float = 0.01,
) -> TriangulationFix | None:
    """:func:`triangulate` from goal detections; None if the two goals are not both seen.

    Non-finite bearings give None too (a malformed detection is not fused).
    """
    b = bearings_from_goals(goals, field)
    if b is None or not np.all(np.isfinite(b)):
        return None
    return triangulate(b, field, prior, sigma_bearing)
