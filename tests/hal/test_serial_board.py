"""Serial board backend over pyserial's loop://: frames, CRC, unwrapping, malformed input."""

from __future__ import annotations

import numpy as np
import pytest
import serial

from omnisoccer.hal.frames import ActuatorCommand
from omnisoccer.hal.serial_board import (
    ENCODER,
    KICK,
    KICKER,
    MOTOR,
    FrameParser,
    SerialBoard,
    SerialFrameError,
    crc16_ccitt,
    decode_kick,
    decode_motor,
    encode_frame,
    encoder_payload,
    kicker_payload,
)


@pytest.fixture
def port() -> serial.Serial:
    p = serial.serial_for_url("loop://", timeout=0)
    yield p
    p.close()


def test_crc_check_value() -> None:
    assert crc16_ccitt(b"123456789") == 0x29B1  # CRC-16/CCITT-FALSE catalogue check value


def test_commands_reach_the_board_exactly(port: serial.Serial) -> None:
    board = SerialBoard(port, n_drive=3)
    board.write(ActuatorCommand(np.array([12.3456, -7.0, 30.0]), kick=2, kick_speed=6.25))
    frames = FrameParser().feed(port.read(port.in_waiting))  # loop:// echoes what we wrote
    assert [f.ftype for f in frames] == [MOTOR, KICK]
    assert [f.seq for f in frames] == [0, 1]
    v = decode_motor(frames[0].payload)
    assert np.allclose(v, [12.346, -7.0, 24.0], atol=5e-4)  # 1 mV steps, clipped to 24 V
    assert decode_kick(frames[1].payload) == (2, 6.25)
    assert len(frames[0].payload) == 6 and port.in_waiting == 0


def test_encoder_ticks_unwrap_across_int32(port: serial.Serial) -> None:
    board = SerialBoard(port, robot=4, n_drive=3, n_free=3)
    start = np.array([2**31 - 250, -(2**31) + 100, 0, 5, 2**31 - 1, -7])
    step = np.array([100, -100, 37, -1, 1000, 3])
    t0 = 2**32 - 20_000  # the board's µs clock wraps after 71.6 min
    for k in range(10):
        ticks = start + k * step
        port.write(encode_frame(ENCODER, k, encoder_payload(t0 + k * 5_000, ticks[:3], ticks[3:])))
        (frame,) = board.read().frames
    assert frame.robot == 4
    np.testing.assert_array_equal(frame.drive_ticks, (start + 9 * step)[:3])
    np.testing.assert_array_equal(frame.free_ticks, (start + 9 * step)[3:])
    assert frame.drive_ticks.dtype == np.int64
    assert frame.t == pytest.approx((t0 + 45_000) * 1e-6)  # unwrapped past 2**32 µs
    assert board.read().frames == ()  # nothing new


def test_kicker_state(port: serial.Serial) -> None:
    board = SerialBoard(port, n_kickers=3)
    port.write(encode_frame(KICKER, 0, kicker_payload(np.array([True, False, True]), 1)))
    port.write(encode_frame(ENCODER, 1, encoder_payload(10, np.zeros(3), np.zeros(3))))
    (f,) = board.read().frames
    assert f.kicker_ready.tolist() == [True, False, True] and f.ball_in_mouth == 1


def test_malformed_frames_rejected_and_counted(port: serial.Serial) -> None:
    """2000 telemetry frames, 30% with one flipped bit, junk between frames."""
    rng = np.random.default_rng(9)
    board = SerialBoard(port)
    good = bad = 0
    stream = bytearray()
    for k in range(2000):
        ticks = rng.integers(-1000, 1000, 6)
        f = bytearray(encode_frame(ENCODER, k, encoder_payload(k * 1000, ticks[:3], ticks[3:])))
        if rng.random() < 0.3:
            bit = int(rng.integers(16, 8 * len(f)))  # not in the start bytes
            f[bit // 8] ^= 1 << (bit % 8)
            bad += 1
        else:
            good += 1
        stream += f
        if rng.random() < 0.2:
            stream += rng.integers(0, 256, int(rng.integers(1, 20)), dtype=np.uint8).tobytes()
    stream += encode_frame(0x33, 0, b"\x01\x02")  # unknown type, valid CRC
    stream += encode_frame(ENCODER, 0, b"\x00\x01")  # payload too short for its type
    received = 0
    for i in range(0, len(stream), 97):  # arrives in arbitrary pieces
        port.write(bytes(stream[i : i + 97]))
        received += len(board.read().frames)
    p = board.parser
    assert p.accepted == good + 1  # every intact frame, plus the short-payload one
    assert good == 1421 and bad == 579
    assert p.rejected["bad_crc"] + p.rejected["bad_length"] >= bad
    assert p.rejected["unknown_type"] == 1 and board.rejected["bad_payload"] == 1
    assert received == good  # one SensorFrame per intact ENCODER frame


def test_random_bytes_never_raise(port: serial.Serial) -> None:
    rng = np.random.default_rng(1)
    board = SerialBoard(port)
    blob = rng.integers(0, 256, 200_000, dtype=np.uint8).tobytes()
    for i in range(0, len(blob), 4096):
        port.write(blob[i : i + 4096])
        board.read()
    assert board.parser.accepted == 0
    assert board.parser.rejected["junk_bytes"] > 190_000


def test_bad_commands_raise_clear_errors(port: serial.Serial) -> None:
    board = SerialBoard(port, n_drive=3, n_kickers=3)
    with pytest.raises(SerialFrameError, match="voltages"):
        board.write(ActuatorCommand(np.zeros(2)))
    with pytest.raises(SerialFrameError, match="kick"):
        board.write(ActuatorCommand(np.zeros(3), kick=3))
    with pytest.raises(SerialFrameError):
        board.write(ActuatorCommand(np.array([0.0, np.nan, 0.0])))
