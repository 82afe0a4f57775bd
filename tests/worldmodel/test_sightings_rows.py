"""observation_from_detections: every row, to the bit, as the module's formulas state it (one
sighting at a time, NumPy-free), and the message keeps the arrays it was built from."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.net.messages import MessageError
from omnisoccer.worldmodel.sensor import SensorModel
from omnisoccer.worldmodel.sightings import _sigma, observation_from_detections


def _reference_row(o, pose, var_xy, var_th, sr, st) -> list[float]:
    d, a = o.distance, pose[2] + o.bearing
    return [
        pose[0] + d * math.cos(a),
        pose[1] + d * math.sin(a),
        d,
        _sigma(d, var_xy, var_th, sr, st),
        min(max(float(o.confidence), 0.0), 1.0),
        math.remainder(a, 2 * math.pi),
        sr,
        st,
    ]


def test_rows_are_the_formulas() -> None:
    rng = np.random.default_rng(4)
    model = SensorModel.shipped()
    balls = tuple(
        BallDetection(float(b), float(d), float(c))
        for b, d, c in zip(
            rng.uniform(-4, 4, 20), rng.uniform(0.2, 9, 20), rng.uniform(0, 1.2, 20), strict=True
        )
    )
    obstacles = tuple(
        ObstacleDetection(float(b), float(d), float(w), 1.0, team)
        for b, d, w, team in zip(
            rng.uniform(-4, 4, 5),
            rng.uniform(0.3, 9, 5),
            rng.uniform(0.02, 0.6, 5),
            ("cyan", "magenta", None, "cyan", "green"),
            strict=True,
        )
    )
    det = Detections(2.0, balls=balls, obstacles=obstacles)
    cov = np.diag([4e-4, 9e-4, 1e-3])
    vel = np.array([0.5, -0.2, 1.5])
    obs = observation_from_detections(
        1, 0, det, [1.0, -2.0, 3.1], cov, 0.7, vel, 0, (True,), pose_t=2.04, sensor=model
    )
    pose = np.array([1.0, -2.0, 3.1]) - vel * (2.04 - 2.0)
    pose[2] = math.remainder(pose[2], 2 * math.pi)
    p = [float(v) for v in pose]
    var_xy, var_th = 0.5 * (4e-4 + 9e-4), 1e-3
    near = sorted(sorted(range(20), key=lambda i: balls[i].distance)[:16])
    want = [
        _reference_row(
            balls[i], p, var_xy, var_th, *model.ball_sigmas(balls[i].distance, balls[i].confidence)
        )
        for i in near
    ]
    assert obs.balls.tolist() == want
    teams = {"cyan": 0.0, "magenta": 1.0}
    want_o = [
        [
            *_reference_row(o, p, var_xy, var_th, *model.obstacle_sigmas(o.distance)),
            max(o.width / 2, 0.05),
            teams.get(o.team, -1.0),
        ]
        for o in obstacles
    ]
    assert obs.obstacles.tolist() == want_o
    assert obs.pose_fcs.tolist() == p
    assert obs.velocity_fcs.tolist() == vel.tolist() and obs.velocity_fcs is not vel
    for a in (obs.pose_fcs, obs.pose_cov, obs.balls, obs.obstacles):
        assert not a.flags.writeable
    assert cov.flags.writeable and obs.pose_cov is not cov  # the caller's stays its own


def test_no_sightings_and_bad_detections() -> None:
    obs = observation_from_detections(0, 1, Detections(0.5), [0, 0, 0], np.eye(3) * 1e-4)
    assert obs.balls.shape == (0, 8) and obs.obstacles.shape == (0, 10)
    bad = Detections(0.5, balls=(BallDetection(0.0, -1.0),))
    with pytest.raises(MessageError, match=r"Observation.balls\[0\]"):
        observation_from_detections(0, 1, bad, [0, 0, 0], np.eye(3) * 1e-4)
    nan = Detections(0.5, obstacles=(ObstacleDetection(0.0, float("nan"), 0.5),))
    with pytest.raises(MessageError, match=r"Observation\.obstacles: not finite"):
        observation_from_detections(0, 1, nan, [0, 0, 0], np.eye(3) * 1e-4)
