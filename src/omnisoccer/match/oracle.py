"""Truth as belief: a team's world model built from the simulator's ground truth.

Drills and AI-only matches use it to test the team AI (behaviours, trajectories, kicks) apart
from sensing, localization and fusion. Robots never see it in a real match.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from omnisoccer.net.messages import Opponents, Teammates, WorldModel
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
    mates, opponents = list(mates), list(opponents)
    ids = opponents if opponent_ids is None else list(opponent_ids)
    n = len(mates)
    return WorldModel(
        team=team,
        t=sim.t,
        ball_pos_fcs=tr.ball_pos[:2],
        ball_vel_fcs=tr.ball_vel[:2],
        ball_sigma=0.02,
        ball_confidence=1.0,
        teammates=Teammates(
            robot=tuple(int(i) for i in mates),
            pose_fcs=tr.robot_poses[mates],
            vel_fcs=tr.robot_twists_fcs[mates],
            confidence=np.ones(n),
            ball_engaged=tuple(sim.ball_in_mouth(int(i)) for i in mates),
            role=("",) * n,
        ),
        opponents=Opponents(
            track=tuple(int(k) for k in ids),
            pos_fcs=tr.robot_poses[opponents, :2],
            vel_fcs=tr.robot_twists_fcs[opponents, :2],
            sigma=np.full(len(ids), 0.05),
            confidence=np.ones(len(ids)),
        ),
    )
