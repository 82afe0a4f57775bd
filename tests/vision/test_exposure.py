"""The robot's auto-exposure: step response (no overshoot, settling), dead time, gain only at
the exposure limit, saturation, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.hal.camera import CameraSettings
from omnisoccer.vision.exposure import ExposureController, ExposureParams


def _run(control: ExposureController, brightness: list[float], dead_frames: int = 0):
    """A camera whose floor green is ``brightness[j] * 135 * exposure_product`` (clipped at
    255), each frame taken with the settings commanded ``dead_frames`` frames before."""
    sent = [control.settings] * (dead_frames + 1)
    levels, products = [], []
    for b in brightness:
        taken = sent[-1 - dead_frames]
        level = min(135.0 * b * taken.exposure_product, 255.0)
        levels.append(level)
        products.append(taken.exposure_product)
        sent.append(control.update(level, taken))
    return np.array(levels), np.array(products)


@pytest.mark.parametrize("dead_frames", [0, 1, 2], ids=["no_delay", "1_frame", "2_frames"])
def test_a_step_in_the_light_settles_without_overshoot(dead_frames: int) -> None:
    control = ExposureController()
    levels, _ = _run(control, [1.0] * 5 + [0.5] * 25, dead_frames)
    assert levels[:5] == pytest.approx(135.0)  # at its target under the reference light
    after = levels[5:]
    assert after[0] == pytest.approx(67.5)  # the step: half the light
    # Monotone rise to the target, never above it (no overshoot, no oscillation) ...
    assert np.all(np.diff(after) >= -1e-9) and after.max() <= 135.0 + 1e-6
    # ... within 2 % after 6 frames past the dead time, and exact at the end.
    assert after[6 + dead_frames] >= 0.98 * 135.0
    assert after[-1] == pytest.approx(135.0, rel=1e-4)
    assert control.settings.exposure_s == pytest.approx(0.02, rel=1e-3)  # twice the exposure
    assert control.settings.gain == pytest.approx(1.0)


def test_the_first_frames_of_the_step_in_numbers() -> None:
    # e_{j+1} = (1 - k_i) e_j: the log error halves per frame; the command covers 80 % of the
    # step at once (k_i + k_p = 0.8), then the rest without crossing the target.
    control = ExposureController(ExposureParams(k_i=0.5, k_p=0.3))
    levels, products = _run(control, [0.5] * 5)
    assert np.log(135.0 / levels) == pytest.approx(
        math.log(2) * np.array([1.0, 0.2, 0.1, 0.05, 0.025]), abs=1e-9
    )
    assert products[-1] == pytest.approx(2 ** (1 - 0.025))


def test_gain_rises_only_at_the_exposure_limit() -> None:
    control = ExposureController()
    _run(control, [0.4] * 30)  # 2.5 x exposure: 25 ms, over the 20 ms limit
    s = control.settings
    assert s.exposure_s == pytest.approx(0.02) and s.gain == pytest.approx(1.25, rel=1e-3)
    _run(control, [2.0] * 30)  # bright: short exposure, no gain
    s = control.settings
    assert s.exposure_s == pytest.approx(0.005, rel=1e-3) and s.gain == 1.0
    _run(control, [0.01] * 60)  # too dark for any setting: both at their limits, no wind-up
    s = control.settings
    assert s.exposure_s == pytest.approx(0.02) and s.gain == pytest.approx(8.0)
    levels, _ = _run(control, [1.0] * 12)  # the light back: out of the limit at once
    assert levels[-1] == pytest.approx(135.0, rel=0.02)


def test_a_saturated_frame_still_walks_out() -> None:
    control = ExposureController(settings=CameraSettings(1.0 / 30.0, 8.0))
    levels, _ = _run(control, [1.0] * 20)  # starts at 27 x: green clipped at 255
    assert levels[0] == 255.0
    assert np.all(np.diff(levels) <= 1e-9) and levels[-1] == pytest.approx(135.0, rel=0.01)


def test_frames_without_floor_leave_the_settings() -> None:
    control = ExposureController()
    before = control.settings
    assert control.update(math.nan, before) is before
    assert control.update_from_pixels(np.zeros(10, np.uint8), before) is before  # too few
    assert control.frames == 0
    with pytest.raises(ValueError, match="overshoot"):
        ExposureParams(k_i=0.8, k_p=0.5)
    with pytest.raises(ValueError, match="target"):
        ExposureParams(target=300.0)
