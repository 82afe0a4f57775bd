"""Hand-built world models and game states for strategy tests."""

from __future__ import annotations

import numpy as np

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.match.oracle import truth_world
from omnisoccer.net.messages import GameState, RobotState, TrackedObject, WorldModel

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
        teammates=tuple(
            RobotState(r, m, np.zeros(3), 1.0, engaged.get(r, -1))
            for r, m in zip(ids, mates, strict=True)
        ),
        opponents=tuple(
            TrackedObject(k, o, v, 0.1, 1.0) for k, (o, v) in enumerate(zip(opps, ov, strict=True))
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

    def pose(p):
        q = -np.asarray(p, float)
        q[2] = np.pi - np.mod(np.pi - (p[2] + np.pi), 2 * np.pi)
        return q

    return WorldModel(
        team=team,
        t=w.t,
        ball_pos_fcs=-w.ball_pos_fcs,
        ball_vel_fcs=-w.ball_vel_fcs,
        ball_sigma=w.ball_sigma,
        ball_confidence=w.ball_confidence,
        ball_owner=-1 if w.ball_owner < 0 else (team if w.ball_owner == w.team else 1 - team),
        teammates=tuple(
            RobotState(
                m.robot, pose(m.pose_fcs), -m.vel_fcs * [1, 1, -1], m.confidence, m.ball_engaged
            )
            for m in w.teammates
        ),
        opponents=tuple(
            TrackedObject(o.track, -o.pos_fcs, -o.vel_fcs, o.sigma, o.confidence)
            for o in w.opponents
        ),
    )
