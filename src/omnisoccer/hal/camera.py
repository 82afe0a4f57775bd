"""A camera image as the HAL hands it to the robot: the omni camera's frame and how it was taken.

A :class:`CameraFrame` comes from whatever camera backend a robot has: the simulator's renderer,
an OpenCV ``VideoCapture`` source on a real robot. The robot's vision pipeline turns it into
:class:`~omnisoccer.hal.detections.Detections`.

:class:`CameraSettings` is what the robot sets on its camera (exposure, analogue gain,
white-balance gains), through a HAL that has camera controls
(:class:`~omnisoccer.hal.protocol.CameraControl`); every frame carries the settings it was
taken with. A pixel's value is proportional to the scene's radiance times
``exposure_s / REFERENCE_EXPOSURE_S * gain * white_balance[channel]`` (clipped at 255), so
the reference settings (10 ms, gain 1, white balance 1) give the image the camera's colours
were calibrated with. :func:`apply_to_capture` sets them on an OpenCV capture where its
driver supports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class CameraFrameError(ValueError):
    """A camera frame that cannot be used: wrong type, shape or values (the message says which)."""


class CameraSettingsError(ValueError):
    """Camera settings out of range or not finite (the message names the setting)."""


#: Exposure time (s) of the reference image: at 10 ms, gain 1 and white balance 1 a pixel
#: shows its material's reference colour.
REFERENCE_EXPOSURE_S = 0.01

#: Exposure range (s) of the omni camera: 50 us up to one 30 Hz frame period.
EXPOSURE_RANGE_S = (5e-5, 1.0 / 30.0)
#: Analogue gain range (1 = none; 16 = +24 dB).
GAIN_RANGE = (1.0, 16.0)
#: Range of each white-balance gain (per channel R, G, B).
WHITE_BALANCE_RANGE = (0.25, 4.0)


@dataclass(frozen=True, slots=True)
class CameraSettings:
    """What the robot sets on its camera.

    Attributes:
        exposure_s: exposure time (s), in :data:`EXPOSURE_RANGE_S`.
        gain: analogue gain (1 = none), in :data:`GAIN_RANGE`; the sensor's noise is
            amplified with it.
        white_balance: (R, G, B) gains, each in :data:`WHITE_BALANCE_RANGE`.

    Raises:
        CameraSettingsError: a setting that is not finite or out of its range (names it).
    """

    exposure_s: float = REFERENCE_EXPOSURE_S
    gain: float = 1.0
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        wb = tuple(self.white_balance)
        if len(wb) != 3:
            raise CameraSettingsError(
                f"CameraSettings.white_balance: need (R, G, B), got {self.white_balance!r}"
            )
        checks = (
            ("exposure_s", self.exposure_s, EXPOSURE_RANGE_S),
            ("gain", self.gain, GAIN_RANGE),
            *((f"white_balance[{k}]", v, WHITE_BALANCE_RANGE) for k, v in enumerate(wb)),
        )
        for name, v, (lo, hi) in checks:
            if not _finite_number(v) or not lo <= v <= hi:
                raise CameraSettingsError(
                    f"CameraSettings.{name} = {v!r}: must be finite, in [{lo:g}, {hi:g}]"
                )
        object.__setattr__(self, "white_balance", tuple(float(v) for v in wb))

    @property
    def exposure_product(self) -> float:
        """``exposure_s / REFERENCE_EXPOSURE_S * gain``: the image's brightness factor over
        the reference settings (1 = reference)."""
        return self.exposure_s / REFERENCE_EXPOSURE_S * self.gain

    def channel_gains(self) -> tuple[float, float, float]:
        """(R, G, B) factors of the pixel values over the reference settings."""
        k = self.exposure_product
        return (k * self.white_balance[0], k * self.white_balance[1], k * self.white_balance[2])


def _finite_number(v: object) -> bool:
    """Whether ``v`` is a real, finite number (bools are not)."""
    if isinstance(v, bool):
        return False
    try:
        return math.isfinite(float(v))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False


#: The reference settings.
DEFAULT_SETTINGS = CameraSettings()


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
        white_balance: (R, G, B) white-balance gains the frame was taken with.

    Raises:
        CameraFrameError: an image that is not (H, W, 3) uint8, or a non-finite time or setting.
    """

    image: NDArray[np.uint8]
    t: float
    robot: int
    seq: int = 0
    exposure_s: float = REFERENCE_EXPOSURE_S
    gain: float = 1.0
    white_balance: tuple[float, float, float] = (1.0, 1.0, 1.0)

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
        wb = self.white_balance
        if len(wb) != 3 or not all(_finite_number(v) and v > 0 for v in wb):
            raise CameraFrameError(
                f"CameraFrame.white_balance = {wb!r}: must be three finite gains > 0"
            )
        if not (self.exposure_s > 0 and self.gain > 0):
            raise CameraFrameError(
                f"CameraFrame: exposure_s = {self.exposure_s}, gain = {self.gain}: must be > 0"
            )

    @property
    def settings(self) -> CameraSettings | None:
        """The settings the frame was taken with, or None where they lie outside the ranges
        a robot can set (a real capture may report anything)."""
        try:
            return CameraSettings(self.exposure_s, self.gain, self.white_balance)
        except CameraSettingsError:
            return None

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.image.shape[1], self.image.shape[0]


# OpenCV capture properties (cv2.CAP_PROP_*), as numbers so this module needs no cv2.
_PROP_EXPOSURE, _PROP_GAIN, _PROP_AUTO_EXPOSURE = 15, 14, 21
_PROP_WB_BLUE, _PROP_WB_RED, _PROP_AUTO_WB = 17, 26, 44


def apply_to_capture(
    capture: object, settings: CameraSettings, exposure_unit_s: float = 1e-4
) -> dict[str, bool]:
    """Set ``settings`` on an OpenCV ``VideoCapture`` where its driver supports it.

    Automatic exposure and white balance are switched off first (V4L2: ``AUTO_EXPOSURE`` 1 is
    manual); the exposure goes in units of ``exposure_unit_s`` (V4L2's absolute exposure counts
    100 us); white balance as OpenCV's red and blue gains scaled by the green one (x1000, as
    V4L2 drivers take them).

    Args:
        capture: an opened ``cv2.VideoCapture`` (anything with ``set(prop, value) -> bool``).
        settings: what to set.
        exposure_unit_s: seconds in one unit of ``CAP_PROP_EXPOSURE``.

    Returns:
        Per setting (``"exposure"``, ``"gain"``, ``"white_balance"``), whether the driver
        accepted it (a file or a URL accepts none).
    """
    setter = getattr(capture, "set", None)
    if setter is None:
        return {"exposure": False, "gain": False, "white_balance": False}
    r, g, b = settings.white_balance
    setter(_PROP_AUTO_EXPOSURE, 1.0)
    exposure = bool(setter(_PROP_EXPOSURE, settings.exposure_s / exposure_unit_s))
    gain = bool(setter(_PROP_GAIN, settings.gain))
    setter(_PROP_AUTO_WB, 0.0)
    wb = bool(setter(_PROP_WB_RED, 1000.0 * r / g)) & bool(setter(_PROP_WB_BLUE, 1000.0 * b / g))
    return {"exposure": exposure, "gain": gain, "white_balance": wb}
