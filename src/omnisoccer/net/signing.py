"""Signed frames: HMAC-SHA256 under a per-team key, a per-sender sequence number and time stamp.

Frame layout (little-endian), after MAVLink 2's signing block:

| offset | size | field | Type (Unit) |
|---|---|---|---|
| 0 | 2 | magic ``b"OS"`` | bytes |
| 2 | 1 | frame version (1) | uint8 |
| 3 | 1 | key id (the team's key slot) | uint8 |
| 4 | 2 | sender id | uint16 |
| 6 | 1 | link id (one stream per sender and link) | uint8 |
| 7 | 4 | sequence number, +1 per frame, wraps at 2**32 | uint32 |
| 11 | 6 | time stamp, 10 µs ticks since 2015-01-01 00:00 UTC | uint48 |
| 17 | n | body (``net.codec`` msgpack bytes) | bytes |
| 17+n | 32 | tag = HMAC-SHA256(key, bytes 0 .. 17+n) | bytes |

Verification order (MAVLink 2 rules, docs/references.md): size and header sanity; the tag, compared
with :func:`hmac.compare_digest`; then freshness (not more than ``max_age_s`` behind the local
clock, nor ``max_future_s`` ahead of it; not older than the stream's newest frame by more than
``reorder_window_s``; not a time stamp this stream has already used). Only a frame that passes
all of these updates the stream's replay state, so a forged or badly signed frame can never lock
out the real sender. Senders make their time stamps strictly increasing, so a restarted sender
(sequence back at 0) is still accepted. Every rejection is counted by reason.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import time
from collections import Counter, deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

MAGIC = b"OS"
FRAME_VERSION = 1
HEADER = struct.Struct("<2sBBHBIIH")  # magic, ver, key, sender, link, seq, ts_lo32, ts_hi16
HEADER_SIZE = HEADER.size  # 17 bytes
TAG_SIZE = 32
OVERHEAD = HEADER_SIZE + TAG_SIZE
EPOCH_2015_NS = 1_420_070_400 * 1_000_000_000
TICK_NS = 10_000  # 10 µs
TS_MAX = 2**48 - 1
MIN_KEY_BYTES = 16

#: Every reason :class:`Verifier` can reject a frame for.
REJECT_REASONS = (
    "truncated",
    "oversized",
    "bad_magic",
    "bad_version",
    "unknown_key",
    "bad_tag",
    "stale",
    "future",
    "out_of_window",
    "replay",
)


class SigningError(ValueError):
    """A key or a signing parameter is invalid (raised at construction, never on receive)."""


def wall_clock_ticks() -> int:
    """Now, in 10 µs ticks since 2015-01-01 00:00 UTC (the frame's time stamp unit)."""
    return (time.time_ns() - EPOCH_2015_NS) // TICK_NS


def seconds_to_ticks(s: float) -> int:
    """A duration (s) in time-stamp ticks (10 µs)."""
    return round(s * 1e9 / TICK_NS)


def clock_from_seconds(seconds: Callable[[], float]) -> Callable[[], int]:
    """A tick clock (for :class:`Signer`/:class:`Verifier`) from a clock in seconds.

    In-process matches pass the simulation clock, so signing is deterministic and freshness is
    judged in simulation time: ``Signer(key, 3, clock=clock_from_seconds(lambda: sim.t))``.
    """
    return lambda: seconds_to_ticks(seconds())


class FrameHeader(NamedTuple):
    """The authenticated header of a verified frame (immutable; a named tuple rather than a
    frozen dataclass: several times cheaper to build, and one is built per frame).

    Attributes:
        key_id: the key slot that signed it.
        sender: sender id (e.g. robot number; the station uses its own id).
        link: link id (0 unless a sender has several links).
        seq: sequence number (uint32).
        timestamp: time stamp (10 µs ticks since 2015-01-01 UTC).
    """

    key_id: int
    sender: int
    link: int
    seq: int
    timestamp: int


def _check_key(key: bytes) -> bytes:
    if not isinstance(key, bytes | bytearray) or len(key) < MIN_KEY_BYTES:
        raise SigningError(f"team key must be at least {MIN_KEY_BYTES} bytes")
    return bytes(key)


class _Tagger:
    """HMAC-SHA256 under one key, keyed once: the stdlib's ``hmac`` object holds the key's
    inner and outer hash states (RFC 2104, section 4) and each tag starts from a copy of it.

    The same tags as ``hmac.digest(key, m, "sha256")`` (tested), and cheaper: the one-shot
    call looks its digest up and keys it anew on every call, and a station checks ten
    observations per cycle.
    """

    def __init__(self, key: bytes) -> None:
        self._keyed = hmac.new(key, digestmod=hashlib.sha256)

    def tag(self, msg: bytes) -> bytes:
        """The 32-byte tag of ``msg``."""
        h = self._keyed.copy()
        h.update(msg)
        return h.digest()


class Signer:
    """Signs bodies for one sender and link, with rising sequence numbers and time stamps.

    Args:
        key: the team's secret key (>= 16 bytes).
        sender: sender id (0..65535).
        key_id: key slot id written into the header (0..255).
        link: link id (0..255).
        clock: returns now in ticks (10 µs since 2015-01-01); defaults to the wall clock. A
            simulation passes its own clock for deterministic runs.
    """

    def __init__(
        self,
        key: bytes,
        sender: int,
        key_id: int = 0,
        link: int = 0,
        clock: Callable[[], int] = wall_clock_ticks,
    ) -> None:
        if not (0 <= sender <= 0xFFFF and 0 <= key_id <= 0xFF and 0 <= link <= 0xFF):
            raise SigningError("sender must fit 16 bits, key_id and link 8 bits")
        self._tagger = _Tagger(_check_key(key))
        self.sender, self.key_id, self.link = sender, key_id, link
        self._clock = clock
        self.seq = 0
        self._last_ts = -1

    def sign(self, body: bytes) -> bytes:
        """One signed frame carrying ``body``."""
        ts = max(int(self._clock()), self._last_ts + 1) & TS_MAX  # strictly rising
        self._last_ts = ts
        header = HEADER.pack(
            MAGIC,
            FRAME_VERSION,
            self.key_id,
            self.sender,
            self.link,
            self.seq,
            ts & 0xFFFFFFFF,
            ts >> 32,
        )
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        msg = header + body
        return msg + self._tagger.tag(msg)


@dataclass
class _Stream:
    newest: int
    recent: deque[int]
    recent_set: set[int]
    floor: int = -1  # every time stamp <= floor has been forgotten: reject it


class Verifier:
    """Checks signed frames and keeps the replay state of every (key, sender, link) stream.

    Args:
        keys: key id -> team key.
        clock: now in ticks (10 µs since 2015-01-01); the same clock the signers use.
        max_age_s: reject frames whose time stamp is more than this behind the local clock.
        max_future_s: reject frames whose time stamp is more than this ahead of it.
        reorder_window_s: accept frames up to this much older than the stream's newest, once.
        max_frame_bytes: largest frame accepted (bytes).
        recent: how many time stamps per stream are remembered for duplicate detection.

    Attributes:
        rejected: Counter of rejection reasons (see :data:`REJECT_REASONS`).
        accepted: number of frames accepted.
    """

    def __init__(
        self,
        keys: Mapping[int, bytes],
        clock: Callable[[], int] = wall_clock_ticks,
        max_age_s: float = 60.0,
        max_future_s: float = 5.0,
        reorder_window_s: float = 0.5,
        max_frame_bytes: int = 65_507,
        recent: int = 256,
    ) -> None:
        if not keys:
            raise SigningError("at least one key is needed")
        self._keys = {int(k): _Tagger(_check_key(v)) for k, v in keys.items()}
        self._clock = clock
        self._max_age = seconds_to_ticks(max_age_s)
        self._max_future = seconds_to_ticks(max_future_s)
        self._window = seconds_to_ticks(reorder_window_s)
        self._max_bytes = max_frame_bytes
        self._recent = recent
        self._streams: dict[tuple[int, int, int], _Stream] = {}
        self.rejected: Counter[str] = Counter()
        self.accepted = 0

    def verify(self, frame: bytes) -> tuple[FrameHeader, bytes] | None:
        """The header and body of a valid, fresh frame, or None (and a counted reason).

        Never raises on any input bytes.
        """
        reason = self._check(frame)
        if isinstance(reason, str):
            self.rejected[reason] += 1
            return None
        return reason

    def _check(self, frame: bytes) -> str | tuple[FrameHeader, bytes]:
        n = len(frame)
        if n < OVERHEAD:
            return "truncated"
        if n > self._max_bytes:
            return "oversized"
        magic, ver, key_id, sender, link, seq, ts_lo, ts_hi = HEADER.unpack_from(frame)
        if magic != MAGIC:
            return "bad_magic"
        if ver != FRAME_VERSION:
            return "bad_version"
        tagger = self._keys.get(key_id)
        if tagger is None:
            return "unknown_key"
        # Slices of the frame, not a memoryview's: a few hundred bytes copy in less time than
        # a view costs to make.
        end = n - TAG_SIZE
        if not hmac.compare_digest(tagger.tag(frame[:end]), frame[end:]):
            return "bad_tag"
        # --- authentic from here on; now freshness, and only then the replay state
        ts = ts_lo | (ts_hi << 32)
        now = int(self._clock())
        if ts < now - self._max_age:
            return "stale"
        if ts > now + self._max_future:
            return "future"
        sid = (key_id, sender, link)
        st = self._streams.get(sid)
        if st is not None:
            if ts < st.newest - self._window or ts <= st.floor:
                return "out_of_window"
            if ts in st.recent_set:
                return "replay"
        else:
            st = self._streams[sid] = _Stream(ts, deque(), set())
        st.newest = max(st.newest, ts)
        st.recent.append(ts)
        st.recent_set.add(ts)
        if len(st.recent) > self._recent:
            old = st.recent.popleft()
            st.recent_set.discard(old)
            st.floor = max(st.floor, old)
        self.accepted += 1
        return FrameHeader(key_id, sender, link, seq, ts), bytes(frame[HEADER_SIZE:end])

    def forget(self, sender: int, key_id: int = 0, link: int = 0) -> None:
        """Drop one stream's replay state (e.g. when a robot is replaced)."""
        self._streams.pop((key_id, sender, link), None)
