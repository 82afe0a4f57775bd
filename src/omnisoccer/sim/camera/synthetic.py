"""A small geometric detection generator: what an omni camera would report at a true pose.

Stand-in for the vision pipeline when scoring self-localization on its own (unit tests, the
``omnisoccer localize`` course). It lives on the *simulator side* of the boundary: it reads the
true pose, and what it returns is a :class:`Detections` in the robot frame, all a robot sees.

Noise model (docs/references.md):
    * line points along the view ray: ``sigma(d) = 0.01 d^2 - 0.01 d + 0.039`` m (the CAMBADA
      distance law: ~4 cm at 1 m, 10 cm at 3 m, 24 cm at 5 m), across it ``d sigma_bearing``;
    * goal-post bearings: ``sigma_bearing`` (rad);
    * a share of false line points (white things outside the field), scattered at random;
    * robots (``obstacles_fcs``) hide the line points behind them.
Line points are the field's line centres sampled every ``line_spacing`` m, those within
``line_range_m`` of the robot, at most ``n_line_points`` of them drawn at random.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.hal.detections import Detections, GoalDetection
from omnisoccer.localization.line_noise import line_point_sigma
from omnisoccer.localization.triangulation import goal_posts_seen


@dataclass(frozen=True)
class DetectionNoise:
    """Camera and detector model.

    Attributes:
        sigma_bearing: bearing noise, 1 sigma (rad).
        goal_range_m: goals farther than this are not seen (m).
        goal_miss_prob: chance a visible goal is missed in a frame.
        line_range_m: (near, far) ground distances at which line points are seen (m).
        n_line_points: at most this many line points per frame.
        line_spacing: spacing of the candidate points along the lines (m).
        false_point_fraction: share of false line points added.
        obstacle_radius_m: radius of the robots that hide lines (m).
    """

    sigma_bearing: float = 0.0087
    goal_range_m: float = 14.0
    goal_miss_prob: float = 0.05
    line_range_m: tuple[float, float] = (0.3, 5.0)
    n_line_points: int = 100
    line_spacing: float = 0.08
    false_point_fraction: float = 0.03
    obstacle_radius_m: float = 0.25


class SyntheticDetector:
    """Detections from a true pose (see module docs).

    Args:
        field: the field.
        rng: generator for every noise draw.
        noise: the camera model.
    """

    def __init__(
        self,
        field: FieldGeometry,
        rng: np.random.Generator,
        noise: DetectionNoise = DetectionNoise(),
    ) -> None:
        self.field = field
        self.rng = rng
        self.noise = noise
        self._line_pts = field.line_points(noise.line_spacing)
        self._posts = goal_posts_seen(field)

    def detect(
        self, pose: ArrayLike, t: float, obstacles_fcs: ArrayLike | None = None
    ) -> Detections:
        """What the camera of a robot at true ``pose`` (3,) sees at time ``t`` (s).

        Args:
            pose: true ``[x, y, theta]`` (m, rad, FCS).
            t: capture time stamped on the result (s).
            obstacles_fcs: (m, 2) centres of other robots (m, FCS) that hide lines.
        """
        n, rng = self.noise, self.rng
        x, y, th = np.asarray(pose, dtype=float)
        goals = []
        for g in range(2):
            rel = self._posts[2 * g : 2 * g + 2] - (x, y)
            if np.hypot(*rel.mean(axis=0)) > n.goal_range_m or rng.random() < n.goal_miss_prob:
                continue
            b = wrap_pi(np.arctan2(rel[:, 1], rel[:, 0]) - th + rng.normal(0, n.sigma_bearing, 2))
            goals.append(GoalDetection(self.field.goal_colour(g), float(b[1]), float(b[0])))
        pts = self._line_points(x, y, th, obstacles_fcs)
        return Detections(t=t, goals=tuple(goals), line_points_rcs=pts)

    def _line_points(self, x: float, y: float, th: float, obstacles: ArrayLike | None) -> NDArray:
        n, rng = self.noise, self.rng
        rel = self._line_pts - (x, y)
        dist = np.hypot(rel[:, 0], rel[:, 1])
        keep = (dist >= n.line_range_m[0]) & (dist <= n.line_range_m[1])
        ang = np.arctan2(rel[:, 1], rel[:, 0])
        if obstacles is not None and len(np.atleast_2d(obstacles)):
            for ox, oy in np.atleast_2d(np.asarray(obstacles, dtype=float)):
                od = np.hypot(ox - x, oy - y)
                if od < 1e-6:
                    continue
                half = np.arcsin(min(1.0, n.obstacle_radius_m / od))
                hidden = (np.abs(wrap_pi(ang - np.arctan2(oy - y, ox - x))) < half) & (dist > od)
                keep &= ~hidden
        idx = np.flatnonzero(keep)
        n_true = min(len(idx), round(n.n_line_points * (1 - n.false_point_fraction)))
        idx = rng.choice(idx, n_true, replace=False) if n_true else idx[:0]
        d = dist[idx] + rng.normal(0, 1, len(idx)) * line_point_sigma(dist[idx])
        a = ang[idx] - th + rng.normal(0, n.sigma_bearing, len(idx))
        n_false = round(n.n_line_points * n.false_point_fraction) if n_true else 0
        fd = rng.uniform(n.line_range_m[0], n.line_range_m[1], n_false)
        fa = rng.uniform(-np.pi, np.pi, n_false)
        d, a = np.concatenate([d, fd]), np.concatenate([a, fa])
        return np.column_stack([d * np.cos(a), d * np.sin(a)])
