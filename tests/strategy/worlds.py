"""Hand-built world models and game states for strategy tests."""

from __future__ import annotations

import numpy as np

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.match.oracle import truth_world
from omnisoccer.net.messages import GameState, Opponents, Teammates, WorldModel

__all__ = ["FIELD", "OMNI3", "ONEHEAD", "game", "mirror_world", "truth_world", "world"]

FIELD = FieldGeometry(load_field("persia2003"))
OMNI3 = load_robot("omni3")
ONEHEAD = load_robot("omni3-onehead")


def world(
    team: int,
    t: float,
    ball,
    mates,
    opps,
    ball_vel=(0.0, 0.0),
    owner: int = -1,
    engaged: dict[int, int] | None = None,
    mate_ids=None,
    opp_vel=None,
) -> WorldModel:
    """A model with teammates ``mates`` (n, 3) and opponents ``opps`` (m, 2), FCS."""
    mates = np.asarray(mates, float).reshape(-1, 3)
    opps = np.asarray(opps, float).reshape(-1, 2)
    ids = list(range(len(mates))) if mate_ids is None else list(mate_ids)
    engaged = engaged or {}
    ov = np.zeros_like(opps) if opp_vel is None else np.asarray(opp_vel, float)
    return WorldModel(
        team=team,
        t=t,
        ball_pos_fcs=np.asarray(ball, float),
        ball_vel_fcs=np.asarray(ball_vel, float),
        ball_sigma=0.05,
        ball_confidence=1.0,
        ball_owner=owner,
        teammates=Teammates(
            robot=ids,
            pose_fcs=mates,
            vel_fcs=np.zeros_like(mates),
            confidence=np.ones(len(ids)),
            ball_engaged=[engaged.get(r, -1) for r in ids],
            role=[""] * len(ids),
        ),
        opponents=Opponents(
            track=range(len(opps)),
            pos_fcs=opps,
            vel_fcs=ov,
            sigma=np.full(len(opps), 0.1),
            confidence=np.ones(len(opps)),
        ),
    )


def game(
    t: float, command: str = "START", target_team: int = -1, spot=(0.0, 0.0), command_t: float = 0.0
) -> GameState:
    return GameState(
        t=t,
        command=command,
        target_team=target_team,
        phase="first_half",
        command_t=command_t,
        ball_pos_fcs=np.asarray(spot, float),
    )


def mirror_world(w: WorldModel, team: int) -> WorldModel:
    """The point reflection of ``w`` about the centre spot, as team ``team``'s model."""

    poses = -w.teammates.pose_fcs
    poses[:, 2] = np.pi - np.mod(np.pi - (w.teammates.pose_fcs[:, 2] + np.pi), 2 * np.pi)
    return WorldModel(
        team=team,
        t=w.t,
        ball_pos_fcs=-w.ball_pos_fcs,
        ball_vel_fcs=-w.ball_vel_fcs,
        ball_sigma=w.ball_sigma,
        ball_confidence=w.ball_confidence,
        ball_owner=-1 if w.ball_owner < 0 else (team if w.ball_owner == w.team else 1 - team),
        teammates=w.teammates.replace(pose_fcs=poses, vel_fcs=-w.teammates.vel_fcs * [1, 1, -1]),
        opponents=w.opponents.replace(pos_fcs=-w.opponents.pos_fcs, vel_fcs=-w.opponents.vel_fcs),
    )
