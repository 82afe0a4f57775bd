"""Filters on detections that need the robot's pose (from self-localization, not from truth).

With the pose known, anything that would lie outside the field is not a ball or a robot: an
orange T-shirt in the crowd, a spare ball beside the field, a spectator, a white shirt read as a
line (the paper's failure case; REFERENCES.md notes white things outside the field too).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from omnisoccer.core.field import FieldGeometry
from omnisoccer.vision.detections import Detections


class PoseError(ValueError):
    """A pose that is not a finite (3,) ``[x, y, theta]`` (m, rad, FCS)."""


def _to_fcs(points_rcs: np.ndarray, pose: np.ndarray) -> np.ndarray:
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    p = np.asarray(points_rcs, dtype=float).reshape(-1, 2)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)


def reject_outside_field(
    detections: Detections, pose: ArrayLike, geometry: FieldGeometry, margin: float = 0.25
) -> Detections:
    """Drop balls, obstacles and line points that would lie outside the field.

    Args:
        detections: what the camera saw (RCS).
        pose: (3,) the robot's pose ``[x, y, theta]`` (m, rad, FCS) as the robot believes it.
        geometry: the field.
        margin: how far beyond the outer lines (m) a detection may still lie (pose error, and
            balls rolling just out).

    Returns:
        The same detections without those outside the field grown by ``margin``; goals stay.
    """
    p = np.asarray(pose, dtype=float)
    if p.shape != (3,) or not math.isfinite(p.sum()):
        raise PoseError(
            f"reject_outside_field: pose must be a finite (3,) [x, y, theta], got {p!r}"
        )
    if not np.isfinite(margin) or margin < 0:
        raise PoseError(f"reject_outside_field: margin = {margin!r} must be >= 0 (m)")

    # Balls, obstacles and line points in one array, one transform and one test.
    objs = detections.balls + detections.obstacles
    polar = [(o.distance * math.cos(o.bearing), o.distance * math.sin(o.bearing)) for o in objs]
    lines = np.reshape(detections.line_points_rcs, (-1, 2))
    points = np.concatenate([np.reshape(polar, (-1, 2)), lines])
    ok = geometry.in_field(_to_fcs(points, p), margin)
    n_balls, n_objs = len(detections.balls), len(objs)
    keep = ok[:n_objs].tolist()
    return Detections(
        t=detections.t,
        balls=tuple(o for o, k in zip(detections.balls, keep[:n_balls], strict=True) if k),
        goals=detections.goals,
        obstacles=tuple(o for o, k in zip(detections.obstacles, keep[n_balls:], strict=True) if k),
        line_points_rcs=lines[ok[n_objs:]],
    )
