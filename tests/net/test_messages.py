"""Message types: fields, shapes, validation (net/messages.py)."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
import pytest

from omnisoccer.net import messages as m

ALLOWED = {int, float, str, bool, type(None), np.ndarray}


def _ok(tp: object) -> bool:
    origin = typing.get_origin(tp)
    if origin is None:
        return tp in ALLOWED or (dataclasses.is_dataclass(tp) and tp in m.MESSAGE_TYPES)
    if origin is tuple:
        return all(_ok(a) for a in typing.get_args(tp) if a is not Ellipsis)
    if origin in (typing.Union, __import__("types").UnionType):
        return all(_ok(a) for a in typing.get_args(tp))
    return origin is np.ndarray


@pytest.mark.parametrize("cls", m.MESSAGE_TYPES, ids=lambda c: c.__name__)
def test_fields_are_plain_and_documented(cls):
    hints = typing.get_type_hints(cls, vars(m) | {"NDArray": np.ndarray})
    assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
    for f in dataclasses.fields(cls):
        assert _ok(hints[f.name]), (cls.__name__, f.name, hints[f.name])
        assert f"| {f.name} |" in cls.__doc__, f"{cls.__name__}.{f.name} missing from its table"


def test_arrays_copied_readonly_and_shape_checked():
    pose = np.array([1.0, 2.0, 0.5])
    obs = m.Observation(robot=1, team=0, t=0.0, pose_fcs=pose)
    pose[0] = 9.0
    assert obs.pose_fcs[0] == 1.0
    with pytest.raises(ValueError):
        obs.pose_fcs[0] = 3.0
    with pytest.raises(m.MessageError, match=r"Observation.pose_fcs: shape \(2,\)"):
        m.Observation(robot=1, team=0, t=0.0, pose_fcs=np.zeros(2))
    with pytest.raises(m.MessageError, match="not finite"):
        m.BallSighting(np.array([np.nan, 0.0]), 1.0, 0.1)
    with pytest.raises(m.MessageError, match="not finite"):
        m.BallSighting(np.frombuffer(np.array([np.inf, 0.0]).tobytes()), 1.0, 0.1)


def test_immutable_arrays_shared_and_readonly_views_copied():
    first = m.BallSighting(np.array([1.0, 2.0]), 1.0, 0.1)
    again = dataclasses.replace(first, confidence=0.5)
    assert again.pos_fcs is first.pos_fcs  # frozen already: shared, not copied
    decoded = np.frombuffer(np.array([3.0, 4.0]).tobytes())  # a packet's read-only buffer
    assert m.BallSighting(decoded, 1.0, 0.1).pos_fcs is decoded
    base = np.array([5.0, 6.0])
    view = base.view()
    view.setflags(write=False)  # read-only, but its owner can still change the data
    s = m.BallSighting(view, 1.0, 0.1)
    base[0] = 9.0
    assert s.pos_fcs[0] == 5.0
    big = m.BallSighting(np.array([1e308, 1e308]), 1.0, 0.1)  # the sum overflows, not the values
    assert big.pos_fcs[0] == 1e308


def test_value_checks():
    with pytest.raises(m.MessageError, match="team"):
        m.Observation(robot=1, team=2, t=0.0, pose_fcs=np.zeros(3))
    with pytest.raises(m.MessageError, match="confidence"):
        m.BallSighting(np.zeros(2), 1.0, 0.1, confidence=1.5)
    with pytest.raises(m.MessageError, match="RefBox"):
        m.GameState(t=0.0, command="DANCE")
    with pytest.raises(m.MessageError, match="play state"):
        m.WorldModel(team=0, t=0.0, play_state="panic")
    assert m.GameState(t=0.0, command="START").running


def test_nested_world_model():
    mate = m.RobotState(2, np.zeros(3), np.zeros(3), 0.9)
    w = m.WorldModel(team=0, t=1.0, teammates=(mate,), play_state="attack")
    assert w.teammate(2) is mate and w.teammate(5) is None


def test_decoded_messages_share_the_packet_bytes_and_are_checked_as_built_ones():
    """Decoding builds messages without copying their arrays (read-only views of the packet)
    but with the constructor's checks: a field the constructor refuses is refused on decode."""
    from omnisoccer.net.codec import CodecError, codec_for

    codec = codec_for(m.MESSAGE_TYPES, version=m.MESSAGE_VERSION)
    obs = m.Observation(
        robot=3, team=1, t=2.5, pose_fcs=np.array([1.0, -2.0, 0.5]),
        balls=(m.BallSighting(np.array([0.5, 0.25]), 1.2, 0.05, 0.9),),
        obstacles=(m.ObstacleSighting(np.array([-1.0, 1.0]), 2.0, 0.1, team=0),),
    )  # fmt: skip
    got = codec.decode(codec.encode(obs))
    assert got.robot == 3 and got.team == 1 and got.t == 2.5
    assert np.array_equal(got.pose_fcs, obs.pose_fcs) and not got.pose_fcs.flags.writeable
    assert isinstance(got.pose_fcs.base, bytes)  # a view of the packet, not a copy
    assert np.array_equal(got.balls[0].pos_fcs, [0.5, 0.25]) and got.balls[0].confidence == 0.9
    assert got.obstacles[0].team == 0 and got.pose_cov.shape == (3, 3)

    def with_field(index: int, value: object) -> bytes:  # the body with one field replaced
        import msgpack

        type_id, version, fields = msgpack.unpackb(codec.encode(obs))
        fields[index] = value
        return msgpack.packb([type_id, version, fields])

    for index, value in ((1, 2), (5, 1.5)):  # team 2; pose confidence 1.5
        with pytest.raises(CodecError, match="rejected by Observation"):
            codec.decode(with_field(index, value))
    with pytest.raises(CodecError, match="not finite"):
        codec.decode(with_field(3, [[3], np.array([0.0, np.nan, 0.0]).tobytes()]))
