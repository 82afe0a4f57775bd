"""One situation per team and cycle: ``Situation.build`` hands out the situation built from
the same model and game state again, shares the attack-frame tables with one that differs in
its ball alone, and every value is the one the plain construction gives (the dataclass's
constructor on arrays turned by the generic :func:`to_attack`). The attack-frame fast paths
and the AI Core's kept centroids are checked against their plain formulas too."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omnisoccer.net.messages import GameState
from omnisoccer.strategy.playstate import AiCore
from omnisoccer.strategy.situation import Situation, _poses_to_attack, to_attack
from tests.strategy.worlds import FIELD, game, world


def _plain(a: np.ndarray, d: int) -> np.ndarray:
    """The generic attack-frame map: negate x, y; heading + pi, wrapped by NumPy."""
    a = np.array(a, dtype=float)
    if d < 0:
        a[..., :2] = -a[..., :2]
        if a.shape[-1] == 3:
            a[..., 2] = np.pi - np.mod(np.pi - (a[..., 2] + np.pi), 2.0 * np.pi)
    return a


def _reference(field, w, g, team: int, d: int) -> Situation:
    """The situation by its dataclass constructor, every array turned by :func:`_plain`."""
    mates, opps = w.teammates, w.opponents
    mp, mv, op, ov = mates.pose_fcs, mates.vel_fcs, opps.pos_fcs, opps.vel_fcs
    ball, ball_vel, spot = w.ball_pos_fcs, w.ball_vel_fcs, g.ball_pos_fcs
    if d < 0:
        mp, op, ball, spot = (_plain(a, d) for a in (mp, op, ball, spot))
        mv, ov, ball_vel = mv * np.array([d, d, 1.0]), ov * d, ball_vel * d
    c = field.config
    return Situation(
        t=w.t,
        hx=field.half_length,
        hy=field.half_width,
        goal_half=c.goal.inner_width / 2,
        penalty_depth=c.penalty_area.depth,
        penalty_half=c.penalty_area.width / 2,
        ball_radius=field.ball_radius,
        ball=ball,
        ball_vel=ball_vel,
        ball_conf=w.ball_confidence,
        owner=0 if w.ball_owner < 0 else (1 if w.ball_owner == team else -1),
        mate_ids=np.array(mates.robot, int),
        mate_pose=mp,
        mate_vel=mv,
        mate_engaged=np.array(mates.ball_engaged, int),
        opp_ids=np.array(opps.track, int),
        opp_pos=op,
        opp_vel=ov,
        command=g.command,
        ours=g.target_team in (team, -1) and g.command != "STOP",
        command_age=max(0.0, w.t - g.command_t),
        spot=spot,
        mate_rows={r: i for i, r in enumerate(mates.robot)},
    )


def _bits(v: object) -> object:
    if isinstance(v, np.ndarray):
        return (v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, float):
        return np.float64(v).tobytes()
    if isinstance(v, tuple):
        return tuple(_bits(x) for x in v)
    return v


#: The situation's facts derived on first use (not dataclass fields).
_DERIVED = ["mate_ball_distance", "opp_ball_distance", "nearest_mate", "nearest_opponent"]


def _assert_same(got: Situation, want: Situation) -> None:
    names = [f.name for f in dataclasses.fields(Situation) if not f.name.startswith("_")]
    for name in names + _DERIVED:
        assert _bits(getattr(got, name)) == _bits(getattr(want, name)), name
    for f in ("ball", "ball_vel", "mate_pose", "mate_vel", "opp_pos", "opp_vel", "spot"):
        assert not getattr(got, f).flags.writeable, f


def _random_world(rng: np.random.Generator, team: int, t: float):
    n, m = int(rng.integers(0, 6)), int(rng.integers(0, 6))
    mates = np.column_stack(
        [rng.uniform(-6, 6, n), rng.uniform(-4, 4, n), rng.uniform(-4 * np.pi, 4 * np.pi, n)]
    )
    mates[: n // 2, 2] = rng.choice([0.0, np.pi, -np.pi, 2 * np.pi], n // 2)  # wrap edges
    return world(
        team,
        t,
        rng.uniform(-6, 6, 2),
        mates,
        np.column_stack([rng.uniform(-6, 6, m), rng.uniform(-4, 4, m)]),
        ball_vel=rng.normal(size=2),
        owner=int(rng.integers(-1, 2)),
        engaged={0: 1} if n and rng.uniform() < 0.3 else None,
        opp_vel=rng.normal(size=(m, 2)),
    )


@pytest.mark.parametrize("team, d", [(0, 1), (1, -1)], ids=["home", "away"])
def test_build_gives_the_plain_construction(team, d):
    """Fresh, reused and ball-only-different situations all equal the plain construction."""
    rng = np.random.default_rng(23 + team)
    for k in range(200):
        w = _random_world(rng, team, 0.1 * k)
        g = GameState(
            t=w.t,
            command=str(rng.choice(["START", "KICKOFF", "STOP", "THROWIN"])),
            target_team=int(rng.integers(-1, 2)),
            ball_pos_fcs=rng.uniform(-4, 4, 2),
            command_t=w.t - float(rng.uniform(-1, 5)),
        )
        sit = Situation.build(FIELD, w, g, team, d)
        _assert_same(sit, _reference(FIELD, w, g, team, d))
        copy = w.replace(play_state="attack")  # what the station sends its robots
        assert Situation.build(FIELD, copy, g, team, d) is sit
        own = dataclasses.replace(w, ball_pos_fcs=rng.uniform(-6, 6, 2), ball_confidence=1.0)
        other = Situation.build(FIELD, own, g, team, d)  # a robot's own ball
        assert other is not sit and other.mate_pose is sit.mate_pose
        _assert_same(other, _reference(FIELD, own, g, team, d))
        later = dataclasses.replace(w, t=w.t + 0.01)
        assert Situation.build(FIELD, later, g, team, d).t == later.t


def test_a_new_game_state_or_table_builds_afresh():
    """Equal values in new objects give an equal situation, never one built from others."""
    w = world(0, 1.0, (1.0, 0.5), [[-2.0, 0.0, 0.0], [0.5, 0.5, 1.0]], [[2.0, 1.0]])
    g = game(1.0, "START")
    sit = Situation.build(FIELD, w, g, 0, 1)
    assert Situation.build(FIELD, w, game(1.0, "STOP"), 0, 1).command == "STOP"
    assert Situation.build(FIELD, w, g, 1, -1).mate_pose[0, 0] == 2.0  # the other team's view
    assert Situation.build(FIELD, w, g, 0, 1) is sit  # the same objects again
    fresh = world(0, 1.0, (1.0, 0.5), [[-2.0, 0.0, 0.0], [0.5, 0.5, 1.0]], [[2.0, 1.0]])
    again = Situation.build(FIELD, fresh, g, 0, 1)
    assert again is not sit and again.mate_pose is not sit.mate_pose
    _assert_same(again, sit)


def test_fast_attack_frame_paths_give_the_generic_map():
    """One pose, one point and rows of poses, away team: the generic array map's bits."""
    rng = np.random.default_rng(5)
    th = np.concatenate([rng.uniform(-20, 20, 500), [0.0, -0.0, np.pi, -np.pi, 3 * np.pi]])
    poses = np.column_stack([rng.normal(size=th.size), rng.normal(size=th.size), th])
    assert _poses_to_attack(poses).tobytes() == _plain(poses, -1).tobytes()
    for p in poses:
        assert to_attack(p, -1).tobytes() == _plain(p, -1).tobytes()
        assert to_attack(p[:2], -1).tobytes() == _plain(p[:2], -1).tobytes()
        assert to_attack(p, 1).tobytes() == p.tobytes()
    assert to_attack([1, 2], -1).tolist() == [-1.0, -2.0]  # not an array: the generic map


def test_kept_centroids_give_the_inferred_value():
    """The AI Core's centroid kept per rule strengths is the one a fresh core infers."""
    core = AiCore()
    rng = np.random.default_rng(9)
    pairs = np.concatenate(
        [rng.uniform(-1, 1, (300, 2)), rng.choice([-1.0, 0.0, 1.0, 0.6, -0.5], (300, 2))]
    )
    for region, own in pairs.tolist():
        got = core.infer(region, own)
        want = AiCore().infer(region, own)
        assert math.isclose(got, want, rel_tol=0, abs_tol=0)
    assert len(core._centroids) < len(pairs)  # saturated inputs repeat their strengths
