"""SimHal: detections and camera images delivered to one robot, handed out by its next read."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.hal import NOTHING, CameraFrame, Detections
from omnisoccer.sim import Simulator
from omnisoccer.sim.hal import SimHal


@pytest.fixture(scope="module")
def hal() -> SimHal:
    sim = Simulator.from_presets("persia2003", teams=(("omni3", 1), ("omni3", 1)), seed=0)
    return SimHal(sim)


def test_an_image_is_handed_out_once_to_its_robot(hal: SimHal) -> None:
    img = np.zeros((48, 64, 3), np.uint8)
    frames = [CameraFrame(img, t=0.1 * k, robot=1, seq=k) for k in range(2)]
    det = Detections(t=0.05)
    hal.sample()
    for f in frames:
        hal.deliver_image(1, f)
    hal.deliver(1, det)
    got = hal[1].read()
    assert len(got.frames) == 1 and got.detections == (det,)
    assert got.images == tuple(frames) and got.images[0].image is img  # not copied
    assert hal[1].read() is NOTHING
    assert hal[0].read().images == ()  # robot 0 got its sensor frame only


def test_an_image_for_another_robot_or_not_an_image_is_refused(hal: SimHal) -> None:
    img = np.zeros((48, 64, 3), np.uint8)
    with pytest.raises(ValueError, match="frame of robot 0 sent to robot 1"):
        hal.deliver_image(1, CameraFrame(img, t=0.0, robot=0))
    with pytest.raises(ValueError, match="need a CameraFrame, got ndarray"):
        hal.deliver_image(1, img)  # type: ignore[arg-type]
    assert hal[1].read().images == ()


def test_a_robot_sets_its_camera_through_its_hal(hal: SimHal) -> None:
    from omnisoccer.hal import CameraControl, CameraSettings, set_camera
    from omnisoccer.hal.camera import DEFAULT_SETTINGS

    assert isinstance(hal[0], CameraControl)
    assert hal.camera_settings == [DEFAULT_SETTINGS, DEFAULT_SETTINGS]
    s = CameraSettings(0.02, 2.0)
    assert set_camera(hal[1], s)
    assert hal.camera_settings == [DEFAULT_SETTINGS, s]  # held for robot 1's next renders
    with pytest.raises(TypeError, match="CameraSettings"):
        hal[1].set_camera(0.02)  # type: ignore[arg-type]
    hal[1].set_camera(DEFAULT_SETTINGS)


def test_waiting_names_the_robots_a_read_hands_something() -> None:
    sim = Simulator.from_presets("persia2003", teams=(("omni3", 2), ("omni3", 1)), seed=0)
    hal = SimHal(sim)
    assert hal.waiting() == []
    hal.sample()
    assert hal.waiting() == [0, 1, 2]  # every robot's frame
    assert hal.take_frames() is not None
    assert hal.waiting() == []
    det = Detections(t=0.05)
    hal.deliver(2, det)
    hal.deliver(0, det)
    assert hal.waiting() == [0, 2]
    assert hal[2].read().detections == (det,)
    assert hal.waiting() == [0]
    hal.sample()
    assert hal.waiting() == [0, 1, 2]
    for i in range(3):
        hal[i].read()
    assert hal.waiting() == [] and all(h.read() is NOTHING for h in hal)
