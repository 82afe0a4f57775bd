"""The receive path: codec + signing in one object that never raises on network bytes.

``Channel.seal(msg)`` encodes a registered message and signs it; ``Channel.open(frame)`` verifies
the frame (tag first, then freshness, then replay state; see ``net.signing``), decodes and
validates the body (``net.codec``) and returns a :class:`Received`, or None with the reason
counted in :attr:`Channel.rejected`. Both transports carry exactly these bytes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from functools import lru_cache
from typing import Any, NamedTuple

from omnisoccer.net.codec import Codec, CodecError, codec_for
from omnisoccer.net.signing import FrameHeader, Signer, Verifier, wall_clock_ticks


class Received(NamedTuple):
    """One accepted message (immutable; a named tuple for its cost, as ``FrameHeader``).

    Attributes:
        msg: the decoded message dataclass.
        header: the authenticated frame header (sender, link, sequence number, time stamp).
        source: where it came from (``(host, port)`` for UDP, the address string in-process).
    """

    msg: Any
    header: FrameHeader
    source: Any = None


class Channel:
    """Seals outgoing messages and opens incoming frames for one endpoint.

    Args:
        codec: the message registry/codec shared by every process of the team.
        signer: this endpoint's signer (its sender id, link and clock).
        verifier: checks other endpoints' frames (same team key, same clock base).

    Attributes:
        rejected: Counter of every rejection reason; signing reasons by name (``"bad_tag"``,
            ``"replay"``, ...), codec reasons as ``"codec:<reason>"``, and ``"internal"`` for any
            unexpected error (which would be a bug, but is still not allowed to propagate).
        accepted: number of messages returned by :meth:`open`.
    """

    def __init__(self, codec: Codec, signer: Signer, verifier: Verifier) -> None:
        self.codec = codec
        self.signer = signer
        self.verifier = verifier
        self._codec_rejected: Counter[str] = Counter()
        self.accepted = 0

    def seal(self, msg: Any) -> bytes:
        """Encode and sign one message.

        Raises:
            CodecError: the message is not registered or does not fit its declared types.
        """
        return self.signer.sign(self.codec.encode(msg))

    def open(self, frame: bytes, source: Any = None) -> Received | None:
        """Verify, decode and validate one frame; None if rejected (never raises)."""
        try:
            ok = self.verifier.verify(frame)
            if ok is None:
                return None
            header, body = ok
            msg = self.codec.decode(body)
        except CodecError as e:
            self._codec_rejected["codec:" + e.reason] += 1
            return None
        except Exception:  # the receive path must never raise
            self._codec_rejected["internal"] += 1
            return None
        self.accepted += 1
        return Received(msg, header, source)

    @property
    def rejected(self) -> Counter[str]:
        """All rejection counts (signing + codec + internal)."""
        return self.verifier.rejected + self._codec_rejected

    @property
    def rejected_total(self) -> int:
        """Total number of rejected frames."""
        return sum(self.verifier.rejected.values()) + sum(self._codec_rejected.values())


@lru_cache(maxsize=1)
def team_codec() -> Codec:
    """The codec of every ``net.messages`` type (ids 1.. in ``MESSAGE_TYPES`` order)."""
    from omnisoccer.net import messages  # local: the message module is a sibling

    return codec_for(messages.MESSAGE_TYPES, version=messages.MESSAGE_VERSION)


def team_channel(
    key: bytes,
    sender: int,
    clock: Callable[[], int] = wall_clock_ticks,
    link: int = 0,
    codec: Codec | None = None,
    **verifier_kwargs: Any,
) -> Channel:
    """A channel for one process of the team: the team codec, its signer, a verifier.

    Args:
        key: the team key (>= 16 bytes), shared by every process of the team.
        sender: this process's sender id (robot id; the station uses its own, e.g. 0xFFFF).
        clock: tick clock for both signing and freshness (see ``signing.clock_from_seconds``).
        link: link id.
        codec: another codec (e.g. :func:`omnisoccer.hal.codec.hal_codec` for the simulator's
            HAL link).
        verifier_kwargs: passed to :class:`~omnisoccer.net.signing.Verifier` (``max_age_s``,
            ``reorder_window_s``, ...).
    """
    return Channel(
        codec or team_codec(),
        Signer(key, sender, link=link, clock=clock),
        Verifier({0: key}, clock=clock, **verifier_kwargs),
    )
