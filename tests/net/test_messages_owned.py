"""Message.owned: a message of arrays its caller made for it, checked as the constructor
checks, without the copies; and a table's rows read without checking again."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omnisoccer.net.messages import (
    Assignments,
    MessageError,
    Observation,
    Teammates,
    WorldModel,
    ball_rows,
    obstacle_rows,
)


def _fields(**changes) -> dict:
    base = {
        "robot": 2,
        "team": 0,
        "t": 1.5,
        "pose_fcs": np.array([1.0, -2.0, 0.5]),
        "pose_cov": np.eye(3) * 0.01,
        "pose_confidence": 0.8,
        "velocity_fcs": np.array([0.1, 0.0, 0.2]),
        "balls": ball_rows([[1.0, 2.0]], 2.0, 0.05, 0.9, 0.3, 0.04, 0.02),
        "obstacles": obstacle_rows([[3.0, 1.0]], 2.5, 0.1, 0.25, 1.0, 1, -0.2, 0.08, 0.05),
        "ball_engaged": -1,
        "kicker_ready": (True, False),
    }
    return base | changes


def _same(a: Observation, b: Observation) -> None:
    for f in dataclasses.fields(Observation):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape and np.array_equal(x, y) and not x.flags.writeable
        else:
            assert x == y


def test_owned_is_the_constructed_message_without_copies() -> None:
    given = _fields()
    obs = Observation.owned(**given)
    _same(obs, Observation(**_fields()))
    for name in Observation._ARRAYS:
        assert obs.__dict__[name] is given[name]  # kept, frozen
    assert list(obs.__dict__) == [f.name for f in dataclasses.fields(Observation)]


def test_owned_copies_what_it_does_not_own() -> None:
    """A view of a writable array, a list, an int array: copied, as by the constructor."""
    producer = np.zeros((2, 3))
    obs = Observation.owned(
        **_fields(pose_fcs=producer[0], velocity_fcs=[0.0, 0.0, 0.0], balls=np.zeros((0, 8)))
    )
    producer[0, 0] = 5.0
    assert obs.pose_fcs[0] == 0.0 and producer.flags.writeable
    _same(
        obs,
        Observation(
            **_fields(pose_fcs=np.zeros(3), velocity_fcs=np.zeros(3), balls=np.zeros((0, 8)))
        ),
    )
    empty = Observation.owned(**_fields(obstacles=np.array([], float)))  # no rows, 1-d
    assert empty.obstacles.shape == (0, 10)


def _error(build, **fields) -> str:
    with pytest.raises(MessageError) as err:
        build(**fields)
    return str(err.value)


@pytest.mark.parametrize(
    "changes",
    [
        {"pose_fcs": np.array([np.nan, 0.0, 0.0])},
        {"velocity_fcs": np.array([0.0, np.inf, 0.0])},
        {"pose_cov": np.ones((2, 2))},
        {"pose_fcs": np.array([np.nan, 0.0, 0.0]), "pose_cov": np.ones((2, 2))},
        {"balls": np.ones((1, 7))},
        {"balls": np.array([[1.0, 2.0, -1.0, 0.1, 0.5, 0.0, 0.1, 0.1]])},
        {"obstacles": obstacle_rows([[3.0, 1.0]], 2.5, 0.1, team=2)},
        {"balls": np.full((1, 8), 1e308)},  # finite, the sum overflows, a confidence > 1
        {"team": 3},
        {"pose_confidence": 1.5},
    ],
    ids=[
        "nan",
        "inf",
        "shape",
        "nan-then-shape",
        "columns",
        "row",
        "team-col",
        "overflow",
        "team",
        "confidence",
    ],
)
def test_owned_errors_are_the_constructors(changes) -> None:
    assert _error(Observation.owned, **_fields(**changes)) == _error(
        Observation, **_fields(**changes)
    )


def test_owned_overflowing_sum_of_finite_values() -> None:
    """Finite values whose sum overflows: checked one by one, as by the constructor."""
    big = np.array([[1e308, 1e308, 1e308, 1e308, 1.0, 0.0, 1e308, 1e308]])
    _same(Observation.owned(**_fields(balls=big)), Observation(**_fields(balls=big.copy())))


def test_owned_needs_every_field() -> None:
    fields = _fields()
    del fields["kicker_ready"]
    with pytest.raises(TypeError, match="kicker_ready"):
        Observation.owned(**fields)
    with pytest.raises(TypeError, match="colour"):
        Observation.owned(**_fields(colour="red"))


def test_owned_table_columns_as_the_constructor() -> None:
    cols = {
        "robot": [1, 2],
        "pose_fcs": np.zeros((2, 3)),
        "vel_fcs": np.zeros((2, 3)),
        "confidence": np.array([0.5, 1.0]),
        "ball_engaged": np.array([-1, 0]),
        "role": ["attacker", ""],
    }
    a, b = Teammates.owned(**dict(cols)), Teammates(**dict(cols))
    assert a.robot == b.robot == (1, 2) and a.ball_engaged == b.ball_engaged == (-1, 0)
    assert _error(Teammates.owned, **(cols | {"confidence": np.array([2.0, 0.0])})) == _error(
        Teammates, **(cols | {"confidence": np.array([2.0, 0.0])})
    )


def test_sealed_arrays_keeps_them_and_checks_the_rest_as_the_constructor() -> None:
    def cols(**changes) -> dict:
        base = {
            "robot": [1, 2],
            "pose_fcs": np.arange(6.0).reshape(2, 3),
            "vel_fcs": np.zeros((2, 3)),
            "confidence": np.array([0.5, 1.0]),
            "ball_engaged": np.array([-1, 0]),
            "role": ["attacker", ""],
        }
        return base | changes

    given = cols()
    a, b = Teammates._sealed_arrays(**given), Teammates(**cols())
    assert a.robot == b.robot == (1, 2) and a.ball_engaged == b.ball_engaged == (-1, 0)
    assert a.role == b.role == ("attacker", "")
    for name in ("pose_fcs", "vel_fcs", "confidence"):
        kept = getattr(a, name)
        assert kept is given[name] and not kept.flags.writeable
        assert np.array_equal(kept, getattr(b, name))
    for bad in (
        {"confidence": np.array([2.0, 0.0])},  # out of [0, 1]
        {"robot": [1, 2, 3]},  # columns of two lengths
    ):
        assert _error(Teammates._sealed_arrays, **cols(**bad)) == _error(Teammates, **cols(**bad))
    world = {"team": 0, "t": 1.0, "ball_pos_fcs": np.array([1.0, 2.0])}
    world |= {"ball_vel_fcs": np.zeros(2), "ball_sigma": 0.1, "ball_confidence": 1.5}
    assert "ball_confidence = 1.5" in _error(WorldModel._sealed_arrays, **world)
    assert _error(WorldModel._sealed_arrays, **world) == _error(WorldModel, **world)


def test_assignment_rows_are_the_constructed_ones() -> None:
    table = Assignments(
        t=3.0,
        robot=(4, 5),
        role=("attacker", "goalkeeper"),
        behaviour=("dribble", "hold"),
        target_fcs=np.array([[1.0, 2.0, 0.5], [-5.0, 0.0, 0.0]]),
        aim_fcs=np.array([[6.0, 0.0], [0.0, 0.0]]),
        kick_kicker=(0, -1),
        kick_speed=np.array([4.0, 0.0]),
        mark=(-1, 7),
    )
    for i, row in enumerate(table):
        built = dataclasses.replace(row)  # through the constructor and its checks
        for f in dataclasses.fields(row):
            x, y = getattr(row, f.name), getattr(built, f.name)
            assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
            if isinstance(x, np.ndarray):
                assert not x.flags.writeable
        assert type(row.kick_speed) is float and row.robot == table.robot[i]
    assert table.of(5).mark == 7 and table.of(9) is None


def test_owned_keeps_a_kernels_fresh_arrays_and_copies_its_views() -> None:
    """A compiled kernel's fresh array is kept; a view of the kernel's input, arrays of one
    allocation the kernel returned together, and a NumPy view of a fresh one are copied."""
    numba = pytest.importorskip("numba")

    @numba.njit
    def fresh(n):
        return np.zeros((n, 8)), np.zeros(3)

    @numba.njit
    def view_of(x):
        return x[:3]

    @numba.njit
    def two_of_one(n):
        a = np.zeros(n)
        return a[:3], a[3:]

    rows, pose = fresh(0)
    obs = Observation.owned(**_fields(balls=rows, pose_fcs=pose))
    assert obs.balls is rows and obs.pose_fcs is pose and not pose.flags.writeable
    producer = np.zeros(5)
    a, b = two_of_one(6)
    for given in (view_of(producer), a, fresh(1)[1][:3]):
        assert Observation.owned(**_fields(pose_fcs=given)).pose_fcs is not given
    producer[0] = 1.0  # the message's copy stays as it was
    kept = Observation.owned(**_fields(velocity_fcs=view_of(producer)))
    producer[0] = 2.0
    assert kept.velocity_fcs[0] == 1.0 and b.flags.writeable
    bad = fresh(1)[0]
    bad[0, 2] = -1.0
    assert _error(Observation.owned, **_fields(balls=bad)) == _error(
        Observation, **_fields(balls=bad.copy())
    )
