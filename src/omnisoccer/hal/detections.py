"""What vision reports: the detection types shared by the image pipeline, the fast detection
model, self-localization and the world model.

All bearings are in rad in the robot frame (RCS: 0 along kicker 0, counter-clockwise positive);
distances are ground distances in m from the robot's centre (the mirror's axis).

A :class:`Detections` also gives its balls and obstacles as rows of numbers
(:attr:`Detections.ball_array`, :attr:`Detections.obstacle_array`, and the obstacles' teams as
indices into a list of marker colours, :meth:`Detections.team_codes`), for compiled consumers
(the world model's sightings): built from the objects on first use, or handed over by a
producer that had them as arrays already (:func:`with_arrays`). A producer that has only the
rows (the fast detection model) makes its frames with :func:`from_rows`: their ball and
obstacle objects are then made from the rows when first read, the same objects the
constructors make; on most frames nobody reads them (the sightings read the rows).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class BallDetection:
    """A ball seen at ``bearing`` (rad, RCS), ``distance`` (m, to the ball's ground point)."""

    bearing: float
    distance: float
    confidence: float = 1.0

    @property
    def position_rcs(self) -> NDArray[np.float64]:
        """(2,) the ball's ground position in the robot frame (m)."""
        return self.distance * np.array([np.cos(self.bearing), np.sin(self.bearing)])


@dataclass(frozen=True)
class GoalDetection:
    """A goal of ``colour`` whose posts are seen at two bearings (rad, RCS).

    ``left_bearing`` is the post further counter-clockwise as the robot sees it, ``right_bearing``
    the other, so the goal spans from right to left counter-clockwise. ``left_occluded`` /
    ``right_occluded`` say that a robot borders that side of the goal in the image, so that
    bearing may be the robot's edge rather than the post's (do not triangulate with it).
    """

    colour: str
    left_bearing: float
    right_bearing: float
    confidence: float = 1.0
    left_occluded: bool = False
    right_occluded: bool = False


@dataclass(frozen=True)
class ObstacleDetection:
    """An obstacle (robot) at ``bearing`` (rad, RCS), ``distance`` (m, to its near edge's centre
    line, i.e. its centre), ``width`` (m) across; ``team`` is its marker colour if seen."""

    bearing: float
    distance: float
    width: float
    confidence: float = 1.0
    team: str | None = None

    @property
    def position_rcs(self) -> NDArray[np.float64]:
        """(2,) the obstacle's centre in the robot frame (m)."""
        return self.distance * np.array([np.cos(self.bearing), np.sin(self.bearing)])


@dataclass(frozen=True)
class Detections:
    """Everything one camera frame yielded, captured at time ``t`` (s).

    ``line_points_rcs`` is a (k, 2) array of white field-line points in the robot frame (m).
    """

    t: float
    balls: tuple[BallDetection, ...] = ()
    goals: tuple[GoalDetection, ...] = ()
    obstacles: tuple[ObstacleDetection, ...] = ()
    line_points_rcs: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))

    @functools.cached_property
    def ball_array(self) -> NDArray[np.float64]:
        """(k, 3) read-only, one row per ball: ``[bearing (rad, RCS), distance (m),
        confidence]``."""
        return _frozen_rows([(b.bearing, b.distance, b.confidence) for b in self.balls], 3)

    @functools.cached_property
    def obstacle_array(self) -> NDArray[np.float64]:
        """(k, 4) read-only, one row per obstacle: ``[bearing (rad, RCS), distance (m),
        width (m), confidence]`` (the team marker stays on the objects)."""
        return _frozen_rows(
            [(o.bearing, o.distance, o.width, o.confidence) for o in self.obstacles], 4
        )

    def team_codes(self, colours: tuple[str, ...]) -> NDArray[np.float64]:
        """(k,) read-only, each obstacle's team as the index (a float) of its marker colour's
        first place in ``colours``; -1.0 for no marker or a colour not in ``colours``."""
        held = self.__dict__.get("_team_codes")
        if held is not None and (held[0] is colours or held[0] == colours):
            return held[1]
        index = _colour_index(colours)
        codes = np.array([index.get(o.team, -1.0) for o in self.obstacles], np.float64)
        codes.setflags(write=False)
        self.__dict__["_team_codes"] = (colours, codes)
        return codes


def with_arrays(
    detections: Detections,
    ball_array: NDArray[np.float64],
    obstacle_array: NDArray[np.float64],
    team_codes: tuple[tuple[str, ...], NDArray[np.float64]] | None = None,
) -> Detections:
    """``detections`` with its :attr:`~Detections.ball_array` and
    :attr:`~Detections.obstacle_array` set to the given rows, which must be the values of its
    objects in their order (a producer that built the objects from these arrays), as C-ordered
    float64 arrays, and (``team_codes``: ``(colours, codes)``) what its
    :meth:`~Detections.team_codes` of ``colours`` is, (k,) float64; they are made read-only."""
    ball_array.setflags(write=False)
    obstacle_array.setflags(write=False)
    detections.__dict__.update(ball_array=ball_array, obstacle_array=obstacle_array)
    if team_codes is not None:
        team_codes[1].setflags(write=False)
        detections.__dict__["_team_codes"] = team_codes
    return detections


def from_rows(
    t: float,
    goals: tuple[GoalDetection, ...],
    line_points_rcs: NDArray[np.float64],
    ball_array: NDArray[np.float64],
    obstacle_array: NDArray[np.float64],
    team_codes: NDArray[np.float64],
    colours: tuple[str, ...],
) -> Detections:
    """The :class:`Detections` captured at ``t`` (s) with ``goals`` and ``line_points_rcs``,
    whose balls are the rows of ``ball_array`` (k, 3) and whose obstacles are those of
    ``obstacle_array`` (k, 4) (:attr:`~Detections.ball_array`, :attr:`~Detections.obstacle_array`
    columns, C-ordered float64), each obstacle's team ``team_codes`` (k,) as
    :meth:`~Detections.team_codes` of ``colours`` gives it (its colour's first index in
    ``colours``; -1.0: none). The arrays become the frame's own, read-only; its ball and
    obstacle objects are made from them when first read (:class:`_FromRows`), and are then
    what the constructors make of the rows' values."""
    ball_array.setflags(write=False)
    obstacle_array.setflags(write=False)
    team_codes.setflags(write=False)
    return made_frozen(  # its balls and obstacles left out: made when read
        Detections,
        {
            "t": t,
            "goals": goals,
            "line_points_rcs": line_points_rcs,
            "ball_array": ball_array,
            "obstacle_array": obstacle_array,
            "_team_codes": (colours, team_codes),
        },
    )


class _FromRows:
    """The ``balls`` or ``obstacles`` field of a :func:`from_rows` frame: ``make`` of the
    frame's dict (its rows) on first read, then kept in that dict. A frame made by the
    constructor holds its own in its dict, which is read first (this descriptor has no
    ``__set__``); on the class it is the field's default, ``()``."""

    def __init__(self, name: str, make: Callable[[dict[str, Any]], tuple]) -> None:
        self.name, self.make = name, make

    def __get__(self, obj: Detections | None, owner: type | None = None) -> tuple:
        if obj is None:
            return ()
        made = obj.__dict__[self.name] = self.make(obj.__dict__)
        return made


def _balls_of_rows(held: dict[str, Any]) -> tuple[BallDetection, ...]:
    """The balls of a :func:`from_rows` frame (``held``: its dict), one per row."""
    return tuple(
        [
            made_frozen(BallDetection, {"bearing": b, "distance": d, "confidence": c})
            for b, d, c in held["ball_array"].tolist()
        ]
    )


def _obstacles_of_rows(held: dict[str, Any]) -> tuple[ObstacleDetection, ...]:
    """The obstacles of a :func:`from_rows` frame (``held``: its dict), one per row, each
    one's team the colour its team code names (-1: none)."""
    colours, codes = held["_team_codes"]
    rows = zip(held["obstacle_array"].tolist(), codes.tolist(), strict=True)
    return tuple(
        [
            made_frozen(
                ObstacleDetection,
                {
                    "bearing": b,
                    "distance": d,
                    "width": w,
                    "confidence": c,
                    "team": colours[int(k)] if k >= 0 else None,
                },
            )
            for (b, d, w, c), k in rows
        ]
    )


Detections.balls = _FromRows("balls", _balls_of_rows)  # type: ignore[assignment]
Detections.obstacles = _FromRows("obstacles", _obstacles_of_rows)  # type: ignore[assignment]


def made_frozen(cls: type, fields: dict[str, Any]) -> Any:
    """An instance of the frozen dataclass ``cls`` (one without ``__post_init__``) holding
    ``fields`` in its dict: its fields by name (every one, but those a :func:`from_rows`
    frame makes when read), and any values cached beside them. That is what its constructor
    makes, without the constructor's per-field ``object.__setattr__``, which costs more than
    the rest of unpacking a frame's detections."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


@functools.cache
def _colour_index(colours: tuple[str, ...]) -> dict[str, float]:
    """Each colour's first index in ``colours``, as a float."""
    return {c: float(colours.index(c)) for c in colours}


def _frozen_rows(rows: list[tuple[float, ...]], columns: int) -> NDArray[np.float64]:
    """``rows`` as a read-only (k, columns) float64 array."""
    a = np.array(rows, dtype=np.float64).reshape(len(rows), columns)
    a.setflags(write=False)
    return a
