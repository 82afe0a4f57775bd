"""VideoCamera and CameraHal: a video written from rendered omni frames plays back as a camera;
bad sources, bad frames and a vanishing camera are reported and counted, never raised."""

from __future__ import annotations

import itertools
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import serial

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal import (
    ActuatorCommand,
    CameraFrame,
    CameraHal,
    FrameSource,
    Hal,
    HalInput,
    SerialBoard,
    VideoCamera,
)
from omnisoccer.hal.serial_board import ENCODER, encode_frame, encoder_payload
from omnisoccer.sim.camera.render import OmniRenderer
from omnisoccer.sim.camera.scene import random_scene
from omnisoccer.vision.mirror import load_camera

N_FRAMES = 8
SIZE = (640, 480)  # (width, height) of the omni3 camera
# MJPG in .avi round-trips here (mp4v in .mp4 too, a little lossier: 2.2 against 1.4-1.8);
# the mean absolute difference of a decoded frame from its rendered one, in RGB units.
MAD_MAX = 3.0
FAST = (0.01, 0.02)  # retry back-off (s) for the tests


@dataclass(frozen=True)
class Video:
    path: Path
    images: list[np.ndarray]  # the rendered RGB frames, in order


@pytest.fixture(scope="module")
def video(tmp_path_factory: pytest.TempPathFactory) -> Video:
    geometry = FieldGeometry(load_field("persia2003"))
    renderer = OmniRenderer(load_camera("omni3"), geometry)
    rng = np.random.default_rng(5)
    images = [renderer.render(random_scene(geometry, rng), rng=rng).image for _ in range(N_FRAMES)]
    path = tmp_path_factory.mktemp("video") / "omni.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, SIZE)
    assert writer.isOpened()
    for img in images:
        writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    writer.release()
    return Video(path, images)


def _until(cond: Callable[[], bool], timeout: float = 5.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.005)


def _drain(cam: VideoCamera, timeout: float = 5.0) -> list[CameraFrame]:
    """Every frame the camera hands out until its thread ends."""
    got: list[CameraFrame] = []
    end = time.monotonic() + timeout
    while cam.running or cam.wait(0):
        assert time.monotonic() < end, "timed out"
        cam.wait(0.05)
        got += cam.take()
    return got


def test_a_video_file_plays_like_a_camera_in_order_and_at_its_rate(video: Video) -> None:
    cam = VideoCamera(str(video.path), robot=2, expected_size=SIZE)
    assert cam.is_file
    got = _drain(cam)
    assert [f.seq for f in got] == sorted({f.seq for f in got}) and got[-1].seq == N_FRAMES
    assert all(isinstance(f, CameraFrame) and f.size == SIZE and f.robot == 2 for f in got)
    assert all(f.exposure_s == 0.01 and f.gain == 1.0 for f in got)  # a file reports none
    for f in got:  # BGR -> RGB, within the codec's loss
        mad = np.abs(f.image.astype(int) - video.images[f.seq - 1].astype(int)).mean()
        assert mad < MAD_MAX, (f.seq, mad)
    c = cam.counts
    assert c["captured"] == N_FRAMES and c["delivered"] + c.get("dropped", 0) == N_FRAMES
    assert got[-1].t - got[0].t >= (got[-1].seq - got[0].seq - 1) / 30.0  # paced at 30 fps
    assert cam.state == "ended" and "ended after 8 frames" in cam.error
    assert cam.stats()["state"] == "ended" and cam.stats()["captured"] == N_FRAMES
    cam.close()
    assert cam.state == "ended" and not cam.running


def test_the_newest_frame_wins_and_a_slow_reader_counts_drops(video: Video) -> None:
    ticks = itertools.count(100)
    cam = VideoCamera(video.path.as_posix(), fps=0, clock=lambda: float(next(ticks)))
    _until(lambda: not cam.running)
    (f,) = cam.take()
    assert f.seq == N_FRAMES and f.t == 100.0 + N_FRAMES - 1  # stamped on the given clock
    assert cam.take() == ()
    assert cam.counts == {"captured": N_FRAMES, "dropped": N_FRAMES - 1, "delivered": 1}


def test_frames_grabbed_before_the_clock_starts_are_refused(video: Video) -> None:
    times = iter([-float("inf")] * 3 + [float(i) for i in range(N_FRAMES)])
    cam = VideoCamera(str(video.path), fps=0, clock=lambda: next(times))
    _until(lambda: not cam.running)
    (f,) = cam.take()
    assert f.seq == N_FRAMES and f.t == N_FRAMES - 4.0
    assert cam.counts["no_clock"] == 3 and cam.counts["captured"] == N_FRAMES - 3
    cam.close()


def test_a_looping_file_restarts_until_closed(video: Video) -> None:
    cam = VideoCamera(str(video.path), fps=0, loop=True)
    _until(lambda: cam.counts.get("loops", 0) >= 2)
    cam.close()
    assert cam.state == "closed" and not cam.running
    c = cam.counts
    assert c["captured"] >= 2 * N_FRAMES and "reopened" not in c and "open_failures" not in c


def test_a_truncated_file_ends_with_what_it_played(video: Video, tmp_path: Path) -> None:
    data = video.path.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    cam = VideoCamera(str(cut), fps=0, expected_size=SIZE)
    _until(lambda: not cam.running)
    assert cam.state == "ended" and "truncated" in cam.error and str(cut) in cam.error
    assert 0 < cam.counts["captured"] < N_FRAMES
    cam.close()


@pytest.mark.parametrize(
    "source",
    [
        pytest.param("garbage", id="garbage_file"),
        pytest.param("/nonexistent/omni.avi", id="missing_file"),
        pytest.param("/dev/video97", id="missing_v4l2_path"),
        pytest.param("97", id="missing_device_index"),
    ],
)
def test_a_source_that_cannot_be_opened_is_retried_and_reported(
    source: str, tmp_path: Path
) -> None:
    if source == "garbage":
        source = str(tmp_path / "garbage.avi")
        Path(source).write_bytes(np.random.default_rng(0).bytes(50_000))
    cam = VideoCamera(source, retry_s=FAST)
    _until(lambda: cam.counts.get("open_failures", 0) >= 3)  # retried, never raised
    assert cam.state == "retrying" and "cannot open" in cam.error and source in cam.error
    assert cam.take() == () and cam.wait(0.01) is False
    cam.close()
    assert cam.state == "closed" and not cam.running


def test_frames_of_the_wrong_size_are_refused_and_counted(video: Video) -> None:
    cam = VideoCamera(str(video.path), fps=0, expected_size=(320, 240))
    _until(lambda: not cam.running)
    assert cam.take() == () and cam.counts == {"wrong_size": N_FRAMES}
    assert "640x480 px, expected 320x240" in cam.error
    cam.close()


class FakeCapture:
    """A live camera: ``script`` is what each grab yields (an image, None for an unreadable
    frame, False for a failed grab); after the script every grab fails."""

    def __init__(self, script: list[Any]) -> None:
        self.script = list(script)
        self.released = False
        self.item: Any = None

    def isOpened(self) -> bool:  # noqa: N802 (OpenCV's name)
        return True

    def grab(self) -> bool:
        if not self.script or self.script[0] is False:
            if self.script:
                self.script.pop(0)
            return False
        self.item = self.script.pop(0)
        return True

    def retrieve(self) -> tuple[bool, Any]:
        return self.item is not None, self.item

    def get(self, prop_id: int) -> float:
        return {15: 50.0, 14: 2.0}.get(prop_id, -1.0)  # exposure 50 x 100 us, gain 2

    def release(self) -> None:
        self.released = True


class FakeOpener:
    """Opens each source in turn from ``plan``: a FakeCapture, None (fails) or an exception."""

    def __init__(self, plan: list[Any]) -> None:
        self.plan = plan
        self.opened: list[FakeCapture] = []

    def __call__(self, source: int | str) -> FakeCapture:
        item = self.plan.pop(0) if self.plan else None
        if isinstance(item, Exception):
            raise item
        cap = item or FakeCapture([])
        if item is None:
            cap.isOpened = lambda: False  # type: ignore[method-assign]
        self.opened.append(cap)
        return cap


def test_a_camera_that_vanishes_is_reported_and_reopened_with_its_frames_resuming() -> None:
    bgr = np.zeros((48, 64, 3), np.uint8)
    bgr[..., 0] = 200  # blue in BGR
    first = FakeCapture([bgr, None, bgr[..., 0].astype(np.float32), bgr])
    second = FakeCapture([bgr, bgr[:, :, :1].squeeze(2)])  # a grey frame is made RGB
    opener = FakeOpener([first, None, RuntimeError("usb gone"), second])
    cam = VideoCamera("0", capture_factory=opener, retry_s=FAST, max_read_failures=3)
    assert cam.source == 0  # a device index
    frames: list[CameraFrame] = []
    _until(lambda: (frames.extend(cam.take()) or cam.counts.get("open_failures", 0)) >= 3)
    frames += cam.take()
    assert cam.state == "retrying" and "cannot open (attempt 3)" in cam.error
    cam.close()
    assert not cam.running and first.released and second.released
    c = cam.counts
    assert c["unreadable"] == 2 and c["captured"] == 4 and c["lost"] == 2
    assert c["read_failures"] == 6 and c["reopened"] == 1
    # seq counts every grab, the rejected ones too; the last frame (a grey one) is never dropped
    assert {f.seq for f in frames} <= {1, 4, 5, 6} and frames[-1].seq == 6
    for f in frames:  # BGR -> RGB; grey -> RGB
        assert f.image[0, 0].tolist() == ([200] * 3 if f.seq == 6 else [0, 0, 200])
        assert f.exposure_s == pytest.approx(0.005) and f.gain == 2.0


def test_a_camera_that_opens_but_never_delivers_backs_off_and_keeps_trying() -> None:
    opener = FakeOpener([FakeCapture([]) for _ in range(20)])
    cam = VideoCamera("/dev/video0", capture_factory=opener, retry_s=FAST, max_read_failures=2)
    _until(lambda: cam.counts.get("lost", 0) >= 3)
    cam.close()
    c = cam.counts
    assert "captured" not in c and c["reopened"] >= 2 and c["read_failures"] >= 6
    assert "'/dev/video0': lost after 2 failed grabs" in cam.error
    assert cam.state == "closed" and all(cap.released for cap in opener.opened)


def test_a_capture_reporting_nonsense_properties_still_plays_with_the_defaults(
    video: Video,
) -> None:
    class Odd:
        def __init__(self, source: int | str) -> None:
            self.cap = cv2.VideoCapture(source)
            self.isOpened, self.grab, self.retrieve = (
                self.cap.isOpened,
                self.cap.grab,
                self.cap.retrieve,
            )
            self.release = self.cap.release

        def get(self, prop_id: int) -> float:
            if prop_id == 5:
                raise RuntimeError("no fps here")
            return float("nan")

    cam = VideoCamera(str(video.path), capture_factory=Odd)  # paced at the default 30 fps
    _until(lambda: not cam.running)
    (f,) = cam.take()
    assert f.seq == N_FRAMES and (f.exposure_s, f.gain) == (0.01, 1.0)
    assert cam.state == "ended" and cam.counts["captured"] == N_FRAMES


class StubCamera:
    def __init__(self, frames: list[CameraFrame]) -> None:
        self.frames, self.closed = frames, False

    def take(self) -> tuple[CameraFrame, ...]:
        out, self.frames = tuple(self.frames), []
        return out

    def close(self) -> None:
        self.closed = True


def test_camera_hal_adds_the_camera_images_to_a_serial_boards_reads() -> None:
    port = serial.serial_for_url("loop://", timeout=0)
    board = SerialBoard(port, robot=0, n_drive=3, n_free=3, n_kickers=3, max_voltage=24.0)
    img = CameraFrame(np.zeros((48, 64, 3), np.uint8), t=0.5, robot=0, seq=1)
    cam = StubCamera([img])
    hal = CameraHal(board, cam)
    assert isinstance(hal, Hal) and isinstance(cam, FrameSource)
    port.write(encode_frame(ENCODER, 0, encoder_payload(5000, np.zeros(3, int), np.zeros(3, int))))
    inp = hal.read()
    assert len(inp.frames) == 1 and inp.images == (img,) and inp.detections == ()
    assert hal.read() == HalInput()  # nothing new on either side
    hal.write(ActuatorCommand(voltages=np.array([1.0, -1.0, 0.0])))
    assert port.in_waiting > 0  # the command went to the board
    hal.close()
    assert cam.closed


def test_camera_hal_with_a_video_camera(video: Video) -> None:
    class Base:
        def read(self) -> HalInput:
            return HalInput()

        def write(self, command: ActuatorCommand) -> None: ...

    cam = VideoCamera(str(video.path), fps=0, expected_size=SIZE)
    hal = CameraHal(Base(), cam)
    _until(lambda: not cam.running)
    (f,) = hal.read().images
    assert f.seq == N_FRAMES and hal.read().images == ()
    hal.close()


def test_importing_the_hal_does_not_load_opencv() -> None:
    code = "import sys, omnisoccer.hal; print('cv2' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
