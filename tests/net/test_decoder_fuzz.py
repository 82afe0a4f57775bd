"""Structural fuzzing of the decoder: mutate valid message trees, never anything but CodecError."""

from __future__ import annotations

import msgpack
import numpy as np

from omnisoccer.net import messages as m
from omnisoccer.net.channel import team_codec
from omnisoccer.net.codec import CodecError
from tests.net.trees import nodes, replaced

HOSTILE = [
    None,
    True,
    False,
    0,
    -1,
    1,
    255,
    256,
    2**31,
    2**63 - 1,
    2**63,
    2**64 - 1,
    -(2**63),
    0.0,
    -0.0,
    1.5,
    float("nan"),
    float("inf"),
    -float("inf"),
    1e308,
    "",
    "x" * 5000,
    "attack",
    b"",
    b"\x00" * 24,
    b"\xff" * 7,
    [],
    [[]],
    [0],
    [2**64 - 1, 0],
    [2**63, 0],
    [-1],
    [3],
    [[3], b"\x00" * 24],
    [[3], b"\x00" * 23],
    [[2**40, 0], b""],
    [[0] * 9, b""],
    [[2**20 + 1, 0], b""],
    {},
    {"a": 1},
    {1: 2},
    [None] * 12,
    [[None] * 3] * 3,
]


def messages(rng: np.random.Generator) -> list[object]:
    obs = m.Observation(
        robot=1,
        team=0,
        t=1.0,
        pose_fcs=rng.normal(size=3),
        balls=m.ball_rows(rng.normal(size=2), 1.0, 0.1),
        obstacles=m.obstacle_rows(rng.normal(size=2), 2.0, 0.1),
        kicker_ready=(True,),
    )
    wm = m.WorldModel(
        team=0,
        t=1.0,
        teammates=m.Teammates(
            robot=[1],
            pose_fcs=np.zeros((1, 3)),
            vel_fcs=np.zeros((1, 3)),
            confidence=[0.5],
            ball_engaged=[-1],
            role=["attacker"],
        ),
        opponents=m.Opponents(
            track=[1],
            pos_fcs=np.zeros((1, 2)),
            vel_fcs=np.zeros((1, 2)),
            sigma=[0.1],
            confidence=[0.5],
        ),
        play_state="build",
    )
    asg = m.Assignments(
        t=0.0,
        robot=[1],
        role=["attacker"],
        behaviour=["b"],
        target_fcs=np.zeros((1, 3)),
        aim_fcs=np.zeros((1, 2)),
        kick_kicker=[-1],
        kick_speed=[0.0],
        mark=[-1],
    )
    return [obs, wm, asg, m.Heartbeat(1, 0, 0.0, 1), m.GameState(t=0.0, command="START")]


def test_mutated_trees_only_ever_raise_codec_error() -> None:
    rng = np.random.default_rng(77)
    codec = team_codec()
    outcomes = {"accepted": 0, "rejected": 0}
    reasons: dict[str, int] = {}
    for msg in messages(rng):
        tree = msgpack.unpackb(codec.encode(msg))
        paths = nodes(tree)
        for _ in range(4000):
            mutant = tree
            for _ in range(int(rng.integers(1, 4))):  # one to three mutations
                p = paths[int(rng.integers(len(paths)))]
                try:
                    mutant = replaced(mutant, p, HOSTILE[int(rng.integers(len(HOSTILE)))])
                except (TypeError, IndexError):  # the path vanished under an earlier mutation
                    continue
            body = msgpack.packb(mutant, use_bin_type=True)
            try:
                codec.decode(body)
                outcomes["accepted"] += 1
            except CodecError as e:  # anything else fails the test
                outcomes["rejected"] += 1
                reasons[e.reason] = reasons.get(e.reason, 0) + 1
    assert outcomes["accepted"] + outcomes["rejected"] == 20_000
    assert outcomes["rejected"] > 15_000  # most mutations break the schema
    assert {"schema", "malformed"} <= set(reasons)
