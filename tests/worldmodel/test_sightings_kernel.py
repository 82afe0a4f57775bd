"""The compiled sighting rows against their readable twin, to the bit: the outside-field
rejection, the nearest rows of a crowded frame, the sigma look-ups (with and without
tangential tables, a partly hidden ball), the bearing's wrap; the whole message against
``observation_python``; the row check against the message's; and the frames it declines."""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection, with_arrays
from omnisoccer.net.messages import MAX_BALLS, MAX_OBSTACLES, MessageError, _check_rows
from omnisoccer.vision.filters import FIELD_MARGIN_M, PoseError, field_box, reject_outside_field
from omnisoccer.worldmodel import sightings
from omnisoccer.worldmodel.sensor import SensorModel
from omnisoccer.worldmodel.sightings import (
    _remainder,
    _rows_valid,
    observation_from_detections,
    observation_python,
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
    # Team codes: each obstacle's marker's first place in the colours, -1.0 none or other.
    assert det.team_codes(("magenta", "cyan")).tolist() == [1.0, -1.0]
    assert det.team_codes(("cyan", "cyan")).tolist() == [0.0, -1.0]
    assert det.team_codes(("magenta",)).tolist() == [-1.0, -1.0]
    assert not det.team_codes(("cyan",)).flags.writeable
    assert Detections(1.0).team_codes(("cyan",)).shape == (0,)
    rows = np.array([[0.5, 2.0, 0.45]])
    seeded = with_arrays(
        Detections(0.0, balls=(BallDetection(0.5, 2.0, 0.45),)), rows, np.zeros((0, 4))
    )
    assert seeded.ball_array is rows and not rows.flags.writeable
    codes = np.array([0.0])
    handed = with_arrays(
        Detections(0.0, obstacles=(ObstacleDetection(0.0, 1.0, 0.5, team="cyan"),)),
        np.zeros((0, 3)),
        np.array([[0.0, 1.0, 0.5, 1.0]]),
        (("cyan", "magenta"), codes),
    )
    assert handed.team_codes(("cyan", "magenta")) is codes and not codes.flags.writeable
    assert handed.team_codes(("magenta", "cyan")).tolist() == [1.0]  # other colours: built
    # A changed copy builds its own arrays from its objects.
    assert dataclasses.replace(seeded, balls=()).ball_array.shape == (0, 3)


def _fields_of(obs) -> list:
    """Every field of ``obs``, arrays as (shape, bytes, writeable)."""
    out = []
    for f in dataclasses.fields(obs):
        v = getattr(obs, f.name)
        if isinstance(v, np.ndarray):
            v = (v.shape, v.tobytes(), v.flags.writeable, v.flags.c_contiguous)
        out.append((f.name, v))
    return out


@pytest.mark.parametrize("model", _models())
def test_compiled_observation_is_the_twins(model: SensorModel, monkeypatch) -> None:
    """The whole message, field by field to the bit, against ``observation_python``: with
    and without a field and a pose time, read-only and writable covariances, headings
    that wrap, a robot on the line (every one of them built by the compiled path)."""
    declined: list[int] = []
    monkeypatch.setattr(
        sightings, "observation_python", lambda *a: declined.append(1) or observation_python(*a)
    )
    rng = np.random.default_rng(11)
    field = FieldGeometry(load_field("persia2003"))
    for k in range(80):
        det = _frame(rng, int(rng.integers(0, 20)), int(rng.integers(0, 40)), t=2.0)
        pose = np.array([rng.uniform(-7, 7), rng.uniform(-5, 5), rng.uniform(-7, 7)])
        if k % 7 == 0:
            pose[0] = field.half_length  # on the end line
        pose.setflags(write=bool(k % 2))
        cov = np.diag(rng.uniform(-1e-5, 2e-3, 3)) + 1e-5
        cov.setflags(write=bool(k % 3))
        vel = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-4, 4)])
        pose_t = (None, 2.0, 2.04, 1.97)[k % 4]
        given = field if k % 5 else None
        args = (3, 1, det, pose, cov, 0.7, vel, 2, (1, 0, True), COLOURS, pose_t, model, given)
        fast = observation_from_detections(*args)
        twin = observation_python(*args)
        assert _fields_of(fast) == _fields_of(twin)
        assert fast.pose_fcs is not pose and fast.velocity_fcs is not vel
        assert (fast.pose_cov is cov) == (not cov.flags.writeable)  # read-only: kept
    assert not declined


def test_compiled_rows_check_is_the_messages() -> None:
    """``_rows_valid`` accepts the rows ``_check_rows`` accepts, boundary values and all."""
    rng = np.random.default_rng(5)
    edges = [0.0, -0.0, 1.0, -1.0, 2.0, 0.5, math.pi, -math.pi, 1e-300, -1e-300]
    edges += [math.nextafter(math.pi, 4.0), math.nextafter(1.0, 2.0), math.inf, math.nan]
    for columns, n_max in ((8, MAX_BALLS), (10, MAX_OBSTACLES)):
        for _ in range(3000):
            k = int(rng.integers(0, 4)) if rng.uniform() < 0.98 else n_max + 1
            rows = np.abs(rng.uniform(0.1, 0.9, (k, columns)))
            if columns == 10:
                rows[:, 9] = rng.choice([-1.0, 0.0, 1.0], k)
            for _ in range(int(rng.integers(0, 3))):
                if k:
                    rows[rng.integers(0, k), rng.integers(0, columns)] = rng.choice(edges)
            try:
                _check_rows(rows, n_max, "rows")
                valid = bool(np.isfinite(rows).all())
            except MessageError:
                valid = False
            assert _rows_valid(rows, n_max) == valid, rows


def test_the_compiled_fields_margin_is_field_boxs() -> None:
    default = inspect.signature(field_box).parameters["margin"].default
    assert default == FIELD_MARGIN_M
    assert inspect.signature(reject_outside_field).parameters["margin"].default == default


def test_observations_the_compiled_path_declines_get_the_twins_errors() -> None:
    """Not finite, out of range, or not the plain types: the twin's steps and the message's
    checks speak, as the constructor would."""
    det = Detections(0.5, balls=(BallDetection(0.0, 1.0),))
    with pytest.raises(MessageError, match=r"Observation.team = 2: must be 0 or 1"):
        observation_from_detections(0, 2, det, [0, 0, 0], np.eye(3) * 1e-4)
    with pytest.raises(MessageError, match=r"pose_confidence = nan"):
        observation_from_detections(0, 0, det, [0, 0, 0], np.eye(3) * 1e-4, math.nan)
    with pytest.raises(MessageError, match=r"Observation.velocity_fcs: not finite"):
        observation_from_detections(0, 0, det, [0, 0, 0], np.eye(3), 1.0, [0, math.inf, 0])
    with pytest.raises(MessageError, match=r"Observation.pose_cov: not finite"):
        observation_from_detections(0, 0, det, [0, 0, 0], np.eye(3) * math.nan)
    with pytest.raises(MessageError, match=r"pose_fcs: shape \(4,\), expected \(3,\)"):
        observation_from_detections(0, 0, Detections(0.5), [0, 0, 0, 0], np.eye(3))
    with pytest.raises(ValueError, match="math domain"):  # the heading's wrap
        observation_from_detections(0, 0, det, [0, 0, math.inf], np.eye(3), pose_t=1.0)
    three = ("cyan", "magenta", "green")  # a third colour's index is no team
    seen = Detections(0.5, obstacles=(ObstacleDetection(0.0, 1.0, 0.4, 1.0, "green"),))
    with pytest.raises(MessageError, match=r"Observation.obstacles\[0\]"):
        observation_from_detections(0, 0, seen, [0, 0, 0], np.eye(3), team_colours=three)
    # A read-only view of writable memory is copied, as the constructor copies it.
    producer = np.eye(3) * 1e-4
    view = producer[:]
    view.setflags(write=False)
    obs = observation_from_detections(0, 0, det, [0, 0, 0], view)
    assert obs.pose_cov is not view and obs.pose_cov.tobytes() == producer.tobytes()
