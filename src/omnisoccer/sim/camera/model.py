"""The fast detection model: :class:`Detections` straight from a :class:`Scene`, no rendering.

For batch matches. Same output types as the image pipeline, with its measured behaviour
(:class:`NoiseCalibration`): distance-dependent ball noise, misses, occlusion by nearer robots,
false balls inside and outside the field (so the pose filter matters), post bearing noise
(white goals with their own measured misses by distance and bearing noise: the pipeline finds
them by shape, not colour), obstacle noise, and line points sampled on the true lines within
the pipeline's range (6 m on the omni3 mirror), as many per metre of line at each range as the
pipeline reports there, each moved by the measured error at its range
(``NoiseCalibration.line_sigma``, which grows with range). False balls outside the field are
drawn where the hall is: at the measured density per distance and turn of bearing, kept where
they land beyond the field (see ``model_reference._false_balls``).

:meth:`DetectionModel.detect_many` takes every robot's frame of one instant in one compiled
call (``sensing.sense_frames``: the truth once, the observers' indices, the profile's camera
errors per robot stacked), and :meth:`DetectionModel.detect` is that call for one observer;
``model_reference.detect_reference`` is the same model per object in plain Python, drawing the
same numbers in the same order (the tests hold the two to the bit).

Occlusion is decided on angular intervals (``sim.camera.evaluation.view_arrays``): something is
hidden when a nearer robot's angular extent overlaps its own (plus 1 deg). A ball partly
hidden is still reported with the measured probability ``ball_occluded_detect``, relative
distance noise ``ball_occluded_rel_sigma`` and confidence 0.45 (the pipeline halves it); a goal
with one post hidden is reported at the measured rate, that post flagged (``*_occluded``) with the
measured wide bearing noise, confidence 0.5; a robot partly hidden by a nearer one is still
reported at the measured rate ``robot_occluded_detect``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import Detections, GoalDetection, from_rows, made_frozen
from omnisoccer.sim.camera.evaluation import OCCLUSION_MARGIN, _posts
from omnisoccer.sim.camera.kernels import visible_floor_points
from omnisoccer.sim.camera.scene import Scene, SceneError
from omnisoccer.sim.camera.sensing import (
    GOAL_COLOURS,
    DistortionTables,
    ModelTables,
    SensedFrames,
    keep_bounds,
    line_boxes,
    sense_frames,
)
from omnisoccer.vision.colour import TEAM_MARKERS
from omnisoccer.vision.noise import (
    FALSE_BALL_MARGIN_M,
    LINE_CANDIDATE_SPACING_M,
    NoiseCalibration,
)

if TYPE_CHECKING:
    from omnisoccer.sim.realism import CameraDistortion


def visible_line_points(
    scene: Scene,
    geometry: FieldGeometry,
    range_max: float,
    body_mask_distance: float = 0.3,
    spacing: float = 0.05,
    _cache: dict | None = None,
    range_min: float | None = None,
) -> NDArray[np.float64]:
    """True line points (RCS, (k, 2), m), ``spacing`` (m) apart along the lines, beyond
    ``range_min`` (m; default ``body_mask_distance``, what the robot's body hides) and within
    ``range_max`` (m), not behind a robot."""
    key = (id(geometry), spacing)
    pts = None if _cache is None else _cache.get(key)
    if pts is None:
        pts = geometry.line_points(spacing)
        if _cache is not None:
            _cache[key] = pts
    return visible_floor_points(
        pts,
        scene.camera_pose,
        body_mask_distance if range_min is None else max(range_min, body_mask_distance),
        range_max,
        scene.robots[:, :2].copy(),
        scene.robot_radius,
    )


#: Range (m) within which the model's line candidates are ``LINE_CANDIDATE_SPACING_M`` apart;
#: beyond it they are ``FAR_LINE_SPACING_M`` apart (see ``model_reference._line_points``).
NEAR_LINES_M = 1.25
FAR_LINE_SPACING_M = 0.05

_FIRST = np.zeros(1, np.int64)  # the one observer of :meth:`DetectionModel.detect`
_NO_BALL = np.zeros(3)
_NO_ACCEL = np.zeros((1, 2))
_NO_DISTORTION = DistortionTables(
    False, np.zeros((1, 2)), np.zeros(1), np.array([1.0, 0.0, 0.0, 0.0, 0.0, np.nan, 0.0])
)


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
        self._line_sigma_d = np.array(self.cal.line_sigma_d, float)
        self._line_sigma_m = np.array(self.cal.line_sigma_m, float)
        self._keep_d = np.array(self.cal.line_keep_d, float)
        self._keep_p = np.clip(np.array(self.cal.line_keep_p, float), 0.0, 1.0)
        # False balls outside: the distance bins' expected counts per frame over a full turn
        # (density * bin width), cumulated for drawing a bin by one uniform.
        e, rho = self.cal.ball_false_out_edges, self.cal.ball_false_out_density
        mass = [r * (b - a) for a, b, r in zip(e, e[1:], rho, strict=False)]
        self._false_out_edges = list(e)
        self._false_out_cum = np.cumsum(mass).tolist() if mass else [0.0]
        self._goal_colours = tuple(
            geometry.goal_colour(g) if geometry.goal_colour(g) in GOAL_COLOURS[:3] else "other"
            for g in (0, 1)
        )
        self._tables = self._pack()

    def _pack(self) -> ModelTables:
        """The calibration and the field as :func:`sense_frames` reads them."""
        cal, g = self.cal, self.geometry
        t = cal._floats
        scalars = np.array(
            [
                cal.ball_range_max_m,
                cal.ball_bearing_sigma,
                cal.ball_occluded_detect,
                cal.ball_occluded_rel_sigma,
                cal.ball_false_in_field,
                cal.post_miss,
                cal.post_occluded_report,
                cal.post_occluded_sigma,
                cal.robot_bearing_sigma,
                cal.robot_miss,
                cal.robot_occluded_detect,
                cal.white_post_occluded_report,
                cal.white_post_occluded_sigma,
                cal.line_range_max_m,
                g.half_length,
                g.half_width,
                FALSE_BALL_MARGIN_M,
                self.body_mask_distance,
                OCCLUSION_MARGIN,
                NEAR_LINES_M,
                FAR_LINE_SPACING_M / LINE_CANDIDATE_SPACING_M,
            ],
            float,
        )
        posts, post_radii = _posts(g)

        def lines(spacing: float) -> NDArray[np.float64]:
            key = (id(g), spacing)
            if key not in self._cache:
                self._cache[key] = g.line_points(spacing)
            return np.ascontiguousarray(self._cache[key], dtype=float)

        near, far = lines(LINE_CANDIDATE_SPACING_M), lines(FAR_LINE_SPACING_M)
        return ModelTables(
            scalars,
            t["ball_sigma_d"],
            t["ball_sigma_m"],
            t["ball_miss_d"],
            t["ball_miss_p"],
            t["post_sigma_d"],
            t["post_sigma_rad"],
            t["white_post_sigma_d"],
            t["white_post_sigma_rad"],
            t["white_miss_d"],
            t["white_miss_p"],
            t["robot_sigma_d"],
            t["robot_sigma_m"],
            self._line_sigma_d,
            self._line_sigma_m,
            self._keep_d,
            self._keep_p,
            np.array(self._false_out_cum, float),
            np.array(self._false_out_edges, float),
            np.ascontiguousarray(posts, dtype=float),
            np.ascontiguousarray(post_radii, dtype=float),
            np.array([GOAL_COLOURS.index(c) for c in self._goal_colours], np.int64),
            near,
            far,
            line_boxes(near),
            line_boxes(far),
            int(cal.line_points_max),
            keep_bounds(self._keep_d, self._keep_p, None, min(NEAR_LINES_M, cal.line_range_max_m)),
            keep_bounds(
                self._keep_d,
                self._keep_p,
                FAR_LINE_SPACING_M / LINE_CANDIDATE_SPACING_M,
                cal.line_range_max_m,
            ),
        )

    def visible_line_points(self, scene: Scene, range_max: float) -> NDArray[np.float64]:
        """True line points (RCS), ``LINE_CANDIDATE_SPACING_M`` apart, within ``range_max`` (m),
        not hidden by a robot."""
        return visible_line_points(
            scene,
            self.geometry,
            range_max,
            self.body_mask_distance,
            LINE_CANDIDATE_SPACING_M,
            _cache=self._cache,
        )

    def detect(self, scene: Scene, rng: np.random.Generator) -> Detections:
        """One frame's detections of ``scene`` (RCS), drawn with ``rng``: the compiled call
        of every robot's frame (:meth:`detect_many`) for this one observer."""
        k = len(scene.robots)
        poses = np.empty((k + 1, 3))
        poses[0], poses[1:] = scene.camera_pose, scene.robots
        team_of = np.zeros(k + 1, np.int64)
        team_of[1:] = scene.robot_teams
        radius = np.ones(k + 1)  # the observer's own size is never read
        radius[1:] = scene.robot_radius
        ball = scene.ball_pos
        frames, _ = self.detect_many(
            scene.t, poses, ball, _FIRST, team_of, radius, scene.ball_radius, rng
        )
        return frames[0]

    def detect_many(
        self,
        t: float,
        poses: NDArray[np.float64],
        ball_pos: NDArray[np.float64] | None,
        observers: NDArray[np.int64],
        team_of: NDArray[np.int64],
        radius: NDArray[np.float64],
        ball_radius: float,
        rng: np.random.Generator,
        distortion: CameraDistortion | None = None,
        accel_rcs: NDArray[np.float64] | None = None,
        latency_s: float = 0.0,
    ) -> tuple[list[Detections], NDArray[np.float64]]:
        """Every observer's frame of one instant in one compiled call
        (:func:`~omnisoccer.sim.camera.sensing.sense_frames`), the same numbers as
        ``model_reference.detect_reference`` on each observer's :class:`Scene` in turn (then
        ``distortion.apply`` and ``distortion.latency_s``).

        Args:
            t: the capture time (s).
            poses: (N, 3) every robot's pose (m, rad, FCS).
            ball_pos: (3,) the ball's centre (m, FCS); None: no ball.
            observers: (m,) int64, the robots whose frames to take, in the order they draw.
            team_of, radius: (N,) each robot's team (0 home, 1 away) and radius (m).
            ball_radius: the ball's radius (m).
            rng: the camera's random stream.
            distortion: the realism profile's camera errors (None: none), with ``accel_rcs``
                (N, 2) each robot's acceleration (m/s^2, its own frame) at capture.
            latency_s: the nominal capture-to-delivery latency (s).

        Returns:
            The m :class:`Detections` (observer ``observers[q]``'s in its own RCS) and (m,)
            each frame's latency (s; ``latency_s`` without a distortion).

        Raises:
            SceneError: arrays of the wrong shapes, or an observer not in ``0 .. N - 1``.
        """
        has_ball = ball_pos is not None
        ball = np.asarray(ball_pos, float) if has_ball else _NO_BALL
        poses = np.ascontiguousarray(poses, dtype=float)
        n = poses.shape[0] if poses.ndim == 2 else -1
        team_of = np.ascontiguousarray(team_of, dtype=np.int64)
        radius = np.ascontiguousarray(radius, dtype=float)
        observers = np.ascontiguousarray(observers, dtype=np.int64)
        seeing = observers.tolist() if observers.ndim == 1 else []  # a handful: plain ints
        if distortion is None:
            dis, drng, accel = _NO_DISTORTION, rng, _NO_ACCEL
        else:
            dis, drng = distortion.tables(), distortion.rng
            accel = np.ascontiguousarray(accel_rcs, dtype=float)
        if (
            poses.shape != (n, 3)
            or ball.shape != (3,)
            or team_of.shape != (n,)
            or radius.shape != (n,)
            or observers.ndim != 1
            or (seeing and not 0 <= min(seeing) <= max(seeing) < n)
            or (distortion is not None and (accel.shape != (n, 2) or len(dis.tilt) < n))
        ):
            raise SceneError(
                f"DetectionModel.detect_many: poses {poses.shape} (want (N, 3)), ball "
                f"{ball.shape}, team_of {team_of.shape} and radius {radius.shape} (want (N,)), "
                f"observers {observers.tolist()} (want 0..N-1), accel_rcs "
                f"{None if accel_rcs is None else np.shape(accel_rcs)} (want (N, 2))"
            )
        out = sense_frames(
            poses,
            ball,
            has_ball,
            observers,
            team_of,
            radius,
            float(ball_radius),
            self._tables,
            rng,
            dis,
            accel,
            drng,
            float(latency_s),
        )
        if distortion is not None:
            distortion.wild_frames += out.wild
        return _unpack(float(t), out), out.latency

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


def _unpack(t: float, out: SensedFrames) -> list[Detections]:
    """Each observer's :class:`Detections` (captured at ``t``, s) from the rows of ``out``:
    its goals made here, its balls and obstacles left to be made from their rows when read
    (``hal.detections.from_rows``: views of the rows, the obstacles' without the marker
    column, their teams as ``team_codes`` of ``TEAM_MARKERS``).

    The goals (frozen dataclasses without a ``__post_init__``) are made with their fields
    put in their dict (``made_frozen``), what their constructors make, in one pass."""
    lines = out.lines
    ball_rows, obstacle_rows = out.balls, np.ascontiguousarray(out.obstacles[:, :4])
    codes = _MARKER_CODES[out.obstacles[:, 4].astype(np.int64)]  # marker -1: last, -1.0
    goals = [
        made_frozen(
            GoalDetection,
            {
                "colour": GOAL_COLOURS[int(c)],
                "left_bearing": lb,
                "right_bearing": rb,
                "confidence": conf,
                "left_occluded": lo > 0.5,
                "right_occluded": ro > 0.5,
            },
        )
        for c, lb, rb, conf, lo, ro in out.goals.tolist()
    ]
    frames = []
    b = g = o = n = 0
    for nb, ng, no, nl in zip(
        out.ball_count.tolist(),
        out.goal_count.tolist(),
        out.obstacle_count.tolist(),
        out.line_count.tolist(),
        strict=True,
    ):
        b1, g1, o1, n1 = b + nb, g + ng, o + no, n + nl
        frames.append(
            from_rows(
                t,
                tuple(goals[g:g1]),
                lines[n:n1],
                ball_rows[b:b1],
                obstacle_rows[o:o1],
                codes[o:o1],
                TEAM_MARKERS,
            )
        )
        b, g, o, n = b1, g1, o1, n1
    return frames


# An obstacle row's marker column (0, 1; -1: none) as its team code of
# ``Detections.team_codes(TEAM_MARKERS)`` (index -1: the last entry).
_MARKER_CODES = np.array([*(TEAM_MARKERS.index(c) for c in TEAM_MARKERS), -1], np.float64)
