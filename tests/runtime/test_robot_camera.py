"""``omnisoccer robot --camera SOURCE``: the robot reads a camera's images through its HAL and
runs its vision pipeline on them; a camera that fails never stops it."""

from __future__ import annotations

import io
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal import ActuatorCommand, HalInput, SensorFrame
from omnisoccer.runtime.events import EventLog, parse_event
from omnisoccer.runtime.robot_service import RobotService, RobotSettings, warm_up
from omnisoccer.sim.camera.render import OmniRenderer
from omnisoccer.sim.camera.scene import random_scene
from omnisoccer.vision.mirror import load_camera


class FakeHal:
    """The simulator's HAL as the robot sees it: one sensor frame per read, 5 ms apart."""

    def __init__(self, robot: int) -> None:
        self.robot, self.t, self.commands = robot, -float("inf"), 0

    def read(self) -> HalInput:
        self.t = 0.005 if self.t == -float("inf") else self.t + 0.005
        z = np.zeros(3, np.int64)
        return HalInput((SensorFrame(self.t, self.robot, z, z, np.ones(3, bool), -1),))

    def write(self, command: ActuatorCommand) -> None:
        self.commands += 1


class FakeLink:
    def poll(self, t: float) -> list:
        return []

    def take_events(self) -> list:
        return []

    def send(self, msg: object, t: float) -> None: ...

    def heartbeat_due(self, t: float) -> bool:
        return False


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    geometry = FieldGeometry(load_field("persia2003"))
    renderer = OmniRenderer(load_camera("omni3"), geometry)
    rng = np.random.default_rng(2)
    path = tmp_path_factory.mktemp("video") / "omni.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
    for _ in range(6):
        image = renderer.render(random_scene(geometry, rng), rng=rng).image
        writer.write(cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    writer.release()
    return path


def _play(source: str, seconds: float) -> tuple[RobotService, FakeHal, list[dict]]:
    """A robot with a camera on ``source``, warmed up as in play, stepped on a fake HAL until
    its camera stops (or ``seconds`` wall s)."""
    buf = io.StringIO()
    s = RobotSettings(robot=1, sim_port=1, station_port=2, camera=source)
    svc = RobotService(s, bytes(32), bytes(32), EventLog("robot1", buf))
    warm_up(s)
    hal = FakeHal(1)
    reader = svc._open_camera(hal)  # type: ignore[arg-type]
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end and (svc.camera.running or svc.camera.wait(0)):
            assert svc.step(hal, FakeLink(), reader)  # type: ignore[arg-type]
            time.sleep(0.005)
        assert svc.step(hal, FakeLink(), reader)  # type: ignore[arg-type]
    finally:
        svc.camera.close()
    events = [e for e in map(parse_event, buf.getvalue().splitlines()) if e]
    return svc, hal, [e for e in events if e["event"] == "camera"]


def test_the_robot_runs_its_pipeline_on_a_videos_frames(video: Path) -> None:
    svc, hal, events = _play(str(video), 30.0)
    assert svc.camera.state == "ended" and svc.camera.counts["captured"] >= 1
    assert svc.counts["images"] >= 1 and svc.agent.vision.stats.frames == svc.counts["images"]
    assert hal.commands == svc.counts["commands"] > 0
    assert events[-1]["state"] == "ended" and "ended after 6 frames" in events[-1]["error"]


def test_a_camera_that_cannot_be_opened_leaves_the_robot_running(tmp_path: Path) -> None:
    missing = str(tmp_path / "none.avi")
    svc, hal, events = _play(missing, 0.3)
    assert svc.counts["images"] == 0 and svc.counts["commands"] == hal.commands > 0
    assert any(e["state"] == "retrying" and "cannot open" in e["error"] for e in events)


def test_model_means_no_camera() -> None:
    s = RobotSettings(robot=1, sim_port=1, station_port=2, camera="model")
    assert s.camera is None
    assert RobotService(s, bytes(32), bytes(32), EventLog("r")).agent.vision is None
