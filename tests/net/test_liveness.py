"""Liveness over a faulty in-process link: dropouts seen within their time-out, rejoins at once."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.net import messages as m
from omnisoccer.net.channel import team_channel
from omnisoccer.net.faults import FaultConfig, FaultInjector
from omnisoccer.net.liveness import LivenessError, PeerTable
from omnisoccer.net.signing import clock_from_seconds
from omnisoccer.net.transport import InProcessNetwork

KEY = b"liveness-test-key-0123456789abcd"
STATION = 0xFFFF


def test_dropout_and_rejoin_under_30pct_loss_and_delay() -> None:
    """4 robots at 30 Hz; robot 2 dies at 5 s and returns at 8 s; the station dies at 11 s."""
    clock = {"t": 0.0}
    net = InProcessNetwork(lambda: clock["t"])
    tick = clock_from_seconds(lambda: clock["t"])
    rng = np.random.default_rng(6)
    cfg = FaultConfig(loss=0.3, delay_s=0.1, jitter_s=0.05)
    robots = {
        i: net.endpoint(f"r{i}", team_channel(KEY, i, tick), FaultInjector(cfg, rng.spawn(1)[0]))
        for i in range(4)
    }
    station = net.endpoint(
        "st", team_channel(KEY, STATION, tick), FaultInjector(cfg, rng.spawn(1)[0])
    )
    robots_seen = PeerTable(timeout_s=0.5)
    station_seen = {i: PeerTable(timeout_s=0.3) for i in range(4)}
    robot_up = lambda i, t: not (i == 2 and 5.0 <= t < 8.0)  # noqa: E731
    station_up = lambda t: t < 11.0  # noqa: E731
    left_at: dict[int, float] = {}
    rejoined_at: dict[int, float] = {}
    local_at: dict[int, float] = {}
    for k in range(int(13.0 * 30)):
        t = clock["t"] = k / 30.0
        if k == 8 * 30:  # robot 2's process restarts: fresh state, same id and key
            station_seen[2] = PeerTable(timeout_s=0.3)
            robots[2].channel = team_channel(KEY, 2, tick)
        for i, ep in robots.items():
            if robot_up(i, t):
                ep.send(m.Heartbeat(sender=i, team=0, t=t, seq=k), "st")
                for r in ep.receive():
                    station_seen[i].heard(r.header.sender, t, r.source)
                if station_seen[i].update(t) and i not in local_at:
                    local_at[i] = t  # this robot now plays on its local world model
            else:
                ep.inbox.clear()  # a dead process reads nothing
        if station_up(t):
            for r in station.receive():
                if robots_seen.heard(r.header.sender, t, r.source) and t > 1.0:
                    rejoined_at[r.header.sender] = t
            for gone in robots_seen.update(t):
                left_at[gone] = t
            for i in robots_seen.alive():
                station.send(m.Heartbeat(sender=-1, team=0, t=t, seq=k), robots_seen.address_of(i))
        else:
            station.inbox.clear()
    assert left_at == {2: pytest.approx(left_at[2])}  # only robot 2 ever timed out
    assert 5.0 < left_at[2] < 6.0  # role can be reassigned within 1 s of the death
    assert 8.0 < rejoined_at[2] < 8.5
    assert set(local_at) == {0, 1, 2, 3}
    assert all(11.0 < t < 11.5 for t in local_at.values()), local_at  # local models < 0.5 s
    assert robots_seen.address_of(2) == "r2"


def test_peer_table_events_and_errors() -> None:
    p = PeerTable(0.5)
    assert p.heard(1, 0.0, "a") and not p.heard(1, 0.1)
    assert p.address_of(1) == "a" and p.silence(1, 0.4) == pytest.approx(0.3)
    assert p.update(0.65) == [1] and p.alive() == []
    assert p.heard(1, 0.7)
    ev = p.take_events()
    assert [(e.peer, e.joined) for e in ev] == [(1, True), (1, False), (1, True)]
    assert ev[1].t == pytest.approx(0.6)  # left when its time-out ran out (0.1 + 0.5)
    with pytest.raises(LivenessError):
        PeerTable(0.0)
    with pytest.raises(LivenessError):
        p.heard(2, float("nan"))
