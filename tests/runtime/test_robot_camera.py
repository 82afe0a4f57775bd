"""``omnisoccer robot --camera SOURCE``: the robot reads a camera's images through its HAL and
runs its vision pipeline on them; a camera that fails never stops it."""

from __future__ import annotations

import asyncio
import dataclasses
import io
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.formation import kickoff_formation
from omnisoccer.hal import ActuatorCommand, HalInput, HalServer, SensorFrame
from omnisoccer.net.channel import team_channel
from omnisoccer.net.transport import LOOPBACK, UdpEndpoint
from omnisoccer.runtime.events import EventLog, parse_event
from omnisoccer.runtime.keys import generate_keys
from omnisoccer.runtime.robot_service import RobotService, RobotSettings, build_agent, warm_up
from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import Scene, random_scene
from omnisoccer.vision.mirror import load_camera
from tests.runtime.fakes import FakeLink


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
    hal.read()  # the robot opens its camera once its clock runs (its first sensor frame)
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


class ReplayHal:
    """Recorded sensor frames played on the wall clock from the first read: each read hands
    out the frames whose time (s, from 0) has come; ``t`` is the newest one's (the robot's
    clock, which also stamps the camera's frames)."""

    def __init__(self, frames: list[SensorFrame]) -> None:
        self.frames, self.next, self.t, self.t0 = frames, 0, -float("inf"), 0.0
        self.commands = 0

    def read(self) -> HalInput:
        k = self.next
        if k == 0:  # the first frame at once: the clock starts
            self.t0, self.next = time.monotonic(), 1
        now = time.monotonic() - self.t0
        while self.next < len(self.frames) and self.frames[self.next].t <= now:
            self.next += 1
        out = tuple(self.frames[k : self.next])
        if out:
            self.t = out[-1].t
        return HalInput(out)

    def write(self, command: ActuatorCommand) -> None:
        self.commands += 1

    @property
    def done(self) -> bool:
        return self.next >= len(self.frames)


def _drive(seconds: float, offset: np.ndarray, seed: int = 5):
    """Robot 1 of a persia2003 match driven in the simulator from ``offset`` (m, m, rad) off its
    kick-off spot through a curve with a turn (PoseController on truth), the others at their
    spots: its sensor frames (200 Hz, time from 0), its true poses at those times, and its
    camera's rendered images at 30 Hz (the match's synthetic camera, noise and blur)."""
    from omnisoccer.agent.vision import VisionConfig
    from omnisoccer.core.config import load_robot
    from omnisoccer.robot.control import PoseController
    from omnisoccer.sim import Simulator
    from omnisoccer.sim.camera.images import ImageCamera

    sim = Simulator.from_presets("persia2003", (("omni3", 4), ("omni3-onehead", 4)), seed=seed)
    poses = kickoff_formation(sim.field, sim.team_of)
    start = poses[1].copy()
    poses[1] = start + offset
    sim.reset(poses)
    camera = ImageCamera(VisionConfig(), sim.field, np.random.default_rng(seed), sim.n_robots)
    renderer, options = camera.renderer, camera.options
    rng = np.random.default_rng(seed + 1)
    ctrl = PoseController(load_robot("omni3"), 1, sim.control_dt)
    target = start + np.array([1.4, 1.0, np.pi / 2])
    radius = np.array([c.radius for c in sim.robot_configs])
    height = np.array([c.height for c in sim.robot_configs])
    frames, truth, images = [], [], []
    t0, next_cam = sim.t, 0.0
    while sim.t - t0 < seconds:
        tr = sim.truth()
        if sim.t - t0 >= next_cam - 1e-9:  # the camera: what robot 1 sees now
            scene = Scene.all_from_truth(tr, sim.team_of, radius, height, sim.ball_radius)[1]
            images.append(renderer.render(scene, options, rng).image)
            next_cam += 1.0 / 30
        out = ctrl.step(tr.robot_poses[1][None], tr.robot_twists_fcs[1][None], target[None])
        sim.apply(1, ActuatorCommand(out.voltages[0]))
        sim.step_control()
        f = sim.sensor_frame(1)
        frames.append(dataclasses.replace(f, t=f.t - t0))
        truth.append(sim.truth().robot_poses[1].copy())
    return start, frames, np.array(truth), images


MOTION_S = 3.0  # length of the motion and of its video (s)


@pytest.fixture(scope="module")
def motion(tmp_path_factory: pytest.TempPathFactory):
    """Robot 1 put down 27 cm off its kick-off spot, driving a curve with a quarter turn, and
    the video its camera takes along it (30 fps): (start, frames, truth, images, path)."""
    start, frames, truth, images = _drive(MOTION_S, np.array([-0.2, 0.18, 0.05]))
    assert np.hypot(*(truth[-1, :2] - truth[0, :2])) > 1.0  # it moves
    path = tmp_path_factory.mktemp("motion") / "motion.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (640, 480))
    for image in images:
        writer.write(cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    writer.release()
    return start, frames, truth, images, path


def test_the_robot_localizes_from_a_video_of_its_own_motion(motion) -> None:
    """The issue's case against the moving simulator: robot 1 is put down 27 cm off where it
    believes it is, then drives a curve with a quarter turn (>1 m). The test writes the video
    its camera would take along that motion (30 fps) and plays it to the robot, whose sensor
    frames are the same motion's encoders on the same clock. From 2 s of video on, its
    estimate is within 10 cm of the truth at every step."""
    seconds = MOTION_S
    start, frames, truth, images, path = motion
    s = RobotSettings(robot=1, sim_port=1, station_port=2, camera=str(path))
    svc = RobotService(s, bytes(32), bytes(32), EventLog("robot1", io.StringIO()))
    warm_up(s)
    assert np.allclose(svc.agent.localizer.estimate().pose, start)
    hal = ReplayHal(frames)
    reader = svc._open_camera(hal)  # type: ignore[arg-type]
    times = np.array([f.t for f in frames])
    errors: list[tuple[float, float]] = []  # (robot clock s, position error m)
    deadline = time.monotonic() + 4 * seconds
    try:
        while not hal.done and time.monotonic() < deadline:
            if svc.step(hal, FakeLink(), reader):  # type: ignore[arg-type]
                k = int(np.searchsorted(times, hal.t))
                est = svc.agent.localizer.estimate().pose
                errors.append((hal.t, float(np.hypot(*(est[:2] - truth[k, :2])))))
            time.sleep(0.002)
    finally:
        svc.camera.close()
    assert hal.done, "the replay fell behind the wall clock"
    err = np.array(errors)
    assert svc.agent.vision.stats.frames >= 0.7 * len(images)  # most of the video was seen
    assert err[0, 1] > 0.2  # it started off
    late = err[err[:, 0] >= 2.0, 1]
    assert len(late) > 50 and late.max() < 0.10, late.max()


def test_the_robot_process_localizes_from_the_video_over_its_hal_link(motion) -> None:
    """The same motion through the robot's real run loop: its sensor frames come from a HAL
    server over UDP, paced to the wall clock as the simulator sends them, and its camera plays
    the motion's video; from 2 s on its estimate is within 10 cm of the truth."""
    _, frames, truth, images, path = motion
    key = generate_keys()
    times = np.array([f.t for f in frames])

    async def run() -> tuple[dict, list[tuple[float, float]]]:
        server = await HalServer.open(key.hal, [3, 3], [3, 3])
        station = await UdpEndpoint.open(team_channel(key.team[0], 99), (LOOPBACK, 0))
        s = RobotSettings(
            robot=1, sim_port=server.address[1], station_port=station.address[1], camera=str(path)
        )
        svc = RobotService(s, key.team[0], key.hal, EventLog("robot1", io.StringIO()))
        stop = asyncio.Event()
        task = asyncio.create_task(svc.run(stop))
        deadline = time.monotonic() + 60
        while 1 not in server.alive():  # the robot is warm and has said hello: the motion starts
            assert time.monotonic() < deadline and not task.done(), "the robot never said hello"
            server.poll(0.0)
            await asyncio.sleep(0.01)
        errors = []
        t0, k = time.monotonic(), 0
        while k < len(frames):
            now = time.monotonic() - t0
            while k < len(frames) and frames[k].t <= now:
                server.poll(frames[k].t)
                server.send_frame(frames[k])
                k += 1
            await asyncio.sleep(0.004)
            est = svc.agent.localizer.estimate()
            if est.t > 0:
                i = min(int(np.searchsorted(times, est.t - 1e-9)), len(truth) - 1)
                errors.append((est.t, float(np.hypot(*(est.pose[:2] - truth[i, :2])))))
        end = time.monotonic() + 2.0  # the video's last frames (it opened with the first frame)
        while svc.camera is not None and svc.camera.running and time.monotonic() < end:
            await asyncio.sleep(0.01)
        stop.set()
        summary = await task
        server.close()
        station.close()
        return summary, errors

    summary, errors = asyncio.run(run())
    err = np.array(errors)
    assert summary["camera"]["captured"] == len(images)
    assert summary["vision"]["frames"] >= 0.7 * len(images)
    assert err[0, 1] > 0.2
    late = err[err[:, 0] >= 2.0, 1]
    assert len(late) > 50 and late.max() < 0.10, late.max()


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
