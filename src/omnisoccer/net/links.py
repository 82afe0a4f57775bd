"""The two ends of the team network: the station's link to its robots and a robot's link to the
station, over any transport (``InProcessEndpoint`` or ``UdpEndpoint``).

:class:`StationLink` learns each robot's address from its authenticated packets, times robots
out (:class:`~omnisoccer.net.liveness.PeerTable`), and sends to one robot or to every live one.
:class:`RobotLink` sends to the station, accepts only the station's packets, tells the agent when
the station has gone quiet (play on the local world model) and when a heartbeat is due.

Both drop a message whose payload claims another sender than the one that signed it (a robot
id in ``msg.robot`` / ``msg.sender`` that differs from ``header.sender``): every process of the
team shares the key, so this is what stops one robot from speaking for another. Such drops are
counted in ``dropped``.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

from omnisoccer.net.channel import Received
from omnisoccer.net.liveness import PeerEvent, PeerTable
from omnisoccer.net.transport import Endpoint

#: Sender id the ground station signs with (robot ids are 0..65534).
STATION_ID = 0xFFFF


def _claimed_sender(msg: Any) -> int | None:
    for name in ("robot", "sender"):
        v = getattr(msg, name, None)
        if isinstance(v, int) and not isinstance(v, bool):
            return v
    return None


class StationLink:
    """The ground station's side.

    Args:
        endpoint: the station's transport endpoint.
        timeout_s: a robot silent this long is dropped (s); 0.5 s lets roles be reassigned
            within 1 s of a robot's death.

    Attributes:
        robots: the liveness table (robot id -> last heard, address).
        dropped: messages refused by this link, by reason (``"sender_mismatch"``).
    """

    def __init__(self, endpoint: Endpoint, timeout_s: float = 0.5) -> None:
        self.endpoint = endpoint
        self.robots = PeerTable(timeout_s)
        self.dropped: Counter[str] = Counter()

    def poll(self, now: float) -> list[Received]:
        """Every message received since the last poll; updates liveness at ``now`` (s)."""
        out = []
        for r in self.endpoint.receive():
            claimed = _claimed_sender(r.msg)
            # a robot's own messages carry its id; -1 would be the station's own convention
            if claimed is not None and claimed >= 0 and claimed != r.header.sender:
                self.dropped["sender_mismatch"] += 1
                continue
            self.robots.heard(r.header.sender, now, r.source)
            out.append(r)
        self.robots.update(now)
        return out

    def alive(self) -> list[int]:
        """Robots heard within the time-out, sorted."""
        return self.robots.alive()

    def send(self, robot: int, msg: Any) -> bool:
        """Send to one live robot; False if it is unknown or timed out."""
        if not self.robots.is_alive(robot):
            return False
        self.endpoint.send(msg, self.robots.address_of(robot))
        return True

    def broadcast(self, msg: Any) -> int:
        """Send to every live robot; returns how many.

        The message is sealed once and the same frame goes to every robot: each robot's
        verifier keeps its own replay state, so one sequence number serves them all, and the
        station encodes and signs its world model once per cycle instead of once per robot.
        """
        alive = self.robots.alive()
        if alive:
            frame = self.endpoint.channel.seal(msg)
            for robot in alive:
                self.endpoint.send_frame(frame, self.robots.address_of(robot))
        return len(alive)

    def take_events(self) -> list[PeerEvent]:
        """Robots that joined or timed out since the last call."""
        return self.robots.take_events()


class RobotLink:
    """A robot agent's side.

    Args:
        endpoint: the robot's transport endpoint.
        robot: this robot's id (its signer's sender id).
        station_address: where the station listens.
        timeout_s: the station counts as down after this much silence (s); 0.3 s at 30 Hz
            keeps the switch to the local world model well inside 0.5 s.
        heartbeat_s: :meth:`heartbeat_due` turns True after this long without sending (s).

    Attributes:
        dropped: messages refused, by reason (``"not_station"``).
    """

    def __init__(
        self,
        endpoint: Endpoint,
        robot: int,
        station_address: Any,
        timeout_s: float = 0.3,
        heartbeat_s: float = 0.5,
    ) -> None:
        self.endpoint = endpoint
        self.robot = robot
        self.station_address = station_address
        self.heartbeat_s = heartbeat_s
        self._station = PeerTable(timeout_s)
        self._last_sent = -float("inf")
        self.dropped: Counter[str] = Counter()

    def poll(self, now: float) -> list[Received]:
        """The station's messages since the last poll (others are dropped and counted)."""
        out = []
        for r in self.endpoint.receive():
            if r.header.sender != STATION_ID:
                self.dropped["not_station"] += 1
                continue
            self._station.heard(STATION_ID, now, r.source)
            out.append(r)
        self._station.update(now)
        return out

    def send(self, msg: Any, now: float) -> None:
        """Send to the station (any message also counts as a heartbeat)."""
        self.endpoint.send(msg, self.station_address)
        self._last_sent = now

    def station_alive(self) -> bool:
        """True while the station has been heard within the time-out (as of the last poll)."""
        return self._station.is_alive(STATION_ID)

    def heartbeat_due(self, now: float) -> bool:
        """True if nothing has been sent for ``heartbeat_s`` seconds."""
        return now - self._last_sent >= self.heartbeat_s

    def take_events(self) -> list[PeerEvent]:
        """Station up/down transitions since the last call."""
        return self._station.take_events()
