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
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.vision.kernels import points_in_field_rcs


class PoseError(ValueError):
    """A pose that is not a finite (3,) ``[x, y, theta]`` (m, rad, FCS)."""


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
    if p.shape != (3,) or not math.isfinite(sum(p.tolist())):
        raise PoseError(
            f"reject_outside_field: pose must be a finite (3,) [x, y, theta], got {p!r}"
        )
    if not math.isfinite(margin) or margin < 0:
        raise PoseError(f"reject_outside_field: margin = {margin!r} must be >= 0 (m)")

    # Per object a few float operations; the line points in one compiled pass.
    x, y, th = p.tolist()
    c, s = math.cos(th), math.sin(th)
    lx, ly = geometry.half_length + margin, geometry.half_width + margin

    def inside(o: BallDetection | ObstacleDetection) -> bool:
        u, v = o.distance * math.cos(o.bearing), o.distance * math.sin(o.bearing)
        return abs(x + c * u - s * v) <= lx and abs(y + s * u + c * v) <= ly

    lines = kernel_array(np.asarray(detections.line_points_rcs, dtype=float).reshape(-1, 2))
    return Detections(
        t=detections.t,
        balls=tuple(o for o in detections.balls if inside(o)),
        goals=detections.goals,
        obstacles=tuple(o for o in detections.obstacles if inside(o)),
        line_points_rcs=lines[points_in_field_rcs(lines, x, y, c, s, lx, ly)],
    )
