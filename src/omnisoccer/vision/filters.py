"""Filters on detections that need the robot's pose (from self-localization, not from truth).

With the pose known, anything that would lie outside the field is not a ball or a robot: an
orange T-shirt in the crowd, a spare ball beside the field, a spectator, a white shirt read as a
line (the paper's failure case; REFERENCES.md notes white things outside the field too).
"""

from __future__ import annotations

import math
from dataclasses import replace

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

    def inside(objs: tuple) -> tuple:
        if not objs:
            return objs
        # Balls and obstacles are (bearing, distance) in the robot frame: straight to FCS.
        a = p[2] + np.array([o.bearing for o in objs])
        d = np.array([o.distance for o in objs])
        fcs = np.stack([p[0] + d * np.cos(a), p[1] + d * np.sin(a)], axis=1)
        ok = geometry.in_field(fcs, margin).tolist()
        return tuple(o for o, k in zip(objs, ok, strict=True) if k)

    lines = detections.line_points_rcs
    if len(lines):
        lines = lines[geometry.in_field(_to_fcs(lines, p), margin)]
    return replace(
        detections,
        balls=inside(detections.balls),
        obstacles=inside(detections.obstacles),
        line_points_rcs=lines,
    )
