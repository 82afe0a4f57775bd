"""The ground station for one team: fuse every robot's observations into one world model, run
the AI Core and the Role Engine, and send the model and the assignments back.

    on_observation(obs)      any time: queued for the next cycle
    cycle(t, game)           30 Hz: -> (WorldModel, Assignments)
"""

from __future__ import annotations

from collections.abc import Mapping

from omnisoccer.core.config import RobotConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net.messages import Assignments, GameState, Observation, WorldModel
from omnisoccer.strategy.brain import TeamBrain
from omnisoccer.worldmodel.fusion import FusionParams, StationFusion


class GroundStation:
    """Fusion plus team AI for ``team``.

    Args:
        team: 0 home, 1 away.
        field: the field.
        robot_configs: robot id -> preset, for the team's robots.
        attack_direction: +1 if the team attacks +x.
    """

    def __init__(
        self,
        team: int,
        field: FieldGeometry,
        robot_configs: Mapping[int, RobotConfig],
        attack_direction: int,
    ) -> None:
        self.team = team
        params = FusionParams.for_field(
            field.half_length, field.half_width, field.config.robots_per_team
        )
        self.fusion = StationFusion(team, params)
        self.brain = TeamBrain(field, robot_configs, team, attack_direction)
        self.world: WorldModel | None = None
        self.observations = 0
        self.rejected = 0

    def on_observation(self, obs: Observation) -> None:
        """Queue one robot's observation; a bad one is counted and dropped."""
        try:
            self.fusion.add(obs)
            self.observations += 1
        except ValueError:
            self.rejected += 1

    def fuse(self, t: float) -> WorldModel:
        """Fuse what arrived into the team's world model at ``t`` (s)."""
        self.world = self.fusion.step(t, roles=self.brain.role_of)
        return self.world

    def decide(self, world: WorldModel, game: GameState) -> tuple[WorldModel, Assignments]:
        """AI Core and Role Engine: the robots' assignments, and the model to send back
        (with the play state the AI Core chose)."""
        assignments = self.brain.decide(world, game)
        self.world = world.replace(play_state=self.brain.play_state)
        return self.world, assignments

    def cycle(self, t: float, game: GameState) -> tuple[WorldModel, Assignments]:
        """One 30 Hz cycle: :meth:`fuse` then :meth:`decide`."""
        return self.decide(self.fuse(t), game)
