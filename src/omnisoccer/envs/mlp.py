"""A trained policy in plain NumPy: the multilayer perceptron of a PPO policy and its
observation normalization, so that a robot runs a learned skill without a deep-learning
library.

For an observation ``o`` (the environments' vector, ``envs.observation``) the action is

    z = clip((o - mu) / sqrt(var + eps), -c, c)          (the running normalization)
    h_0 = z,   h_i = tanh(W_i h_(i-1) + b_i)   for the hidden layers i = 1 .. L-1
    a = clip(W_L h_(L-1) + b_L, -1, 1)                   (the Gaussian's mean: deterministic)

which is what Stable-Baselines3's ``PPO.predict(VecNormalize.normalize_obs(o),
deterministic=True)`` computes for an ``MlpPolicy`` with tanh activations (its default) on
the environments' [-1, 1] action box. ``examples/train_shoot.py --export`` writes a checkpoint
in this form (an ``.npz``), with observations and the library's own actions for them
(``check_obs``, ``check_actions``), so the equality can be tested without the library.

The file may also carry a :class:`~omnisoccer.envs.skill.SkillGate` (``gate_*`` entries):
where the skill was trained. A robot given such a policy plays it inside that region only,
and its own behaviours elsewhere (``envs.policy``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from omnisoccer.envs.skill import SkillGate


class PolicyFileError(ValueError):
    """A policy file that does not load (missing entries, shapes that do not chain)."""


@dataclass(frozen=True, eq=False)  # arrays: compare policies by their actions, not by ==
class MlpPolicy:
    """The deterministic policy of the module's formula.

    Attributes:
        weights: ``W_i`` (out, in) per layer, the last the action layer.
        biases: ``b_i`` (out,) per layer.
        obs_mean, obs_var: the normalization's ``mu`` and ``var`` (observation size,).
        obs_clip: ``c``; epsilon: ``eps``.
        kick_margin: the environments' ``kick_margin`` it was trained with (``envs.pilot``).
        gate: where it plays (None: everywhere).
        check_obs, check_actions: recorded observations and the training library's actions.
    """

    weights: tuple[NDArray[np.float64], ...]
    biases: tuple[NDArray[np.float64], ...]
    obs_mean: NDArray[np.float64]
    obs_var: NDArray[np.float64]
    obs_clip: float = 10.0
    epsilon: float = 1e-8
    kick_margin: float = 0.0
    gate: SkillGate | None = None
    check_obs: NDArray[np.float32] = field(default_factory=lambda: np.zeros((0, 0), np.float32))
    check_actions: NDArray[np.float32] = field(default_factory=lambda: np.zeros((0, 0), np.float32))

    def __post_init__(self) -> None:
        if not self.weights or len(self.weights) != len(self.biases):
            raise PolicyFileError("policy: one bias per weight matrix, at least one layer")
        width = len(self.obs_mean)
        if self.obs_var.shape != (width,):
            raise PolicyFileError(
                f"policy: obs_var of shape {self.obs_var.shape}, obs_mean has ({width},)"
            )
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
                raise PolicyFileError(
                    f"policy: layer {i} has weights {w.shape} and bias {b.shape}; "
                    f"it takes {width} inputs, so expected (out, {width}) and (out,)"
                )
            width = w.shape[0]
        if not np.all(self.obs_var >= 0.0):  # fails here, not at the first step
            raise PolicyFileError("policy: obs_var has negative or NaN entries")
        # 1 / sqrt(var + eps), once: the policy runs every planning cycle of every robot
        object.__setattr__(self, "_inv_std", 1.0 / np.sqrt(self.obs_var + self.epsilon))

    @property
    def obs_size(self) -> int:
        """Length of the observation it takes."""
        return len(self.obs_mean)

    @property
    def action_size(self) -> int:
        """Length of the action it returns."""
        return self.weights[-1].shape[0]

    def __call__(self, obs: object) -> NDArray[np.float32]:
        """The action (action size,) for ``obs`` (observation size,); see the module docs.

        Raises:
            ValueError: ``obs`` of another shape.
        """
        o = np.asarray(obs, dtype=np.float64)
        if o.shape != (self.obs_size,):
            raise ValueError(f"policy: observation of shape {o.shape}, expected ({self.obs_size},)")
        h = np.clip((o - self.obs_mean) * self._inv_std, -self.obs_clip, self.obs_clip)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = w @ h + b
            if i < last:
                h = np.tanh(h)
        return np.clip(h, -1.0, 1.0).astype(np.float32)

    def save(self, path: str | Path) -> None:
        """Write the policy to ``path`` (``.npz``; see :meth:`load`)."""
        entries = {
            "obs_mean": self.obs_mean,
            "obs_var": self.obs_var,
            "obs_clip": np.float64(self.obs_clip),
            "epsilon": np.float64(self.epsilon),
            "kick_margin": np.float64(self.kick_margin),
            "check_obs": self.check_obs,
            "check_actions": self.check_actions,
        }
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            entries[f"w{i}"], entries[f"b{i}"] = w, b
        if self.gate is not None:
            entries.update({f"gate_{k}": np.float64(v) for k, v in self.gate.as_dict().items()})
        np.savez_compressed(path, **entries)

    @classmethod
    def load(cls, path: str | Path) -> MlpPolicy:
        """The policy in ``path`` (an ``.npz`` of :meth:`save`).

        Raises:
            PolicyFileError: the file is missing, not an ``.npz`` or lacks an entry, or its
                layers do not chain.
        """
        try:
            with np.load(path, allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
        except (OSError, ValueError) as err:
            raise PolicyFileError(f"policy file {str(path)!r}: {err}") from None
        try:
            n = sum(1 for k in data if k.startswith("w") and k[1:].isdigit())
            weights = tuple(np.asarray(data[f"w{i}"], float) for i in range(n))
            biases = tuple(np.asarray(data[f"b{i}"], float) for i in range(n))
            gate_entries = {k[5:]: float(v) for k, v in data.items() if k.startswith("gate_")}
            return cls(
                weights,
                biases,
                np.asarray(data["obs_mean"], float),
                np.asarray(data["obs_var"], float),
                float(data["obs_clip"]),
                float(data["epsilon"]),
                float(data["kick_margin"]),
                SkillGate.from_dict(gate_entries) if gate_entries else None,
                data.get("check_obs", np.zeros((0, 0), np.float32)),
                data.get("check_actions", np.zeros((0, 0), np.float32)),
            )
        except KeyError as err:
            raise PolicyFileError(f"policy file {str(path)!r}: no entry {err}") from None
        except (PolicyFileError, TypeError, ValueError) as err:
            raise PolicyFileError(f"policy file {str(path)!r}: {err}") from None
