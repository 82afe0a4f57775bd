"""Kickers: which one to use for a direction, and whether the ball sits in one's mouth.

A robot with kickers at body angles k_j (rad, RCS) and heading theta kicks towards field
direction d with the kicker that needs the least rotation ``wrap(d - theta - k_j)``. With the
paper's three kickers at 0, 120 and 240 deg that rotation is never more than 60 deg; a one-head
robot may need up to 180 deg.

A kicker's mouth is the patch in front of it where the ball touches the body: the ball's centre
at ``radius + ball_radius`` (up to ``mouth_depth`` more) along the kicker's axis and within
``mouth_width / 2`` across it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.core.geometry import wrap_pi


class KickChoice(NamedTuple):
    """The kicker to use (index), the rotation it needs first (rad, CCW positive) and the
    heading (rad, FCS) the robot must take. (A named tuple: several are made per robot and
    cycle, and it is the cheapest immutable record.)"""

    kicker: int
    rotation: float
    heading: float


@dataclass(frozen=True)
class KickerLayout:
    """Kicker directions ``angles`` (k,) in rad (RCS), body radius and mouth size (m)."""

    angles: NDArray[np.float64]
    body_radius: float
    mouth_depth: float
    mouth_width: float
    speed_max: float

    @classmethod
    def from_config(cls, robot: RobotConfig) -> KickerLayout:
        k = robot.kickers
        return cls(
            np.radians(k.angles_deg), robot.radius, k.mouth_depth, k.mouth_width, k.speed_max
        )

    def select(self, heading: float, direction: float) -> KickChoice:
        """The kicker needing the least rotation to kick towards ``direction`` (rad, FCS)."""
        # Plain floats: one to three kickers, called for every robot at every cycle, where
        # NumPy's per-call overhead is ten times the arithmetic.
        angles = self._angle_list
        turn = direction - heading
        best, rot, size = 0, math.inf, math.inf
        for j, a in enumerate(angles):
            r = wrap_pi(turn - a)
            if abs(r) < size:
                best, rot, size = j, r, abs(r)
        return KickChoice(best, rot, wrap_pi(direction - angles[best]))

    def max_rotation(self) -> float:
        """The largest rotation (rad) ever needed before a kick: half the widest gap."""
        return self._max_rotation

    @functools.cached_property
    def _max_rotation(self) -> float:
        a = np.sort(np.mod(self.angles, 2 * np.pi))
        gaps = np.diff(np.concatenate([a, [a[0] + 2 * np.pi]]))
        return float(np.max(gaps) / 2)

    def direction(self, heading: float, kicker: int) -> float:
        """The direction (rad, not wrapped) ``kicker`` points in for a robot at ``heading``."""
        return heading + self._angle_list[kicker]

    def mouth_reach(self, ball_radius: float) -> float:
        """A distance (m) from the robot's centre to the ball's beyond which no mouth holds
        it (a safe bound, not the tightest one: ``radius + ball_radius + depth + width``)."""
        return self.body_radius + ball_radius + self.mouth_depth + self.mouth_width

    @functools.cached_property
    def _angle_list(self) -> list[float]:
        """The kicker angles (rad) as floats, computed once."""
        return self.angles.tolist()

    @functools.cached_property
    def _axes(self) -> list[tuple[float, float]]:
        """``(cos, sin)`` of each kicker's angle, computed once (by NumPy, as before)."""
        return list(zip(np.cos(self.angles).tolist(), np.sin(self.angles).tolist(), strict=True))

    def ball_in_mouth(self, ball_rcs: ArrayLike, ball_radius: float) -> int:
        """Index of the kicker whose mouth holds the ball at ``ball_rcs`` (2,) (m), or -1."""
        # Plain floats (the same products and sums as the array version): the simulator asks
        # for every robot near the ball at every control tick.
        b0, b1 = np.asarray(ball_rcs, float).tolist()
        contact = self.body_radius + ball_radius
        for j, (c, s) in enumerate(self._axes):
            along = b0 * c + b1 * s
            across = -b0 * s + b1 * c
            if (
                along >= contact - 0.02
                and along <= contact + self.mouth_depth
                and abs(across) <= self.mouth_width / 2
            ):
                return j
        return -1
