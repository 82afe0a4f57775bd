"""The station's tables and model (teammates, opponents, world model, assignments), built
without copying its own fresh arrays (``Message.owned``), hold what the constructor would make
of the same fields, frozen, and a bad value is refused as the constructor refuses it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omnisoccer.core import FieldGeometry, load_field, load_robot
from omnisoccer.net import messages as m
from omnisoccer.station import GroundStation
from omnisoccer.strategy.brain import _assignments


def _fields(msg: object) -> dict[str, object]:
    return {f.name: getattr(msg, f.name) for f in dataclasses.fields(msg) if f.init}


def _assert_built_as_by_constructor(msg: object) -> None:
    """``msg`` equals its type's constructor on its own fields, its arrays frozen."""
    again = type(msg)(**_fields(msg))
    for name, v in _fields(msg).items():
        w = getattr(again, name)
        if isinstance(v, np.ndarray):
            assert not v.flags.writeable and v.dtype == np.float64, name
            assert v.shape == w.shape and v.tobytes() == w.tobytes(), name
        elif dataclasses.is_dataclass(v):
            _assert_built_as_by_constructor(v)
        else:
            assert type(v) is type(w) and v == w, name
    assert list(msg.__dict__) == list(again.__dict__)  # the same fields, in the same order


def test_a_station_cycle_builds_its_messages_as_the_constructor_would():
    field, omni3 = FieldGeometry(load_field("persia2003")), load_robot("omni3")
    station = GroundStation(0, field, {r: omni3 for r in range(4)}, attack_direction=+1)
    rng = np.random.default_rng(3)
    poses = np.array([[-5.0, 0.0, 0.0], [-2.0, 1.0, 0.0], [-2.0, -1.0, 0.0], [-0.5, 0.0, 0.0]])
    game = m.GameState(t=0.0, command="START", phase="first_half")
    opp = np.array([[1.5, 1.0], [2.5, -1.0], [4.0, 0.0]])
    for k in range(20):
        t = k / 30
        for r, pose in enumerate(poses):
            seen = opp + rng.normal(0, 0.02, opp.shape)
            rows = m.obstacle_rows(seen, np.hypot(*(seen - pose[:2]).T), 0.05, team=1)
            station.on_observation(
                m.Observation(
                    robot=r,
                    team=0,
                    t=t,
                    pose_fcs=pose,
                    pose_cov=np.eye(3) * 1e-4,
                    balls=m.ball_rows([1.0, 0.5], 2.0, 0.02),
                    obstacles=rows,
                )
            )
        world, assignments = station.cycle(t + 0.02, game)
    assert len(world.teammates) == 4 and len(world.opponents) >= 1
    _assert_built_as_by_constructor(world)
    _assert_built_as_by_constructor(assignments)
    _assert_built_as_by_constructor(station.fusion.opponents.objects(1.0))
    _assert_built_as_by_constructor(station.fusion.teammates(1.0))


def test_a_bad_assignment_row_is_refused_as_by_the_constructor():
    row = (0, "attacker", "shoot", np.array([1.0, np.nan, 0.0]), np.zeros(2), -1, 0.0, -1)
    with pytest.raises(m.MessageError, match="target_fcs"):
        _assignments(0.0, [row])
    with pytest.raises(m.MessageError, match="kick_speed"):
        _assignments(0.0, [(*row[:3], np.zeros(3), np.zeros(2), 0, -1.0, -1)])
