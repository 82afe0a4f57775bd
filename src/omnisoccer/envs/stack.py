"""The team stack an environment plays on: an in-process :class:`~omnisoccer.match.Match`
(simulator, referee, cameras, one agent per robot, one ground station per team), with the
learners' agents piloted (:class:`~omnisoccer.envs.pilot.PilotedAgent`) and every other robot
played by its own agent and station, exactly as in ``omnisoccer match``.

One environment step is one planning cycle of the learners (the stations' 30 Hz cycle): the
match's 200 Hz control ticks up to and including the next tick on which the learners plan.
A scenario may put the robots and the ball anywhere and start open play at once
(:meth:`EnvMatch.place`, ``kickoff=False``), or play from the referee's kick-off.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from omnisoccer.agent.agent import AgentControl
from omnisoccer.envs.truth import STACKS, NoCameras, TruthCache, TruthFusion, TruthLocalizer
from omnisoccer.localization.localizer import Localizer
from omnisoccer.match.runner import Match, MatchConfig
from omnisoccer.sim.referee import RefereeCall, RefereeRules
from omnisoccer.strategy.brain import MotionCommand

#: An environment step never runs more control ticks than this (a planning cycle is 6-7).
MAX_TICKS_PER_STEP = 40


@dataclass(frozen=True)
class StepEvents:
    """What one environment step saw: ``goals`` (2,) scored by home and away during it, the
    referee's ``calls`` during it, and ``ticks``, the control ticks it ran."""

    goals: tuple[int, int]
    calls: tuple[RefereeCall, ...]
    ticks: int


class EnvMatch:
    """A match whose robots ``pilots`` (match-wide ids) are driven from outside.

    Args:
        config: the match to build (presets, seed, realism, camera source, team sizes).
        pilots: the robots an outside policy drives.
        keeperless: teams (0 / 1) whose station plays every robot in the field, no goalkeeper
            (a one-robot team's only robot is its keeper otherwise).
        stack: ``"full"`` (the robots' cameras, localization and the stations' fusion) or
            ``"truth"`` (perception from the simulator, :mod:`omnisoccer.envs.truth`).
    """

    def __init__(
        self,
        config: MatchConfig,
        pilots: Sequence[int],
        keeperless: Sequence[int] = (),
        stack: str = "full",
    ) -> None:
        if stack not in STACKS:
            raise ValueError(f"stack={stack!r}: choose from {STACKS}")
        self.match = m = Match(config)
        m.scoring = False  # no match statistics: an environment reads the referee's calls
        self.sim, self.referee = m.sim, m.referee
        self.stack = stack
        self.lead_s = 0.5 / config.station_hz  # half a planning cycle (s)
        from omnisoccer.envs.pilot import PilotedAgent

        self.pilots = [int(i) for i in pilots]
        for i in self.pilots:
            m.agents[i] = PilotedAgent.adopt(m.agents[i], self.lead_s)
        m.control = AgentControl(m.agents)  # the same controllers, regrouped
        for team in keeperless:
            m.stations[team].brain.goalkeeper = -1  # no robot has this id: all field players
        if stack == "truth":
            truth, team_of = TruthCache(self.sim), self.sim.team_of.tolist()
            m.cameras = NoCameras()
            for agent in m.agents:
                agent.localizer = TruthLocalizer(truth, agent.robot)
            for team, st in enumerate(m.stations):
                st.fusion = TruthFusion(truth, team, team_of, st.fusion.params)

    @property
    def agents(self):
        """The piloted agents, in ``pilots`` order."""
        return [self.match.agents[i] for i in self.pilots]

    def place(self, poses: ArrayLike, ball: ArrayLike) -> None:
        """Put every robot at ``poses`` (N, 3) and the ball at rest at ``ball`` (2,) (FCS, m,
        rad) before the first step: each robot is put down there knowing where it is (its
        localization starts at its pose, as after a referee's placement it is told of)."""
        poses = np.asarray(poses, float)
        self.sim.reset(poses=poses, ball=ball)
        for i, agent in enumerate(self.match.agents):
            loc = agent.localizer
            if self.stack == "full":
                agent.localizer = Localizer(
                    agent.field, agent.config, loc.rng, poses[i], 0.0, loc.params
                )
            agent.motion = MotionCommand(poses[i].copy(), np.zeros(3), None)
            agent.assignment = dataclasses.replace(agent.assignment, target_fcs=poses[i].copy())
            agent.controller.reset()
        for agent in self.agents:
            agent.pilot(agent.command)

    def play_on(self) -> None:
        """Open play now: the first half runs and the referee's command is START (no kick-off)."""
        ref, t = self.referee, self.sim.t
        ref.phase, ref.half_start = "first_half", t
        ref.command, ref.target_team, ref.command_t = "START", -1, t

    def kick_off(self) -> None:
        """Start the match as ``omnisoccer match`` does: the referee's kick-off."""
        self.match.start()

    def advance(self, stop_on_call: bool = True) -> StepEvents:
        """Run control ticks up to and including the learners' next planning cycle (or, with
        ``stop_on_call``, the first tick on which the referee makes a call: a goal, the ball
        out), at most :data:`MAX_TICKS_PER_STEP`."""
        m, ref, calls = self.match, self.referee, self.referee.calls
        agents = self.agents
        plans0 = [a.plans for a in agents]
        calls0, goals0 = len(calls), list(ref.stats.goals)
        ticks = 0
        while ticks < MAX_TICKS_PER_STEP and not ref.ended:
            m.step()
            ticks += 1
            if stop_on_call and len(calls) != calls0:
                break
            if [a.plans for a in agents] != plans0:
                break
        goals = ref.stats.goals
        return StepEvents(
            (goals[0] - goals0[0], goals[1] - goals0[1]), tuple(ref.calls[calls0:]), ticks
        )


def rules_for(seconds: float) -> RefereeRules:
    """Referee rules for an episode of ``seconds`` (s): one half that outlasts it, and no
    dropped ball for a still ball within it."""
    return RefereeRules(half_seconds=seconds + 60.0, stall_s=seconds + 60.0)
