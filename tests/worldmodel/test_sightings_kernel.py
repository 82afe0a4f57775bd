"""The compiled sighting rows against their readable twin, to the bit: the outside-field
rejection, the nearest rows of a crowded frame, the sigma look-ups (with and without
tangential tables, a partly hidden ball), the bearing's wrap; and the frames it declines."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection, with_arrays
from omnisoccer.vision.filters import PoseError, reject_outside_field
from omnisoccer.worldmodel.sensor import SensorModel
from omnisoccer.worldmodel.sightings import (
    _remainder,
    observation_from_detections,
    sighting_rows_python,
)

COLOURS = ("magenta", "cyan")


def _frame(rng: np.random.Generator, nb: int, no: int, t: float = 1.0) -> Detections:
    """A frame of ``nb`` balls and ``no`` obstacles, some far outside the field, some at
    one distance (ties for the nearest), some balls partly hidden."""
    d_b = rng.uniform(0.0, 14.0, nb)
    d_b[: nb // 4] = 3.0  # ties
    balls = tuple(
        BallDetection(float(b), float(d), float(c))
        for b, d, c in zip(
            rng.uniform(-math.pi, math.pi, nb),
            d_b,
            rng.choice([1.0, 0.45, 1.3, -0.1], nb),
            strict=True,
        )
    )
    d_o = rng.uniform(0.0, 14.0, no)
    d_o[: no // 4] = 2.5
    obstacles = tuple(
        ObstacleDetection(float(b), float(d), float(w), float(c), team)
        for b, d, w, c, team in zip(
            rng.uniform(-math.pi, math.pi, no),
            d_o,
            rng.uniform(0.02, 0.6, no),
            rng.uniform(-0.2, 1.2, no),
            rng.choice(np.array(["magenta", "cyan", None, "green"], dtype=object), no),
            strict=True,
        )
    )
    return Detections(t, balls=balls, obstacles=obstacles)


def _models() -> list[SensorModel]:
    shipped = SensorModel.shipped()
    d = shipped.ball_sigma_d
    tangential = dataclasses.replace(
        shipped,
        ball_tangential_m=tuple(0.01 + 0.02 * x for x in d),
        obstacle_tangential_m=tuple(0.03 + 0.01 * x for x in shipped.obstacle_sigma_d),
    )
    return [shipped, SensorModel.from_law((0.01, -0.01, 0.039), math.radians(1.0)), tangential]


@pytest.mark.parametrize("model", _models())
def test_kernel_rows_are_the_twins(model: SensorModel) -> None:
    rng = np.random.default_rng(7)
    field = FieldGeometry(load_field("persia2003"))
    cov = np.diag([4e-4, 9e-4, 1e-3])
    for k in range(60):
        det = _frame(rng, int(rng.integers(0, 24)), int(rng.integers(0, 45)))
        pose = [float(rng.uniform(-6, 6)), float(rng.uniform(-4, 4)), float(rng.uniform(-4, 4))]
        given = field if k % 3 else None
        obs = observation_from_detections(
            3, 1, det, pose, cov, 0.9, (0.4, -0.3, 2.0), -1, (), COLOURS, 1.03, model, given
        )
        kept = det if given is None else reject_outside_field(det, pose, field, lines=False)
        p = obs.pose_fcs.tolist()
        balls, obstacles = sighting_rows_python(kept, *p, 0.5 * (4e-4 + 9e-4), 1e-3, model, COLOURS)
        assert obs.balls.tobytes() == balls.tobytes() and obs.balls.shape == balls.shape
        assert obs.obstacles.tobytes() == obstacles.tobytes()
        assert obs.obstacles.shape == obstacles.shape


def test_remainder_is_pythons() -> None:
    tau = 2 * math.pi
    rng = np.random.default_rng(2)
    xs = [*rng.uniform(-20, 20, 2000).tolist(), *rng.uniform(-1e6, 1e6, 200).tolist()]
    xs += [k * math.pi for k in range(-15, 16)] + [-0.0, 0.0, 1e300, -5e-324]
    for x in xs:
        want, got = math.remainder(x, tau), _remainder(x, tau)
        assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), x


def test_the_field_drops_what_reject_outside_field_drops() -> None:
    field = FieldGeometry(load_field("persia2003"))
    # A ball 5 m ahead of a robot 1 m from the end line: outside; one 1 m ahead: inside.
    det = Detections(
        0.0,
        balls=(BallDetection(0.0, 5.0), BallDetection(0.0, 1.0)),
        obstacles=(ObstacleDetection(0.0, 5.0, 0.5), ObstacleDetection(math.pi, 2.0, 0.5)),
    )
    pose = [field.half_length - 1.0, 0.0, 0.0]
    obs = observation_from_detections(0, 0, det, pose, np.eye(3) * 1e-4, field=field)
    assert obs.balls[:, 2].tolist() == [1.0] and obs.obstacles[:, 2].tolist() == [2.0]
    with pytest.raises(PoseError, match="finite"):
        observation_from_detections(0, 0, det, [math.nan, 0, 0], np.eye(3), field=field)


def test_declined_frames_go_to_the_twin() -> None:
    # A bearing of inf: the twin's math.remainder says so (the kernel declines the frame).
    det = Detections(0.0, balls=(BallDetection(math.inf, 1.0),))
    with pytest.raises(ValueError, match="math domain"):
        observation_from_detections(0, 0, det, [0, 0, 0], np.eye(3) * 1e-4)
    # Not numbers at all: the twin's TypeError.
    det = Detections(0.0, balls=(BallDetection("north", 1.0),))  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        observation_from_detections(0, 0, det, [0, 0, 0], np.eye(3) * 1e-4)


def test_detections_arrays() -> None:
    det = Detections(
        0.0,
        balls=(BallDetection(0.5, 2.0, 0.45),),
        obstacles=(
            ObstacleDetection(-1.0, 3.0, 0.4, 0.9, "cyan"),
            ObstacleDetection(2.0, 1.0, 0.5),
        ),
    )
    assert det.ball_array.tolist() == [[0.5, 2.0, 0.45]]
    assert det.obstacle_array.tolist() == [[-1.0, 3.0, 0.4, 0.9], [2.0, 1.0, 0.5, 1.0]]
    assert not det.ball_array.flags.writeable and not det.obstacle_array.flags.writeable
    assert Detections(1.0).ball_array.shape == (0, 3)
    assert Detections(1.0).obstacle_array.shape == (0, 4)
    rows = np.array([[0.5, 2.0, 0.45]])
    seeded = with_arrays(
        Detections(0.0, balls=(BallDetection(0.5, 2.0, 0.45),)), rows, np.zeros((0, 4))
    )
    assert seeded.ball_array is rows and not rows.flags.writeable
    # A changed copy builds its own arrays from its objects.
    assert dataclasses.replace(seeded, balls=()).ball_array.shape == (0, 3)
