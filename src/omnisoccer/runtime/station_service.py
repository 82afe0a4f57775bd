"""``omnisoccer station --team 0|1``: one team's ground station as a process.

``station.GroundStation`` (fusion + AI Core + Role Engine) behind a ``StationLink`` on UDP, with
a ``RefBoxClient`` to the RefBox (the simulator plays it, or the league's):

- the station runs on its own clock from start-up (:class:`~omnisoccer.runtime.clock.StationClock`,
  ``speed`` x wall time), so it cycles, and sends the RefBox its world state, before any robot
  is heard: with no robot alive the world state lists no robot and no ball;
- each robot's clock is followed against it (:class:`~omnisoccer.runtime.clock.RobotClocks`:
  offset and drift from the stamps of its observations and heartbeats), and the station's
  cycles and messages are stamped in the robots' time (the median offset), which the robots
  compare with their own; nothing goes to the robots before one robot's clock is known;
- observations from the robots arrive any time and are queued for the next cycle;
- a cycle every 1/30 s: fuse, decide, then send the ``WorldModel`` and the ``GameState`` and the
  ``Assignments`` (each robot reads its own row) to every live robot;
- the RefBox client maps the league's commands to the game state; its robot commands (``REPAIR``,
  ``REPAIR_END``, cards, ``SUBSTITUTION``, ``IS_ALIVE``) go to the station's lineup
  (``station.Lineup``): a robot out of play gets an assignment that takes it over the touch
  line, and the others' roles are planned without it; the world state (``net.worldstate``) goes
  out at 12.5 Hz, checked against the schema, listing every robot alive.

A robot that dies is dropped by the link after ``robot_timeout_s`` and by fusion after
``teammate_timeout_s`` (0.5 s instead of the league-style 7 s default), and its departure resets
the Role Engine (``station.StationParams``), so its role goes to a robot still present well
within 1 s. The RefBox does not say where a set piece is taken; the station uses the fused ball
while a set piece is pending (the referee has placed the ball there).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import math
import os
from dataclasses import dataclass

import msgspec
import numpy as np

from omnisoccer.core.config import CameraTiming, RobotConfig, load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net.channel import team_channel, team_codec
from omnisoccer.net.links import STATION_ID, StationLink
from omnisoccer.net.liveness import PeerTable
from omnisoccer.net.messages import (
    Assignments,
    GameState,
    Heartbeat,
    Observation,
    WorldModel,
    ball_rows,
    obstacle_rows,
)
from omnisoccer.net.refbox import RefBoxClient, RefBoxClientConfig, game_state_message
from omnisoccer.net.refbox_protocol import REFBOX_PORT, TEAM_ADDRESSES
from omnisoccer.net.transport import LOOPBACK, UdpEndpoint
from omnisoccer.net.worldstate import WorldState, world_state_from_model
from omnisoccer.runtime.clock import RobotClocks, StationClock
from omnisoccer.runtime.events import EventLog
from omnisoccer.runtime.netfaults import TeamNetFaults
from omnisoccer.runtime.process import freeze_heap
from omnisoccer.station import LineupError, load_lineup, save_lineup
from omnisoccer.station.station import GroundStation, StationParams
from omnisoccer.strategy.brain import load_team

TEAM_NAMES = ("omnisoccer-home", "omnisoccer-away")
#: A step back of the robots' time base larger than this (s) starts the station afresh; a
#: smaller one is held (the station's time waits for the robots').
REBASE_S = 1.0


class StationSettingsError(ValueError):
    """A station setting is out of range."""


@dataclass(frozen=True)
class StationSettings:
    """One station process's settings.

    Attributes:
        team: 0 home, 1 away.
        field, home, away, robots_per_team: the match (to know the team's robots).
        speed: nominal simulation seconds per wall second (until measured from messages).
        host, port: UDP address the station listens on (port 0: any, see ``ready``).
        refbox_host, refbox_port: the RefBox's TCP address.
        cycle_hz: station cycle rate (Hz of simulation time).
        robot_timeout_s: the link drops a robot silent this long (simulation s).
        teammate_timeout_s: fusion drops a teammate whose newest observation is this old (s).
        camera: the robots' camera timing: an observation reaches the station at least
            ``camera.latency_s`` after its capture time; added when reading the clock off it.
        seed: seed of the RefBox client's back-off spread and the fault plan.
        faults: faults on the team network (what this station sends).
        tactics: the team preset (name or TOML path) the station's AI plays.
        spares: ids of the team's spare robots (not among the match's robots; same preset):
            off the field until a ``SUBSTITUTION`` brings one in.
        lineup_file: where the lineup is kept (JSON, rewritten on every change): a station
            started again with the same file knows who is in repair or sent off. None: kept
            in memory only.
    """

    team: int = 0
    field: str = "persia2003"
    home: str = "omni3"
    away: str = "omni3-onehead"
    robots_per_team: int | None = None
    speed: float = 1.0
    host: str = LOOPBACK
    port: int = 0
    refbox_host: str = LOOPBACK
    refbox_port: int = REFBOX_PORT
    cycle_hz: float = 30.0
    robot_timeout_s: float = 0.5
    teammate_timeout_s: float = 0.5
    camera: CameraTiming = dataclasses.field(default_factory=CameraTiming)
    seed: int = 0
    faults: TeamNetFaults = dataclasses.field(default_factory=TeamNetFaults)
    tactics: str = "default"
    spares: tuple[int, ...] = ()
    lineup_file: str | None = None

    def __post_init__(self) -> None:
        if self.team not in (0, 1):
            raise StationSettingsError(f"StationSettings.team = {self.team}: must be 0 or 1")
        if not 1.0 <= self.cycle_hz <= 200.0:
            raise StationSettingsError(f"StationSettings.cycle_hz = {self.cycle_hz}: 1..200 Hz")
        if not self.speed > 0:
            raise StationSettingsError(f"StationSettings.speed = {self.speed}: must be > 0")

    @property
    def station_params(self) -> StationParams:
        """The deployed ground station's parameters: fusion drops a silent teammate after
        ``teammate_timeout_s``, a departure resets the Role Engine, and the AI plays the team
        preset ``tactics``."""
        return StationParams(
            self.teammate_timeout_s,
            reset_roles_on_departure=True,
            team=load_team(self.tactics),
            spares=tuple(self.spares),
        )


def team_robots(
    field: str, home: str, away: str, n: int | None, team: int
) -> dict[int, RobotConfig]:
    """Robot id -> preset for ``team``, numbered as the simulator does (home 0..n-1, away n..)."""
    n = n or load_field(field).robots_per_team
    cfg = load_robot(home if team == 0 else away)
    return {team * n + k: cfg for k in range(n)}


def warm_up_station(s: StationSettings, seconds: float = 2.0) -> int:
    """Run a throw-away station through ``seconds`` of cycles, so the compiled (numba) kernels
    are loaded (or, on a fresh install, compiled) before the first real cycle. Returns the
    assignments made.

    Three robots report the ball and two opponents (duplicates to merge) for the first quarter,
    then the ball only: the opponent tracks are predicted, age, and are dropped."""
    field = FieldGeometry(load_field(s.field))
    robots = team_robots(s.field, s.home, s.away, s.robots_per_team, s.team)
    st = GroundStation(s.team, field, robots, 1 if s.team == 0 else -1, s.station_params)
    codec = team_codec()  # decoded, as in play (read-only arrays: see robot_service.warm_up)
    seen = np.array([[0.0, 1.0], [1.5, -2.0]])
    n = 0
    for k in range(round(seconds * s.cycle_hz)):
        t = k / s.cycle_hz
        for j, robot in enumerate(sorted(robots)[:3]):
            pose = np.array([-3.0 + j, 0.5 * j, 0.1 * j])
            obstacles = (
                obstacle_rows(seen + 0.02 * j, np.hypot(*(seen - pose[:2]).T), 0.2)
                if 4 * k < seconds * s.cycle_hz
                else ()
            )
            obs = Observation(
                robot=robot,
                team=s.team,
                t=t,
                pose_fcs=pose,
                balls=ball_rows([-1.0, 0.5], 2.1, 0.1),
                obstacles=obstacles,
            )
            st.on_observation(codec.decode(codec.encode(obs)))
        n += len(st.cycle(t, GameState(t=t, command="START"))[1])
    return n


class StationService:
    """The station process. ``await service.run(stop)``.

    Args:
        settings: its settings.
        key: the team key.
        events: where events go.
    """

    def __init__(self, settings: StationSettings, key: bytes, events: EventLog) -> None:
        s = self.settings = settings
        self.key = key
        self.events = events
        fcfg = load_field(s.field)
        self.field = FieldGeometry(fcfg)
        self.robots = team_robots(s.field, s.home, s.away, s.robots_per_team, s.team)
        clash = set(s.spares) & set(self.robots)
        if clash:
            raise StationSettingsError(f"StationSettings.spares {sorted(clash)}: already play")
        preset = load_robot(s.home if s.team == 0 else s.away)
        self.robots.update({r: preset for r in s.spares})
        self.station = self._new_station()
        self._restore_lineup()
        self.clock = StationClock(s.speed)
        self.robot_clocks = RobotClocks()
        self.timebases = 0  # how often the robots' time base started afresh
        self._last_t = -math.inf
        self._now = -math.inf
        self.refbox = RefBoxClient(
            RefBoxClientConfig(host=s.refbox_host, port=s.refbox_port, team=TEAM_ADDRESSES[s.team]),
            self._world_state,
            np.random.default_rng(s.seed + 101 * s.team),
        )
        self.link: StationLink | None = None
        self.cycles = 0
        self.command_t = 0.0
        self._last_command: tuple[str, int] = ("STOP", -1)
        self._roles: dict[int, str] = {}
        self._alive: list[int] = []
        self.foreign = 0  # observations of robots not in the team
        self._assignments = Assignments(t=0.0)

    def _restore_lineup(self) -> None:
        """Take over the lineup kept in ``settings.lineup_file``, if there is one. A file that
        is not a lineup of this team is refused (an event says why) and moved aside to
        ``<file>.bad``, so nothing is lost and the station starts with the full team."""
        path = self.settings.lineup_file
        lineup = self.station.lineup
        if path is not None:
            try:
                if load_lineup(path, lineup):
                    self.station.brain.out_of_play = lineup.out_of_play()
                    self.events.emit("lineup_restored", path=path, out=self._out())
            except LineupError as err:
                os.replace(path, path + ".bad")
                self.events.emit("lineup_refused", path=path, reason=str(err))
        self._lineup_kept = lineup.changes

    def _keep_lineup(self) -> None:
        """Write the lineup to ``settings.lineup_file`` if it changed since the last write."""
        lineup = self.station.lineup
        if self.settings.lineup_file is not None and lineup.changes != self._lineup_kept:
            save_lineup(self.settings.lineup_file, lineup)
            self._lineup_kept = lineup.changes

    def _out(self) -> dict[str, str]:
        return {str(k): v for k, v in self.station.lineup.out_of_play().items()}

    def _new_station(self) -> GroundStation:
        s = self.settings
        attack = 1 if s.team == 0 else -1
        return GroundStation(s.team, self.field, self.robots, attack, s.station_params)

    # ------------------------------------------------------------ time
    def now(self) -> float:
        """The team's time now (s): the station's clock in the robots' time base. It never
        steps back by less than ``REBASE_S`` (estimation noise, a re-started estimate: held);
        a larger step back is a new time base (:meth:`_timebase`)."""
        t = self.robot_clocks.robot_time(self.clock.now())
        if self._now - REBASE_S < t < self._now:
            return self._now
        self._now = t
        return t

    def _timebase(self, t: float) -> None:
        """Start afresh when the robots' time base jumps back by more than ``REBASE_S`` (the
        first robot heard after start-up, a restarted simulator): fusion and the AI only ever go
        forward in time, and the link hears every robot afresh (its last-heard times are of the
        old base). The lineup is kept (the RefBox's decisions still hold)."""
        if t < self._last_t - REBASE_S:
            old = self.station
            self.station = self._new_station()
            self.station.lineup = lineup = old.lineup
            self.station.observations, self.station.rejected = old.observations, old.rejected
            self.station.role_resets = old.role_resets
            self.station.brain.out_of_play = lineup.out_of_play()
            if self.link is not None:  # last-heard times of the old base: heard afresh
                self.link.robots = PeerTable(self.link.robots.timeout_s)
            self.timebases += 1
            self.command_t = t
            self.events.emit("timebase", t=round(t, 3), back_s=round(self._last_t - t, 3))
        self._last_t = t

    # ------------------------------------------------------------ RefBox
    def _world_state(self) -> WorldState:
        """The world state to send the RefBox now: every robot alive (this answers
        ``IS_ALIVE``), the ball and the opponents while one is; a robot out of play says why
        in its intention."""
        s = self.settings
        world = self.station.world
        name = TEAM_NAMES[s.team]
        alive = set(self.link.alive()) if self.link is not None else set()
        if world is None or not alive:
            return WorldState(name, "" if world is None else world.play_state)
        a = self._assignments
        targets = dict(zip(a.robot, a.target_fcs, strict=True))
        intentions = dict(zip(a.robot, a.behaviour, strict=True))
        intentions.update(self.station.lineup.out_of_play())
        age_ms = max(0.0, (self.now() - world.t) * 1000.0)
        ws = world_state_from_model(
            world,
            name,
            world.play_state,
            age_ms if math.isfinite(age_ms) else 0.0,
            targets,
            intentions,
            mirror=s.team == 1,
        )
        robots = tuple(r for r in ws.robots if r.id in alive)
        return ws if len(robots) == len(ws.robots) else msgspec.structs.replace(ws, robots=robots)

    def refbox_commands(self, t: float) -> None:
        """Every RefBox command queued since the last cycle, in order, to the lineup (then kept
        in ``settings.lineup_file``)."""
        ours = TEAM_ADDRESSES[self.settings.team]
        for cmd in self.refbox.drain():
            if self.station.on_refbox(cmd, cmd.target_team == ours, t):
                self.events.emit(
                    "lineup",
                    t=round(t, 3),
                    command=cmd.command.value,
                    robot=cmd.robot_id,
                    out=self._out(),
                )
        self._keep_lineup()

    def game_state(self, t: float) -> GameState:
        """The game state at ``t`` from the RefBox client's state (its robot commands go to
        the lineup first)."""
        self.refbox_commands(t)
        g = game_state_message(self.refbox.state, t, self.settings.team, self.command_t)
        if (g.command, g.target_team) != self._last_command:
            self._last_command = (g.command, g.target_team)
            self.command_t = t
        spot = np.zeros(2)
        world = self.station.world
        pending = g.command not in ("START", "STOP", "KICKOFF")
        if pending and world is not None and world.ball_confidence > 0.3:
            spot = np.array(world.ball_pos_fcs)
        return GameState(
            t=t,
            command=g.command,
            target_team=g.target_team,
            phase=g.phase,
            score_home=g.score_home,
            score_away=g.score_away,
            command_t=self.command_t,
            ball_pos_fcs=spot,
        )

    # ------------------------------------------------------------ one cycle
    def receive(self) -> None:
        """Take every packet that arrived: observations into fusion, liveness into the link,
        the stamps of both and of heartbeats into the robots' clocks."""
        assert self.link is not None
        for r in self.link.poll(self.now()):
            msg = r.msg
            if isinstance(msg, Heartbeat):
                if msg.sender in self.robots and msg.team == self.settings.team:
                    self.robot_clocks.heard(msg.sender, msg.t, self.clock.now())  # send time
                    self._timebase(self.now())
            elif isinstance(msg, Observation):
                if msg.robot not in self.robots or msg.team != self.settings.team:
                    self.foreign += 1
                    continue
                stamp = msg.t + self.settings.camera.latency_s
                self.robot_clocks.heard(msg.robot, stamp, self.clock.now())
                self._timebase(self.now())
                self.station.on_observation(msg)

    def cycle(self, t: float) -> tuple[WorldModel, Assignments]:
        """Fuse, decide, send; returns the model and the assignments."""
        assert self.link is not None
        self._timebase(t)
        game = self.game_state(t)
        world, assignments = self.station.cycle(t, game)
        self._keep_lineup()
        self._assignments = assignments
        if self.robot_clocks.robots:  # stamped in the robots' time: only once it is known
            self.link.broadcast(world)
            self.link.broadcast(game)
            self.link.broadcast(assignments)
        self.cycles += 1
        roles = dict(self.station.brain.role_of)
        alive = self.link.alive()
        if roles != self._roles or alive != self._alive:
            self._roles, self._alive = roles, alive
            self.events.emit(
                "roles",
                t=round(t, 3),
                roles={str(k): v for k, v in sorted(roles.items())},
                alive=alive,
                mates=list(world.teammates.robot),
            )
        return world, assignments

    # ------------------------------------------------------------ the loop
    async def run(self, stop: asyncio.Event) -> dict:
        """Serve until ``stop`` is set; returns counts."""
        s = self.settings
        faults = s.faults.injector(s.seed, 1000 + s.team)
        ep = await UdpEndpoint.open(
            team_channel(self.key, STATION_ID), (s.host, s.port), faults=faults
        )
        self.link = StationLink(ep, timeout_s=s.robot_timeout_s)
        warm_up_station(s)
        frozen = freeze_heap()
        self.events.emit(
            "ready", port=ep.address[1], team=s.team, robots=sorted(self.robots), frozen=frozen
        )
        refbox_task = asyncio.create_task(self.refbox.run())
        period = 1.0 / s.cycle_hz
        next_cycle = -math.inf
        try:
            while not stop.is_set():
                self.receive()
                t = self.now()
                if t < next_cycle - REBASE_S:
                    next_cycle = t  # the robots' time base jumped back: cycle now
                if t >= next_cycle:
                    next_cycle = max(next_cycle + period, t - period)
                    self.cycle(t)
                rate = s.speed * max(self.robot_clocks.team_rate(self.clock.now()), 0.1)
                wait = (next_cycle - self.now()) / rate
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), max(wait, 0.001))
        finally:
            self.refbox.stop()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await asyncio.wait_for(refbox_task, 2.0)
            ep.close()
        return {
            "team": s.team,
            "cycles": self.cycles,
            "observations": self.station.observations,
            "rejected_observations": self.station.rejected,
            "foreign": self.foreign,
            "role_resets": self.station.role_resets,
            "rejected": dict(ep.channel.rejected),
            "link_dropped": dict(self.link.dropped),
            "refbox": dict(self.refbox.stats),
            "refbox_last_errors": self.refbox.last_errors[:3],
            "timebases": self.timebases,
            "clocks": {str(r): v for r, v in self.robot_clocks.summary(self.clock.now()).items()},
            "lineup": self._out(),
            "score": [self.refbox.state.us.goals, self.refbox.state.them.goals][:: 1 - 2 * s.team],
        }
