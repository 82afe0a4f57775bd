"""Trained skills shipped with the package, as ``module:callable`` policies for
``omnisoccer match --policy ROBOT=omnisoccer.envs.trained:shoot`` (and ``up``, ``robot``).

- ``shoot`` (``envs/shoot.npz``): the finish of an attack. PPO on ``Shoot-v0`` from the
  ``"spot"`` and ``"mouth"`` starts with ``start_seen`` (each episode starts once the robot's
  belief has the ball, as a hand-over does), on belief through the full stack, in the
  realistic world; its gate (``envs.skill``, the default) keeps it to a part of those starts,
  and the robot's behaviours play the rest of the game. Handed over from the scripted
  striker it scores as the striker does (72 of 100 ``"spot"`` starts against 75, 77 of 100
  ``"mouth"`` starts against 79: ``docs/envs.md``). It is the example's policy and the test
  of the policy-file path, not a stronger striker.

Each is an :class:`~omnisoccer.envs.mlp.MlpPolicy`, loaded on first use.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from omnisoccer.envs.mlp import MlpPolicy

_FILES = {"shoot": "shoot.npz"}


@cache
def _load(name: str) -> MlpPolicy:
    with resources.as_file(resources.files("omnisoccer.envs") / _FILES[name]) as path:
        return MlpPolicy.load(path)


def __getattr__(name: str) -> MlpPolicy:
    if name not in _FILES:
        raise AttributeError(f"module 'omnisoccer.envs.trained' has no attribute {name!r}")
    return _load(name)
