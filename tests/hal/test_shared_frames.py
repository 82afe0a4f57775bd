"""Camera frames through shared memory: what arrives intact is handed out, a frame from the
wrong robot, a stale, torn, overwritten, forged or wrongly sized one is refused and counted,
and the segment is gone once its owner closes or dies."""

from __future__ import annotations

import asyncio
import dataclasses
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from omnisoccer.hal import ActuatorCommand, CameraHal, HalInput, HalServer, NetworkHal
from omnisoccer.hal.camera import CameraFrame
from omnisoccer.hal.codec import hal_codec
from omnisoccer.hal.shared_frames import (
    FrameNotice,
    SharedFrameReader,
    SharedFramesError,
    SharedFrameWriter,
    remove_segments,
)

KEY = bytes(range(32))
SIZE = (64, 48)  # (width, height) px: small frames, the same code as 640x480


def _frame(seq: int, robot: int = 2, size: tuple[int, int] = SIZE) -> CameraFrame:
    w, h = size
    image = np.random.default_rng(seq).integers(0, 256, (h, w, 3), dtype=np.uint8)
    return CameraFrame(image, t=seq / 30, robot=robot, seq=seq, exposure_s=0.008, gain=1.5)


class Inbox:
    """The notices a robot's HAL received (what ``NetworkHal.take_notices`` hands out)."""

    def __init__(self) -> None:
        self.notices: list[FrameNotice] = []

    def __call__(self) -> list[FrameNotice]:
        out, self.notices = self.notices, []
        return out


@pytest.fixture
def ring():
    writer = SharedFrameWriter(KEY, robot=2, size=SIZE, slots=3)
    inbox = Inbox()
    reader = SharedFrameReader(KEY, 2, inbox, expected_size=SIZE)
    yield writer, inbox, reader
    reader.close()
    writer.close()


def test_a_published_frame_arrives_intact(ring) -> None:
    writer, inbox, reader = ring
    sent = [_frame(1), _frame(2)]
    inbox.notices = [writer.publish(f) for f in sent]
    got = reader.take()
    assert len(got) == 2 and reader.state == "streaming"
    for a, b in zip(sent, got, strict=True):
        assert np.array_equal(a.image, b.image) and b.image.flags.writeable
        assert (a.t, a.robot, a.seq, a.exposure_s, a.gain) == (b.t, b.robot, b.seq, 0.008, 1.5)
    assert reader.counts.frames == 2 and not reader.counts.rejected
    assert reader.take() == []  # each notice once


def test_the_notice_travels_on_the_hal_codec(ring) -> None:
    writer, inbox, reader = ring
    codec = hal_codec()
    inbox.notices = [codec.decode(codec.encode(writer.publish(_frame(1))))]
    assert len(reader.take()) == 1


def _rejected(reader: SharedFrameReader) -> dict[str, int]:
    return dict(reader.counts.rejected)


def test_a_frame_for_another_robot_is_refused(ring) -> None:
    writer, inbox, _ = ring
    other = SharedFrameReader(KEY, 3, inbox, expected_size=SIZE)
    inbox.notices = [writer.publish(_frame(1))]
    assert other.take() == [] and _rejected(other) == {"wrong_robot": 1}
    # a notice rewritten to name robot 3 still points into robot 2's segment
    inbox.notices = [dataclasses.replace(writer.publish(_frame(2)), robot=3)]
    assert other.take() == [] and _rejected(other) == {"wrong_robot": 2}
    assert "robot 2" in other.error
    other.close()


def test_a_stale_or_replayed_frame_is_refused(ring) -> None:
    writer, inbox, reader = ring
    first = writer.publish(_frame(5))
    inbox.notices = [first]
    assert len(reader.take()) == 1
    inbox.notices = [first, writer.publish(_frame(4))]  # the same again; an older one
    assert reader.take() == [] and _rejected(reader) == {"stale": 2}


def test_an_overwritten_slot_is_refused(ring) -> None:
    writer, inbox, reader = ring
    notices = [writer.publish(_frame(k)) for k in range(1, 5)]  # 3 slots: frame 1 is gone
    inbox.notices = notices
    got = reader.take()
    assert [f.seq for f in got] == [2, 3, 4] and _rejected(reader) == {"overwritten": 1}


def test_a_torn_frame_is_refused(ring) -> None:
    writer, inbox, reader = ring
    notice = writer.publish(_frame(1))
    # the writer's lock is odd while it writes: the reader finds it so
    at = 64 + notice.slot * writer.slot_size
    buf = writer._buf
    buf[at] += 1
    inbox.notices = [notice]
    assert reader.take() == [] and _rejected(reader) == {"torn": 1}
    buf[at] -= 1

    # the writer starts the slot again while the reader copies it
    class Racing(SharedFrameReader):
        def _copy_pixels(self, b, a, n):
            out = super()._copy_pixels(b, a, n)
            writer.publish(_frame(7))  # into the slot being copied
            return out

    racing = Racing(KEY, 2, inbox, expected_size=SIZE)
    writer.written = notice.slot  # the next publish goes to the slot being copied
    inbox.notices = [notice]
    assert racing.take() == [] and dict(racing.counts.rejected) == {"torn": 1}
    racing.close()


def test_forged_pixels_or_notices_are_refused(ring) -> None:
    writer, inbox, reader = ring
    notice = writer.publish(_frame(1))
    at = 64 + notice.slot * writer.slot_size + 128
    writer._buf[at + 10] ^= 0xFF  # one pixel changed behind the writer's back
    inbox.notices = [notice]
    assert reader.take() == [] and _rejected(reader) == {"bad_digest": 1}
    # a notice whose digest does not match, and a reader under another key
    inbox.notices = [dataclasses.replace(writer.publish(_frame(2)), digest="00" * 32)]
    assert reader.take() == [] and _rejected(reader) == {"bad_digest": 2}
    stranger = SharedFrameReader(bytes(32), 2, inbox, expected_size=SIZE)
    inbox.notices = [writer.publish(_frame(3))]
    assert stranger.take() == [] and dict(stranger.counts.rejected) == {"bad_digest": 1}
    stranger.close()


def test_a_frame_of_the_wrong_size_is_refused(ring) -> None:
    writer, inbox, _ = ring
    reader = SharedFrameReader(KEY, 2, inbox, expected_size=(640, 480))
    inbox.notices = [writer.publish(_frame(1))]
    assert reader.take() == [] and dict(reader.counts.rejected) == {"wrong_size": 1}
    assert "640x480" in reader.error
    reader.close()
    with pytest.raises(SharedFramesError, match="ring of"):
        writer.publish(_frame(2, size=(32, 24)))
    with pytest.raises(SharedFramesError, match="robot 1"):
        writer.publish(_frame(2, robot=1))


def test_a_missing_or_foreign_segment_is_refused(ring, tmp_path) -> None:
    writer, inbox, reader = ring
    good = writer.publish(_frame(1))
    inbox.notices = [dataclasses.replace(good, segment="omnisoccer-frames-nobody")]
    inbox.notices.append(dataclasses.replace(good, slot=9))
    assert reader.take() == [] and _rejected(reader) == {"no_segment": 1, "bad_slot": 1}
    assert reader.state == "waiting"


def test_the_owner_unlinks_its_segment_on_close() -> None:
    writer = SharedFrameWriter(KEY, robot=0, size=SIZE)
    path = f"/dev/shm/{writer.name}"
    assert os.path.exists(path)
    writer.close()
    writer.close()  # idempotent
    assert not os.path.exists(path)
    with pytest.raises(SharedFramesError, match="closed"):
        writer.publish(_frame(1, robot=0))


_OWNER = """
import sys, time
from omnisoccer.hal.shared_frames import SharedFrameWriter
w = SharedFrameWriter(bytes(32), robot=0, size=(64, 48))
print(w.name, flush=True)
time.sleep(60)
"""

_READER = """
import sys, time
from omnisoccer.hal.shared_frames import _Mapping
m = _Mapping(sys.argv[1])
print("mapped", flush=True)
time.sleep(60)
"""


def _child(code: str, *args: str) -> tuple[subprocess.Popen, str]:
    p = subprocess.Popen(
        [sys.executable, "-c", code, *args], stdout=subprocess.PIPE, text=True, env=os.environ
    )
    assert p.stdout is not None
    return p, p.stdout.readline().strip()


def _gone(path: str, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if not os.path.exists(path):
            return True
        time.sleep(0.05)
    return False


def test_a_crashed_reader_leaves_the_segment_to_its_owner() -> None:
    writer = SharedFrameWriter(KEY, robot=0, size=SIZE)
    reader, said = _child(_READER, writer.name)
    assert said == "mapped"
    reader.send_signal(signal.SIGKILL)
    reader.wait()
    inbox = Inbox()
    inbox.notices = [writer.publish(_frame(1, robot=0))]
    assert len(SharedFrameReader(KEY, 0, inbox).take()) == 1  # the owner goes on
    writer.close()
    assert not os.path.exists(f"/dev/shm/{writer.name}")


def test_a_crashed_owners_segment_is_removed() -> None:
    owner, name = _child(_OWNER)
    assert os.path.exists(f"/dev/shm/{name}")
    owner.send_signal(signal.SIGKILL)  # its resource tracker unlinks what it leaked
    owner.wait()
    assert _gone(f"/dev/shm/{name}")
    assert remove_segments([name]) == []  # and the launcher's sweep finds nothing left


def test_the_launchers_sweep_removes_a_leftover_segment() -> None:
    writer = SharedFrameWriter(KEY, robot=0, size=SIZE)
    assert remove_segments([writer.name, "omnisoccer-frames-nobody"]) == [writer.name]
    assert not os.path.exists(f"/dev/shm/{writer.name}")
    writer.close()  # nothing left to unlink: no error


def test_a_camera_hal_hands_out_the_frames_as_images(ring) -> None:
    writer, inbox, reader = ring

    class Base:
        def read(self) -> HalInput:
            return HalInput()

        def write(self, command) -> None: ...

    hal = CameraHal(Base(), reader)
    inbox.notices = [writer.publish(_frame(1))]
    inp = hal.read()
    assert len(inp.images) == 1 and inp.images[0].seq == 1


def test_notices_travel_signed_on_the_hal_link_and_the_frames_arrive() -> None:
    async def run() -> None:
        server = await HalServer.open(KEY, [3], [1])
        robot = await NetworkHal.open(KEY, 0, server.address)
        robot.write(ActuatorCommand(np.zeros(3)))
        await asyncio.sleep(0.05)
        server.poll(0.0)  # learns the robot's address from its command
        writer = SharedFrameWriter(KEY, robot=0, size=SIZE)
        reader = SharedFrameReader(KEY, 0, robot.take_notices, expected_size=SIZE)
        hal = CameraHal(robot, reader)
        try:
            for k in range(1, 4 + NetworkHal.max_notices):
                assert server.send_notice(writer.publish(_frame(k, robot=0)))
            assert await robot.wait(1.0)
            await asyncio.sleep(0.05)
            images = hal.read().images  # the newest max_notices notices are kept ...
            assert robot.dropped["notices_unread"] == 3
            # ... of which the ring (4 slots) still holds the last 4 frames
            assert [f.seq for f in images] == [8, 9, 10, 11]
            assert dict(reader.counts.rejected) == {"overwritten": 4}
            assert server.stats.notices_sent == 3 + NetworkHal.max_notices
        finally:
            reader.close()
            writer.close()
            server.close()
            robot.close()

    asyncio.run(run())
