"""The hardware interface's two messages: sensor frames in, actuator commands out.

The robot-side code sees the robot only through these; the simulator is one backend, a serial
motor board would be another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class SensorFrame:
    """One sample of a robot's proprioceptive sensors.

    Attributes:
        t: sample time (s), as the robot's clock stamps it (may carry timing jitter).
        robot: robot index in the match.
        drive_ticks: (n,) cumulative encoder counts of the drive wheels (int64).
        free_ticks: (m,) cumulative encoder counts of the free odometry wheels (empty if none).
        kicker_ready: (k,) whether each kicker is charged.
        ball_in_mouth: index of the kicker whose mouth holds the ball, or -1.
    """

    t: float
    robot: int
    drive_ticks: NDArray[np.int64]
    free_ticks: NDArray[np.int64]
    kicker_ready: NDArray[np.bool_]
    ball_in_mouth: int


@dataclass(frozen=True)
class ActuatorCommand:
    """What a robot asks of its hardware until the next command.

    Attributes:
        voltages: (n,) drive motor voltages (V); the hardware clips them to its supply.
        kick: index of the kicker to fire now, or -1 for none.
        kick_speed: ball speed to kick at (m/s), clipped to the kicker's maximum.
    """

    voltages: NDArray[np.float64]
    kick: int = -1
    kick_speed: float = 0.0
