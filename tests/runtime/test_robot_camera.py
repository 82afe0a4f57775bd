"""``omnisoccer robot --camera SOURCE``: the robot reads a camera's images through its HAL and
runs its vision pipeline on them; a camera that fails never stops it."""

from __future__ import annotations

import asyncio
import io
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal import ActuatorCommand, HalInput, HalServer, SensorFrame
from omnisoccer.net.channel import team_channel
from omnisoccer.net.transport import LOOPBACK, UdpEndpoint
from omnisoccer.runtime.events import EventLog, parse_event
from omnisoccer.runtime.keys import generate_keys
from omnisoccer.runtime.robot_service import RobotService, RobotSettings, build_agent, warm_up
from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import Scene, random_scene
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


def test_the_robot_localizes_from_a_video_of_where_it_stands(tmp_path: Path) -> None:
    """The robot believes it stands at its kick-off spot; the video is taken 30 cm away. With
    no odometry to go on, 2 s of the video's frames bring its estimate within 10 cm."""
    s = RobotSettings(robot=1, sim_port=1, station_port=2)
    start = build_agent(s).localizer.estimate().pose
    truth = start + np.array([0.25, -0.15, 0.05])
    geometry = FieldGeometry(load_field(s.field))
    renderer = OmniRenderer(load_camera("omni3"), geometry)
    scene = Scene(camera_pose=truth, ball_pos=np.array([truth[0] + 1.5, truth[1] + 0.5, 0.11]))
    rng = np.random.default_rng(4)
    images = [renderer.render(scene, RenderOptions(noise_sigma=3), rng).image for _ in range(6)]
    path = tmp_path / "standing.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
    for i in range(60):  # 2 s at 30 fps
        writer.write(cv2.cvtColor(images[i % len(images)], cv2.COLOR_RGB2BGR))
    writer.release()
    svc, _, _ = _play(str(path), 30.0)
    est = svc.agent.localizer.estimate().pose
    assert svc.agent.vision.stats.frames >= 30 and svc.camera.counts["captured"] == 60
    assert np.hypot(*(est[:2] - truth[:2])) < 0.10 < np.hypot(*(start[:2] - truth[:2]))


@pytest.mark.parametrize(
    ("kind", "state", "says"),
    [
        ("missing", "retrying", "cannot open"),
        ("garbage", "retrying", "cannot open"),
        ("truncated", "ended", "truncated"),
        ("wrong_size", "ended", "expected 640x480"),
    ],
)
def test_a_bad_camera_leaves_the_robot_running_and_says_why(
    kind: str, state: str, says: str, video: Path, tmp_path: Path
) -> None:
    path = tmp_path / f"{kind}.avi"
    if kind == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(40_000))
    elif kind == "truncated":
        data = video.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif kind == "wrong_size":
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (320, 240))
        for _ in range(3):
            writer.write(np.zeros((240, 320, 3), np.uint8))
        writer.release()
    svc, hal, events = _play(str(path), 0.5)
    assert svc.counts["commands"] == hal.commands > 0  # it kept running on odometry
    assert any(e["state"] == state and says in e["error"] for e in events), events
    assert svc.agent.vision.stats.refused_total == 0  # bad frames stop at the camera


def test_the_robots_summary_carries_the_camera_and_pipeline_counts(video: Path) -> None:
    """What the stopped-event of ``omnisoccer robot --camera`` reports, over a real HAL link."""
    key = generate_keys()

    async def run() -> dict:
        server = await HalServer.open(key.hal, [3, 3], [3, 3])
        station = await UdpEndpoint.open(team_channel(key.team[0], 99), (LOOPBACK, 0))
        s = RobotSettings(
            robot=1,
            sim_port=server.address[1],
            station_port=station.address[1],
            camera=str(video),
        )
        svc = RobotService(s, key.team[0], key.hal, EventLog("robot1", io.StringIO()))
        stop = asyncio.Event()
        task = asyncio.create_task(svc.run(stop))
        z = np.zeros(3, np.int64)
        t = 0.0
        for _ in range(400):  # 2 s of sensor frames at 200 Hz
            server.poll(t)
            server.send_frame(SensorFrame(t, 1, z, z, np.ones(3, bool), -1))
            t += 0.005
            await asyncio.sleep(0.005)
            if svc.camera is not None and not svc.camera.running:
                break
        stop.set()
        summary = await task
        server.close()
        station.close()
        return summary

    summary = asyncio.run(run())
    assert summary["camera"]["state"] == "ended" and summary["camera"]["captured"] >= 1
    assert summary["vision"]["frames"] >= 1 and summary["images"] == summary["vision"]["frames"]


def test_model_means_no_camera() -> None:
    s = RobotSettings(robot=1, sim_port=1, station_port=2, camera="model")
    assert s.camera is None
    assert RobotService(s, bytes(32), bytes(32), EventLog("r")).agent.vision is None
