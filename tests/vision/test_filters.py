"""reject_outside_field: the known-pose filter."""

from __future__ import annotations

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
