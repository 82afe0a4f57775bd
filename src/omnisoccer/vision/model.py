"""The fast detection model: :class:`Detections` straight from a :class:`Scene`, no rendering.

For batch matches. Same output types as the image pipeline, with its measured behaviour
(:class:`NoiseCalibration`): distance-dependent ball noise, misses, occlusion by nearer robots,
false balls inside and outside the field (so the pose filter matters), post bearing noise,
obstacle noise, and line points sampled on the true lines within the pipeline's range.

Occlusion is decided on angular intervals (:func:`truth_view`): something is hidden when a
nearer robot's angular extent overlaps its own (plus 1 deg). A ball partly hidden is still
reported with the measured probability ``ball_occluded_detect``, relative distance noise
``ball_occluded_rel_sigma`` and confidence 0.45 (the pipeline halves it); a goal with one
post hidden is reported at the measured rate, that post flagged (``*_occluded``) with the
measured wide bearing noise, confidence 0.5.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.vision.calibration import NoiseCalibration
from omnisoccer.vision.detections import BallDetection, Detections, GoalDetection, ObstacleDetection
from omnisoccer.vision.evaluation import truth_view
from omnisoccer.vision.scene import TEAM_MARKERS, Scene


def visible_line_points(
    scene: Scene,
    geometry: FieldGeometry,
    range_max: float,
    body_mask_distance: float = 0.3,
    spacing: float = 0.05,
    _cache: dict | None = None,
) -> NDArray[np.float64]:
    """True line points (RCS, (k, 2), m) within ``range_max`` (m) and not behind a robot."""
    key = (id(geometry), spacing)
    pts = None if _cache is None else _cache.get(key)
    if pts is None:
        pts = geometry.line_points(spacing)
        if _cache is not None:
            _cache[key] = pts
    x, y, th = scene.camera_pose
    box = (np.abs(pts[:, 0] - x) <= range_max) & (np.abs(pts[:, 1] - y) <= range_max)
    rel = pts[box] - [x, y]
    d = np.hypot(rel[:, 0], rel[:, 1])
    near = (d <= range_max) & (d > body_mask_distance)
    rel, d = rel[near], d[near]
    keep = np.ones(len(d), bool)
    if len(scene.robots) and len(d):
        b = np.arctan2(rel[:, 1], rel[:, 0])
        rr = scene.robots[:, :2] - [x, y]
        rd = np.hypot(rr[:, 0], rr[:, 1])
        half = np.arcsin(np.clip(scene.robot_radius / np.maximum(rd, 1e-6), 0.0, 1.0))
        rb = np.arctan2(rr[:, 1], rr[:, 0])
        diff = np.abs(np.pi - np.mod(np.pi - (b[:, None] - rb[None, :]), 2 * np.pi))
        behind = d[:, None] > (rd - scene.robot_radius)[None, :]
        keep = ~((diff < half[None, :]) & behind).any(axis=1)
    c, s = np.cos(th), np.sin(th)
    rel = rel[keep]
    return np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=1)


def _wrap(a: float) -> float:
    """An angle (rad) wrapped to (-pi, pi] (scalar ``wrap_pi`` without numpy overhead)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


class DetectionModel:
    """Detections from a scene with the pipeline's measured noise (see the module docstring).

    Args:
        geometry: the field.
        calibration: measured noise; ``None`` loads the one shipped with the package.
        body_mask_distance: floor distance (m) hidden by the robot's own body.
    """

    def __init__(
        self,
        geometry: FieldGeometry,
        calibration: NoiseCalibration | None = None,
        body_mask_distance: float = 0.3,
    ) -> None:
        self.geometry = geometry
        self.cal = calibration or NoiseCalibration.load()
        self.body_mask_distance = body_mask_distance
        self._cache: dict = {}

    def visible_line_points(self, scene: Scene, range_max: float) -> NDArray[np.float64]:
        """True line points (RCS) within ``range_max`` (m), not hidden by a robot."""
        return visible_line_points(
            scene, self.geometry, range_max, self.body_mask_distance, _cache=self._cache
        )

    def detect(self, scene: Scene, rng: np.random.Generator) -> Detections:
        """One frame's detections of ``scene`` (RCS), drawn with ``rng``."""
        cal = self.cal
        tv = truth_view(scene, self.geometry, self.body_mask_distance)
        balls: list[BallDetection] = []
        if tv.ball is not None and tv.ball.distance <= cal.ball_range_max:
            p_seen = (1.0 - float(cal.ball_miss_rate(tv.ball.distance))) * (
                1.0 if tv.ball.visible else cal.ball_occluded_detect
            )
            if rng.uniform() < p_seen:
                d0 = tv.ball.distance
                if tv.ball.visible:
                    d, conf = d0 + rng.normal(0.0, float(cal.ball_sigma(d0))), 0.9
                else:  # partly hidden: the pipeline's estimate is worse and flagged
                    d, conf = d0 * (1.0 + rng.normal(0.0, cal.ball_occluded_rel_sigma)), 0.45
                b = tv.ball.bearing + rng.normal(0.0, cal.ball_bearing_sigma)
                balls.append(BallDetection(_wrap(float(b)), float(max(d, 0.05)), conf))
        balls += self._false_balls(scene, rng)
        goals = []
        for colour, (left, right) in tv.posts.items():
            if colour not in ("yellow", "blue") or not (left.visible or right.visible):
                continue
            both = left.visible and right.visible
            if rng.uniform() < (cal.post_miss if both else 1.0 - cal.post_occluded_report):
                continue
            # A hidden post's bearing is the occluder's edge: the measured, much wider noise.
            sl = float(cal.post_sigma(left.distance)) if left.visible else cal.post_occluded_sigma
            sr = float(cal.post_sigma(right.distance)) if right.visible else cal.post_occluded_sigma
            goals.append(
                GoalDetection(
                    colour,
                    _wrap(float(left.bearing + rng.normal(0, max(sl, 1e-4)))),
                    _wrap(float(right.bearing + rng.normal(0, max(sr, 1e-4)))),
                    1.0 if both else 0.5,
                    left_occluded=not left.visible,
                    right_occluded=not right.visible,
                )
            )
        obstacles = []
        for k, r in enumerate(tv.robots):
            if not r.visible or rng.uniform() < cal.robot_miss:
                continue
            sd = float(cal.robot_sigma(r.distance))
            team = TEAM_MARKERS[int(scene.robot_teams[k])]
            obstacles.append(
                ObstacleDetection(
                    _wrap(float(r.bearing + rng.normal(0, cal.robot_bearing_sigma))),
                    float(max(r.distance + rng.normal(0, sd), 0.1)),
                    float(2 * scene.robot_radius[k]),
                    1.0,
                    team,
                )
            )
        lines = self._line_points(scene, rng)
        return Detections(
            t=scene.t,
            balls=tuple(balls),
            goals=tuple(goals),
            obstacles=tuple(obstacles),
            line_points_rcs=lines,
        )

    def detect_all(
        self,
        truth: Any,
        team_of: ArrayLike,
        robot_radius: ArrayLike,
        robot_height: ArrayLike,
        rng: np.random.Generator,
    ) -> list[Detections]:
        """Every robot's detections of one simulator instant.

        Args:
            truth: anything with ``t``, ``robot_poses`` (N, 3) and ``ball_pos`` (3,) (FCS).
            team_of: (N,) team of each robot (0 home, 1 away).
            robot_radius, robot_height: (N,) or scalar sizes (m).
            rng: random generator.

        Returns:
            N :class:`Detections`, robot i's in RCS of robot i.
        """
        ball_r = self.geometry.config.ball.diameter / 2
        return [
            self.detect(
                Scene.from_truth(truth, i, team_of, robot_radius, robot_height, ball_r), rng
            )
            for i in range(len(truth.robot_poses))
        ]

    def _false_balls(self, scene: Scene, rng: np.random.Generator) -> list[BallDetection]:
        """False balls: inside the field at the measured rate, and in the crowd outside."""
        cal = self.cal
        g = self.geometry
        x, y, th = scene.camera_pose
        out = []
        hx, hy = g.half_length, g.half_width
        for _ in range(rng.poisson(cal.ball_false_in_field)):
            p = np.array([rng.uniform(-hx, hx), rng.uniform(-hy, hy)])
            out.append(self._ball_at(p, x, y, th, 0.3))
        border = g.config.border
        for _ in range(rng.poisson(max(cal.ball_false_outside, 0.0))):
            side = rng.integers(4)
            off = rng.uniform(0.2, 1.5) + border
            if side < 2:
                p = np.array(
                    [rng.uniform(-hx - border, hx + border), (hy + off) * (1 if side else -1)]
                )
            else:
                p = np.array(
                    [(hx + off) * (1 if side == 3 else -1), rng.uniform(-hy - border, hy + border)]
                )
            out.append(self._ball_at(p, x, y, th, 0.5))
        return out

    @staticmethod
    def _ball_at(p: NDArray, x: float, y: float, th: float, conf: float) -> BallDetection:
        rel = p - [x, y]
        return BallDetection(
            _wrap(float(np.arctan2(rel[1], rel[0]) - th)), float(np.hypot(*rel)), conf
        )

    def _line_points(self, scene: Scene, rng: np.random.Generator) -> NDArray[np.float64]:
        cal = self.cal
        pts = self.visible_line_points(scene, cal.line_range_max)
        if len(pts) == 0:
            return np.zeros((0, 2))
        pts = pts[rng.uniform(size=len(pts)) < cal.line_keep]
        d = np.hypot(pts[:, 0], pts[:, 1])
        sigma = cal.line_sigma(d)
        pts = pts + rng.normal(size=pts.shape) * sigma[:, None]  # per axis: |perp| has this sigma
        if len(pts) > cal.line_points_max:
            pts = pts[np.sort(rng.choice(len(pts), cal.line_points_max, replace=False))]
        return pts
