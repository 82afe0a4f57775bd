"""Transports that carry sealed frames: in-process (lock-step matches) and UDP (asyncio).

Both carry the same bytes (``Channel.seal``) and open them the same way (``Channel.open``), so a
message crosses a process boundary exactly as it crosses a function call. Both accept an
optional :class:`~omnisoccer.net.faults.FaultInjector` on the sending side.

- :class:`InProcessNetwork` / :class:`InProcessEndpoint`: addresses are strings; delivery is in
  the network's clock (simulation time, s); nothing is delivered before its due time; ties keep
  send order, so a seeded run is deterministic.
- :class:`UdpEndpoint`: a UDP socket on the asyncio event loop, bound to 127.0.0.1 unless told
  otherwise. Each time the socket is readable every datagram waiting in the kernel is read,
  opened and queued (bounded; the oldest is dropped and counted when full).
"""

from __future__ import annotations

import asyncio
import heapq
import socket
import time
from collections.abc import Callable
from typing import Any, Protocol

from omnisoccer.net.channel import Channel, Received
from omnisoccer.net.faults import FaultInjector

LOOPBACK = "127.0.0.1"


class TransportError(ValueError):
    """Bad transport use: unknown address, duplicate address, closed endpoint."""


class Endpoint(Protocol):
    """What agents and the ground station need from any transport."""

    channel: Channel  # seals what it sends, opens what it receives

    def send(self, msg: Any, to: Any) -> None:
        """Seal ``msg`` and send it to address ``to``."""
        ...

    def send_frame(self, frame: bytes, to: Any) -> None:
        """Send a frame already sealed (one message to several addresses, sealed once)."""
        ...

    def receive(self) -> list[Received]:
        """Every message that has arrived since the last call (non-blocking)."""
        ...

    def close(self) -> None:
        """Stop sending and receiving."""
        ...


# ----------------------------------------------------------------------------- in-process
class InProcessNetwork:
    """An in-memory datagram network in simulation time.

    Args:
        clock: returns the current time (s); the simulator's clock in lock-step matches.
            Defaults to :func:`time.monotonic`.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self._heap: list[tuple[float, int, str, bytes, str]] = []
        self._n = 0
        self._endpoints: dict[str, InProcessEndpoint] = {}

    def endpoint(
        self, address: str, channel: Channel, faults: FaultInjector | None = None
    ) -> InProcessEndpoint:
        """Attach a new endpoint at ``address``.

        Raises:
            TransportError: the address is taken.
        """
        if address in self._endpoints:
            raise TransportError(f"in-process address {address!r} is already in use")
        ep = InProcessEndpoint(self, address, channel, faults)
        self._endpoints[address] = ep
        return ep

    def post(self, src: str, dst: str, frame: bytes, faults: FaultInjector | None) -> None:
        """Schedule a frame's delivery (after the fault plan, if any)."""
        now = self.clock()
        for delay in faults.plan() if faults is not None else (0.0,):
            heapq.heappush(self._heap, (now + delay, self._n, dst, frame, src))
            self._n += 1

    def deliver_due(self) -> None:
        """Move every frame that is due into its endpoint's inbox."""
        now = self.clock()
        while self._heap and self._heap[0][0] <= now:
            _, _, dst, frame, src = heapq.heappop(self._heap)
            ep = self._endpoints.get(dst)
            if ep is not None:
                ep.inbox.append((frame, src))

    @property
    def in_flight(self) -> int:
        """Frames scheduled but not yet delivered."""
        return len(self._heap)

    def detach(self, address: str) -> None:
        """Remove an endpoint; frames to it are dropped from then on."""
        self._endpoints.pop(address, None)


class InProcessEndpoint:
    """One endpoint on an :class:`InProcessNetwork` (create it with ``network.endpoint``)."""

    def __init__(
        self,
        network: InProcessNetwork,
        address: str,
        channel: Channel,
        faults: FaultInjector | None,
    ) -> None:
        self.network = network
        self.address = address
        self.channel = channel
        self.faults = faults
        self.inbox: list[tuple[bytes, str]] = []
        self.closed = False

    def send(self, msg: Any, to: str) -> None:
        """Seal ``msg`` and post it to address ``to``."""
        self.send_frame(self.channel.seal(msg), to)

    def send_frame(self, frame: bytes, to: str) -> None:
        """Post raw bytes (already sealed, or anything at all when testing the receiver)."""
        if self.closed:
            raise TransportError(f"endpoint {self.address!r} is closed")
        self.network.post(self.address, to, frame, self.faults)

    def receive(self) -> list[Received]:
        """Open every due frame; rejected ones are counted in ``channel.rejected``."""
        self.network.deliver_due()
        frames, self.inbox = self.inbox, []
        out = [self.channel.open(f, src) for f, src in frames]
        return [r for r in out if r is not None]

    def close(self) -> None:
        """Detach from the network."""
        self.closed = True
        self.network.detach(self.address)


# ----------------------------------------------------------------------------- UDP
#: Datagrams read per wake-up of the event loop at most: enough for every robot's backlog, small
#: enough (~60 ms of opening frames) that a flood cannot stall the loop; the rest wakes it again.
MAX_READ_BATCH = 1024


class UdpEndpoint:
    """A UDP endpoint on the asyncio event loop carrying sealed frames. Create it with
    :meth:`open`.

    Every time the socket is readable the endpoint reads all the datagrams the OS holds (up
    to :data:`MAX_READ_BATCH`), not one as asyncio's datagram transports do: a process that
    wakes up once per control tick (the simulator, a robot) must not let the kernel's buffer
    grow into seconds of stale frames while it reads one per tick.

    Attributes:
        channel: seals and opens frames.
        dropped_queue_full: messages dropped because nobody drained the queue.
        socket_errors: errors the OS reported (e.g. ICMP port unreachable on loopback, a full
            send buffer).
        received_frames: datagrams read, valid or not.
    """

    def __init__(
        self,
        sock: socket.socket,
        channel: Channel,
        faults: FaultInjector | None,
        max_queue: int,
        loop: asyncio.AbstractEventLoop,
    ) -> None:
        self.channel = channel
        self.faults = faults
        self._sock: socket.socket | None = sock
        self._loop = loop
        self._queue: asyncio.Queue[Received] = asyncio.Queue(max_queue)
        self.dropped_queue_full = 0
        self.socket_errors = 0
        self.received_frames = 0
        self._address = sock.getsockname()[:2]

    @classmethod
    async def open(
        cls,
        channel: Channel,
        local: tuple[str, int] = (LOOPBACK, 0),
        faults: FaultInjector | None = None,
        max_queue: int = 4096,
    ) -> UdpEndpoint:
        """Bind a UDP endpoint (127.0.0.1, ephemeral port by default)."""
        loop = asyncio.get_running_loop()
        family, _, _, _, addr = socket.getaddrinfo(*local, type=socket.SOCK_DGRAM)[0]
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            sock.setblocking(False)
            sock.bind(addr)
        except OSError:
            sock.close()
            raise
        ep = cls(sock, channel, faults, max_queue, loop)
        loop.add_reader(sock.fileno(), ep._read_ready)
        return ep

    def _read_ready(self) -> None:
        sock = self._sock
        for _ in range(MAX_READ_BATCH):
            if sock is None:
                return
            try:
                data, addr = sock.recvfrom(65_536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self.socket_errors += 1
                return
            self._deliver(data, addr)

    def _deliver(self, data: bytes, addr: tuple[str, int]) -> None:
        self.received_frames += 1
        r = self.channel.open(data, addr)
        if r is None:
            return
        if self._queue.full():
            self._queue.get_nowait()
            self.dropped_queue_full += 1
        self._queue.put_nowait(r)

    # public API
    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port)."""
        if self._sock is None:
            raise TransportError("UDP endpoint is not open")
        return self._address

    def send(self, msg: Any, to: tuple[str, int]) -> None:
        """Seal ``msg`` and send it to ``(host, port)``."""
        self.send_frame(self.channel.seal(msg), to)

    def send_frame(self, frame: bytes, to: tuple[str, int]) -> None:
        """Send raw bytes, through the fault plan if there is one."""
        if self._sock is None:
            raise TransportError("UDP endpoint is closed")
        if self.faults is None:
            self._sendto(frame, to)
            return
        for delay in self.faults.plan():
            if delay <= 0.0:
                self._sendto(frame, to)
            else:
                self._loop.call_later(delay, self._sendto, frame, to)

    def _sendto(self, frame: bytes, to: tuple[str, int]) -> None:
        if self._sock is None:  # closed while a delayed send was pending
            return
        try:
            self._sock.sendto(frame, to)
        except (BlockingIOError, InterruptedError, OSError):
            self.socket_errors += 1  # UDP: a datagram the OS cannot take now is lost

    def receive(self) -> list[Received]:
        """Every message queued so far (non-blocking)."""
        out = []
        while not self._queue.empty():
            out.append(self._queue.get_nowait())
        return out

    async def recv(self, timeout: float | None = None) -> Received | None:
        """The next message, or None after ``timeout`` seconds."""
        try:
            return await asyncio.wait_for(self._queue.get(), timeout)
        except TimeoutError:
            return None

    def close(self) -> None:
        """Close the socket (delayed sends still pending are dropped)."""
        sock, self._sock = self._sock, None
        if sock is not None:
            if not self._loop.is_closed():
                self._loop.remove_reader(sock.fileno())
            sock.close()
