"""Who is alive: last-heard times per peer, time-outs, joins and leaves.

The ground station uses one :class:`PeerTable` for its robots (a robot that falls silent for
``timeout_s`` leaves, and its role can be reassigned); each robot uses one for the station (when
the station is silent for ``timeout_s`` the robot falls back on its local world model, and
rejoins when the station is heard again). Any authenticated message counts as a sign of life,
so heartbeats are only needed when there is nothing else to send. Time is whatever clock the
caller uses (simulation time in-process, ``time.monotonic()`` across processes), in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


class LivenessError(ValueError):
    """A bad time-out or a non-finite time."""


@dataclass(frozen=True)
class PeerEvent:
    """A peer joined (``joined=True``) or timed out (``joined=False``) at time ``t`` (s)."""

    peer: int
    t: float
    joined: bool


@dataclass
class _Peer:
    last_t: float
    address: Any
    alive: bool = True


class PeerTable:
    """Last-heard bookkeeping with a time-out.

    Args:
        timeout_s: a peer silent for longer than this is gone (s). For roles reassigned within
            1 s of a robot dying and robots on their local models within 0.5 s of the station
            dying, choose e.g. 0.5 s (station) and 0.3 s (robot) at 30 Hz.

    Attributes:
        events: joins and leaves not yet taken with :meth:`take_events`, in order.
    """

    def __init__(self, timeout_s: float) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise LivenessError(f"PeerTable.timeout_s = {timeout_s!r}: must be > 0 s")
        self.timeout_s = timeout_s
        self._peers: dict[int, _Peer] = {}
        self.events: list[PeerEvent] = []

    def heard(self, peer: int, t: float, address: Any = None) -> bool:
        """Record a sign of life from ``peer`` at ``t`` (s); True if it (re)joined just now.

        Args:
            peer: the sender id (the authenticated ``FrameHeader.sender``).
            t: local receive time (s).
            address: where it was heard from (replies go there); None keeps the last one.
        """
        self._check(t)
        p = self._peers.get(peer)
        if p is None:
            self._peers[peer] = _Peer(t, address)
            self.events.append(PeerEvent(peer, t, True))
            return True
        p.last_t = max(p.last_t, t)
        if address is not None:
            p.address = address
        if not p.alive:
            p.alive = True
            self.events.append(PeerEvent(peer, t, True))
            return True
        return False

    def update(self, t: float) -> list[int]:
        """Time out silent peers at time ``t`` (s); returns those that left just now."""
        self._check(t)
        gone = []
        for peer, p in self._peers.items():
            if p.alive and t - p.last_t > self.timeout_s:
                p.alive = False
                gone.append(peer)
                self.events.append(PeerEvent(peer, p.last_t + self.timeout_s, False))
        return gone

    @staticmethod
    def _check(t: float) -> None:
        if not math.isfinite(t):
            raise LivenessError(f"PeerTable: time {t!r} is not finite")

    def alive(self, t: float | None = None) -> list[int]:
        """Peers alive now (after timing out at ``t`` if given), sorted."""
        if t is not None:
            self.update(t)
        return sorted(k for k, p in self._peers.items() if p.alive)

    def is_alive(self, peer: int, t: float | None = None) -> bool:
        """True if ``peer`` has been heard within the time-out."""
        if t is not None:
            self.update(t)
        p = self._peers.get(peer)
        return p is not None and p.alive

    def address_of(self, peer: int) -> Any:
        """Where ``peer`` was last heard from (None if never)."""
        p = self._peers.get(peer)
        return None if p is None else p.address

    def silence(self, peer: int, t: float) -> float:
        """Seconds since ``peer`` was last heard (inf if never)."""
        p = self._peers.get(peer)
        return math.inf if p is None else t - p.last_t

    def take_events(self) -> list[PeerEvent]:
        """Joins and leaves since the last call, oldest first."""
        out, self.events = self.events, []
        return out
