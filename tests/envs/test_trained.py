"""The trained skills shipped with the package (``envs.trained``)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from omnisoccer.envs.mlp import MlpPolicy
from omnisoccer.envs.observation import feature_names
from omnisoccer.envs.skill import SkillGate


def test_the_shipped_shooting_skill_acts_as_the_library_did_and_carries_its_gate():
    from omnisoccer.envs.policy import load_policy_spec

    robot, skill = load_policy_spec("2=omnisoccer.envs.trained:shoot", 8)
    assert robot == 2 and isinstance(skill, MlpPolicy)
    assert skill.gate == SkillGate() and skill.kick_margin == 1.0
    assert skill.obs_size == len(feature_names(3)) and skill.action_size == 7
    assert len(skill.check_obs) == 64
    worst = max(
        float(np.max(np.abs(skill(o) - a)))
        for o, a in zip(skill.check_obs, skill.check_actions, strict=True)
    )
    assert worst < 1e-5
