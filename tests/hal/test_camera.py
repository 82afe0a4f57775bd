"""CameraFrame: what a camera hands the robot, and the frames it refuses."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.hal import CameraFrame, CameraFrameError, HalInput


def test_a_frame_carries_its_image_time_and_settings() -> None:
    img = np.zeros((480, 640, 3), np.uint8)
    f = CameraFrame(img, t=1.25, robot=3, seq=7, exposure_s=0.008, gain=2.0)
    assert f.size == (640, 480) and f.image is img  # not copied
    assert HalInput(images=(f,)).images[0] is f and HalInput().images == ()


@pytest.mark.parametrize(
    ("kw", "says"),
    [
        ({"image": np.zeros((480, 640, 3), np.float32)}, "uint8"),
        ({"image": np.zeros((480, 640), np.uint8)}, "shape"),
        ({"image": np.zeros((4, 640, 3), np.uint8)}, "shape"),
        ({"image": [[0, 0, 0]]}, "uint8"),
        ({"t": float("nan")}, "CameraFrame.t"),
        ({"exposure_s": 0.0}, "exposure_s"),
        ({"gain": float("inf")}, "CameraFrame.gain"),
    ],
)
def test_a_bad_frame_is_refused_with_what_is_wrong(kw: dict, says: str) -> None:
    args = {"image": np.zeros((48, 64, 3), np.uint8), "t": 0.0, "robot": 0} | kw
    with pytest.raises(CameraFrameError, match=says):
        CameraFrame(**args)
