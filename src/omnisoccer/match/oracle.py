"""Truth as belief: a team's world model built from the simulator's ground truth.

Drills and AI-only matches use it to test the team AI (behaviours, trajectories, kicks) apart
from sensing, localization and fusion. Robots never see it in a real match.
"""

from __future__ import annotations

from collections.abc import Sequence

from omnisoccer.net.messages import RobotState, TrackedObject, WorldModel
from omnisoccer.sim.simulator import Simulator


def truth_world(
    sim: Simulator,
    team: int,
    mates: Sequence[int],
    opponents: Sequence[int] = (),
    opponent_ids: Sequence[int] | None = None,
) -> WorldModel:
    """Team ``team``'s model at the simulator's time, exact: the ball, the robots ``mates``
    (robot indices, each with the kicker holding the ball) and the ``opponents`` (robot
    indices; their tracks numbered by ``opponent_ids``, default the indices). FCS, m, rad."""
    tr = sim.truth()
    ids = list(opponents) if opponent_ids is None else list(opponent_ids)
    return WorldModel(
        team=team,
        t=sim.t,
        ball_pos_fcs=tr.ball_pos[:2],
        ball_vel_fcs=tr.ball_vel[:2],
        ball_sigma=0.02,
        ball_confidence=1.0,
        teammates=tuple(
            RobotState(
                int(i), tr.robot_poses[i], tr.robot_twists_fcs[i], 1.0, sim.ball_in_mouth(int(i))
            )
            for i in mates
        ),
        opponents=tuple(
            TrackedObject(int(k), tr.robot_poses[j, :2], tr.robot_twists_fcs[j, :2], 0.05, 1.0)
            for j, k in zip(opponents, ids, strict=True)
        ),
    )
