"""The fast detection model per robot, in plain Python: the readable twin of the compiled
:func:`omnisoccer.sim.camera.sensing.sense_frames` that ``DetectionModel.detect`` calls.

Each step says its maths on scalars, one object at a time, and draws from the generator in the
order the compiled call does: per frame one block of uniforms (the ball, the two goals, each
other robot) and one of normals (ball distance and bearing, the four posts, each other robot's
bearing and distance); then the false balls (two Poisson counts, then their uniforms); then one
uniform per line candidate in range (kept by the measured share at its range) and the line
detector's draws (``kernels.sample_line_points``). The tests hold the two to the same numbers.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from numpy.typing import NDArray

from omnisoccer.hal.detections import BallDetection, Detections, GoalDetection, ObstacleDetection
from omnisoccer.sim.camera.evaluation import view_arrays
from omnisoccer.sim.camera.kernels import sample_line_points, visible_floor_points
from omnisoccer.sim.camera.model import (
    FAR_LINE_SPACING_M,
    NEAR_LINES_M,
    DetectionModel,
    visible_line_points,
)
from omnisoccer.sim.camera.scene import Scene
from omnisoccer.vision.colour import TEAM_MARKERS
from omnisoccer.vision.noise import FALSE_BALL_MARGIN_M, LINE_CANDIDATE_SPACING_M


def _wrap(a: float) -> float:
    """An angle (rad) wrapped to (-pi, pi] (scalar ``wrap_pi`` without numpy overhead)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


def detect_reference(model: DetectionModel, scene: Scene, rng: np.random.Generator) -> Detections:
    """One frame's detections of ``scene`` (RCS), drawn with ``rng``: what
    ``DetectionModel.detect`` computes, per object in plain Python."""
    cal = model.cal
    view = view_arrays(scene, model.geometry, model.body_mask_distance)
    # Plain lists: the rest reads single entries, where NumPy scalars cost 5-10x.
    bearing, dist, visible = view[0].tolist(), view[1].tolist(), view[3].tolist()
    k = len(scene.robots)
    # One block of draws per frame (this runs per robot per camera frame): uniforms for
    # the ball, the two goals and the k robots; normals for ball distance and bearing,
    # the four posts, and each robot's bearing and distance.
    u = rng.random(3 + k).tolist()
    z = rng.standard_normal(6 + 2 * k).tolist()
    balls: list[BallDetection] = []
    if scene.ball_pos is not None and dist[-1] <= cal.ball_range_max_m:
        d0, seen = dist[-1], visible[-1]
        p_seen = (1.0 - cal.ball_miss_rate_at(d0)) * (1.0 if seen else cal.ball_occluded_detect)
        if u[0] < p_seen:
            if seen:
                d, conf = d0 + z[0] * cal.ball_draw_sigma_at(d0), 0.9
            else:  # partly hidden: the pipeline's estimate is worse and flagged
                d, conf = d0 * (1.0 + z[0] * cal.ball_occluded_rel_sigma), 0.45
            b = bearing[-1] + z[1] * cal.ball_bearing_sigma
            balls.append(BallDetection(_wrap(b), max(d, 0.05), conf))
    balls += _false_balls(model, scene, rng)
    post_sigma = [max(cal.post_sigma_at(d), 1e-4) for d in dist[:4]]
    goals = []
    for goal in (0, 1):
        i, j = 2 * goal, 2 * goal + 1
        if _wrap(bearing[j] - bearing[i]) > 0:  # j further counter-clockwise: left
            i, j = j, i
        colour = model.geometry.goal_colour(goal)
        left, right = visible[i], visible[j]
        if not (left or right):
            continue
        both = left and right
        if colour == "white":  # found by shape: its own measured misses and noise
            p_miss = (
                cal.white_miss_rate_at(max(dist[i], dist[j]))
                if both
                else 1.0 - cal.white_post_occluded_report
            )
            if u[1 + goal] < p_miss:
                continue
            hidden = cal.white_post_occluded_sigma
            sl = max(cal.white_post_sigma_at(dist[i]), 1e-4) if left else hidden
            sr = max(cal.white_post_sigma_at(dist[j]), 1e-4) if right else hidden
        elif colour not in ("yellow", "blue"):
            continue
        else:
            if u[1 + goal] < (cal.post_miss if both else 1.0 - cal.post_occluded_report):
                continue
            # A hidden post's bearing is the occluder's edge: the measured, wider noise.
            sl = post_sigma[i] if left else cal.post_occluded_sigma
            sr = post_sigma[j] if right else cal.post_occluded_sigma
        goals.append(
            GoalDetection(
                colour,
                _wrap(bearing[i] + z[2 + i] * sl),
                _wrap(bearing[j] + z[2 + j] * sr),
                1.0 if both else 0.5,
                left_occluded=not left,
                right_occluded=not right,
            )
        )
    obstacles = []
    if k:
        radius, teams = scene.robot_radius.tolist(), scene.robot_teams.tolist()
        for n in range(k):
            # A visible robot is missed at the measured rate; one a nearer robot partly
            # hides is still reported at the measured rate (the pipeline sees its edge).
            if visible[4 + n]:
                if u[3 + n] < cal.robot_miss:
                    continue
            elif u[3 + n] >= cal.robot_occluded_detect:
                continue
            d = dist[4 + n]
            obstacles.append(
                ObstacleDetection(
                    _wrap(bearing[4 + n] + z[6 + 2 * n] * cal.robot_bearing_sigma),
                    max(d + z[7 + 2 * n] * cal.robot_sigma_at(d), 0.1),
                    2 * radius[n],
                    1.0,
                    TEAM_MARKERS[teams[n]],
                )
            )
    lines = _line_points(model, scene, rng)
    return Detections(
        t=scene.t,
        balls=tuple(balls),
        goals=tuple(goals),
        obstacles=tuple(obstacles),
        line_points_rcs=lines,
    )


def _false_balls(
    model: DetectionModel, scene: Scene, rng: np.random.Generator
) -> list[BallDetection]:
    """False balls: inside the field at the measured rate, and the hall's orange things.

    Outside ones are candidates at a bearing drawn uniformly over the full turn and a
    distance drawn from the measured density (``ball_false_out_*``, per turn of bearing), of
    which those that land beyond the field's lines grown by ``FALSE_BALL_MARGIN_M`` are
    reported: a camera near the border sees more of them, and nearer.
    """
    cal, g = model.cal, model.geometry
    cum, edges = model._false_out_cum, model._false_out_edges
    # Two scalar draws: the same stream as one draw of both, a tenth of the cost.
    n_in = rng.poisson(cal.ball_false_in_field)
    n_out = rng.poisson(cum[-1])
    if n_in + n_out == 0:
        return []
    # A frame has a few: plain floats from one block of uniforms beat array maths.
    u = iter(rng.random(2 * n_in + 3 * n_out).tolist())
    hx, hy = g.half_length, g.half_width
    x, y, th = scene.camera_pose.tolist()
    out = []
    for _ in range(n_in):
        px, py = (2 * next(u) - 1) * hx, (2 * next(u) - 1) * hy
        out.append(
            BallDetection(_wrap(math.atan2(py - y, px - x) - th), math.hypot(px - x, py - y), 0.3)
        )
    lx, ly = hx + FALSE_BALL_MARGIN_M, hy + FALSE_BALL_MARGIN_M
    for _ in range(n_out):
        j = min(bisect.bisect_right(cum, next(u) * cum[-1]), len(cum) - 1)
        d = edges[j] + next(u) * (edges[j + 1] - edges[j])
        a = 2.0 * math.pi * next(u)
        if abs(x + d * math.cos(a)) > lx or abs(y + d * math.sin(a)) > ly:
            out.append(BallDetection(_wrap(a - th), d, 0.5))
    return out


def _line_points(
    model: DetectionModel, scene: Scene, rng: np.random.Generator
) -> NDArray[np.float64]:
    """The true line points in range, each kept with the measured share at its range
    (``line_keep_*``, per ``LINE_CANDIDATE_SPACING_M`` of line), moved by the measured
    noise, at most ``line_points_max``.

    Within ``NEAR_LINES_M`` the candidates are ``LINE_CANDIDATE_SPACING_M`` apart; beyond,
    where the pipeline finds less than half of those, 2.5 times as far apart with 2.5
    times the share (at most 1): the same expected points per metre of line, a fraction
    of the visibility tests.
    """
    cal, far_m = model.cal, FAR_LINE_SPACING_M / LINE_CANDIDATE_SPACING_M
    r_max = cal.line_range_max_m
    near = visible_line_points(
        scene,
        model.geometry,
        min(NEAR_LINES_M, r_max),
        model.body_mask_distance,
        LINE_CANDIDATE_SPACING_M,
        model._cache,
    )
    far = visible_line_points(
        scene,
        model.geometry,
        r_max,
        model.body_mask_distance,
        FAR_LINE_SPACING_M,
        model._cache,
        range_min=NEAR_LINES_M,
    )
    pts = np.concatenate([near, far])
    if len(pts):
        share = np.interp(np.hypot(pts[:, 0], pts[:, 1]), model._keep_d, model._keep_p)
        share[len(near) :] = np.minimum(share[len(near) :] * far_m, 1.0)
        pts = pts[rng.random(len(pts)) < share]
    return sample_line_points(
        pts,
        rng,
        1.0,
        model._line_sigma_d,
        model._line_sigma_m,
        cal.line_points_max,
    )


def kept_floor_points_reference(
    points_fcs: NDArray[np.float64],
    camera_pose: NDArray[np.float64],
    range_min: float,
    range_max: float,
    robots_xy: NDArray[np.float64],
    robot_radius: NDArray[np.float64],
    keep_d: NDArray[np.float64],
    keep_v: NDArray[np.float64],
    scale: float | None,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """The readable twin of ``sensing.kept_floor_points``: the floor points (FCS (P, 2), m)
    ``kernels.visible_floor_points`` sees from ``camera_pose`` (RCS, m), each kept when one
    uniform from ``rng`` is below the share ``np.interp(|q|, keep_d, keep_v)`` at its range
    ``|q|`` (m; ``scale`` not None: times ``scale``, at most 1), as :func:`_line_points` keeps
    the near and the far candidates."""
    pts = visible_floor_points(
        points_fcs, camera_pose, range_min, range_max, robots_xy, robot_radius
    )
    share = np.interp(np.hypot(pts[:, 0], pts[:, 1]), keep_d, keep_v)
    if scale is not None:
        share = np.minimum(share * scale, 1.0)
    return pts[rng.random(len(pts)) < share]
