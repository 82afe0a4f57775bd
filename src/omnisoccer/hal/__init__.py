"""Hardware abstraction: what a robot's software sees of its robot.

The interface
    Hal, HalInput, NOTHING                 (one read verb, one write verb: see hal.protocol)
    CameraControl, set_camera              (optional: the robot sets its camera)
Messages (the robot-side interface types)
    SensorFrame, ActuatorCommand                       (sensor frames in, commands out)
    Detections, BallDetection, GoalDetection, ObstacleDetection   (what the camera reported)
    CameraFrame, CameraFrameError                      (what the camera saw)
    CameraSettings, CameraSettingsError                (how the camera takes it)
Backends
    HalServer, NetworkHal, HAL_SERVER_ID   (the simulator over the network; ``hal_codec``)
    SerialBoard                            (a motor and kicker board on a serial line)
    VideoCamera                            (a camera on any OpenCV source: device, file, URL)
    CameraHal, FrameSource                 (a backend plus a camera's images: one Hal)
    (the in-process simulator's is ``sim.hal.SimHal``: it needs the simulator)
"""

from omnisoccer.hal.camera import (
    CameraFrame,
    CameraFrameError,
    CameraSettings,
    CameraSettingsError,
)
from omnisoccer.hal.camera_hal import CameraHal, FrameSource
from omnisoccer.hal.codec import hal_codec
from omnisoccer.hal.detections import BallDetection, Detections, GoalDetection, ObstacleDetection
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.network import HAL_SERVER_ID, HalServer, NetworkHal
from omnisoccer.hal.protocol import NOTHING, CameraControl, Hal, HalInput, set_camera
from omnisoccer.hal.serial_board import SerialBoard
from omnisoccer.hal.video import VideoCamera

# Grouped in the docstring above; sorted here (ruff RUF022).
__all__ = [
    "HAL_SERVER_ID",
    "NOTHING",
    "ActuatorCommand",
    "BallDetection",
    "CameraControl",
    "CameraFrame",
    "CameraFrameError",
    "CameraHal",
    "CameraSettings",
    "CameraSettingsError",
    "Detections",
    "FrameSource",
    "GoalDetection",
    "Hal",
    "HalInput",
    "HalServer",
    "NetworkHal",
    "ObstacleDetection",
    "SensorFrame",
    "SerialBoard",
    "VideoCamera",
    "hal_codec",
    "set_camera",
]
