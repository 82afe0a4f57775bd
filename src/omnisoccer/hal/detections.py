"""What vision reports: the detection types shared by the image pipeline, the fast detection
model, self-localization and the world model.

All bearings are in rad in the robot frame (RCS: 0 along kicker 0, counter-clockwise positive);
distances are ground distances in m from the robot's centre (the mirror's axis).

A :class:`Detections` also gives its balls and obstacles as rows of numbers
(:attr:`Detections.ball_array`, :attr:`Detections.obstacle_array`, and the obstacles' teams as
indices into a list of marker colours, :meth:`Detections.team_codes`), for compiled consumers
(the world model's sightings): built from the objects on first use, or handed over by a
producer that had them as arrays already (:func:`with_arrays`, the fast detection model).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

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


@functools.cache
def _colour_index(colours: tuple[str, ...]) -> dict[str, float]:
    """Each colour's first index in ``colours``, as a float."""
    return {c: float(colours.index(c)) for c in colours}


def _frozen_rows(rows: list[tuple[float, ...]], columns: int) -> NDArray[np.float64]:
    """``rows`` as a read-only (k, columns) float64 array."""
    a = np.array(rows, dtype=np.float64).reshape(len(rows), columns)
    a.setflags(write=False)
    return a
