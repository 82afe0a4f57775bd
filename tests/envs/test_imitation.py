"""The scripted striker's steps as actions: ``scripted_action()`` after ``step_scripted()`` is
an imitation label, and replaying the labels from the same start plays the striker's game."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from omnisoccer.envs import ShootEnv

SEEDS = range(20)


def _scripted(env: ShootEnv, seed: int) -> tuple[list[np.ndarray], bool]:
    """The labels of one scripted episode from ``seed`` and whether the striker scored."""
    env.reset(seed=seed)
    labels = []
    while True:
        *_, term, trunc, info = env.step_scripted()
        labels.append(env.scripted_action())
        if term or trunc:
            return labels, info["is_success"]


def _replayed(env: ShootEnv, seed: int, labels: list[np.ndarray]) -> bool:
    """Whether the labels, played as actions from the same start, score."""
    env.reset(seed=seed)
    for action in labels:
        *_, term, trunc, info = env.step(action)
        if term or trunc:
            return info["is_success"]
    return False


def test_replayed_labels_score_as_the_scripted_striker_from_the_mouth():
    env = ShootEnv(start="mouth", time_limit_s=3.0, obs="truth", stack="truth")
    scripted = replayed = kicks = 0
    for seed in SEEDS:
        labels, scored = _scripted(env, seed)
        for a in labels:
            assert a.shape == env.action_space.shape and env.action_space.contains(a)
        kicks += sum(int(np.argmax(a[3:])) > 0 for a in labels)
        scripted += scored
        replayed += _replayed(env, seed, labels)
    print(f"scripted {scripted}, replayed {replayed} of {len(SEEDS)}, kick labels {kicks}")
    assert scripted >= 10  # the striker lines the ball up and scores from about two in three
    assert replayed >= scripted - 2  # its labels, played open loop, score as often
    assert kicks >= scripted  # every goal came from a labelled kick


def test_the_label_needs_twist_actions():
    env = ShootEnv(action="voltages", obs="truth", realism="ideal", time_limit_s=0.5)
    env.reset(seed=0)
    env.step_scripted()
    with pytest.raises(ValueError, match="mode 'voltages'"):
        env.scripted_action()


@pytest.mark.parametrize("twist", [(0.0, 0.0, 2.0), (-0.5, 0.0, 0.0)], ids=["turn", "back"])
def test_the_striker_takes_over_where_a_policy_left_the_robot(twist):
    # DAgger's labels (examples/train_shoot.py --recover): a policy plays the first cycles,
    # the robot's own stack plays on from there. After a third of a second of turning at
    # 2 rad/s or of backing off at 0.5 m/s the striker scored from 8 and 14 of these 20
    # starts (from 11 with no detour).
    env = ShootEnv(start="mouth", time_limit_s=3.0, obs="truth", stack="truth")
    detour = env.codec.encode(twist)
    goals = 0
    for seed in SEEDS:
        env.reset(seed=seed)
        for _ in range(10):
            *_, term, trunc, _ = env.step(detour)
            assert not (term or trunc)
        while not (term or trunc):
            *_, term, trunc, info = env.step_scripted()
            assert env.action_space.contains(env.scripted_action())
        goals += info["is_success"]
    print(f"striker after the detour {twist}: {goals} goals of {len(SEEDS)}")
    assert goals >= 6
