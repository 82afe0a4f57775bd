"""The hardware interface's two messages: sensor frames in, actuator commands out.

The robot-side code sees the robot only through these; the simulator is one backend, a serial
motor board would be another.
"""

from __future__ import annotations

from collections.abc import Sequence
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


@dataclass(frozen=True)
class SensorFrames:
    """Every robot's sensor frame of one instant as arrays: the in-process fast path beside
    :class:`SensorFrame` (one backend samples all robots at once, one process reads them all);
    :meth:`frame` is robot ``i``'s :class:`SensorFrame`, the same numbers.

    Attributes:
        t: sample time (s).
        drive_ticks: (N, w) cumulative drive-wheel encoder counts (int64); robot ``i``'s are
            its first ``n_drive[i]`` columns.
        free_ticks: (N, f) cumulative free-wheel encoder counts (int64); robot ``i``'s first
            ``n_free[i]`` columns (none without free wheels).
        n_drive: (N,) each robot's number of drive wheels.
        n_free: (N,) each robot's number of free wheels.
        kicker_ready: (N,) each robot's (k,) kicker readiness.
        ball_in_mouth: (N,) each robot's kicker holding the ball, or -1.
    """

    t: float
    drive_ticks: NDArray[np.int64]
    free_ticks: NDArray[np.int64]
    n_drive: Sequence[int]
    n_free: Sequence[int]
    kicker_ready: Sequence[NDArray[np.bool_]]
    ball_in_mouth: Sequence[int]

    def __len__(self) -> int:
        return len(self.n_drive)

    def frame(self, robot: int) -> SensorFrame:
        """Robot ``robot``'s :class:`SensorFrame` (its ticks are views of the arrays)."""
        return SensorFrame(
            t=self.t,
            robot=robot,
            drive_ticks=self.drive_ticks[robot, : self.n_drive[robot]],
            free_ticks=self.free_ticks[robot, : self.n_free[robot]],
            kicker_ready=self.kicker_ready[robot],
            ball_in_mouth=self.ball_in_mouth[robot],
        )
