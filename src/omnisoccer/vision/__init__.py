"""Omni-vision: detection types (and, as they land, the mirror model, renderer and pipeline).

Detections
    BallDetection, GoalDetection, ObstacleDetection, Detections
"""

from omnisoccer.vision.detections import (
    BallDetection,
    Detections,
    GoalDetection,
    ObstacleDetection,
)

__all__ = ["BallDetection", "Detections", "GoalDetection", "ObstacleDetection"]
