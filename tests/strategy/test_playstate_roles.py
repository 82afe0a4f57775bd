"""AI Core and Role Engine."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.net.messages import PLAY_STATES
from omnisoccer.strategy import AiCore, RoleEngine, TeamBrain, field_roles
from omnisoccer.strategy.roles import RoleError
from tests.strategy.worlds import FIELD, OMNI3, game, world

DT = 1 / 30


@pytest.mark.parametrize(
    ("region", "owner", "state"),
    [
        ("own", "theirs", "defend"),
        ("mid", "loose", "contain"),
        ("opp", "ours", "attack"),
        ("mid", "ours", "build"),
    ],
    ids=["deep-theirs", "mid-loose", "high-ours", "mid-ours"],
)
def test_fuzzy_states(region, owner, state):
    x = {"own": -0.9, "mid": 0.0, "opp": 0.9}[region]
    o = {"theirs": -1.0, "loose": 0.0, "ours": 1.0}[owner]
    ai = AiCore()
    assert ai.tick(0.0, x, o).state == state


def test_only_neighbouring_transitions_and_dwell():
    rng = np.random.default_rng(3)
    ai = AiCore()
    idx, changes = [], []
    for k in range(3000):  # inputs jumping at random every 0.5 s
        if k % 15 == 0:
            x, o = rng.uniform(-1, 1), rng.choice([-1.0, 0.0, 1.0])
        r = ai.tick(k * DT, x, o)
        if idx and r.index != idx[-1]:
            changes.append(k * DT)
        idx.append(r.index)
    steps = np.abs(np.diff(idx))
    assert steps.max() == 1  # defence never jumps straight to attack
    assert np.min(np.diff(changes)) >= ai.params.dwell_s - 1e-9
    assert len(set(idx)) == 4


def test_defend_to_attack_goes_through_every_state():
    ai = AiCore()
    ai.tick(0.0, -0.9, -1.0)
    seen = [ai.tick(k * DT, 0.9, 1.0).state for k in range(1, 300)]
    order = [s for i, s in enumerate(seen) if i == 0 or s != seen[i - 1]]
    assert order == list(PLAY_STATES)


def test_role_table_and_errors():
    assert field_roles("attack", 3) == ("attacker", "supporter", "supporter")
    assert field_roles("defend", 4).count("defender") == 2
    with pytest.raises(RoleError, match="panic"):
        field_roles("panic", 3)


def _open_play_minute(seed: int, seconds: float = 60.0, role_params=None):
    """A minute of a moving ball; robots drift towards their targets at 1 m/s."""
    rng = np.random.default_rng(seed)
    brain = TeamBrain(
        FIELD, {r: OMNI3 for r in range(4)}, team=0, attack_direction=1, role_params=role_params
    )
    mates = np.array([[-5.5, 0, 0], [-1, 1, 0], [-2, -1, 0], [1, -2, 0]], float)
    opps = np.array([[2.0, 0.5], [3.0, -1.5], [-1.0, 2.0], [5.5, 0.0]])
    ball, bv = np.zeros(2), np.array([1.5, 0.8])
    hist = {r: [] for r in range(4)}
    attackers = []
    for k in range(int(seconds / DT)):
        t = k * DT
        if rng.random() < 0.02:
            bv = rng.normal(0, 3.0, 2)
        ball = ball + bv * DT
        for ax, h in ((0, 5.5), (1, 3.5)):
            if abs(ball[ax]) > h:
                bv[ax] = -bv[ax]
                ball[ax] = np.clip(ball[ax], -h, h)
        opps = opps + rng.normal(0, 0.02, opps.shape)
        opps += 0.02 * (ball - opps) * (np.arange(4) == 0)[:, None]
        w = world(0, t, ball, mates, np.clip(opps, [-5.8, -3.8], [5.8, 3.8]), ball_vel=bv)
        asg = brain.decide(w, game(t))
        for a in asg:
            hist[a.robot].append(a.role)
            step = a.target_fcs[:2] - mates[a.robot, :2]
            n = np.hypot(*step)
            mates[a.robot, :2] += step * min(1.0, 1.0 * DT / max(n, 1e-9))
            mates[a.robot, 2] = a.target_fcs[2]
        attackers.append(sum(a.role == "attacker" for a in asg))
    return brain, hist, np.array(attackers)


@pytest.mark.parametrize("seed", [1, 2, 3, 4], ids=["seed1", "seed2", "seed3", "seed4"])
def test_role_changes_hysteresis(seed):
    brain, hist, attackers = _open_play_minute(seed)
    for r in range(1, 4):
        times = brain.roles.change_times(r)
        # gh-5: at most 3 role changes per robot per minute, never two within 1 s
        assert len(times) <= 3, (r, times)
        assert np.all(np.diff(times) >= 1.0)
    assert all(role == "goalkeeper" for role in hist[0])
    assert np.mean(attackers == 1) >= 0.95  # one attacker almost always
    assert sum(len(brain.roles.change_times(r)) for r in range(1, 4)) >= 1  # roles do move


def test_attacker_moves_after_long_pass_with_delay():
    """The ball jumps next to another robot: after the hysteresis delay (not before) that
    robot becomes the attacker, swapping with the old one in the same cycle."""
    brain = TeamBrain(FIELD, {r: OMNI3 for r in range(4)}, team=0, attack_direction=1)
    mates = [[-5.5, 0, 0], [-1.0, 0.0, 0], [2.5, 2.5, 0], [-3.0, -1.0, 0]]
    opps = [[4.0, -3.0], [4.0, 3.0], [-4.0, 3.0], [5.5, 0.0]]
    roles = {}
    for k in range(200):
        t = k * DT
        ball = (-0.6, 0.0) if t < 3.0 else (2.8, 2.2)
        roles = {a.robot: a.role for a in brain.decide(world(0, t, ball, mates, opps), game(t))}
        if k == 95:  # 1/6 s after the pass: hysteresis still holds the old roles
            assert roles[1] == "attacker"
    assert roles[2] == "attacker" and roles[1] != "attacker"
    t_new = brain.roles.change_times(2)
    assert len(t_new) == 1 and 3.5 <= t_new[0] <= 6.0
    assert brain.roles.change_times(1) == t_new


def test_new_robot_takes_role_at_once():
    eng = RoleEngine()
    roles = eng.tick(
        0.0,
        np.array([1, 2]),
        np.array([[0.0, 0.0], [-3.0, 0.0]]),
        "defend",
        np.array([0.2, 0.0]),
        6.0,
        4.0,
        1.5,
    )
    assert roles == {1: "attacker", 2: "defender"}


def test_ai_cores_share_their_output_sets_read_only():
    """The play states' fuzzy sets are made once per resolution (every station builds an AI
    Core per match) and cannot be changed through one AI Core."""
    a, b = AiCore(), AiCore()
    assert a._out is b._out and a._out.shape == (4, a.params.resolution)
    with pytest.raises(ValueError):
        a._out[0, 0] = 1.0
    assert a.infer(-1.0, -1.0) == b.infer(-1.0, -1.0) < 0.25
