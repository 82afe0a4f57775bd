"""The ground station's cycle (station/station.py): fusion, then the team AI."""

from __future__ import annotations

import dataclasses

import numpy as np

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net import messages as m
from omnisoccer.station import GroundStation


def _observation(robot: int, t: float, pose: list[float], ball: list[float]) -> m.Observation:
    d = float(np.hypot(ball[0] - pose[0], ball[1] - pose[1]))
    return m.Observation(robot=robot, team=0, t=t, pose_fcs=np.array(pose),
                         balls=m.ball_rows(ball, d, 0.05))  # fmt: skip


def test_cycle_sends_the_fused_model_with_the_chosen_play_state_and_one_assignment_each():
    fc = load_field("persia2003")
    station = GroundStation(0, FieldGeometry(fc), {i: load_robot("omni3") for i in range(4)}, 1)
    poses = [[-5.0, 0.0, 0.0], [-1.0, 1.0, 0.5], [1.0, -1.0, -0.5], [2.0, 0.5, 3.0]]
    for c in range(5):
        t = c / 30.0
        for i, pose in enumerate(poses):
            station.on_observation(_observation(i, t, pose, [1.5, 0.2]))
        station.on_observation(dataclasses.replace(_observation(0, t, poses[0], [0, 0]), team=1))
        fused = station.fuse(t)
        world, assignments = station.decide(fused, m.GameState(t=t, command="START"))
    assert station.rejected == 5 and station.observations == 20  # the other team's: refused
    assert world.play_state == station.brain.play_state != ""
    assert repr(world) == repr(dataclasses.replace(fused, play_state=world.play_state))
    assert world.teammates is fused.teammates and world.ball_pos_fcs is fused.ball_pos_fcs
    assert [a.robot for a in assignments] == [0, 1, 2, 3]
    assert assignments[0].role == "goalkeeper" and all(a.t == t for a in assignments)
    assert set(assignments.role[1:]) <= {"attacker", "supporter", "defender"}
