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

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.triangulation_reference``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.hal.detections import GoalDetection
from omnisoccer.localization.validation import all_finite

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


@numba.njit(cache=True)
def _triangulate(b, posts, prior, has_prior):  # pragma: no cover - compiled
    """:func:`triangulate` without the covariance's scaling, in one compiled call (it runs
    for every camera frame that sees both goals): the closed form (two circles and their
    intersections, see module docs), :func:`_refine` of both candidates, the choice between
    them, and ``(J^T J)^-1`` at the winner.

    Returns (pose (3,), (J^T J + 1e-8 I)^-1 (3, 3), RMS residual (rad), ambiguous).
    """
    # Circles on which each goal's chord subtends its measured angle.
    cen = np.empty((2, 2))
    rad = np.empty(2)
    for g in range(2):
        rx, ry = posts[2 * g, 0], posts[2 * g, 1]
        lx, ly = posts[2 * g + 1, 0], posts[2 * g + 1, 1]
        alpha = np.pi - np.mod(np.pi - (b[2 * g + 1] - b[2 * g]), 2.0 * np.pi)
        alpha = min(max(alpha, 1e-4), np.pi - 1e-4)
        chx, chy = lx - rx, ly - ry
        w = np.hypot(chx, chy)
        off = w / (2.0 * np.tan(alpha))
        cen[g, 0] = (rx + lx) / 2 + (-chy / w) * off
        cen[g, 1] = (ry + ly) / 2 + (chx / w) * off
        rad[g] = w / (2.0 * abs(np.sin(alpha)))
    # Their two intersections (the closest-approach point twice if they miss).
    dvx, dvy = cen[1, 0] - cen[0, 0], cen[1, 1] - cen[0, 1]
    d = np.hypot(dvx, dvy)
    ux, uy = dvx / d, dvy / d
    a = (rad[0] * rad[0] - rad[1] * rad[1] + d * d) / (2.0 * d)
    h2 = rad[0] * rad[0] - a * a
    h = np.sqrt(h2) if h2 > 0 else 0.0
    bx, by = cen[0, 0] + a * ux, cen[0, 1] + a * uy
    n = posts.shape[0]
    poses = np.empty((2, 3))
    res = np.empty(2)
    diff = np.empty(n)
    for k in range(2):
        sign = 1.0 if k == 0 else -1.0
        px, py = bx + sign * h * (-uy), by + sign * h * ux
        # Heading: circular mean of atan2(post - p) - bearing.
        ss, cc = 0.0, 0.0
        for i in range(n):
            diff[i] = np.arctan2(posts[i, 1] - py, posts[i, 0] - px) - b[i]
            ss += np.sin(diff[i])
            cc += np.cos(diff[i])
        poses[k, 0], poses[k, 1], poses[k, 2] = px, py, np.arctan2(ss, cc)
        p, r = _refine(poses[k], b, posts)
        poses[k] = p
        res[k] = r
    # The mirror solution: the smaller residual wins, or the prior when both fit alike.
    apart = np.hypot(poses[0, 0] - poses[1, 0], poses[0, 1] - poses[1, 1]) > 0.1
    ambiguous = apart and abs(res[0] - res[1]) < _AMBIGUOUS_RMS_RAD
    if ambiguous and has_prior:
        dist = np.empty(2)
        for k in range(2):
            dh = np.pi - np.mod(np.pi - (poses[k, 2] - prior[2]), 2.0 * np.pi)
            dist[k] = np.hypot(poses[k, 0] - prior[0], poses[k, 1] - prior[1]) + 0.5 * abs(dh)
        best = 0 if dist[0] <= dist[1] else 1
    else:
        best = 0 if res[0] <= res[1] else 1
    pose = poses[best].copy()
    # J^T J of the bearings atan2(post - p) - theta at the winner.
    jac = np.empty((n, 3))
    for i in range(n):
        dx, dy = posts[i, 0] - pose[0], posts[i, 1] - pose[1]
        r2 = max(dx * dx + dy * dy, 1e-6)
        jac[i, 0], jac[i, 1], jac[i, 2] = dy / r2, -dx / r2, -1.0
    jtj = np.zeros((3, 3))
    for a_ in range(3):
        for b_ in range(3):
            acc = 0.0
            for i in range(n):
                acc += jac[i, a_] * jac[i, b_]
            jtj[a_, b_] = acc + (1e-8 if a_ == b_ else 0.0)
    return pose, np.linalg.inv(jtj), res[best], ambiguous


@numba.njit(cache=True)
def _triangulate_fix(b, posts, prior, has_prior, var_b, floor, out):  # pragma: no cover
    """:func:`triangulate` in one compiled call: :func:`_triangulate`, then the covariance
    ``C = var_b (J^T J)^-1 + floor``, symmetrised ``(C + C^T) / 2`` (``var_b`` the bearing
    variance, rad^2; ``floor`` (3, 3)), each entry the same two IEEE operations as NumPy's
    element-wise arrays. Writes the pose into ``out[0]`` and the covariance into ``out[1:]``
    (``out`` (4, 3), the caller's: a compiled call boxes every array it returns) and returns
    (RMS residual (rad), ambiguous)."""
    pose, inv_jtj, res, ambiguous = _triangulate(b, posts, prior, has_prior)
    cov = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            cov[i, j] = var_b * inv_jtj[i, j] + floor[i, j]
    out[0] = pose
    for i in range(3):
        for j in range(3):
            out[1 + i, j] = 0.5 * (cov[i, j] + cov[j, i])
    return res, ambiguous


def _goals_of(field: FieldGeometry) -> tuple[NDArray[np.float64], str, str]:
    """:func:`goal_posts_seen` (read-only) and the two goal colours of ``field``, made once per
    field object (looked up by identity: hashing the field's configuration costs ~6 us)."""
    hit = _GOALS.get(id(field))
    if hit is None or hit[0] is not field:
        if len(_GOALS) > 16:
            _GOALS.clear()
        posts = goal_posts_seen(field)
        posts.setflags(write=False)
        hit = (field, (posts, field.goal_colour(0), field.goal_colour(1)))
        _GOALS[id(field)] = hit
    return hit[1]


_GOALS: dict[int, tuple[FieldGeometry, tuple[NDArray[np.float64], str, str]]] = {}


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
    b = kernel_array(bearings)
    pr = _NO_PRIOR if prior is None else kernel_array(prior)
    # Gauss-Newton covariance: sigma_b^2 (J^T J)^-1, large where the geometry is ill-conditioned.
    out = np.empty((4, 3))  # the pose in row 0, the covariance in rows 1-3
    res, ambiguous = _triangulate_fix(
        b, _goals_of(field)[0], pr, prior is not None, sigma_bearing**2, _COV_FLOOR, out
    )
    return TriangulationFix(out[0], out[1:], float(res), bool(ambiguous))


_NO_PRIOR = np.zeros(3)
_COV_FLOOR = np.diag([1e-6, 1e-6, 1e-7])  # (m^2, m^2, rad^2) added to every fix's covariance


def bearings_from_goals(goals: Sequence[GoalDetection], field: FieldGeometry) -> NDArray | None:
    """The four post bearings ``[r0, l0, r1, l1]`` from goal detections, or None.

    A goal is recognised by its colour (``field.goal_colour``); None unless both goals are seen
    and their colours differ (two goals of one colour, today's white MSL goals, cannot be told
    apart: :func:`goal_hypotheses` tries both assignments). Detections of another colour are
    ignored.
    """
    _, c0, c1 = _goals_of(field)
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
    if b is None or not all_finite(b):
        return None
    return triangulate(b, field, prior, sigma_bearing)


def _same_colour_pair(
    goals: Sequence[GoalDetection], colour: str
) -> tuple[GoalDetection, GoalDetection] | None:
    """The two most confident detections of ``colour`` that are two different goals (their
    centres more than 90 deg apart as the robot sees them: the goals face each other), or
    None."""
    seen = sorted((g for g in goals if g.colour == colour), key=lambda g: -g.confidence)
    for i, a in enumerate(seen):
        ca = a.right_bearing + 0.5 * _wrap_py(a.left_bearing - a.right_bearing)
        for b in seen[i + 1 :]:
            cb = b.right_bearing + 0.5 * _wrap_py(b.left_bearing - b.right_bearing)
            if abs(_wrap_py(ca - cb)) > np.pi / 2:
                return a, b
    return None


def _wrap_py(a: float) -> float:
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def goal_hypotheses(
    goals: Sequence[GoalDetection],
    field: FieldGeometry,
    prior: ArrayLike | None = None,
    sigma_bearing: float = 0.01,
) -> list[TriangulationFix]:
    """Every triangulation the goal detections admit, the one nearest ``prior`` first.

    With goals of two colours: at most one (:func:`triangulate_goals`). With two goals of the
    same colour (white MSL goals) both seen: which is which is unknown, so both assignments
    are triangulated (goal 0 = the first detection, and swapped), giving a pose and its
    180-degree mirror; both come back (``ambiguous`` set on each), ordered by distance to the
    prior (position plus 0.5 m per rad of heading), or by bearing residual without one. A
    tracker takes the first (the goal consistent with its estimate); relocalization keeps both
    hypotheses. Non-finite bearings give none.
    """
    _, c0, c1 = _goals_of(field)
    if c0 != c1:
        fix = triangulate_goals(goals, field, prior, sigma_bearing)
        return [] if fix is None else [fix]
    pair = _same_colour_pair(goals, c0)
    if pair is None:
        return []
    a, b = pair
    out = []
    for g0, g1 in ((a, b), (b, a)):
        bear = np.array([g0.right_bearing, g0.left_bearing, g1.right_bearing, g1.left_bearing])
        if not all_finite(bear):
            return []
        fix = triangulate(bear, field, prior, sigma_bearing)
        out.append(TriangulationFix(fix.pose, fix.cov, fix.residual_rad, True))
    if prior is None:
        out.sort(key=lambda f: f.residual_rad)
    else:
        pr = np.asarray(prior, dtype=float)

        def dist(f: TriangulationFix) -> float:
            return float(np.hypot(*(f.pose[:2] - pr[:2])) + 0.5 * abs(_wrap_py(f.pose[2] - pr[2])))

        out.sort(key=dist)
    return out
