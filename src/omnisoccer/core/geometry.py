"""Planar geometry: angle wrapping, rotations and poses.

Frames (docs/architecture.md):
    FCS, field frame: origin at the centre spot, +x towards the opponent goal, +y to the left,
        heading counter-clockwise from +x.
    RCS, robot frame: +x along kicker 0, +y to the robot's left.

Worked example: a robot at (1, 2) with heading pi/2 faces +y of the field; a point at field
(1, 3) is 1 m straight ahead of it, i.e. at robot (1, 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def wrap_pi(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap an angle (rad) or array of angles to (-pi, pi].

    Args:
        angle: angle(s) in rad, any shape.

    Returns:
        The wrapped angle(s), same shape; a Python float for scalar input.
    """
    # Scalar fast path (~10^5 calls a match-second), a plain float tested first: cheapest.
    if type(angle) is float or isinstance(angle, float | int):
        return math.pi - (math.pi - angle) % math.tau
    a = np.asarray(angle, dtype=float)
    w = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return float(w) if w.ndim == 0 else w


def rotation(theta: float) -> NDArray[np.float64]:
    """The (2, 2) matrix that rotates a vector counter-clockwise by ``theta`` rad."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def rot_fcs_to_rcs(vec_fcs: ArrayLike, heading: float) -> NDArray[np.float64]:
    """Express a field-frame vector (..., 2) in the frame of a robot with ``heading`` rad."""
    v = np.asarray(vec_fcs, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], axis=-1)


def rot_rcs_to_fcs(vec_rcs: ArrayLike, heading: float) -> NDArray[np.float64]:
    """Express a robot-frame vector (..., 2) in the field frame, robot heading ``heading`` rad."""
    return rot_fcs_to_rcs(vec_rcs, -heading)


@dataclass(frozen=True)
class Pose:
    """A planar pose in the field frame: position (m) and heading (rad, wrapped)."""

    x: float
    y: float
    theta: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "theta", wrap_pi(self.theta))

    def as_array(self) -> NDArray[np.float64]:
        """The pose as a (3,) array ``[x, y, theta]``."""
        return np.array([self.x, self.y, self.theta])

    def point_to_rcs(self, point_fcs: ArrayLike) -> NDArray[np.float64]:
        """A field point (..., 2) seen from this pose, in the robot frame (m)."""
        p = np.asarray(point_fcs, dtype=float) - np.array([self.x, self.y])
        return rot_fcs_to_rcs(p, self.theta)

    def point_to_fcs(self, point_rcs: ArrayLike) -> NDArray[np.float64]:
        """A robot-frame point (..., 2) in the field frame (m)."""
        return rot_rcs_to_fcs(point_rcs, self.theta) + np.array([self.x, self.y])

    def compose(self, delta_rcs: Pose) -> Pose:
        """This pose moved by ``delta_rcs`` expressed in this pose's robot frame."""
        p = self.point_to_fcs([delta_rcs.x, delta_rcs.y])
        return Pose(float(p[0]), float(p[1]), self.theta + delta_rcs.theta)
