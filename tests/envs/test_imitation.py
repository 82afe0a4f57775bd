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
