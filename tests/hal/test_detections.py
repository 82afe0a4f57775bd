"""Frames made from rows (``hal.detections.from_rows``): their ball and obstacle objects are
made when first read, and are then what the constructors make."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np

from omnisoccer.hal.codec import hal_codec
from omnisoccer.hal.detections import (
    BallDetection,
    Detections,
    GoalDetection,
    ObstacleDetection,
    from_rows,
)

COLOURS = ("magenta", "cyan")


def _pair() -> tuple[Detections, Detections]:
    """The same frame made from rows and by the constructors."""
    goals = (GoalDetection("yellow", 0.5, -0.5, 1.0, False, True),)
    lines = np.array([[1.0, 2.0], [3.0, -1.5]])
    balls = np.array([[0.25, 2.5, 0.9], [-3.0, 7.0, 0.3]])
    obstacles = np.array([[1.0, 3.0, 0.5, 1.0], [-2.0, 1.5, 0.52, 1.0], [0.1, 4.0, 0.6, 1.0]])
    codes = np.array([1.0, -1.0, 0.0])
    lazy = from_rows(2.0, goals, lines, balls, obstacles, codes, COLOURS)
    built = Detections(
        2.0,
        balls=(BallDetection(0.25, 2.5, 0.9), BallDetection(-3.0, 7.0, 0.3)),
        goals=goals,
        obstacles=(
            ObstacleDetection(1.0, 3.0, 0.5, 1.0, "cyan"),
            ObstacleDetection(-2.0, 1.5, 0.52, 1.0, None),
            ObstacleDetection(0.1, 4.0, 0.6, 1.0, "magenta"),
        ),
        line_points_rcs=lines,
    )
    return lazy, built


def _fields(det: Detections) -> list:
    out = []
    for f in dataclasses.fields(Detections):
        v = getattr(det, f.name)
        if isinstance(v, np.ndarray):
            v = (v.shape, v.tobytes())
        else:
            v = [(type(o), vars(o)) for o in v] if isinstance(v, tuple) else v
        out.append((f.name, v))
    return out


def test_from_rows_objects_are_the_constructors() -> None:
    lazy, built = _pair()
    assert "balls" not in vars(lazy) and "obstacles" not in vars(lazy)  # not made yet
    assert lazy.team_codes(COLOURS).tolist() == built.team_codes(COLOURS).tolist()
    assert lazy.team_codes(("cyan",)).tolist() == [0.0, -1.0, -1.0]
    assert _fields(lazy) == _fields(built)  # names, values and types of every object
    assert lazy.balls is lazy.balls  # made once, then kept
    for a in ("ball_array", "obstacle_array"):
        assert np.array_equal(getattr(lazy, a), getattr(built, a))
        assert not getattr(lazy, a).flags.writeable
    # The class still gives the fields' defaults; a constructed frame keeps its own.
    assert Detections.balls == () and Detections.obstacles == ()
    assert Detections(0.0).balls == () and Detections(0.0).obstacles == ()


def test_from_rows_frames_copy_pickle_replace_and_encode() -> None:
    _, built = _pair()
    codec = hal_codec()
    for made in (lambda d: d, pickle.loads, copy.copy, copy.deepcopy):
        lazy, _ = _pair()
        frame = made(pickle.dumps(lazy)) if made is pickle.loads else made(lazy)
        assert _fields(frame) == _fields(built)
        assert codec.encode(_pair()[0]) == codec.encode(built)
    lazy, _ = _pair()
    moved = dataclasses.replace(lazy, t=3.0)
    assert moved.t == 3.0 and _fields(moved)[1:] == _fields(built)[1:]
    assert repr(_pair()[0]).replace("\n", "") == repr(built).replace("\n", "")
