"""Transports: in-process (simulation time) and UDP over loopback, with and without faults."""

from __future__ import annotations

import asyncio
import socket
import time

import numpy as np
import pytest

from omnisoccer.net import messages as m
from omnisoccer.net.channel import Channel
from omnisoccer.net.codec import codec_for
from omnisoccer.net.faults import FaultConfig, FaultInjector
from omnisoccer.net.signing import Signer, Verifier
from omnisoccer.net.transport import InProcessNetwork, TransportError, UdpEndpoint

KEY = b"0123456789abcdef0123456789abcdef"
CODEC = codec_for(m.MESSAGE_TYPES, version=m.MESSAGE_VERSION)


def channel(sender: int) -> Channel:
    return Channel(CODEC, Signer(KEY, sender), Verifier({0: KEY}))


def hb(i: int, t: float) -> m.Heartbeat:
    return m.Heartbeat(sender=1, team=0, t=t, seq=i)


class SimClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


# ----------------------------------------------------------------------------- in-process
def test_in_process_delivers_in_order_and_only_when_due() -> None:
    clock = SimClock()
    net = InProcessNetwork(clock)
    faults = FaultInjector(FaultConfig(delay_s=0.1), np.random.default_rng(0))
    robot = net.endpoint("robot1", channel(1), faults)
    station = net.endpoint("station", channel(0))
    for i in range(5):
        robot.send(hb(i, clock.t), "station")
    clock.t = 0.099
    assert station.receive() == []
    clock.t = 0.1
    got = station.receive()
    assert [r.msg.seq for r in got] == [0, 1, 2, 3, 4]
    assert {r.source for r in got} == {"robot1"} and got[0].header.sender == 1


def test_in_process_faults_are_seeded_and_counted() -> None:
    def run(seed: int) -> list[int]:
        clock = SimClock()
        net = InProcessNetwork(clock)
        cfg = FaultConfig(loss=0.3, delay_s=0.1, jitter_s=0.05, duplicate=0.1)
        robot = net.endpoint("r", channel(1), FaultInjector(cfg, np.random.default_rng(seed)))
        st = net.endpoint("s", channel(0))
        seqs = []
        for i in range(2000):
            clock.t = i / 30.0
            robot.send(hb(i, clock.t), "s")
            seqs += [r.msg.seq for r in st.receive()]
        clock.t += 1.0
        seqs += [r.msg.seq for r in st.receive()]
        assert st.channel.rejected["replay"] == robot.faults.duplicated  # copies all refused
        return seqs

    a, b = run(5), run(5)
    assert a == b  # deterministic for a seed
    assert 0.66 < len(a) / 2000 < 0.74  # 30% loss
    assert len(set(a)) == len(a)  # no duplicate accepted
    assert a != sorted(a)  # jitter (±50 ms at 30 Hz) reorders some


def test_in_process_bad_use() -> None:
    net = InProcessNetwork(SimClock())
    ep = net.endpoint("a", channel(1))
    with pytest.raises(TransportError):
        net.endpoint("a", channel(2))
    ep.close()
    with pytest.raises(TransportError):
        ep.send(hb(0, 0.0), "b")


# ----------------------------------------------------------------------------- UDP
async def _udp_exchange(n: int, rate_hz: float, cfg: FaultConfig | None) -> dict:
    rng = np.random.default_rng(11)
    f_up = FaultInjector(cfg, rng.spawn(1)[0]) if cfg else None
    f_down = FaultInjector(cfg, rng.spawn(1)[0]) if cfg else None
    station = await UdpEndpoint.open(channel(0), faults=f_down)
    robot = await UdpEndpoint.open(channel(1), faults=f_up)
    assert station.address[0] == "127.0.0.1"
    up_delays, rtts, replies = [], [], 0

    async def serve() -> None:
        while True:
            r = await station.recv(timeout=1.0)
            if r is None:
                return
            up_delays.append(time.monotonic() - r.msg.t)
            station.send(
                m.Assignments(
                    t=r.msg.t,
                    robot=[1],
                    role=["attacker"],
                    behaviour=["b"],
                    target_fcs=np.zeros((1, 3)),
                    aim_fcs=np.zeros((1, 2)),
                    kick_kicker=[-1],
                    kick_speed=[0.0],
                    mark=[-1],
                ),
                r.source,
            )

    server = asyncio.create_task(serve())
    for i in range(n):
        robot.send(hb(i, time.monotonic()), station.address)
        for r in robot.receive():
            rtts.append(time.monotonic() - r.msg.t)
            replies += 1
        await asyncio.sleep(1.0 / rate_hz)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        r = await robot.recv(timeout=0.05)
        if r is not None:
            rtts.append(time.monotonic() - r.msg.t)
            replies += 1
    await server
    out = {
        "delivered": len(up_delays),
        "replies": replies,
        "up": np.array(up_delays),
        "rtt": np.array(rtts),
        "station_rejected": dict(station.channel.rejected),
        "robot_rejected": dict(robot.channel.rejected),
    }
    robot.close()
    station.close()
    return out


def test_udp_loopback_clean_round_trip() -> None:
    out = asyncio.run(_udp_exchange(100, 200.0, None))
    assert out["delivered"] == 100 and out["replies"] == 100
    assert np.median(out["rtt"]) < 0.02  # loopback, two busy cores


def test_udp_survives_30pct_loss_and_100ms_50ms_delay() -> None:
    cfg = FaultConfig(loss=0.3, delay_s=0.1, jitter_s=0.05, duplicate=0.05)
    out = asyncio.run(_udp_exchange(300, 200.0, cfg))
    assert 0.58 < out["delivered"] / 300 < 0.82  # 70% expected
    assert 0.35 < out["replies"] / 300 < 0.63  # 49% expected both ways
    up = out["up"]
    assert up.min() > 0.045 and np.median(up) < 0.13  # 100 ± 50 ms one way
    assert 0.1 < np.median(out["rtt"]) < 0.3  # two faulty legs
    # duplicates are refused as replays, nothing else is rejected
    assert set(out["station_rejected"]) <= {"replay"}
    assert set(out["robot_rejected"]) <= {"replay"}


def test_udp_reads_the_whole_backlog_at_each_wake_up() -> None:
    """A process that yields to its event loop once per tick (the simulator) must get every
    datagram that arrived meanwhile, not one per tick: one per tick let the robots' commands
    queue in the kernel for 2 s (wall) in `omnisoccer up`, and the robots spun out of control."""

    async def run() -> list[list[int]]:
        station = await UdpEndpoint.open(channel(0))
        robot = channel(1)
        frames = [robot.seal(hb(i, 0.0)) for i in range(300)]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
            for f in frames:  # all sent while the station's loop does not run
                s.sendto(f, station.address)
            got = []
            for _ in range(5):  # five ticks: busy, then one yield to the event loop each
                time.sleep(0.002)
                await asyncio.sleep(0)
                got.append([r.msg.seq for r in station.receive()])
        station.close()
        return got

    got = asyncio.run(run())
    first = got[0] + got[1]  # the first wake-up may come on the second yield
    assert len(first) >= 250, [len(g) for g in got]  # loopback may drop a few
    assert first == sorted(first) and not any(got[2:])


def test_udp_random_datagrams_are_counted_and_harmless() -> None:
    async def run() -> tuple[int, dict, int]:
        station = await UdpEndpoint.open(channel(0))
        robot = await UdpEndpoint.open(channel(1))
        rng = np.random.default_rng(3)
        blob = rng.integers(0, 256, 2000 * 64, dtype=np.uint8).tobytes()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for i in range(2000):
                s.sendto(blob[i * 64 : i * 64 + 1 + i % 64], station.address)
                if i % 20 == 0:  # let the loop drain the socket (small kernel buffer)
                    await asyncio.sleep(0.001)
        robot.send(hb(0, 0.0), station.address)
        got = None
        end = time.monotonic() + 3.0
        while got is None and time.monotonic() < end:
            r = await station.recv(timeout=0.1)
            if r is not None and isinstance(r.msg, m.Heartbeat):
                got = r
        await asyncio.sleep(0.05)
        n = station.received_frames
        rej = dict(station.channel.rejected)
        station.close()
        robot.close()
        return n, rej, 0 if got is None else 1

    n, rejected, ok = asyncio.run(run())
    assert ok == 1  # the genuine heartbeat still arrives
    assert sum(rejected.values()) == n - 1 >= 1900  # loopback UDP may drop a few under load
    assert set(rejected) <= {"truncated", "bad_magic"}


def test_sim_time_channels_give_identical_bytes_for_a_seed() -> None:
    """In lock-step matches signing follows simulation time: runs are byte-for-byte equal."""
    from omnisoccer.net.channel import team_channel
    from omnisoccer.net.signing import clock_from_seconds

    def run() -> list[bytes]:
        clock = SimClock()
        tick = clock_from_seconds(clock)
        a, b = team_channel(KEY, 1, tick), team_channel(KEY, 0xFFFF, tick)
        out = []
        for i in range(50):
            clock.t = i / 30.0
            f = a.seal(hb(i, clock.t))
            assert b.open(f).header.timestamp == round(i / 30.0 * 1e5)
            out.append(f)
        return out

    assert run() == run()
