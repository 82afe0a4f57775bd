"""The robot's own velocity from its free-wheel encoders, for the controllers' derivative term.

Per sensor frame: rim distances (m) since the last frame over the frame interval give rim
speeds, the kinematics give the body twist (RCS), the heading estimate rotates it into the
field frame, and a first-order low-pass with time constant ``tau`` (s) smooths quantisation::

    twist_fcs <- twist_fcs + (dt / (tau + dt)) (R(theta) W^+ (d_rim / dt) - twist_fcs)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization.odometry import EncoderWheels


class TwistEstimator:
    """Low-passed body velocity in the field frame from encoder frames.

    Args:
        wheels: the encoder set to use (free wheels on omni3).
        tau: low-pass time constant (s).
    """

    def __init__(self, wheels: EncoderWheels, tau: float = 0.02) -> None:
        self.wheels = wheels
        self.tau = tau
        self.twist_fcs = np.zeros(3)
        self._last: tuple[float, list[float]] | None = None
        self._inverse = wheels.geometry.inverse  # rim speeds -> twist_rcs (kinematics)
        self._free = wheels.source == "free"
        self._metres_per_tick = wheels.metres_per_tick

    def update(self, frame: SensorFrame, heading: float) -> NDArray[np.float64]:
        """Fold in one frame (already validated by localization); returns (3,) twist, FCS."""
        ticks = frame.free_ticks if self._free else frame.drive_ticks
        # Scalars, not 3-vectors: this runs per robot per control tick. (A count times the
        # distance per count is the same float as NumPy's int64 -> float64 product.)
        q = self._metres_per_tick
        rim = [n * q for n in ticks.tolist()]
        if self._last is not None:
            t0, rim0 = self._last
            dt = frame.t - t0
            if dt > 1e-6:
                rates = np.array([(a - b) / dt for a, b in zip(rim, rim0, strict=True)])
                # ndarray.dot makes the same BLAS call as @ at half the call overhead.
                u, v, w = self._inverse.dot(rates).tolist()
                c, s = math.cos(heading), math.sin(heading)
                a = dt / (self.tau + dt)
                vx, vy, om = self.twist_fcs.tolist()
                self.twist_fcs = np.array(
                    [
                        vx + a * (c * u - s * v - vx),
                        vy + a * (s * u + c * v - vy),
                        om + a * (w - om),
                    ]
                )
        self._last = (frame.t, rim)
        return self.twist_fcs
