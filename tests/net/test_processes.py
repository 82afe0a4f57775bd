"""Real processes over loopback UDP with 30% loss and 100 ± 50 ms delay: a robot killed, the
station killed and restarted; dropouts are seen in time and nobody else crashes."""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing as mp
import os
import queue
import signal
import socket
import time

import numpy as np
import pytest

from omnisoccer.net import messages as m
from omnisoccer.net.channel import team_channel
from omnisoccer.net.faults import FaultConfig, FaultInjector
from omnisoccer.net.links import STATION_ID, RobotLink, StationLink
from omnisoccer.net.transport import UdpEndpoint

# Wall-clock reaction times of real processes: `make test` runs these alone (see the Makefile).
pytestmark = pytest.mark.serial

KEY = b"process-test-key-0123456789abcde"
FAULTS = FaultConfig(loss=0.3, delay_s=0.1, jitter_s=0.05)


def _station_main(port: int, seed: int, q: mp.Queue) -> None:
    async def run() -> None:
        faults = FaultInjector(FAULTS, np.random.default_rng(seed))
        ep = await UdpEndpoint.open(team_channel(KEY, STATION_ID), ("127.0.0.1", port), faults)
        link = StationLink(ep, timeout_s=0.5)
        q.put(("station_ready", -1, time.monotonic()))
        k = 0
        while True:
            now = time.monotonic()
            link.poll(now)
            for e in link.take_events():
                q.put(("robot_join" if e.joined else "robot_leave", e.peer, now))
            link.broadcast(m.Heartbeat(sender=-1, team=0, t=now, seq=k))
            k += 1
            await asyncio.sleep(1 / 30)

    asyncio.run(run())


def _robot_main(robot: int, port: int, seed: int, q: mp.Queue) -> None:
    async def run() -> None:
        faults = FaultInjector(FAULTS, np.random.default_rng(seed))
        ep = await UdpEndpoint.open(team_channel(KEY, robot), faults=faults)
        link = RobotLink(ep, robot, ("127.0.0.1", port), timeout_s=0.3)
        q.put(("robot_ready", robot, time.monotonic()))
        while True:
            now = time.monotonic()
            link.send(m.Observation(robot=robot, team=0, t=now, pose_fcs=np.zeros(3)), now)
            link.poll(now)
            for e in link.take_events():
                q.put(("station_up" if e.joined else "station_down", robot, now))
            await asyncio.sleep(1 / 30)

    asyncio.run(run())


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _collect(q: mp.Queue, events: list, until: float) -> None:
    while time.monotonic() < until:
        with contextlib.suppress(queue.Empty):
            events.append(q.get(timeout=0.02))


def test_kill_a_robot_then_the_station_over_faulty_udp() -> None:
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    port = _free_port()
    station = ctx.Process(target=_station_main, args=(port, 1, q), daemon=True)
    robots = {
        i: ctx.Process(target=_robot_main, args=(i, port, 10 + i, q), daemon=True) for i in range(3)
    }
    procs = [station, *robots.values()]
    events: list[tuple[str, int, float]] = []
    try:
        for p in procs:
            p.start()
        end = time.monotonic() + 60.0
        while sum(e[0].endswith("_ready") for e in events) < 4 and time.monotonic() < end:
            _collect(q, events, time.monotonic() + 0.1)
        _collect(q, events, time.monotonic() + 1.5)  # everyone joins
        t_robot_kill = time.monotonic()
        os.kill(robots[2].pid, signal.SIGKILL)
        _collect(q, events, time.monotonic() + 1.5)
        t_station_kill = time.monotonic()
        os.kill(station.pid, signal.SIGKILL)
        station.join()
        _collect(q, events, time.monotonic() + 1.0)
        t_restart = time.monotonic()
        station = ctx.Process(target=_station_main, args=(port, 2, q), daemon=True)
        procs.append(station)
        station.start()
        end = time.monotonic() + 20.0
        while time.monotonic() < end and not (
            {w for k, w, t in events if k == "station_up" and t > t_restart} >= {0, 1}
            and {w for k, w, t in events if k == "robot_join" and t > t_restart} >= {0, 1}
        ):
            _collect(q, events, time.monotonic() + 0.1)
        _collect(q, events, time.monotonic() + 0.3)
        alive_at_end = [robots[i].is_alive() for i in (0, 1)]
    finally:
        for p in procs:
            if p.is_alive():
                p.kill()
            p.join(timeout=5)

    def times(kind: str, who: int, after: float) -> list[float]:
        return [t for k, w, t in events if k == kind and w == who and t >= after]

    leave = times("robot_leave", 2, t_robot_kill)
    assert leave and leave[0] - t_robot_kill < 1.0, events  # role can be reassigned within 1 s
    for i in (0, 1):
        down = times("station_down", i, t_station_kill)
        assert down and down[0] - t_station_kill < 0.5, (i, events)  # local models < 0.5 s
        up = times("station_up", i, t_restart)
        ready = times("station_ready", -1, t_restart)
        assert up and ready and up[0] - ready[0] < 1.0, (i, events)  # rejoin after restart
    assert alive_at_end == [True, True]  # the surviving robots never crashed
    # the restarted station learns the surviving robots again (robot 2 stays dead)
    assert times("robot_join", 0, t_restart) and times("robot_join", 1, t_restart), events
    assert not times("robot_join", 2, t_robot_kill)
    down_s = [
        round(times("station_down", i, t_station_kill)[0] - t_station_kill, 2) for i in (0, 1)
    ]
    up_s = [round(times("station_up", i, t_restart)[0] - ready[0], 2) for i in (0, 1)]
    print(
        f"robot death seen after {leave[0] - t_robot_kill:.2f} s; station death after {down_s} s;"
        f" rejoin {up_s} s after the new station was ready"
    )
