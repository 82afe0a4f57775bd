"""The hardware interface every backend implements: one read verb, one write verb.

A robot's software sees its robot only through :class:`Hal`:

| direction | verb, field | message | Type (Unit) | clock, rate |
|---|---|---|---|---|
| in | ``read().frames`` | ``SensorFrame`` | encoder counts (int64), kickers | ``t`` (s), 200 Hz |
| in | ``read().detections`` | ``Detections`` | bearings (rad, RCS), ranges (m) | ``t`` (s), 30 Hz |
| in | ``read().images`` | ``CameraFrame`` | (H, W, 3) uint8 RGB, exposure (s) | ``t`` (s), 30 Hz |
| out | ``write(cmd)`` | ``ActuatorCommand`` | voltages (V), kicker, speed (m/s) | held |
| out | ``set_camera(s)`` | ``CameraSettings`` | exposure (s), gain, white balance | held |

- ``SensorFrame.t`` is the robot's clock (simulation time in simulation, the board's
  microsecond counter on a motor board); frames come one per control period, oldest first.
- ``Detections.t`` is the capture time on the same clock; a detection set arrives a camera
  latency after it (40 ms by default), so it is older than the frames read with it.
- ``CameraFrame.t`` likewise: a camera backend hands out images (the robot runs its vision
  pipeline on them), a backend that runs the camera model itself hands out detections.
- An ``ActuatorCommand`` has no time: the hardware holds its voltages until the next command
  and fires its kick once.

``read()`` never blocks: it hands out what arrived since the previous ``read()`` (possibly
nothing) and forgets it. A backend without a camera (a motor board) never reports detections
or images.
``write()`` sends one command; the caller writes once per batch of sensor frames.

Camera controls are optional: a backend whose camera the robot can set also has
``set_camera(settings)`` (:class:`CameraControl`); the camera holds the settings until the next
call and stamps every frame with the settings it was taken with (frames already in flight keep
the older ones). :func:`set_camera` sends settings to any HAL and says whether it took them.

Backends: the in-process simulator (:class:`omnisoccer.sim.hal.SimRobotHal`), the simulator over
the network (:class:`~omnisoccer.hal.network.NetworkHal`) and a serial motor and kicker board
(:class:`~omnisoccer.hal.serial_board.SerialBoard`). A camera joins any of them through
:class:`~omnisoccer.hal.camera_hal.CameraHal`, e.g. an OpenCV source
(:class:`~omnisoccer.hal.video.VideoCamera`) beside a motor board. A new backend needs only the
two methods; ``isinstance(x, Hal)`` checks that they exist.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from omnisoccer.hal.camera import CameraFrame, CameraSettings
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame


@dataclass(frozen=True, slots=True)
class HalInput:
    """What one :meth:`Hal.read` hands out: everything that arrived since the previous read.

    Attributes:
        frames: sensor frames, oldest first (empty if none arrived).
        detections: the camera's detection sets, oldest first, each stamped with its capture
            time (empty if none arrived, and always for a backend without a camera).
        images: the camera's images, oldest first, each stamped with its capture time (empty
            if none arrived, and always for a backend that reports detections instead).
    """

    frames: Sequence[SensorFrame] = ()
    detections: Sequence[Detections] = ()
    images: Sequence[CameraFrame] = ()


#: A read that found nothing.
NOTHING = HalInput()


@runtime_checkable
class Hal(Protocol):
    """A robot's hardware: sensor frames and detections in, actuator commands out (see the
    module table)."""

    def read(self) -> HalInput:
        """Everything that arrived since the previous read (never blocks)."""
        ...

    def write(self, command: ActuatorCommand) -> None:
        """Send one actuator command; the hardware holds it until the next."""
        ...


@runtime_checkable
class CameraControl(Protocol):
    """A HAL whose camera the robot can set (exposure, gain, white balance)."""

    def set_camera(self, settings: CameraSettings) -> None:
        """Hold ``settings`` for the frames captured from now on."""
        ...


def set_camera(hal: object, settings: CameraSettings) -> bool:
    """Send ``settings`` to ``hal``'s camera if it has camera controls.

    Returns:
        Whether the HAL has camera controls (it took the settings).

    Raises:
        TypeError: ``settings`` is not a :class:`~omnisoccer.hal.camera.CameraSettings`.
    """
    if not isinstance(settings, CameraSettings):
        raise TypeError(f"set_camera: need CameraSettings, got {type(settings).__name__}")
    control = getattr(hal, "set_camera", None)
    if control is None:
        return False
    control(settings)
    return True
