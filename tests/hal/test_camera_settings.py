"""Camera settings: range checks, the frames that carry them, the HAL path that sets them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.hal import CameraFrame, CameraHal, CameraSettings, CameraSettingsError, set_camera
from omnisoccer.hal.camera import DEFAULT_SETTINGS, apply_to_capture
from omnisoccer.hal.protocol import NOTHING, CameraControl


def test_settings_are_checked_and_name_the_setting() -> None:
    s = CameraSettings(0.02, 2.0, (1.1, 1.0, 0.9))
    assert s.exposure_product == pytest.approx(4.0)
    assert s.channel_gains() == pytest.approx((4.4, 4.0, 3.6))
    assert DEFAULT_SETTINGS.exposure_product == 1.0
    for kwargs, name in (
        ({"exposure_s": 0.5}, "exposure_s"),
        ({"exposure_s": math.nan}, "exposure_s"),
        ({"gain": 0.5}, "gain"),
        ({"gain": 100.0}, "gain"),
        ({"white_balance": (1.0, 9.0, 1.0)}, r"white_balance\[1\]"),
        ({"white_balance": (1.0, 1.0)}, "white_balance"),
        ({"gain": True}, "gain"),
    ):
        with pytest.raises(CameraSettingsError, match=name):
            CameraSettings(**kwargs)


def test_frames_carry_their_settings() -> None:
    img = np.zeros((16, 16, 3), np.uint8)
    f = CameraFrame(img, 1.0, 0, 1, exposure_s=0.005, gain=3.0, white_balance=(1.2, 1.0, 0.8))
    assert f.settings == CameraSettings(0.005, 3.0, (1.2, 1.0, 0.8))
    assert CameraFrame(img, 1.0, 0).settings == DEFAULT_SETTINGS
    # A capture may report settings no robot could set: the frame is fine, its settings unknown.
    assert CameraFrame(img, 1.0, 0, exposure_s=2.0).settings is None
    with pytest.raises(ValueError, match="white_balance"):
        CameraFrame(img, 1.0, 0, white_balance=(1.0, math.inf, 1.0))


class _Board:
    def read(self):
        return NOTHING

    def write(self, command) -> None:
        pass


class _Camera:
    def __init__(self) -> None:
        self.settings = None

    def take(self):
        return ()

    def close(self) -> None:
        pass

    def set_camera(self, settings) -> None:
        self.settings = settings


def test_set_camera_reaches_a_camera_through_any_hal() -> None:
    s = CameraSettings(0.004, 1.5)
    assert not set_camera(_Board(), s)  # no camera controls: nothing happens
    assert not isinstance(_Board(), CameraControl)
    cam = _Camera()
    hal = CameraHal(_Board(), cam)
    assert isinstance(hal, CameraControl)
    assert set_camera(hal, s) and cam.settings == s
    with pytest.raises(TypeError, match="CameraSettings"):
        set_camera(hal, {"exposure_s": 0.01})


def test_settings_go_to_an_opencv_capture() -> None:
    class Capture:
        def __init__(self, supported: set[int]) -> None:
            self.props: dict[int, float] = {}
            self.supported = supported

        def set(self, prop: int, value: float) -> bool:
            self.props[prop] = value
            return prop in self.supported

    cap = Capture({15, 14, 17, 26})
    got = apply_to_capture(cap, CameraSettings(0.005, 2.0, (1.2, 1.0, 0.8)))
    assert got == {"exposure": True, "gain": True, "white_balance": True}
    assert cap.props[15] == pytest.approx(50.0)  # 5 ms in 100 us units
    assert cap.props[14] == 2.0 and cap.props[26] == pytest.approx(1200.0)
    file = apply_to_capture(Capture(set()), DEFAULT_SETTINGS)  # a video file takes nothing
    assert file == {"exposure": False, "gain": False, "white_balance": False}
