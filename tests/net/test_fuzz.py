"""Fuzz the receive path: >= 100,000 hostile packets, all rejected and counted, none raise."""

from __future__ import annotations

import time
from collections import Counter

import msgpack
import numpy as np

from omnisoccer.net import messages as m
from omnisoccer.net.channel import Channel
from omnisoccer.net.codec import codec_for
from omnisoccer.net.signing import OVERHEAD, Signer, Verifier, seconds_to_ticks

KEY = b"team-key-omnisoccer-0123456789ab"
WRONG_KEY = b"not-the-team-key-0123456789abcde"
N_EACH = 12_500  # x 8 categories = 100,000 hostile packets


class Clock:
    def __init__(self) -> None:
        self.t = seconds_to_ticks(3.0e8)

    def __call__(self) -> int:
        return self.t


def chunks(rng: np.random.Generator, n: int, lo: int, hi: int) -> list[bytes]:
    """``n`` random byte strings of lengths in [lo, hi), cut from one vectorised draw."""
    lens = rng.integers(lo, hi, n)
    blob = rng.integers(0, 256, int(lens.sum()), dtype=np.uint8).tobytes()
    ends = np.cumsum(lens)
    return [blob[e - k : e] for e, k in zip(ends.tolist(), lens.tolist(), strict=True)]


def test_fuzz_100k_packets_all_rejected_and_counted() -> None:
    rng = np.random.default_rng(2026)
    clock = Clock()
    codec = codec_for(m.MESSAGE_TYPES, version=m.MESSAGE_VERSION)
    sender = Channel(codec, Signer(KEY, 3, clock=clock), Verifier({0: KEY}, clock=clock))
    rx = Channel(codec, Signer(KEY, 0, clock=clock), Verifier({0: KEY}, clock=clock))
    forger = Signer(WRONG_KEY, 3, clock=clock)
    raw_signer = Signer(KEY, 4, clock=clock)  # right key, garbage bodies

    def genuine(i: int) -> bytes:
        clock.t += 1
        return sender.seal(m.Heartbeat(sender=3, team=0, t=i * 0.033, seq=i))

    valid = [genuine(i) for i in range(N_EACH)]
    assert all(rx.open(f) is not None for f in valid)
    assert rx.accepted == N_EACH
    t_start = time.perf_counter()

    cut = rng.integers(0, [len(f) for f in valid])
    flips = rng.integers(0, [8 * len(f) for f in valid])

    def flipped(f: bytes, bit: int) -> bytes:
        b = bytearray(f)
        b[bit // 8] ^= 1 << (bit % 8)
        return bytes(b)

    big = rng.integers(0, 256, 70_000, dtype=np.uint8).tobytes()
    msgpack_junk = [
        msgpack.packb(x)
        for x in (
            [2, 1, []],
            [4, 1, [3, 0, 1.0, 1.5, "ok"]],
            [4, 1, [3, 0, "t", 1, "ok"]],
            [4, 9, []],
            [4, 1, [3, 0, float("nan"), True, "ok"]],
            {"a": 1},
            [None, None, None],
            "x" * 100,
        )
    ]
    categories = {
        "random": chunks(rng, N_EACH, 0, 120),
        "random_with_header": [
            valid[0][:11] + c for c in chunks(rng, N_EACH, OVERHEAD, OVERHEAD + 80)
        ],
        "truncated": [f[:k] for f, k in zip(valid, cut.tolist(), strict=True)],
        "bit_flipped": [flipped(f, b) for f, b in zip(valid, flips.tolist(), strict=True)],
        "oversized": [big[: 65_508 + int(k)] for k in rng.integers(0, 4_000, N_EACH)],
        "replayed": valid,
        "forged": [forger.sign(f[17:-32]) for f in valid],
        "signed_garbage": [
            raw_signer.sign(c) for c in chunks(rng, N_EACH - len(msgpack_junk), 0, 60)
        ]
        + [raw_signer.sign(j) for j in msgpack_junk],
    }
    n_total = sum(len(v) for v in categories.values())
    assert n_total >= 100_000

    per_category: dict[str, Counter[str]] = {}
    for name, packets in categories.items():
        before = Counter(rx.rejected)
        accepted = [rx.open(p, ("127.0.0.1", 9)) for p in packets]  # must never raise
        assert all(a is None for a in accepted), name
        per_category[name] = rx.rejected - before
        assert sum(per_category[name].values()) == len(packets), name
    elapsed = time.perf_counter() - t_start

    assert rx.accepted == N_EACH  # nothing hostile got through
    assert rx.rejected_total == n_total
    assert rx.rejected["internal"] == 0  # no unexpected exception inside the receive path
    # replays: remembered stamps are "replay", older ones fall below the stream's floor
    assert set(per_category["replayed"]) == {"replay", "out_of_window"}
    assert per_category["replayed"]["replay"] == 256  # the Verifier's default memory
    assert per_category["forged"] == Counter(bad_tag=N_EACH)
    assert per_category["oversized"] == Counter(oversized=N_EACH)
    assert set(per_category["signed_garbage"]) <= {
        "codec:truncated",
        "codec:malformed",
        "codec:schema",
        "codec:unknown_type",
        "codec:bad_version",
    }
    assert per_category["bit_flipped"]["bad_tag"] >= 0.9 * N_EACH
    assert elapsed < 30.0, f"fuzz run took {elapsed:.1f} s"
    # the genuine sender still gets through after all that
    assert rx.open(genuine(N_EACH)) is not None
