"""The Gymnasium environments: one learner's robot in a scenario on the team stack.

- ``omnisoccer/Shoot-v0`` (1 v 1, 10 s): the learner (home robot 0) starts anywhere with the
  ball loose (the drill's far starts; or nearer, ``ShootEnv``'s ``start``), their keeper in
  goal; ends on a goal (+1; an own goal -1) or the ball out (0).
- ``omnisoccer/Keep-v0`` (1 v 1, 6 s): the learner is the keeper, in goal; their attacker
  (a field player of its stack) starts 0.5 m behind the ball in our half; -1 for a goal
  against (ends), +1 when the ball goes out of play otherwise (ends) or at the time limit.
- ``omnisoccer/Pass-v0`` (2 v 2, 8 s): the learner has the ball at its kicker 0, its
  teammate (the stack's field player) stands 2.5-4 m upfield, their keeper in goal and their
  field player 1.8 m from the ball; +1 when the teammate holds the ball after a kick of the
  learner (0 if it took the ball without one), -1 when an opponent holds it, +-1 for a goal
  (all end), 0 for the ball out (ends).
- ``omnisoccer/Match-v0`` (4 v 4, 60 s): the learner is home robot 3, a field player, from the
  referee's kick-off; +-1 per goal, play goes on after a goal.

Every other robot is its team's stack (agent and ground station). The rewards come from the
simulator's truth (``goal_reward`` scales the +-1; the shaping options of ``envs.core`` add to
it); ``info["is_success"]`` says whether the episode ended the learner's way.
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from omnisoccer.envs.core import SEEN_WAIT_S, EnvOptions, Episode
from omnisoccer.envs.observation import SEEN_CONFIDENCE, feature_names
from omnisoccer.envs.skill import SkillGate
from omnisoccer.envs.stack import StepEvents
from omnisoccer.experiments.drill import STARTS
from omnisoccer.experiments.drill import starts as drill_starts

KEEPER_DEPTH_M = 0.35  # a keeper stands this far in front of its goal line (as at set pieces)
#: Shoot-v0's ``"mouth"`` starts: robot centre to ball centre (m), along the kicker's axis; the
#: omni3 mouth holds the ball's centre 0.34-0.42 m out (body radius + ball radius, -0.02 to
#: +mouth_depth), so the ball rests in the middle of it.
MOUTH_GAP_M = 0.38
#: Shoot-v0's ``"handover"`` starts: the region in which the learner takes over from the
#: scripted striker's approach (the robot and the ball may move; lined up within 45 deg).
HANDOVER_GATE = SkillGate(
    line_deg=45.0, ball_speed_max=2.0, robot_speed_max=math.inf, turn_rate_max=math.inf
)
#: ... the longest the scripted striker plays before the start is drawn again (s), and how
#: many approaches may fail before a plain ``"near"`` start is taken.
HANDOVER_WAIT_S = 4.0
HANDOVER_TRIES = 8


class SoccerEnv(gym.Env):
    """The single-learner environment; subclasses set the scenario.

    Keyword arguments: the options of :class:`~omnisoccer.envs.core.EnvOptions`.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 30}
    env_id = "omnisoccer/Soccer"
    robots_per_team: int | None = 1
    learner = 0  # match-wide id of the learner's robot
    keeperless: tuple[int, ...] = ()
    time_limit_s = 10.0
    kickoff = False  # True: the referee's kick-off; False: _starts places everything
    stop_on_call = True
    half_minutes: float | None = None

    def __init__(self, **options) -> None:
        options.setdefault("time_limit_s", self.time_limit_s)
        self.options = EnvOptions(**options)
        self.render_mode = self.options.render_mode
        self.episode: Episode | None = None
        probe = self._episode(0)
        ob = probe.observers[0]
        self.observation_space = gym.spaces.Box(ob.low, ob.high, (ob.size,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (probe.codecs[0].size,), np.float32)
        self.codec = probe.codecs[0]

    def _episode(self, seed: int) -> Episode:
        return Episode(
            self.options,
            seed,
            self.robots_per_team,
            [self.learner],
            self.keeperless,
            f"{self.env_id} action_space Box(-1, 1)",
            self.half_minutes,
        )

    # ------------------------------------------------------------ scenario hooks
    def _starts(self, rng: np.random.Generator, ep: Episode) -> tuple[NDArray, NDArray]:
        """Every robot's pose (N, 3) and the ball (2,) (FCS) of a new episode."""
        raise NotImplementedError

    def _judge(self, ep: Episode, events: StepEvents) -> tuple[float, bool, bool]:
        """(reward, terminated, success) of one step, shaping aside."""
        raise NotImplementedError

    # ------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        ep = self.episode = self._episode(int(rng.integers(2**31 - 1)))
        if self.kickoff:
            ep.stack.kick_off()
        else:
            poses, ball = self._starts(rng, ep)
            ep.stack.place(poses, ball)
            ep.stack.play_on()
        ep.stack.advance(self.stop_on_call)  # the first planning cycle: a world model exists
        if self.options.start_seen and not self.kickoff:
            self._wait_until_seen(ep)
        ep.shaping(0)
        return ep.observations()[0], self._info(ep, False, ())

    def _wait_until_seen(self, ep: Episode) -> None:
        """Hold the learner still, planning cycle by planning cycle, until its world model
        has the ball (confidence above the observation's ``SEEN_CONFIDENCE``) or
        ``SEEN_WAIT_S`` has passed (or the referee calls); if it held, the episode's clock
        starts then."""
        conf = feature_names(0).index("ball_confidence")
        hold = self.codec.encode()
        held = False
        while ep.t < SEEN_WAIT_S and ep.observations()[0][conf] <= SEEN_CONFIDENCE:
            ep.act(0, hold)
            held = True
            if ep.stack.advance(self.stop_on_call).calls:
                break
        if held:
            ep.t0 = ep.sim.t

    def step(self, action):
        ep = self.episode
        if ep is None:
            raise RuntimeError(f"{self.env_id}: call reset() before step()")
        ep.act(0, action)
        return self._advance(ep)

    def step_scripted(self):
        """One step with the learner's robot played by its own team stack (its station's
        assignment through its Behaviour Engine) instead of an action: the scripted baseline
        from the same starts. Returns what :meth:`step` does."""
        ep = self.episode
        if ep is None:
            raise RuntimeError(f"{self.env_id}: call reset() before step_scripted()")
        ep.stack.agents[0].pilot(None)
        return self._advance(ep)

    def scripted_action(self) -> NDArray[np.float32]:
        """The action that asks for what the learner's controller commands now
        (:meth:`PilotedAgent.commanded <omnisoccer.envs.pilot.PilotedAgent.commanded>`):
        after :meth:`step_scripted`, that step's label for imitation learning (the
        observation before it, this action). Twist actions only."""
        ep = self.episode
        if ep is None:
            raise RuntimeError(f"{self.env_id}: call reset() before scripted_action()")
        return ep.stack.agents[0].commanded(self.codec)

    def _advance(self, ep: Episode):
        events = ep.stack.advance(self.stop_on_call)
        reward, terminated, success = self._judge(ep, events)
        reward += ep.shaping(0, events)
        truncated = not terminated and ep.t >= self.options.time_limit_s - 1e-9
        if ep.stack.referee.ended:
            terminated = True
        obs = ep.observations()[0]
        return obs, float(reward), terminated, truncated, self._info(ep, success, events.calls)

    def _info(self, ep: Episode, success: bool, calls) -> dict:
        return {
            "t": ep.t,
            "is_success": bool(success),
            "score": tuple(ep.stack.referee.stats.goals),
            "calls": [c.command for c in calls],
        }

    def render(self):
        if self.render_mode != "rgb_array" or self.episode is None:
            return None
        return self.episode.render()

    def close(self) -> None:
        self.episode = None


class ShootEnv(SoccerEnv):
    """Score against their keeper from a loose ball (see the module docs).

    Args:
        start: the drill's kinds of start (``experiments.drill.starts``): ``"far"`` (the ball
            anywhere in a 4 m x 5 m box in front of the goal, the robot anywhere in a
            6 m x 6 m box) or ``"near"`` (the ball 0.4-0.7 m from the robot, any direction);
            or ``"spot"``: the ball 2-4 m from the goal line (within 1 m of the middle), the
            robot 0.45 m behind it on the line from the goal, turned up to 30 deg off it;
            or ``"mouth"``: the ball at rest in the mouth of one of the robot's kickers (drawn
            uniformly), :data:`MOUTH_GAP_M` from the robot's centre along that kicker's axis,
            the ball 2-5 m from the goal line (within 1.5 m of the middle), that kicker
            pointing up to 45 deg off the line from the ball to the goal's centre;
            or ``"handover"``: from a ``"near"`` start the learner's own stack (the scripted
            striker) plays its robot until its observation enters ``gate``, and the episode
            starts there, the robot and the ball as the approach left them: where a skill
            with that gate takes over in play (a start whose approach ends in a call or
            takes longer than :data:`HANDOVER_WAIT_S` is drawn again; after
            :data:`HANDOVER_TRIES` such approaches the next start is a plain ``"near"`` one).
        gate: the ``"handover"`` starts' region (default :data:`HANDOVER_GATE`).
        **options: as :class:`SoccerEnv`.
    """

    env_id = "omnisoccer/Shoot-v0"
    keeperless = (0,)  # the learner's team: a striker, no keeper (its scripted role: attacker)

    starts = (*STARTS, "spot", "mouth", "handover")

    def __init__(self, start: str = "far", gate: SkillGate | None = None, **options) -> None:
        if start not in self.starts:
            raise ValueError(f"Shoot-v0 start={start!r}: choose from {self.starts}")
        if gate is not None and not isinstance(gate, SkillGate):
            raise TypeError(f"Shoot-v0 gate: want an envs.skill.SkillGate, got {gate!r}")
        self.start = start
        self.gate = gate or HANDOVER_GATE
        super().__init__(**options)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        if self.start != "handover":
            return obs, info
        for _ in range(HANDOVER_TRIES):
            if self._scripted_until_gate(self.episode):
                break
            # The next start from the environment's stream (still seeded); after the last
            # failed approach this one, a plain "near" start, is taken as it is placed.
            super().reset()
        ep = self.episode
        ep.t0 = ep.sim.t  # the episode's clock starts at the hand-over
        ep.shaping(0)
        return ep.observations()[0], self._info(ep, False, ())

    def _scripted_until_gate(self, ep: Episode) -> bool:
        """Play the learner's robot by its own stack (the scripted striker) from a ``"near"``
        start, planning cycle by planning cycle, until its observation enters :attr:`gate`:
        True then; False when play stops or ``HANDOVER_WAIT_S`` passes first."""
        axes = [math.radians(a) for a in ep.sim.robot_configs[self.learner].kickers.angles_deg]
        t_end = ep.sim.t + HANDOVER_WAIT_S
        ep.stack.agents[0].pilot(None)
        while ep.sim.t < t_end:
            if self.gate.enters(ep.observations()[0], axes):
                return True
            events = ep.stack.advance(self.stop_on_call)
            if events.calls or any(events.goals) or ep.stack.referee.ended:
                return False
        return False

    def _starts(self, rng, ep):
        hx = ep.sim.field.half_length
        if self.start == "spot":
            ball = np.array([hx - rng.uniform(2.0, 4.0), rng.uniform(-1.0, 1.0)])
            line = math.atan2(-ball[1], hx - ball[0])  # from the ball to the goal's centre
            x, y = ball - 0.45 * np.array([math.cos(line), math.sin(line)])
            pose = np.array([x, y, line + rng.uniform(-0.5, 0.5)])
        elif self.start == "mouth":
            ball = np.array([hx - rng.uniform(2.0, 5.0), rng.uniform(-1.5, 1.5)])
            line = math.atan2(-ball[1], hx - ball[0])
            kickers = ep.sim.robot_configs[self.learner].kickers.angles_deg
            axis = math.radians(kickers[int(rng.integers(len(kickers)))])
            aim = line + rng.uniform(-math.pi / 4, math.pi / 4)  # the kicker's direction (FCS)
            x, y = ball - MOUTH_GAP_M * np.array([math.cos(aim), math.sin(aim)])
            pose = np.array([x, y, aim - axis])
        else:  # the drill's; "handover" starts as "near" does
            kind = "near" if self.start == "handover" else self.start
            pose, ball = drill_starts(kind, int(rng.integers(2**31 - 1)), 1)[0]
        return np.array([pose, [hx - KEEPER_DEPTH_M, 0.0, math.pi]]), ball

    def _judge(self, ep, events):
        g = ep.options.goal_reward
        diff = ep.team_goals(0, events.goals)
        if diff:
            return g * diff, True, diff > 0
        return 0.0, bool(events.calls), False


class KeepEnv(SoccerEnv):
    """Keep their attacker's shots out (see the module table)."""

    env_id = "omnisoccer/Keep-v0"
    keeperless = (1,)
    time_limit_s = 6.0

    def _starts(self, rng, ep):
        hx = ep.sim.field.half_length
        ball = np.array([rng.uniform(-hx + 2.0, -hx + 5.0), rng.uniform(-2.0, 2.0)])
        aim = math.atan2(-ball[1], -hx - ball[0])  # from the ball towards our goal
        back = ball - 0.5 * np.array([math.cos(aim), math.sin(aim)])
        keeper = [-hx + KEEPER_DEPTH_M, rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi)]
        return np.array([keeper, [back[0], back[1], aim]]), ball

    def _judge(self, ep, events):
        g = ep.options.goal_reward
        diff = ep.team_goals(0, events.goals)
        if diff:
            return g * diff, True, diff > 0
        if events.calls:
            return g, True, True  # out of play without a goal: saved or missed
        if ep.t >= ep.options.time_limit_s - 1e-9:
            return g, False, True
        return 0.0, False, False


class PassEnv(SoccerEnv):
    """Pass to the teammate past their defender (see the module table)."""

    env_id = "omnisoccer/Pass-v0"
    robots_per_team = 2
    time_limit_s = 8.0
    mate = 1

    def _starts(self, rng, ep):
        hx = ep.sim.field.half_length
        x, y, th = rng.uniform(-3.0, 0.0), rng.uniform(-2.0, 2.0), rng.uniform(-math.pi, math.pi)
        ball = np.array([x + 0.45 * math.cos(th), y + 0.45 * math.sin(th)])
        a, r = rng.uniform(-0.8, 0.8), rng.uniform(2.5, 4.0)
        mate = [x + r * math.cos(a), float(np.clip(y + r * math.sin(a), -3.0, 3.0)), math.pi]
        b = rng.uniform(-math.pi, math.pi)
        defender = [ball[0] + 1.8 * math.cos(b), ball[1] + 1.8 * math.sin(b), 0.0]
        keeper = [hx - KEEPER_DEPTH_M, 0.0, math.pi]
        return np.array([[x, y, th], mate, keeper, defender]), ball

    def _judge(self, ep, events):
        g = ep.options.goal_reward
        diff = ep.team_goals(0, events.goals)
        if diff:
            return g * diff, True, diff > 0
        if ep.sim.ball_in_mouth(self.mate) >= 0:  # a pass if the learner kicked it
            passed = int(ep.sim.kicks_hit[self.learner]) > 0
            return (g if passed else 0.0), True, passed
        if any(ep.sim.ball_in_mouth(i) >= 0 for i in (2, 3)):
            return -g, True, False
        return 0.0, bool(events.calls), False


class MatchEnv(SoccerEnv):
    """One field player in a whole match, every other robot its team's stack."""

    env_id = "omnisoccer/Match-v0"
    robots_per_team = None
    learner = 3
    time_limit_s = 60.0
    kickoff = True
    stop_on_call = False
    half_minutes = 5.0

    def _judge(self, ep, events):
        diff = ep.team_goals(0, events.goals)
        return ep.options.goal_reward * diff, False, False
