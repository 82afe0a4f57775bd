"""reject_outside_field: the known-pose filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.vision.filters import PoseError, reject_outside_field


def _ball_at(pose, xy) -> BallDetection:
    x, y, th = pose
    rel = np.asarray(xy) - [x, y]
    return BallDetection(float(np.arctan2(rel[1], rel[0]) - th), float(np.hypot(*rel)))


def test_keeps_inside_drops_outside(world) -> None:
    pose = np.array([4.0, 2.0, 2.5])
    inside = _ball_at(pose, [5.9, 3.9])  # 10 cm inside the corner
    edge = _ball_at(pose, [6.2, 0.0])  # 20 cm beyond the goal line: kept with 0.25 m margin
    out = _ball_at(pose, [6.5, 4.8])  # in the crowd
    obs_out = ObstacleDetection(0.0, 9.0, 0.5)  # straight ahead 9 m: far outside
    lines = np.array([[0.5, 0.0], [0.0, 9.0]])
    det = Detections(0.0, balls=(inside, edge, out), obstacles=(obs_out,), line_points_rcs=lines)
    kept = reject_outside_field(det, pose, world.geometry, margin=0.25)
    assert kept.balls == (inside, edge)
    assert kept.obstacles == ()
    assert len(kept.line_points_rcs) == 1
    strict = reject_outside_field(det, pose, world.geometry, margin=0.0)
    assert strict.balls == (inside,)


@pytest.mark.parametrize("pose", [[0.0, 0.0], [np.nan, 0.0, 0.0]], ids=["short", "nan"])
def test_bad_pose(world, pose) -> None:
    with pytest.raises(PoseError, match="pose"):
        reject_outside_field(Detections(0.0), pose, world.geometry)


def test_bad_margin(world) -> None:
    with pytest.raises(PoseError, match="margin"):
        reject_outside_field(Detections(0.0), [0, 0, 0], world.geometry, margin=-1.0)


def test_lines_kept_as_given(world) -> None:
    """lines=False filters the balls and obstacles alike and hands the line points on as they
    came; with nothing outside, the detection tuples themselves are handed on."""
    pose = np.array([4.0, 2.0, 2.5])
    inside, out = _ball_at(pose, [5.9, 3.9]), _ball_at(pose, [6.5, 4.8])
    lines = np.array([[0.5, 0.0], [0.0, 9.0]])
    det = Detections(0.0, balls=(inside, out), obstacles=(ObstacleDetection(0.0, 9.0, 0.5),))
    det = Detections(0.0, balls=det.balls, obstacles=det.obstacles, line_points_rcs=lines)
    full = reject_outside_field(det, pose, world.geometry)
    objects = reject_outside_field(det, pose, world.geometry, lines=False)
    assert objects.balls == full.balls == (inside,)
    assert objects.obstacles == full.obstacles == ()
    assert objects.line_points_rcs is lines
    clean = Detections(0.0, balls=(inside,))
    assert reject_outside_field(clean, pose, world.geometry).balls is clean.balls


def test_near_objects_are_kept_without_the_exact_test(world) -> None:
    """Objects nearer than the robot's distance to the grown field's edge are kept without
    their exact test: the same objects as the exact test keeps, edges included; with nothing
    dropped and lines=False the detections themselves come back."""
    rng = np.random.default_rng(3)
    g = world.geometry
    lx, ly = g.half_length + 0.25, g.half_width + 0.25
    for _ in range(300):
        pose = np.array([rng.uniform(-lx, lx), rng.uniform(-ly, ly), rng.uniform(-4, 4)])
        x, y, th = pose
        near = min(lx - abs(x), ly - abs(y))
        balls = tuple(
            BallDetection(float(rng.uniform(-4, 4)), float(d))
            for d in near * rng.uniform(0.9, 1.1, 6)
        )
        det = Detections(0.0, balls=balls)
        c, s = math.cos(th), math.sin(th)
        want = []  # the exact test, as the filter writes it
        for b in balls:
            u, v = b.distance * math.cos(b.bearing), b.distance * math.sin(b.bearing)
            if abs(x + c * u - s * v) <= lx and abs(y + s * u + c * v) <= ly:
                want.append(b)
        want = tuple(want)
        got = reject_outside_field(det, pose, g, lines=False)
        assert got.balls == want
        assert (got is det) == (len(want) == len(balls))
