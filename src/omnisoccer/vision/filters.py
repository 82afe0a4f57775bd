"""Filters on detections that need the robot's pose (from self-localization, not from truth).

With the pose known, anything that would lie outside the field is not a ball or a robot: an
orange T-shirt in the crowd, a spare ball beside the field, a spectator, a white shirt read as a
line (the paper's failure case; docs/references.md notes white things outside the field too).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.vision.kernels import points_in_field_rcs

#: How far beyond the outer lines (m) a detection may lie and still be kept, by default.
FIELD_MARGIN_M = 0.25


class PoseError(ValueError):
    """A pose that is not a finite (3,) ``[x, y, theta]`` (m, rad, FCS)."""


def field_box(
    pose: ArrayLike, geometry: FieldGeometry, margin: float = FIELD_MARGIN_M
) -> tuple[float, float, float, float, float, float, float]:
    """The numbers :func:`reject_outside_field` tests a detection with: a point ``d (cos b,
    sin b)`` (m, RCS) stays when ``|d| <= near``, or else when ``|x + c u - s v| <= lx`` and
    ``|y + s u + c v| <= ly`` (``u, v = d cos b, d sin b``).

    Args:
        pose: (3,) the robot's pose ``[x, y, theta]`` (m, rad, FCS) as the robot believes it.
        geometry: the field.
        margin: how far beyond the outer lines (m) a detection may still lie.

    Returns:
        ``(x, y, c, s, lx, ly, near)``: the pose's position (m), ``cos theta``, ``sin theta``,
        the field's half length and half width plus ``margin`` (m), and the distance (m)
        within which a point lies inside whatever its bearing.

    Raises:
        PoseError: ``pose`` not a finite (3,), or ``margin`` negative or not finite.
    """
    p = np.asarray(pose, dtype=float)
    if p.shape != (3,) or not math.isfinite(sum(p.tolist())):
        raise PoseError(
            f"reject_outside_field: pose must be a finite (3,) [x, y, theta], got {p!r}"
        )
    if not math.isfinite(margin) or margin < 0:
        raise PoseError(f"reject_outside_field: margin = {margin!r} must be >= 0 (m)")
    x, y, th = p.tolist()
    lx, ly = geometry.half_length + margin, geometry.half_width + margin
    # An object nearer than this lies inside whatever its bearing (the rotated point is at
    # most its distance from the robot; the factor covers the rounding many times over).
    near = min(lx / (1.0 + 1e-9) - abs(x), ly / (1.0 + 1e-9) - abs(y))
    return x, y, math.cos(th), math.sin(th), lx, ly, near


def reject_outside_field(
    detections: Detections,
    pose: ArrayLike,
    geometry: FieldGeometry,
    margin: float = FIELD_MARGIN_M,
    lines: bool = True,
) -> Detections:
    """Drop balls, obstacles and line points that would lie outside the field.

    Args:
        detections: what the camera saw (RCS).
        pose: (3,) the robot's pose ``[x, y, theta]`` (m, rad, FCS) as the robot believes it.
        geometry: the field.
        margin: how far beyond the outer lines (m) a detection may still lie (pose error, and
            balls rolling just out).
        lines: filter the line points too; False passes them on as they came (for a caller
            that reads only the balls and obstacles: the robot's observation).

    Returns:
        The same detections without those outside the field grown by ``margin``; goals stay
        (``detections`` itself when nothing is dropped and ``lines`` is False).
    """
    x, y, c, s, lx, ly, near = field_box(pose, geometry, margin)

    def inside(objects: tuple[BallDetection | ObstacleDetection, ...]) -> tuple:
        kept = []
        for o in objects:
            if abs(o.distance) <= near:
                kept.append(o)
                continue
            u, v = o.distance * cos(o.bearing), o.distance * sin(o.bearing)
            if abs(x + c * u - s * v) <= lx and abs(y + s * u + c * v) <= ly:
                kept.append(o)
        return objects if type(objects) is tuple and len(kept) == len(objects) else tuple(kept)

    cos, sin = math.cos, math.sin
    balls, obstacles = inside(detections.balls), inside(detections.obstacles)
    if not lines and balls is detections.balls and obstacles is detections.obstacles:
        return detections  # nothing dropped: the same detections
    points = detections.line_points_rcs
    if lines:
        pts = kernel_array(np.asarray(points, dtype=float).reshape(-1, 2))
        points = pts[points_in_field_rcs(pts, x, y, c, s, lx, ly)]
    return Detections(
        t=detections.t,
        balls=balls,
        goals=detections.goals,
        obstacles=obstacles,
        line_points_rcs=points,
    )
