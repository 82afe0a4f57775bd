"""What every environment shares: the options, building the stack for an episode, the spaces,
one learner's observation, action, shaping and rendering.

Options (keyword arguments of every environment):

| option | default | meaning |
|---|---|---|
| ``field`` | ``"persia2003"`` | field preset |
| ``robot`` | ``"omni3"`` | the learners' robot preset (and their team's) |
| ``opponent`` | ``"omni3"`` | the other team's robot preset |
| ``obs`` | ``"belief"`` | ``"belief"`` (what the robot knows) or ``"truth"`` |
| ``action`` | ``"twist"`` | ``"twist"`` (PoseController) or ``"voltages"`` (raw wheels) |
| ``realism`` | ``"realistic"`` | realism profile (``core.realism``: name or TOML path) |
| ``camera`` | ``"model"`` | camera source (``match.parse_camera_source``: ``model``, ``images``) |
| ``time_limit_s`` | per environment | episode length (s of simulation): truncation |
| ``kick_speed`` | kickers' maximum | ball speed of the learner's kicks (m/s) |
| ``goal_reward`` | 1.0 | reward for a goal scored (minus for one conceded) |
| ``ball_to_goal_weight`` | 0.0 | shaping: reward per m the ball moves to the goal attacked |
| ``robot_to_ball_weight`` | 0.0 | shaping: reward per m the learner gets closer to the ball |
| ``aim_weight`` | 0.0 | shaping: reward per rad the learner's aim improves (below) |
| ``kick_margin`` | 0.0 | a kicker fires only when its score beats the no-kick score by more |
| ``tactics`` | ``"default"`` | the team preset both stations play (``strategy.load_team``) |
| ``render_mode`` | None | ``"rgb_array"``: :meth:`render` returns a picture |
| ``render_view`` | ``"top"`` | ``"top"`` (the field from above), ``"camera"`` (the learner's) |
| ``stack`` | ``"full"`` | ``"full"`` (cameras, localization, fusion) or ``"truth"`` (perception
  from the simulator, ``envs.truth``: a cheaper ablation) |
| ``start_seen`` | False | skill environments: ``reset`` holds the learner still until its world
  model has the ball (at most :data:`SEEN_WAIT_S`); the episode's clock starts when it lets go |

With ``obs="belief"`` a robot put down at a start sees the ball only after a few camera
frames (about 70 ms): a policy's first decisions are then blind, and a policy can learn a
motion to start blind from a start's fixed geometry. ``start_seen`` starts the episode where
a skill handed over in play starts (``envs.skill``): the robot still, the ball in its belief.

The learner's *aim* is the angle at the learner (rad, 0 to pi) between its directions to the
ball and to the centre of the goal it attacks: 0 when the ball lies on the robot's line to the
goal, as it does when the kicker holding the ball points at the goal. A kicked ball keeps the
aim as it flies off along the kicker's line (the robot standing still), so the term rewards
lining up, not the kick's outcome, which the goal reward and the ball's shaping judge. Like the
other two terms, its shaping is the change of a potential (the aim, the distances) between
steps, so it rewards getting there, not staying. ``kick_margin``
(0 to 2) changes what an action fires (``envs.pilot``): with a margin, a policy that does
not yet know what it wants holds the ball instead of firing it in a quarter of its steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.envs.observation import Observer
from omnisoccer.envs.pilot import ActionCodec
from omnisoccer.envs.render import RobotCamera, TopView
from omnisoccer.envs.stack import EnvMatch, StepEvents, rules_for
from omnisoccer.envs.truth import STACKS
from omnisoccer.match.runner import MatchConfig

RENDER_VIEWS = ("top", "camera")
DEFAULT_REALISM = "realistic"
SEEN_WAIT_S = 1.0  # ``start_seen``: the longest a reset waits for the learner to see the ball


@dataclass(frozen=True)
class EnvOptions:
    """The options of the module table, checked."""

    field: str = "persia2003"
    robot: str = "omni3"
    opponent: str = "omni3"
    obs: str = "belief"
    action: str = "twist"
    realism: str = DEFAULT_REALISM
    camera: str = "model"
    time_limit_s: float = 10.0
    kick_speed: float | None = None
    goal_reward: float = 1.0
    ball_to_goal_weight: float = 0.0
    robot_to_ball_weight: float = 0.0
    aim_weight: float = 0.0
    kick_margin: float = 0.0
    tactics: str = "default"
    render_mode: str | None = None
    render_view: str = "top"
    stack: str = "full"
    start_seen: bool = False

    def __post_init__(self) -> None:
        if self.stack not in STACKS:
            raise ValueError(f"stack={self.stack!r}: choose from {STACKS}")
        if not 0.0 <= self.kick_margin < 2.0:
            raise ValueError(f"kick_margin = {self.kick_margin}: must be in [0, 2)")
        if not self.time_limit_s > 0:
            raise ValueError(f"time_limit_s = {self.time_limit_s}: must be > 0")
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={self.render_mode!r}: choose None or 'rgb_array'")
        if self.render_view not in RENDER_VIEWS:
            raise ValueError(f"render_view={self.render_view!r}: choose from {RENDER_VIEWS}")
        load_field(self.field), load_robot(self.robot), load_robot(self.opponent)  # fail early


class Episode:
    """One episode's stack and its learners' views.

    Args:
        options: the environment's options.
        seed: the match's seed (every stream of the episode comes from it).
        robots_per_team: team size (None: the field preset's).
        pilots: the learners (match-wide robot ids).
        keeperless: teams whose station plays without a goalkeeper.
        space_name: how action errors name the space.
    """

    def __init__(
        self,
        options: EnvOptions,
        seed: int,
        robots_per_team: int | None,
        pilots: Sequence[int],
        keeperless: Sequence[int] = (),
        space_name: str = "action_space",
        half_minutes: float | None = None,
    ) -> None:
        o = self.options = options
        config = MatchConfig(
            field=o.field,
            home=o.robot,
            away=o.opponent,
            robots_per_team=robots_per_team,
            half_minutes=half_minutes or (o.time_limit_s + 60.0) / 60.0,
            seed=seed,
            rules=None if half_minutes else rules_for(o.time_limit_s),
            tactics=(o.tactics, o.tactics),
            camera_source=o.camera,
            realism=o.realism,
        )
        self.stack = EnvMatch(config, pilots, keeperless, o.stack)
        self.sim = self.stack.sim
        m = self.stack.match
        team_of = self.sim.team_of.tolist()
        self.pilots = list(pilots)
        self.codecs = [
            ActionCodec(m.agents[i].config, o.action, o.kick_speed, space_name, o.kick_margin)
            for i in pilots
        ]
        self.observers = []
        for i in pilots:  # the goals where the robot believes they are: the nominal field
            a = m.agents[i]
            hx = a.field.half_length
            self.observers.append(Observer(a, hx, m.attack[team_of[i]], o.obs, team_of))
        self._camera: RobotCamera | None = None
        self._top: TopView | None = None
        self._progress = [self._potentials(i) for i in pilots]
        self.t0 = 0.0  # when the episode's clock started (s of simulation; ``start_seen``)

    @property
    def t(self) -> float:
        """The episode's time (s): from its start on."""
        return self.sim.t - self.t0

    def time_left(self) -> float:
        return 1.0 - self.t / self.options.time_limit_s

    def observations(self) -> list[NDArray[np.float32]]:
        """Every learner's observation now."""
        truth = self.sim.truth() if self.options.obs == "truth" else None
        left, t = self.time_left(), self.sim.t
        return [ob.observe(t, left, truth) for ob in self.observers]

    def act(self, k: int, action: object) -> None:
        """Learner ``k``'s action (checked: :class:`~omnisoccer.envs.pilot.ActionError`)."""
        self.stack.agents[k].pilot(self.codecs[k].decode(action))

    def _potentials(self, i: int) -> tuple[float, float, float]:
        """(ball to the goal robot ``i`` attacks (m), robot ``i`` to the ball (m), its aim
        (rad, module docs)), from the truth."""
        tr = self.sim.truth()
        d = self.stack.match.attack[int(self.sim.team_of[i])]
        bx, by = tr.ball_pos[:2].tolist()
        x, y = tr.robot_poses[i, :2].tolist()
        gx = d * self.sim.field.half_length
        to_goal = math.atan2(-y, gx - x)
        to_ball = math.atan2(by - y, bx - x)
        aim = abs(math.remainder(to_goal - to_ball, math.tau))
        return math.hypot(gx - bx, by), math.hypot(bx - x, by - y), aim

    def shaping(self, k: int, events: StepEvents | None = None) -> float:
        """Learner ``k``'s shaping reward since the last call (truth; the weights' units are
        reward per metre and per rad). On a step with a referee's call the referee may have
        moved the ball: a goal for the learner's team counts as the ball reaching the goal,
        and the rest of that step is not shaped."""
        o = self.options
        if not (o.ball_to_goal_weight or o.robot_to_ball_weight or o.aim_weight):
            return 0.0
        now = self._potentials(self.pilots[k])
        before, self._progress[k] = self._progress[k], now
        if events is not None and events.calls:
            team = int(self.sim.team_of[self.pilots[k]])
            return o.ball_to_goal_weight * before[0] if events.goals[team] > 0 else 0.0
        return (
            o.ball_to_goal_weight * (before[0] - now[0])
            + o.robot_to_ball_weight * (before[1] - now[1])
            + o.aim_weight * (before[2] - now[2])
        )

    def team_goals(self, team: int, goals: tuple[int, int]) -> int:
        """Goals for ``team`` minus goals against it in ``goals`` (home, away)."""
        return goals[team] - goals[1 - team]

    def render(self, learner: int = 0) -> NDArray[np.uint8]:
        """The picture of :attr:`options.render_view <EnvOptions.render_view>`: (H, W, 3)
        uint8 RGB."""
        sim = self.sim
        if self.options.render_view == "camera":
            if self._camera is None:
                self._camera = RobotCamera(sim)
            return self._camera.image(self.pilots[learner])
        if self._top is None:
            self._top = TopView(sim.field)
        tr = sim.truth()
        radii = [c.radius for c in sim.robot_configs]
        return self._top.draw(
            tr.robot_poses, sim.team_of.tolist(), radii, tr.ball_pos, sim.ball_radius, self.pilots
        )
