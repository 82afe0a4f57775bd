"""Hardware abstraction: what a robot's software sees of its robot.

Messages (the robot-side interface types)
    SensorFrame, ActuatorCommand                       (sensor frames in, commands out)
    Detections, BallDetection, GoalDetection, ObstacleDetection   (what the camera reported)
Backends
    HalServer, NetworkHal, HAL_SERVER_ID   (the simulator over the network; ``hal_codec``)
    SerialBoard                            (a motor and kicker board on a serial line)
"""

from omnisoccer.hal.codec import hal_codec
from omnisoccer.hal.detections import BallDetection, Detections, GoalDetection, ObstacleDetection
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.network import HAL_SERVER_ID, HalServer, NetworkHal
from omnisoccer.hal.serial_board import SerialBoard

# Grouped in the docstring above; sorted here (ruff RUF022).
__all__ = [
    "HAL_SERVER_ID",
    "ActuatorCommand",
    "BallDetection",
    "Detections",
    "GoalDetection",
    "HalServer",
    "NetworkHal",
    "ObstacleDetection",
    "SensorFrame",
    "SerialBoard",
    "hal_codec",
]
