"""Signing: tag first, then freshness, then replay state (MAVLink 2 rules), every reason counted."""

from __future__ import annotations

import pytest

from omnisoccer.net.signing import (
    HEADER_SIZE,
    OVERHEAD,
    REJECT_REASONS,
    Signer,
    SigningError,
    Verifier,
    seconds_to_ticks,
)

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
T0 = seconds_to_ticks(1_000_000.0)  # an arbitrary "now" in ticks


class Clock:
    """A settable clock in ticks (10 µs)."""

    def __init__(self, t: int = T0) -> None:
        self.t = t

    def __call__(self) -> int:
        return self.t

    def advance(self, s: float) -> None:
        self.t += seconds_to_ticks(s)


def make(clock: Clock, sender: int = 5, key: bytes = KEY) -> tuple[Signer, Verifier]:
    return Signer(key, sender, clock=clock), Verifier({0: KEY}, clock=clock)


def test_valid_frame_accepted_with_its_header() -> None:
    clock = Clock()
    s, v = make(clock)
    frame = s.sign(b"hello")
    assert len(frame) == len(b"hello") + OVERHEAD == 5 + 17 + 32
    header, body = v.verify(frame)
    assert body == b"hello"
    assert (header.sender, header.seq, header.timestamp) == (5, 0, T0)
    assert v.accepted == 1 and sum(v.rejected.values()) == 0


def test_every_single_bit_flip_is_rejected() -> None:
    clock = Clock()
    s, v = make(clock)
    frame = s.sign(b"\x93\x01\x01\x90" * 4)
    n_bits = 8 * len(frame)
    for bit in range(n_bits):
        bad = bytearray(frame)
        bad[bit // 8] ^= 1 << (bit % 8)
        assert v.verify(bytes(bad)) is None
    assert sum(v.rejected.values()) == n_bits == 8 * (16 + OVERHEAD)
    assert v.rejected["bad_tag"] >= n_bits - 8 * 4  # all but magic/version/key-id bits
    assert v.accepted == 0
    assert v.verify(frame) is not None  # the genuine frame still passes afterwards


def test_forged_replayed_stale_future_and_truncated_are_counted() -> None:
    clock = Clock()
    s, v = make(clock)
    forger = Signer(OTHER_KEY, 5, clock=clock)
    f1 = s.sign(b"a")
    assert v.verify(f1) is not None
    assert v.verify(f1) is None  # replay
    assert v.verify(forger.sign(b"evil")) is None  # bad tag
    assert v.verify(f1[: HEADER_SIZE + 3]) is None  # truncated
    assert v.verify(b"XX" + s.sign(b"b")[2:]) is None  # bad magic
    old = Signer(KEY, 6, clock=Clock(T0 - seconds_to_ticks(61.0)))
    assert v.verify(old.sign(b"c")) is None  # stale (> 60 s behind)
    ahead = Signer(KEY, 7, clock=Clock(T0 + seconds_to_ticks(6.0)))
    assert v.verify(ahead.sign(b"d")) is None  # future (> 5 s ahead)
    unknown_key = Signer(KEY, 8, key_id=3, clock=clock)
    assert v.verify(unknown_key.sign(b"e")) is None
    assert v.verify(b"\x00" * 70_000) is None
    assert dict(v.rejected) == {
        "replay": 1,
        "bad_tag": 1,
        "truncated": 1,
        "bad_magic": 1,
        "stale": 1,
        "future": 1,
        "unknown_key": 1,
        "oversized": 1,
    }
    assert set(v.rejected) <= set(REJECT_REASONS)


def test_forged_frame_never_moves_replay_state() -> None:
    """A badly signed frame with a far-future stamp must not lock out the real sender."""
    clock = Clock()
    s, v = make(clock)
    assert v.verify(s.sign(b"1")) is not None
    forger = Signer(OTHER_KEY, 5, clock=Clock(T0 + seconds_to_ticks(4.0)))
    for _ in range(10):
        assert v.verify(forger.sign(b"lockout")) is None
    clock.advance(0.01)
    assert v.verify(s.sign(b"2")) is not None
    assert v.rejected["bad_tag"] == 10


def test_reordering_inside_the_window_is_accepted_once() -> None:
    clock = Clock()
    s, v = make(clock)
    frames = []
    for _ in range(5):
        frames.append(s.sign(b"x"))
        clock.advance(0.033)
    for i in (0, 2, 1, 4, 3):  # reordered
        assert v.verify(frames[i]) is not None
    assert all(v.verify(f) is None for f in frames)  # and each only once
    assert v.rejected["replay"] == 5


def test_frames_older_than_the_window_are_rejected() -> None:
    clock = Clock()
    s, v = make(clock)
    late = s.sign(b"late")
    clock.advance(1.0)
    assert v.verify(s.sign(b"new")) is not None
    assert v.verify(late) is None
    assert v.rejected["out_of_window"] == 1


def test_restarted_sender_is_accepted() -> None:
    """Sequence numbers restart at 0; the rising time stamp keeps the stream valid."""
    clock = Clock()
    s, v = make(clock)
    for _ in range(3):
        assert v.verify(s.sign(b"x")) is not None
    clock.advance(2.0)
    s2 = Signer(KEY, 5, clock=clock)
    header, _ = v.verify(s2.sign(b"y"))
    assert header.seq == 0


def test_signer_stamps_rise_even_with_a_stuck_clock() -> None:
    clock = Clock()
    s, v = make(clock)
    stamps = [v.verify(s.sign(b"z"))[0].timestamp for _ in range(100)]
    assert stamps == list(range(T0, T0 + 100))


def test_forgotten_stamps_cannot_be_replayed() -> None:
    clock = Clock()
    s = Signer(KEY, 1, clock=clock)
    v = Verifier({0: KEY}, clock=clock, recent=4)
    frames = [s.sign(bytes([i])) for i in range(10)]  # stuck clock: stamps T0 .. T0+9
    assert all(v.verify(f) is not None for f in frames)
    assert all(v.verify(f) is None for f in frames)
    assert v.rejected["replay"] == 4 and v.rejected["out_of_window"] == 6


@pytest.mark.parametrize(
    "kwargs",
    [{"key": b"short", "sender": 1}, {"key": KEY, "sender": 70_000}, {"key": KEY, "sender": -1}],
    ids=["short_key", "sender_too_big", "negative_sender"],
)
def test_bad_signer_settings(kwargs: dict) -> None:
    with pytest.raises(SigningError):
        Signer(**kwargs)


@pytest.mark.parametrize("key_len", [16, 32, 64, 65, 200], ids=lambda n: f"key{n}")
def test_tag_is_hmac_sha256(key_len: int) -> None:
    """The precomputed-pad tagger gives RFC 2104's HMAC-SHA256, keys longer than a block
    (64 bytes) hashed first, for messages of every length around the block size."""
    import hashlib
    import hmac

    from omnisoccer.net.signing import _Tagger

    key = bytes((7 * i + 3) % 256 for i in range(key_len))
    tagger = _Tagger(key)
    for n in (0, 1, 55, 56, 63, 64, 65, 560, 4000):
        msg = bytes((i * 13) % 251 for i in range(n))
        assert tagger.tag(msg) == hmac.digest(key, msg, hashlib.sha256)
        assert tagger.tag(memoryview(msg)) == tagger.tag(msg)  # state copied, never consumed
    frame = Signer(key, 3, clock=Clock()).sign(b"body")
    assert frame[-32:] == hmac.digest(key, frame[:-32], hashlib.sha256)
