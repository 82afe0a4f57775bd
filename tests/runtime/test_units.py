"""Unit tests of the runtime's plumbing: keys, clocks, events, the network HAL, the agent."""

from __future__ import annotations

import asyncio
import gc
import io
import math
import weakref

import numpy as np
import pytest

from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.network import HalServer, NetworkHal
from omnisoccer.runtime.clock import ClockError, Pacer, SimClock
from omnisoccer.runtime.events import EventLog, parse_event
from omnisoccer.runtime.keys import (
    HAL_KEY_ENV,
    TEAM_KEY_ENV,
    KeyConfigError,
    child_env,
    generate_keys,
    key_from_env,
)
from omnisoccer.runtime.netfaults import TeamNetFaults
from omnisoccer.runtime.process import freeze_heap
from omnisoccer.runtime.robot_service import RobotSettings, RobotSettingsError, build_agent
from omnisoccer.runtime.simulator_service import MatchRefBox, SimulatorService, SimulatorSettings


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


# ----------------------------------------------------------------------------- keys
def test_keys_are_fresh_hidden_and_handed_over_by_environment_only() -> None:
    a, b = generate_keys(), generate_keys()
    assert len(a.hal) == 32 and len(a.team[0]) == 32
    assert a.team[0] != a.team[1] != a.hal and a.hal != b.hal
    assert a.hal.hex() not in repr(a)
    env = child_env({"PATH": "/bin", TEAM_KEY_ENV: "stale"}, team_key=a.team[1])
    assert env[TEAM_KEY_ENV] == a.team[1].hex() and HAL_KEY_ENV not in env
    assert key_from_env(TEAM_KEY_ENV, env) == a.team[1]
    for bad, what in (
        ({}, "not set"),
        ({HAL_KEY_ENV: "zz"}, "not hex"),
        ({HAL_KEY_ENV: "ab" * 8 + "a"}, "not hex"),
        ({HAL_KEY_ENV: "ab" * 15}, "shorter"),
    ):
        with pytest.raises(KeyConfigError, match=what):
            key_from_env(HAL_KEY_ENV, bad)


# ----------------------------------------------------------------------------- clocks
def test_pacer_holds_real_time_at_the_speed_and_forgives_a_backlog() -> None:
    clock = FakeClock()
    p = Pacer(speed=0.5, max_lag_s=0.25, clock=clock)
    p.start(0.0)
    assert p.delay(0.1) == pytest.approx(0.2)  # 0.1 s of simulation = 0.2 s wall at 0.5x
    clock.now += 0.3
    assert p.delay(0.1) == 0.0  # late by 0.1 s: no wait, no resync
    assert p.resyncs == 0
    clock.now += 1.0
    assert p.delay(0.2) == 0.0 and p.resyncs == 1  # 1.1 s behind: start over from now
    assert p.delay(0.25) == pytest.approx(0.1)
    with pytest.raises(ClockError):
        Pacer(speed=0.0)


def test_sim_clock_extrapolates_measures_its_rate_and_never_goes_back() -> None:
    clock = FakeClock()
    c = SimClock(speed=1.0, clock=clock, rate_window_s=1.0)
    assert c.now() == -math.inf and c.wall_until(5.0) == 0.0
    c.heard(10.0)
    clock.now += 0.5
    assert c.now() == pytest.approx(10.5)
    for _ in range(8):  # the simulator actually runs at 0.4x
        clock.now += 0.5
        c.heard(c._ref[0] + 0.2)
    assert c.rate == pytest.approx(0.4, abs=0.05)
    before = c.now()
    c.heard(before - 0.3)  # an old observation arrives late
    assert c.now() >= before
    assert c.wall_until(c.now() + 0.4) == pytest.approx(1.0, rel=0.15)


# ----------------------------------------------------------------------------- events
def test_events_are_json_lines_and_junk_is_not_an_event() -> None:
    buf = io.StringIO()
    log = EventLog("robot3", buf)
    log.emit("source", t=1.25, source="local", arr=np.arange(2))
    ev = parse_event(buf.getvalue())
    assert ev is not None
    assert (ev["event"], ev["proc"], ev["t"], ev["arr"]) == ("source", "robot3", 1.25, [0, 1])
    assert parse_event("Traceback (most recent call last):") is None
    assert parse_event('{"no": "event"}') is None and parse_event("{broken") is None


def test_fault_settings_make_seeded_injectors_only_when_needed() -> None:
    assert TeamNetFaults().injector(0, 1) is None
    f = TeamNetFaults(loss=0.3, delay_ms=100, jitter_ms=50)
    a, b = f.injector(0, 1), f.injector(0, 1)
    plans_a = [a.plan() for _ in range(200)]
    assert plans_a == [b.plan() for _ in range(200)]
    lost = sum(1 for p in plans_a if not p) / 200
    assert 0.2 < lost < 0.4
    delays = [d for p in plans_a for d in p]
    assert min(delays) >= 0.05 - 1e-9 and max(delays) <= 0.15 + 1e-9


# ----------------------------------------------------------------------------- network HAL
def test_network_hal_round_trip_hold_and_timeout() -> None:
    key = generate_keys().hal

    async def run() -> None:
        server = await HalServer.open(key, [3, 2], [3, 1], timeout_s=0.5)
        robot = await NetworkHal.open(key, 1, server.address)
        intruder = await NetworkHal.open(generate_keys().hal, 0, server.address)
        robot.write(ActuatorCommand(np.array([1.0, -2.0]), kick=0, kick_speed=3.0))
        intruder.write(ActuatorCommand(np.zeros(3)))
        robot.write(ActuatorCommand(np.array([1.0, 2.0, 3.0])))  # wrong voltage count
        await asyncio.sleep(0.05)
        server.poll(0.0)
        assert server.alive() == [1]
        assert server.stats.bad_commands["bad_voltages"] == 1
        assert server.endpoint.channel.rejected["bad_tag"] == 1
        first = server.take_command(1)
        assert first.kick == 0 and list(first.voltages) == [1.0, -2.0]
        held = server.take_command(1)
        assert held.kick == -1 and list(held.voltages) == [1.0, -2.0]  # held, kicked once
        frame = SensorFrame(0.005, 1, np.array([1, 2]), np.zeros(0, np.int64), np.array([True]), -1)
        assert server.send_frame(frame)
        assert not server.send_frame(
            SensorFrame(0.005, 0, frame.drive_ticks, frame.free_ticks, frame.kicker_ready, -1)
        )
        server.send_detections(1, Detections(t=0.0))
        assert await robot.wait(1.0)
        await asyncio.sleep(0.05)
        got = robot.read()
        assert [f.robot for f in got.frames] == [1] and len(got.detections) == 1
        assert robot.t == 0.005 and robot.read().frames == ()
        assert server.poll(0.3) == []
        assert server.poll(0.6) == [1]  # silent > 0.5 s: zero voltage
        assert list(server.take_command(1).voltages) == [0.0, 0.0]
        assert server.stats.timeouts == 1
        for x in (server, robot, intruder):
            x.close()

    asyncio.run(run())


# ----------------------------------------------------------------------------- agent, refbox
def test_robot_agent_is_the_one_match_builds() -> None:
    from omnisoccer.match.runner import load_match

    match = load_match(seed=3)
    for robot in (0, 6):
        s = RobotSettings(robot=robot, seed=3, sim_port=1, station_port=2)
        agent = build_agent(s)
        ref = match.agents[robot]
        assert (agent.team, agent.config.name) == (ref.team, ref.config.name)
        np.testing.assert_allclose(agent.localizer.estimate().pose, ref.localizer.estimate().pose)
        assert agent.local.params.stale_after_s == 0.35  # configured through AgentParams.local
        assert ref.local.params.stale_after_s == 0.5  # the in-process default
    with pytest.raises(RobotSettingsError, match=r"robots 0\.\.7"):
        build_agent(RobotSettings(robot=8, sim_port=1, station_port=2))
    with pytest.raises(RobotSettingsError, match="UDP ports"):
        RobotSettings(robot=0)


def test_the_station_process_runs_the_ground_station_with_the_deployed_settings() -> None:
    from omnisoccer.runtime.station_service import StationService, StationSettings
    from omnisoccer.station import GroundStation, StationParams

    svc = StationService(StationSettings(team=0), generate_keys().team[0], EventLog("st"))
    assert type(svc.station) is GroundStation
    assert svc.station.params == StationParams(0.5, reset_roles_on_departure=True)
    assert svc.station.fusion.params.teammate_timeout_s == 0.5


def test_refbox_resync_rebuilds_the_game_state_for_a_late_station() -> None:
    from omnisoccer.net.refbox_protocol import RefereeState, apply_command

    svc = SimulatorService(SimulatorSettings(minutes=1.0), generate_keys().hal, EventLog("s"))
    ref = svc.referee
    ref.start()
    ref.stats.goals[:] = [2, 1]
    ref._call("STOP")
    ref._call("THROWIN", 1)
    box = MatchRefBox("127.0.0.1", 0, ref)
    state = RefereeState()
    for cmd in box.resync_commands():
        state = apply_command(state, cmd, "224.16.32.202")  # the away station
    assert (state.us.goals, state.them.goals) == (1, 2)
    assert state.set_piece is not None and state.set_piece.value == "THROWIN" and state.ours
    assert state.phase.value == "first_half"


def test_station_game_state_from_refbox_commands() -> None:
    from omnisoccer.net.messages import WorldModel
    from omnisoccer.net.refbox_protocol import Command, RefBoxCommand, apply_command
    from omnisoccer.runtime.simulator_service import TEAM_ADDRESSES
    from omnisoccer.runtime.station_service import StationService, StationSettings

    svc = StationService(StationSettings(team=1), generate_keys().team[1], EventLog("st"))
    away, home = TEAM_ADDRESSES[1], TEAM_ADDRESSES[0]

    def send(cmd: Command, target: str = "") -> None:
        svc.refbox.state = apply_command(svc.refbox.state, RefBoxCommand(cmd, target), away)

    send(Command.FIRST_HALF)
    send(Command.KICKOFF, home)
    g = svc.game_state(1.0)
    assert (g.command, g.target_team, g.phase, g.command_t) == ("KICKOFF", 0, "first_half", 1.0)
    assert list(g.ball_pos_fcs) == [0.0, 0.0]
    send(Command.START)
    assert svc.game_state(7.0).command == "START" and svc.game_state(7.5).command_t == 7.0
    send(Command.GOAL, away)
    send(Command.STOP)
    send(Command.THROWIN, away)
    svc.station.world = WorldModel(
        team=1, t=9.0, ball_pos_fcs=np.array([2.0, 3.9]), ball_confidence=0.9
    )
    g = svc.game_state(9.0)
    assert (g.command, g.target_team, g.score_home, g.score_away) == ("THROWIN", 1, 0, 1)
    assert list(g.ball_pos_fcs) == [2.0, 3.9]  # the placed ball, as the team sees it
    ws = svc._world_state()
    assert ws is not None and ws.to_json()["type"] == "worldstate"


class _Node:
    def __init__(self) -> None:
        self.me = self  # a reference cycle: only the collector can free it


def test_freeze_heap_takes_the_start_up_heap_out_of_collections_but_still_collects():
    """A warmed-up service freezes its start-up objects: a full collection then has (almost)
    nothing to traverse, yet garbage made afterwards (here a reference cycle) is freed."""
    before = _Node()
    alive = weakref.ref(before)
    gc.collect()  # garbage the earlier tests of this worker left is not part of the heap
    tracked = len(gc.get_objects())
    try:
        frozen = freeze_heap()
        assert frozen >= 0.9 * tracked  # everything alive went to the permanent generation
        assert len(gc.get_objects()) < 0.01 * tracked
        later = _Node()
        freed = weakref.ref(later)
        del before, later
        gc.collect()
        assert freed() is None  # made after the freeze: collected as before
        assert alive() is not None  # frozen: kept (it was alive when the service froze)
    finally:
        gc.unfreeze()
