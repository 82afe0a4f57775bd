"""Station and robot links: addresses learnt, impersonation refused, time-outs, heartbeats."""

from __future__ import annotations

import numpy as np

from omnisoccer.net import messages as m
from omnisoccer.net.channel import team_channel
from omnisoccer.net.links import STATION_ID, RobotLink, StationLink
from omnisoccer.net.signing import clock_from_seconds
from omnisoccer.net.transport import InProcessNetwork

KEY = b"links-test-key-0123456789abcdefg"


def setup(n: int = 3):
    clock = {"t": 0.0}
    net = InProcessNetwork(lambda: clock["t"])
    tick = clock_from_seconds(lambda: clock["t"])
    station = StationLink(net.endpoint("st", team_channel(KEY, STATION_ID, tick)))
    robots = [
        RobotLink(net.endpoint(f"r{i}", team_channel(KEY, i, tick)), i, "st") for i in range(n)
    ]
    return clock, net, station, robots


def obs(robot: int, t: float) -> m.Observation:
    return m.Observation(robot=robot, team=0, t=t, pose_fcs=np.array([robot, 0.0, 0.0]))


def test_station_learns_robots_and_answers_them() -> None:
    _, _, station, robots = setup()
    for r in robots:
        r.send(obs(r.robot, 0.0), 0.0)
    got = station.poll(0.0)
    assert sorted(x.msg.robot for x in got) == [0, 1, 2] and station.alive() == [0, 1, 2]
    assert station.broadcast(m.Heartbeat(sender=-1, team=0, t=0.0, seq=0)) == 3
    assert station.send(1, m.Heartbeat(sender=-1, team=0, t=0.0, seq=1))
    inbox = [r.poll(0.0) for r in robots]
    assert [len(x) for x in inbox] == [1, 2, 1]
    assert all(r.station_alive() for r in robots)
    assert [e.peer for e in station.take_events()] == [0, 1, 2]


def test_a_broadcast_is_sealed_once_and_every_robot_accepts_it() -> None:
    _, _, station, robots = setup(4)
    for r in robots:
        r.send(obs(r.robot, 0.0), 0.0)
    station.poll(0.0)
    ch = station.endpoint.channel
    sealed = []
    seal = ch.seal
    ch.seal = lambda msg: sealed.append(seal(msg)) or sealed[-1]
    world = m.WorldModel(team=0, t=0.0, ball_pos_fcs=np.array([1.0, 2.0]))
    assert station.broadcast(world) == 4
    assert len(sealed) == 1  # one encoding and one tag for the whole team
    got = [r.poll(0.0) for r in robots]
    assert [len(x) for x in got] == [1, 1, 1, 1]
    assert all(x[0].msg.ball_pos_fcs.tolist() == [1.0, 2.0] for x in got)
    for r in robots:  # the same frame again: each robot's replay state refuses it
        r.endpoint.send_frame(sealed[0], "r0")
    assert robots[0].poll(0.0) == [] and robots[0].endpoint.channel.rejected["replay"] == 4


def test_a_robot_cannot_speak_for_another() -> None:
    _, _, station, robots = setup()
    robots[1].send(obs(2, 0.0), 0.0)  # signed by robot 1, claims robot 2
    robots[1].send(m.Heartbeat(sender=0, team=0, t=0.0, seq=1), 0.0)
    assert station.poll(0.0) == []
    assert station.dropped["sender_mismatch"] == 2 and station.alive() == []
    robots[0].endpoint.send(obs(0, 0.0), "r2")  # robot to robot: not the station
    assert robots[2].poll(0.0) == [] and robots[2].dropped["not_station"] == 1


def test_timeouts_and_heartbeats() -> None:
    clock, _, station, robots = setup(2)
    for k in range(31):  # 1 s at 30 Hz; robot 1 dies at 0.5 s
        t = clock["t"] = k / 30.0
        for r in robots:
            alive = r.robot == 0 or t < 0.5
            if alive and (r.heartbeat_due(t) or k % 3 == 0):
                r.send(m.Heartbeat(sender=r.robot, team=0, t=t, seq=k), t)
        station.poll(t)
        station.broadcast(m.Heartbeat(sender=-1, team=0, t=t, seq=k))
        for r in robots:
            r.poll(t)
    assert station.alive() == [0]
    (left,) = [e for e in station.take_events() if not e.joined]
    assert left.peer == 1 and abs(left.t - 0.9) < 1e-9  # last heard at 0.4 s + 0.5 s time-out
    assert not station.send(1, m.Heartbeat(sender=-1, team=0, t=1.0, seq=99))
    for k in range(31, 50):  # the station goes down at 1.0 s
        t = clock["t"] = k / 30.0
        for r in robots:
            r.poll(t)
    assert not robots[0].station_alive()
    down = [e for e in robots[0].take_events() if not e.joined]
    assert len(down) == 1 and abs(down[0].t - (1.0 + 0.3)) < 0.04
    assert robots[0].heartbeat_due(2.0) and not robots[0].heartbeat_due(1.0)
