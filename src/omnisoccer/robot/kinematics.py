"""Wheel kinematics for any number of omni wheels at any angles, and for differential drive.

A wheel i sits at ``p_i`` (m, RCS) and rolls along the unit vector ``d_i``. Its rim speed for a
body twist ``(vx, vy, omega)`` (m/s, m/s, rad/s, RCS) is the velocity of its contact point along
``d_i``::

    v_i = d_i . (vx, vy) + (p_i x d_i) * omega          (p x d = px*dy - py*dx)

Stacked over the wheels this is ``v = W @ twist`` with the Jacobian ``W`` (n, 3). For omni
wheels on a circle of radius L at angles t_i, d_i = (-sin t_i, cos t_i) and p_i x d_i = L, which
is the paper's model (Kalmar-Nagy et al. 2004); summed over three wheels 120 deg apart the
translational parts cancel and sum(v_i) = 3 L omega.

The inverse is exact for three independent wheels and least squares (pseudo-inverse) for more;
for a differential drive (rank 2) it gives the twist with vy = 0.

Field-frame twists are rotated by the heading: ``twist_rcs = R(-theta) twist_fcs``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import FreeWheelsConfig, WheelsConfig


@dataclass(frozen=True)
class WheelGeometry:
    """Where the wheels are and which way they roll.

    Attributes:
        positions: (n, 2) wheel contact points in the robot frame (m).
        directions: (n, 2) unit rolling directions in the robot frame.
        radius: wheel radius (m).
        jacobian: (n, 3) ``W`` with rim speeds ``v = W @ twist_rcs``.
        inverse: (3, n) pseudo-inverse of ``W``.
    """

    positions: NDArray[np.float64]
    directions: NDArray[np.float64]
    radius: float
    jacobian: NDArray[np.float64] = field(init=False, repr=False)
    inverse: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p, d = np.asarray(self.positions, float), np.asarray(self.directions, float)
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        w = np.column_stack([d[:, 0], d[:, 1], p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0]])
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "directions", d)
        object.__setattr__(self, "jacobian", w)
        object.__setattr__(self, "inverse", np.linalg.pinv(w))

    @property
    def n(self) -> int:
        """Number of wheels."""
        return len(self.positions)

    @classmethod
    def on_circle(
        cls,
        angles: ArrayLike,
        distance: float,
        radius: float,
        drive_dirs: ArrayLike | None = None,
    ) -> WheelGeometry:
        """Wheels at ``angles`` (rad, RCS) on a circle of ``distance`` (m).

        ``drive_dirs`` (rad) default to tangential (angle + pi/2), i.e. omni wheels.
        """
        t = np.asarray(angles, dtype=float)
        b = t + np.pi / 2 if drive_dirs is None else np.asarray(drive_dirs, dtype=float)
        pos = distance * np.column_stack([np.cos(t), np.sin(t)])
        return cls(pos, np.column_stack([np.cos(b), np.sin(b)]), radius)

    @classmethod
    def from_config(cls, cfg: WheelsConfig | FreeWheelsConfig) -> WheelGeometry:
        """The drive wheels or the free encoder wheels of a robot preset."""
        dirs = getattr(cfg, "drive_dirs_deg", None)
        return cls.on_circle(
            np.radians(cfg.angles_deg),
            cfg.distance,
            cfg.radius,
            None if dirs is None else np.radians(dirs),
        )


def wheel_speeds_from_twist(twist_rcs: ArrayLike, geometry: WheelGeometry) -> NDArray[np.float64]:
    """Rim speeds (..., n) in m/s for body twists (..., 3) ``(vx, vy, omega)`` in the RCS."""
    return np.asarray(twist_rcs, dtype=float) @ geometry.jacobian.T


def twist_from_wheel_speeds(speeds: ArrayLike, geometry: WheelGeometry) -> NDArray[np.float64]:
    """Body twists (..., 3) in the RCS from rim speeds (..., n) (m/s); least squares for n > 3."""
    return np.asarray(speeds, dtype=float) @ geometry.inverse.T


def twist_fcs_to_rcs(twist_fcs: ArrayLike, heading: ArrayLike) -> NDArray[np.float64]:
    """Rotate twists (..., 3) from the field frame into the frame of robots with ``heading``."""
    t = np.asarray(twist_fcs, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([c * t[..., 0] + s * t[..., 1], -s * t[..., 0] + c * t[..., 1], t[..., 2]], -1)


def twist_rcs_to_fcs(twist_rcs: ArrayLike, heading: ArrayLike) -> NDArray[np.float64]:
    """Rotate twists (..., 3) from the robot frame (robot heading ``heading``) to the field."""
    return twist_fcs_to_rcs(twist_rcs, -np.asarray(heading, dtype=float))


def wheel_speeds_from_twist_fcs(
    twist_fcs: ArrayLike, heading: ArrayLike, geometry: WheelGeometry
) -> NDArray[np.float64]:
    """Rim speeds (..., n) for field-frame twists (..., 3) of robots with ``heading`` (rad)."""
    return wheel_speeds_from_twist(twist_fcs_to_rcs(twist_fcs, heading), geometry)


def twist_fcs_from_wheel_speeds(
    speeds: ArrayLike, heading: ArrayLike, geometry: WheelGeometry
) -> NDArray[np.float64]:
    """Field-frame twists (..., 3) from rim speeds (..., n) of robots with ``heading`` (rad)."""
    return twist_rcs_to_fcs(twist_from_wheel_speeds(speeds, geometry), heading)


# ------------------------------------------------------------ differential drive, closed form
def diff_wheel_speeds(v: ArrayLike, omega: ArrayLike, half_track: float) -> NDArray[np.float64]:
    """(..., 2) rim speeds ``(left, right)`` (m/s) of a differential drive.

    Args:
        v: forward speed (m/s).
        omega: turn rate (rad/s, CCW).
        half_track: distance from the centre to each wheel (m).
    """
    v, omega = np.asarray(v, float), np.asarray(omega, float)
    return np.stack([v - half_track * omega, v + half_track * omega], axis=-1)


def diff_twist(speeds: ArrayLike, half_track: float) -> NDArray[np.float64]:
    """(..., 2) ``(v, omega)`` of a differential drive from rim speeds ``(left, right)``."""
    s = np.asarray(speeds, float)
    return np.stack([(s[..., 0] + s[..., 1]) / 2, (s[..., 1] - s[..., 0]) / (2 * half_track)], -1)
