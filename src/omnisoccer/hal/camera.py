"""A camera image as the HAL hands it to the robot: the omni camera's frame and how it was taken.

A :class:`CameraFrame` comes from whatever camera backend a robot has: the simulator's renderer,
an OpenCV ``VideoCapture`` source on a real robot. The robot's vision pipeline turns it into
:class:`~omnisoccer.hal.detections.Detections`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class CameraFrameError(ValueError):
    """A camera frame that cannot be used: wrong type, shape or values (the message says which)."""


@dataclass(frozen=True)
class CameraFrame:
    """One image of a robot's omni camera.

    Attributes:
        image: (H, W, 3) uint8 RGB image as the sensor delivered it.
        t: capture time (s) on the robot's clock (the mid-exposure instant).
        robot: robot index in the match.
        seq: frame counter of the camera, +1 per frame it captured (a gap: frames dropped).
        exposure_s: exposure time (s) the frame was taken with.
        gain: analogue gain the frame was taken with (1 = none).

    Raises:
        CameraFrameError: an image that is not (H, W, 3) uint8, or a non-finite time or setting.
    """

    image: NDArray[np.uint8]
    t: float
    robot: int
    seq: int = 0
    exposure_s: float = 0.01
    gain: float = 1.0

    def __post_init__(self) -> None:
        img = self.image
        if not isinstance(img, np.ndarray) or img.dtype != np.uint8:
            kind = getattr(img, "dtype", type(img).__name__)
            raise CameraFrameError(f"CameraFrame.image: must be a uint8 array, got {kind}")
        if img.ndim != 3 or img.shape[2] != 3 or min(img.shape[:2]) < 8:
            raise CameraFrameError(
                f"CameraFrame.image: must have shape (H, W, 3), H, W >= 8, got {img.shape}"
            )
        for name in ("t", "exposure_s", "gain"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise CameraFrameError(f"CameraFrame.{name} = {v!r}: must be finite")
        if not (self.exposure_s > 0 and self.gain > 0):
            raise CameraFrameError(
                f"CameraFrame: exposure_s = {self.exposure_s}, gain = {self.gain}: must be > 0"
            )

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.image.shape[1], self.image.shape[0]
