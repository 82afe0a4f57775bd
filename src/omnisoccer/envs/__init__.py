"""Reinforcement-learning environments on the team stack (Gymnasium and PettingZoo).

Importing this package registers the Gymnasium environments ``omnisoccer/Shoot-v0``,
``omnisoccer/Keep-v0``, ``omnisoccer/Pass-v0`` and ``omnisoccer/Match-v0``
(``gymnasium.make("omnisoccer/Shoot-v0", obs="truth")``); ``omnisoccer_v0`` is the PettingZoo
parallel environment (``omnisoccer_v0.parallel_env()``) with every robot of a team as an agent.

What it offers: the environments (``ShootEnv``, ``KeepEnv``, ``PassEnv``, ``MatchEnv``, their
base ``SoccerEnv``, ``SoccerParallelEnv``); the learner's action and observation
(``ActionCodec``, ``ActionError``, ``Command``, ``motion_from``, ``Observer``,
``feature_names``, ``observation_size``); the stack underneath (``EnvMatch``, ``EnvOptions``,
``Episode``, ``PilotedAgent``, ``StepEvents``); a trained policy in a match
(``PolicyRunner``, ``attach_policy``), as a skill inside its gate, a part of its training
region (``SkillGate``, ``Handover``), and as a NumPy policy file (``MlpPolicy``); pictures
(``TopView``, ``RobotCamera``).
"""

from __future__ import annotations

import importlib
from typing import Any

from gymnasium.envs.registration import register, registry

_IDS = {
    "omnisoccer/Shoot-v0": "omnisoccer.envs.skills:ShootEnv",
    "omnisoccer/Keep-v0": "omnisoccer.envs.skills:KeepEnv",
    "omnisoccer/Pass-v0": "omnisoccer.envs.skills:PassEnv",
    "omnisoccer/Match-v0": "omnisoccer.envs.skills:MatchEnv",
}
for _id, _entry in _IDS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry)

# Name -> module. Loaded on first use, so that a robot process that runs a trained policy
# (``envs.policy``, ``envs.observation``, ``envs.pilot``: belief only) never loads the
# simulator that the environments themselves need.
_WHERE = {
    "DEFAULT_REALISM": "core",
    "EnvOptions": "core",
    "Episode": "core",
    "Observer": "observation",
    "feature_names": "observation",
    "observation_size": "observation",
    "SoccerParallelEnv": "parallel",
    "ActionCodec": "pilot",
    "ActionError": "pilot",
    "Command": "pilot",
    "PilotedAgent": "pilot",
    "motion_from": "pilot",
    "MlpPolicy": "mlp",
    "PolicyRunner": "policy",
    "Handover": "skill",
    "SkillGate": "skill",
    "attach_policy": "policy",
    "RobotCamera": "render",
    "TopView": "render",
    "KeepEnv": "skills",
    "MatchEnv": "skills",
    "PassEnv": "skills",
    "ShootEnv": "skills",
    "SoccerEnv": "skills",
    "EnvMatch": "stack",
    "StepEvents": "stack",
}


def __getattr__(name: str) -> Any:
    if name == "omnisoccer_v0":
        return importlib.import_module("omnisoccer.envs.omnisoccer_v0")
    if name not in _WHERE:
        raise AttributeError(f"module 'omnisoccer.envs' has no attribute {name!r}")
    return getattr(importlib.import_module(f"omnisoccer.envs.{_WHERE[name]}"), name)


__all__ = sorted([*_WHERE, "omnisoccer_v0"])  # every name, loaded on first use
