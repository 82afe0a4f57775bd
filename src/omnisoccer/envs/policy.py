"""A trained policy as a robot's behaviour in an ordinary match: the skill learned in an
environment plays with the rest of the team stack in ``omnisoccer match``.

:class:`PolicyRunner` takes the place of a robot's Behaviour Engine (``RobotAgent.runner``):
at each planning cycle it builds the environment's observation from the robot's own belief
(``envs.observation``, ``obs="belief"``), calls the policy (any callable observation ->
action, e.g. ``lambda obs: model.predict(obs, deterministic=True)[0]`` for Stable-Baselines3)
and turns the action into the controller's target exactly as the environments do
(``envs.pilot``, twist actions). A policy that raises or returns an action outside the space
is counted (``errors``, ``last_error``) and the robot holds still for that cycle: a robot does
not crash on a bad policy. A policy trained with a ``kick_margin`` (``envs.core``) is decoded
with the same margin: the runner's argument, or else the callable's own ``kick_margin``
attribute (how a ``ROBOT=module:callable`` policy of ``omnisoccer match --policy`` brings it).

A policy with a :class:`~omnisoccer.envs.skill.SkillGate` (the runner's ``gate``, or else the
callable's own ``gate`` attribute, as an exported ``.npz`` policy brings it: ``envs.mlp``) is
a skill: it plays only inside its gate (a part of its training region), and the robot's own
Behaviour Engine plays everywhere else (``envs.skill.Handover``). ``omnisoccer match
--policy 3=file.npz`` loads such a file.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from omnisoccer.agent.agent import RobotAgent
from omnisoccer.envs.observation import Observer
from omnisoccer.envs.pilot import ActionCodec, Command, motion_from
from omnisoccer.envs.skill import Handover, SkillGate
from omnisoccer.strategy.brain import MotionCommand

Policy = Callable[[np.ndarray], object]


class PolicyRunner:
    """Robot ``agent``'s behaviours replaced by ``policy`` (see the module docs).

    Args:
        agent: the robot's agent (its belief is the policy's observation).
        policy: observation (float32 vector) -> action (the environments' twist action).
        attack_direction: +1 if the robot's team attacks +x.
        station_hz: the planning rate (Hz): a twist's target leads by half its period.
        episode_s: the ``time_left`` entry counts down over this (s; the match's length).
        kick_margin: the environments' ``kick_margin`` the policy was trained with (None: the
            policy's ``kick_margin`` attribute, 0 without one).
        gate: where the policy plays (None: the policy's ``gate`` attribute; without one,
            everywhere); the robot's behaviours (``agent.runner`` when the runner is made)
            play outside it.
    """

    def __init__(
        self,
        agent: RobotAgent,
        policy: Policy,
        attack_direction: int,
        station_hz: float = 30.0,
        episode_s: float = 600.0,
        kick_margin: float | None = None,
        gate: SkillGate | None = None,
    ) -> None:
        self.agent, self.policy = agent, policy
        self.observer = Observer(agent, agent.field.half_length, attack_direction, "belief")
        if kick_margin is None:
            kick_margin = float(getattr(policy, "kick_margin", 0.0))
        self.codec = ActionCodec(
            agent.config, "twist", space_name="policy action", kick_margin=kick_margin
        )
        self.lead_s, self.episode_s = 0.5 / station_hz, episode_s
        self.errors = 0
        self.last_error = ""
        if gate is None:
            gate = getattr(policy, "gate", None)
        if gate is not None and not isinstance(gate, SkillGate):
            raise TypeError(f"policy gate: a SkillGate or None, not {type(gate).__name__}")
        self.behaviours = agent.runner
        self.handover = None if gate is None else Handover(gate, agent.config.kickers.angles_deg)

    def stats(self) -> dict[str, int | str]:
        """``policy_errors``, ``policy_last_error`` and, with a gate, ``policy_handovers`` (times
        the skill took over) and ``policy_skill_cycles`` (planning cycles it played)."""
        out: dict[str, int | str] = {
            "policy_errors": self.errors,
            "policy_last_error": self.last_error,
        }
        if self.handover is not None:
            out["policy_handovers"] = self.handover.handovers
            out["policy_skill_cycles"] = self.handover.cycles
        return out

    def step(self, assignment, pose, world, game, engaged) -> MotionCommand:
        """The planning cycle (``BehaviourRunner.step``'s signature): the policy's command, or
        with a gate outside its region the robot's behaviours'."""
        t = world.t
        obs = self.observer.observe(t, 1.0 - t / self.episode_s)
        if self.handover is not None:
            if not self.handover.update(obs, t):
                return self.behaviours.step(assignment, pose, world, game, engaged)
            obs = self.handover.skill_obs(obs, t)
        try:
            command = self.codec.decode(self.policy(obs))
        except Exception as err:  # a bad policy must not stop the robot: count, hold still
            self.errors += 1
            self.last_error = f"{type(err).__name__}: {err}"
            command = Command(np.zeros(3), None, -1, 0.0)
        return motion_from(command, pose, self.lead_s)


def attach_policy(
    match,
    robot: int,
    policy: Policy,
    kick_margin: float | None = None,
    gate: SkillGate | None = None,
) -> PolicyRunner:
    """Let ``policy`` play robot ``robot`` (match-wide id) of an in-process ``match``
    (``match.Match``) from now on (``kick_margin``, ``gate``: :class:`PolicyRunner`'s);
    returns its runner."""
    agent = match.agents[robot]
    runner = PolicyRunner(
        agent,
        policy,
        match.attack[agent.team],
        match.config.station_hz,
        2 * match.referee.rules.half_seconds,
        kick_margin,
        gate,
    )
    agent.runner = runner
    return runner


class PolicySpecError(ValueError):
    """A ``ROBOT=module:callable`` or ``ROBOT=file.npz`` policy spec that does not parse or
    load."""


def _is_file_target(target: str) -> bool:
    return target.endswith(".npz")


def parse_policy_spec(spec: str, n_robots: int) -> tuple[int, str]:
    """``"3=package.module:name"`` -> (robot 3, ``"package.module:name"``), without importing;
    ``"3=policy.npz"`` -> (robot 3, ``"policy.npz"``), without reading.

    Raises:
        PolicySpecError: not of either form, or a robot outside ``0 .. n_robots - 1``.
    """
    robot_text, sep, target = spec.partition("=")
    module_name, colon, attr = target.partition(":")
    if not sep or not (_is_file_target(target) or (colon and module_name and attr)):
        raise PolicySpecError(f"policy {spec!r}: expected ROBOT=module:callable or ROBOT=file.npz")
    try:
        robot = int(robot_text)
    except ValueError:
        raise PolicySpecError(f"policy {spec!r}: robot {robot_text!r} is not a number") from None
    if not 0 <= robot < n_robots:
        raise PolicySpecError(f"policy {spec!r}: robot {robot} not in 0..{n_robots - 1}")
    return robot, target


def load_policy(target: str) -> Policy:
    """``"package.module:name"`` -> the callable ``name`` of that module; ``"file.npz"`` -> the
    exported policy in that file (``envs.mlp.MlpPolicy``, with its gate if it has one).

    Raises:
        PolicySpecError: not of either form, a module or name that does not import, a name
            that is not callable, or a file that does not load.
    """
    import importlib

    if _is_file_target(target):
        from omnisoccer.envs.mlp import MlpPolicy, PolicyFileError

        try:
            return MlpPolicy.load(target)
        except PolicyFileError as err:
            raise PolicySpecError(str(err)) from None
    module_name, colon, attr = target.partition(":")
    if not colon or not module_name or not attr:
        raise PolicySpecError(f"policy {target!r}: expected module:callable")
    try:
        fn = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as err:
        raise PolicySpecError(f"policy {target!r}: {err}") from None
    if not callable(fn):
        raise PolicySpecError(f"policy {target!r}: {attr} is not callable")
    return fn


def load_policy_spec(spec: str, n_robots: int) -> tuple[int, Policy]:
    """``"3=package.module:name"`` -> (robot 3, the callable ``name`` of that module).

    Raises:
        PolicySpecError: see :func:`parse_policy_spec` and :func:`load_policy`.
    """
    robot, target = parse_policy_spec(spec, n_robots)
    return robot, load_policy(target)
