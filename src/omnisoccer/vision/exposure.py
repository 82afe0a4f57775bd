"""Auto-exposure on the robot: holds the field's green at its target level.

:class:`ExposureController` reads, per frame, the level of pixels the robot knows are floor
(the scan samples the colour table calls green; the samples of a ring of floor around the
robot if too few are green) and sets the camera's exposure and gain
(:class:`~omnisoccer.hal.camera.CameraSettings`) so that the level stays at its target.

The maths. Below saturation a pixel's value is proportional to the exposure product
``k = exposure_s * gain``, so in logarithms the plant is one addition::

    y_j = u_j + b_j            y = log(level), u = log(k) of frame j, b = log(floor brightness)

with ``b`` unknown (the hall's light, where the robot stands) and a dead time of one or more
frames between a command and the first frame taken with it. Every frame carries the settings
it was taken with (``u_j``), so ``b_j = y_j - u_j`` is measured directly, whatever the dead
time (a Smith predictor: the prediction of the level under the controller's own state ``z``
is ``z + b_j``). The PI law on that predicted error::

    e_j     = log(target) - (z_j + b_j)
    z_{j+1} = clip(z_j + K_i e_j, u_min, u_max)        (integral; clipped: no wind-up)
    u_{j+1} = clip(z_{j+1} + K_p e_j, u_min, u_max)    (the command)

With ``b`` constant, ``e_{j+1} = (1 - K_i) e_j``: the error decays geometrically, without a
change of sign for ``0 < K_i <= 1``, and the command ``u - u* = -(1 - K_i - K_p) e`` approaches
its final value from one side when ``K_i + K_p <= 1``: no overshoot, no oscillation, for any
dead time. The defaults (``K_i = 0.5``, ``K_p = 0.3``) settle a step to 2 % in 6 frames.
A saturated frame (green clipped at 255, or the level lost in the dark) underestimates ``|e|``
but keeps its sign, so the loop still walks out of it; the per-frame step is limited to
``max_step`` (log units).

Exposure first, gain last: the command ``k = exp(u)`` is met with gain 1 while the exposure
can (up to ``max_exposure_s``, so moving robots do not blur), and with gain (which amplifies the
sensor noise) only beyond it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from omnisoccer.hal.camera import (
    EXPOSURE_RANGE_S,
    GAIN_RANGE,
    REFERENCE_EXPOSURE_S,
    CameraSettings,
)


@dataclass(frozen=True)
class ExposureParams:
    """Tuning of :class:`ExposureController`.

    Attributes:
        target: the floor's green level to hold (0-255 units of the green channel).
        k_i: integral gain (per frame, log units).
        k_p: proportional gain (log units).
        max_step: largest change of ``log(exposure * gain)`` per frame.
        min_exposure_s: shortest exposure (s).
        max_exposure_s: longest exposure (s) before the gain rises.
        max_gain: highest gain.
        min_samples: floor samples a frame needs to count.
    """

    target: float = 135.0
    k_i: float = 0.5
    k_p: float = 0.3
    max_step: float = math.log(4.0)
    min_exposure_s: float = EXPOSURE_RANGE_S[0]
    max_exposure_s: float = 0.02
    max_gain: float = 8.0
    min_samples: int = 50

    def __post_init__(self) -> None:
        if not 0.0 < self.k_i <= 1.0 or not 0.0 <= self.k_p <= 1.0 - self.k_i:
            raise ValueError(
                f"ExposureParams: need 0 < k_i <= 1 and 0 <= k_p <= 1 - k_i (no overshoot), "
                f"got k_i = {self.k_i}, k_p = {self.k_p}"
            )
        if not 1.0 <= self.target <= 254.0:
            raise ValueError(f"ExposureParams.target = {self.target}: must be in [1, 254]")
        lo, hi = EXPOSURE_RANGE_S
        if not lo <= self.min_exposure_s < self.max_exposure_s <= hi:
            raise ValueError(
                f"ExposureParams: exposure range [{self.min_exposure_s}, "
                f"{self.max_exposure_s}] s must lie in [{lo}, {hi}] s"
            )
        if not GAIN_RANGE[0] <= self.max_gain <= GAIN_RANGE[1]:
            raise ValueError(f"ExposureParams.max_gain = {self.max_gain}: must be in {GAIN_RANGE}")


class ExposureController:
    """The PI auto-exposure of the module docs: :meth:`update` per frame, :attr:`settings` out.

    Args:
        params: tuning.
        settings: the camera's settings to start from (the reference settings by default).

    Attributes:
        settings: the settings to send to the camera now.
        level: the floor's green level of the last frame that counted (0-255; NaN before).
        error: the last predicted error ``e`` (log units; NaN before).
        frames: frames that counted.
    """

    def __init__(
        self, params: ExposureParams | None = None, settings: CameraSettings | None = None
    ) -> None:
        self.params = p = params or ExposureParams()
        self.settings = settings or CameraSettings()
        self._u_min = math.log(p.min_exposure_s)
        self._u_max = math.log(p.max_exposure_s * p.max_gain)
        self._z = self._clip(math.log(self.settings.exposure_s * self.settings.gain))
        self.level = float("nan")
        self.error = float("nan")
        self.frames = 0

    def _clip(self, u: float) -> float:
        return min(max(u, self._u_min), self._u_max)

    def update(self, level: float, settings: CameraSettings) -> CameraSettings:
        """One frame: the floor's green ``level`` (0-255) measured in a frame taken with
        ``settings``; returns (and holds in :attr:`settings`) the settings for the next frames.

        A level that is not finite leaves the settings as they are.
        """
        if not math.isfinite(level):
            return self.settings
        p = self.params
        self.level = float(level)
        b = math.log(max(level, 0.5)) - math.log(settings.exposure_s * settings.gain)
        e = math.log(p.target) - (self._z + b)
        e = min(max(e, -p.max_step), p.max_step)
        self._z = self._clip(self._z + p.k_i * e)
        u = self._clip(self._z + p.k_p * e)
        self.error = e
        self.frames += 1
        self.settings = self._split(math.exp(u))
        return self.settings

    def update_from_pixels(
        self, green: NDArray[np.uint8], settings: CameraSettings
    ) -> CameraSettings:
        """:meth:`update` from floor pixels' green channel values (n,) uint8: their mean level
        (a frame with fewer than ``min_samples`` of them does not count)."""
        if green.size < self.params.min_samples:
            return self.settings
        return self.update(float(np.mean(green)), settings)

    def _split(self, product: float) -> CameraSettings:
        """Exposure first (up to ``max_exposure_s``), then gain, for ``exposure * gain =
        product`` (s); the white balance stays as it is."""
        p = self.params
        exposure = min(max(product, p.min_exposure_s), p.max_exposure_s)
        gain = min(max(product / exposure, 1.0), p.max_gain)
        return CameraSettings(exposure, gain, self.settings.white_balance)

    @property
    def exposure_product(self) -> float:
        """The held settings' brightness factor over the reference (``exposure / 10 ms *
        gain``)."""
        return self.settings.exposure_s * self.settings.gain / REFERENCE_EXPOSURE_S
