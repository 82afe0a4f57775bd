"""Serial HAL backend: a motor and kicker board on a serial line (pyserial).

The host (robot computer) sends motor voltages and kick commands; the board sends encoder ticks
and kicker state. Both directions use the same frame:

| offset | size | field | Type (Unit) |
|---|---|---|---|
| 0 | 2 | start of frame ``0xA5 0x5A`` | bytes |
| 2 | 1 | frame type (table below) | uint8 |
| 3 | 1 | sequence number, +1 per frame and sender, wraps | uint8 |
| 4 | 1 | payload length N (0..64) | uint8 |
| 5 | N | payload (little-endian) | bytes |
| 5+N | 2 | CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of bytes 2..4+N, big-endian | uint16 |

Payloads (all little-endian):

| type | direction | payload | Type (Unit) |
|---|---|---|---|
| 0x01 MOTOR | host -> board | n drive voltages | n x int16 (mV) |
| 0x02 KICK | host -> board | kicker index, ball speed | uint8, uint16 (mm/s) |
| 0x81 ENCODER | board -> host | board time | uint32 (µs) |
| | | n_drive, n_free | uint8, uint8 |
| | | cumulative ticks, drive then free | (n_drive + n_free) x int32 (counts) |
| 0x82 KICKER | board -> host | ready bits (bit i = kicker i) | uint8 |
| | | kicker holding the ball, -1 none | int8 |
| | | n_kickers | uint8 |

The board's 32-bit counters and clock wrap; the host unwraps them into int64 counts and seconds.
The receiver resynchronises on the start bytes after any error; frames with a bad CRC, a bad
length, an unknown type or a payload that does not fit their type are dropped and counted in
:attr:`FrameParser.rejected`, never raised.
"""

from __future__ import annotations

import binascii
import struct
from collections import Counter
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.protocol import NOTHING, HalInput

SOF = b"\xa5\x5a"
MAX_PAYLOAD = 64
HEADER_SIZE = 5
CRC_SIZE = 2
MOTOR, KICK, ENCODER, KICKER = 0x01, 0x02, 0x81, 0x82
FRAME_TYPES = (MOTOR, KICK, ENCODER, KICKER)
_KICK = struct.Struct("<BH")
_ENC_HEAD = struct.Struct("<IBB")
_KICKER = struct.Struct("<BbB")


class SerialFrameError(ValueError):
    """A value that cannot be put into a frame (the message names the field)."""


def crc16_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection); '123456789' -> 0x29B1."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(ftype: int, seq: int, payload: bytes) -> bytes:
    """One frame (see the module table)."""
    if not 0 <= ftype <= 0xFF or len(payload) > MAX_PAYLOAD:
        raise SerialFrameError(f"frame type {ftype} or payload length {len(payload)} invalid")
    body = bytes((ftype, seq & 0xFF, len(payload))) + payload
    return SOF + body + crc16_ccitt(body).to_bytes(2, "big")


def motor_payload(voltages: np.ndarray, max_voltage: float) -> bytes:
    """MOTOR payload: voltages (V) clipped to +-max_voltage, as int16 millivolts."""
    v = np.asarray(voltages, dtype=np.float64)
    if v.ndim != 1 or not 1 <= v.size <= MAX_PAYLOAD // 2 or not np.isfinite(v).all():
        raise SerialFrameError(f"motor voltages must be 1..32 finite values, got {v!r}")
    mv = np.round(np.clip(v, -max_voltage, max_voltage) * 1000.0)
    return np.clip(mv, -32768, 32767).astype("<i2").tobytes()


def kick_payload(kicker: int, speed: float) -> bytes:
    """KICK payload: kicker index and ball speed (m/s -> mm/s, clipped to 0..65.535 m/s)."""
    if not 0 <= kicker <= 0xFF or not np.isfinite(speed):
        raise SerialFrameError(f"kick: kicker {kicker} must be 0..255, speed finite")
    return _KICK.pack(kicker, int(np.clip(round(speed * 1000.0), 0, 0xFFFF)))


def encoder_payload(t_us: int, drive: np.ndarray, free: np.ndarray) -> bytes:
    """ENCODER payload (board side): time (µs, wraps at 2**32) and int32 tick counters."""
    d = np.asarray(drive, dtype=np.int64)
    f = np.asarray(free, dtype=np.int64)
    if _ENC_HEAD.size + 4 * (d.size + f.size) > MAX_PAYLOAD:
        raise SerialFrameError("encoder: too many wheels for one frame")
    ticks = ((np.concatenate([d, f]) + 2**31) % 2**32 - 2**31).astype("<i4")  # int32 wrap
    return _ENC_HEAD.pack(t_us & 0xFFFFFFFF, d.size, f.size) + ticks.tobytes()


def kicker_payload(ready: np.ndarray, ball_in_mouth: int) -> bytes:
    """KICKER payload (board side): ready bits, kicker holding the ball (-1 none)."""
    r = np.asarray(ready, dtype=bool)
    if r.size > 8 or not -1 <= ball_in_mouth < max(r.size, 1):
        raise SerialFrameError(f"kicker: {r.size} kickers (max 8), ball {ball_in_mouth}")
    mask = int(np.sum(r.astype(np.int64) << np.arange(r.size)))
    return _KICKER.pack(mask, ball_in_mouth, r.size)


@dataclass(frozen=True)
class Frame:
    """One received, CRC-checked frame."""

    ftype: int
    seq: int
    payload: bytes


class FrameParser:
    """Streaming frame parser that resynchronises on errors.

    Attributes:
        rejected: counts of ``bad_crc``, ``bad_length``, ``unknown_type`` and ``junk_bytes``
            (bytes skipped while looking for a start of frame).
        accepted: frames returned.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.rejected: Counter[str] = Counter()
        self.accepted = 0

    def feed(self, data: bytes) -> list[Frame]:
        """Every complete valid frame in ``data`` plus what was buffered, in order."""
        self._buf += data
        buf = self._buf
        out: list[Frame] = []
        while True:
            i = buf.find(SOF)
            if i < 0:
                keep = 1 if buf[-1:] == SOF[:1] else 0  # a start byte split over reads
                self.rejected["junk_bytes"] += len(buf) - keep
                del buf[: len(buf) - keep]
                break
            if i:
                self.rejected["junk_bytes"] += i
                del buf[:i]
            if len(buf) < HEADER_SIZE:
                break
            n = buf[4]
            if n > MAX_PAYLOAD:
                self.rejected["bad_length"] += 1
                del buf[:1]  # resync from the next byte
                continue
            end = HEADER_SIZE + n + CRC_SIZE
            if len(buf) < end:
                break
            body = bytes(buf[2 : HEADER_SIZE + n])
            if crc16_ccitt(body) != int.from_bytes(buf[end - 2 : end], "big"):
                self.rejected["bad_crc"] += 1
                del buf[:1]
                continue
            del buf[:end]
            if body[0] not in FRAME_TYPES:
                self.rejected["unknown_type"] += 1
                continue
            self.accepted += 1
            out.append(Frame(body[0], body[1], body[3:]))
        return out


class SerialPort(Protocol):
    """The part of ``serial.Serial`` the board uses."""

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...


class SerialBoard:
    """A :class:`~omnisoccer.hal.protocol.Hal` backed by a serial motor and kicker board.

    :meth:`read` never blocks (the port is opened with ``timeout=0``) and reports no
    detections; :meth:`write` sends a MOTOR frame and, for a kick, a KICK frame.

    Args:
        port: an open serial port (``serial.Serial`` or ``serial.serial_for_url(...)``), opened
            with ``timeout=0`` so reads never block.
        robot: robot index, copied into every SensorFrame.
        n_drive: drive wheels (voltages per MOTOR frame, drive counters per ENCODER frame).
        n_free: free odometry wheels.
        n_kickers: kickers.
        max_voltage: supply voltage (V); commands are clipped to +-max_voltage.

    Attributes:
        parser: the frame parser (its ``rejected`` counts malformed frames).
        rejected: payload-level rejections (``bad_payload``, ``wrong_wheel_count``).
    """

    def __init__(
        self,
        port: SerialPort,
        robot: int = 0,
        n_drive: int = 3,
        n_free: int = 3,
        n_kickers: int = 3,
        max_voltage: float = 24.0,
    ) -> None:
        if not (n_drive >= 1 and n_free >= 0 and n_drive + n_free <= 14 and 0 <= n_kickers <= 8):
            raise SerialFrameError("SerialBoard: 1..14 wheels in all and 0..8 kickers")
        self.port = port
        self.robot, self.n_drive, self.n_free, self.n_kickers = robot, n_drive, n_free, n_kickers
        self.max_voltage = max_voltage
        self.parser = FrameParser()
        self.rejected: Counter[str] = Counter()
        self._seq = 0
        self._raw: np.ndarray | None = None  # last int32 counters
        self._ticks = np.zeros(n_drive + n_free, dtype=np.int64)
        self._t_raw: int | None = None
        self._t_us = 0
        self._ready = np.zeros(n_kickers, dtype=bool)
        self._ball = -1

    def _send(self, ftype: int, payload: bytes) -> None:
        self.port.write(encode_frame(ftype, self._seq, payload))
        self._seq = (self._seq + 1) & 0xFF

    def write(self, command: ActuatorCommand) -> None:
        """Send the command: one MOTOR frame, plus a KICK frame if ``command.kick >= 0``.

        Raises:
            SerialFrameError: wrong number of voltages, or a kicker index out of range.
        """
        v = np.asarray(command.voltages, dtype=np.float64)
        if v.shape != (self.n_drive,):
            raise SerialFrameError(
                f"ActuatorCommand.voltages: shape {v.shape}, want ({self.n_drive},)"
            )
        self._send(MOTOR, motor_payload(v, self.max_voltage))
        if command.kick >= 0:
            if command.kick >= self.n_kickers:
                raise SerialFrameError(f"ActuatorCommand.kick = {command.kick}: no such kicker")
            self._send(KICK, kick_payload(command.kick, command.kick_speed))

    def read(self) -> HalInput:
        """Parse what has arrived: one SensorFrame per valid ENCODER frame, oldest first, each
        with the kicker state the stream had reported by then; no detections (no camera)."""
        n = self.port.in_waiting
        if not n:
            return NOTHING
        out: list[SensorFrame] = []
        for f in self.parser.feed(self.port.read(n)):
            if f.ftype == ENCODER:
                if self._on_encoder(f.payload):
                    out.append(self._frame())
            elif f.ftype == KICKER:
                self._on_kicker(f.payload)
            # MOTOR/KICK frames are the host's own direction: not for us, ignored
        return HalInput(tuple(out)) if out else NOTHING

    def _frame(self) -> SensorFrame:
        """The SensorFrame of the counters, clock and kicker state now."""
        return SensorFrame(
            t=self._t_us * 1e-6,
            robot=self.robot,
            drive_ticks=self._ticks[: self.n_drive].copy(),
            free_ticks=self._ticks[self.n_drive :].copy(),
            kicker_ready=self._ready.copy(),
            ball_in_mouth=self._ball,
        )

    def _on_encoder(self, p: bytes) -> bool:
        if len(p) < _ENC_HEAD.size:
            self.rejected["bad_payload"] += 1
            return False
        t_raw, nd, nf = _ENC_HEAD.unpack_from(p)
        if len(p) != _ENC_HEAD.size + 4 * (nd + nf):
            self.rejected["bad_payload"] += 1
            return False
        if (nd, nf) != (self.n_drive, self.n_free):
            self.rejected["wrong_wheel_count"] += 1
            return False
        raw = np.frombuffer(p, dtype="<i4", offset=_ENC_HEAD.size).astype(np.int64)
        if self._raw is not None:
            # unwrap: the shortest signed step between two int32 readings
            self._ticks += (raw - self._raw + 2**31) % 2**32 - 2**31
            self._t_us += (t_raw - self._t_raw) % 2**32  # type: ignore[operator]
        else:
            self._ticks = raw.copy()
            self._t_us = t_raw
        self._raw, self._t_raw = raw, t_raw
        return True

    def _on_kicker(self, p: bytes) -> None:
        if len(p) != _KICKER.size:
            self.rejected["bad_payload"] += 1
            return
        mask, ball, nk = _KICKER.unpack(p)
        if nk != self.n_kickers or not -1 <= ball < nk:
            self.rejected["bad_payload"] += 1
            return
        self._ready = ((mask >> np.arange(nk)) & 1).astype(bool)
        self._ball = ball


def decode_motor(payload: bytes) -> np.ndarray:
    """Board side: MOTOR payload -> (n,) voltages (V)."""
    if len(payload) % 2 or not payload:
        raise SerialFrameError(f"MOTOR payload of {len(payload)} bytes")
    return np.frombuffer(payload, dtype="<i2").astype(np.float64) / 1000.0


def decode_kick(payload: bytes) -> tuple[int, float]:
    """Board side: KICK payload -> (kicker, ball speed m/s)."""
    if len(payload) != _KICK.size:
        raise SerialFrameError(f"KICK payload of {len(payload)} bytes")
    k, mm = _KICK.unpack(payload)
    return k, mm / 1000.0
