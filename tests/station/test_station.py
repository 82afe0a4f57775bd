"""The ground station's cycle (station/station.py): fusion, then the team AI; its parameters
(the in-process defaults and the deployed time-out and role reset)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net import messages as m
from omnisoccer.station import GroundStation, StationParams, StationParamsError


def _observation(robot: int, t: float, pose: list[float], ball: list[float]) -> m.Observation:
    d = float(np.hypot(ball[0] - pose[0], ball[1] - pose[1]))
    return m.Observation(
        robot=robot, team=0, t=t, pose_fcs=np.array(pose), balls=m.ball_rows(ball, d, 0.05)
    )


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


def _silent_teammate(params: StationParams | None) -> tuple[GroundStation, list[tuple]]:
    """Four robots report at 30 Hz for 2 s, then robot 3 falls silent for 1.5 s: per cycle
    after that, (time since its last report, whether it is in the fused model, its role)."""
    fc = load_field("persia2003")
    robots = {i: load_robot("omni3") for i in range(4)}
    kw = {} if params is None else {"params": params}
    station = GroundStation(0, FieldGeometry(fc), robots, 1, **kw)
    poses = [[-5.0, 0.0, 0.0], [-1.0, 1.0, 0.5], [1.0, -1.0, -0.5], [2.0, 0.5, 3.0]]
    after, last = [], None
    for c in range(105):
        t = c / 30.0
        for i, pose in enumerate(poses):
            if i != 3 or c < 60:
                station.on_observation(_observation(i, t, pose, [1.5, 0.2]))
                last = t if i == 3 else last
        world, _ = station.cycle(t, m.GameState(t=t, command="START"))
        if c >= 60:
            after.append((t - last, 3 in world.teammates.robot, station.brain.role_of.get(3)))
    return station, after


def test_the_default_station_keeps_a_silent_teammate_and_its_roles() -> None:
    station, after = _silent_teammate(None)
    assert station.params == StationParams() and station.params.teammate_timeout_s == 7.0
    assert all(present for _, present, _ in after)  # 1.5 s silent: still within 7 s
    assert station.role_resets == 0


def test_the_deployed_station_drops_a_silent_teammate_after_half_a_second_and_resets_roles():
    station, after = _silent_teammate(StationParams(0.5, reset_roles_on_departure=True))
    gone = [age for age, present, _ in after if not present]
    kept = [age for age, present, _ in after if present]
    assert max(kept) <= 0.5 + 1e-9 and 0.5 < min(gone) <= 0.5 + 1 / 30 + 1e-9
    assert all(not present for age, present, _ in after if age > 0.5 + 1e-9)  # stays gone
    assert station.role_resets == 1  # one departure, one reset
    assert after[-1][2] is None  # the departed robot holds no role
    assert set(station.brain.role_of) == {0, 1, 2}


def test_station_params_are_checked() -> None:
    with pytest.raises(StationParamsError, match="teammate_timeout_s"):
        StationParams(teammate_timeout_s=0.0)
