"""The learner's robot: the team's own :class:`~omnisoccer.agent.RobotAgent` with its
Behaviour Engine replaced by an outside command (a policy's action).

Everything else of the robot runs as in a match: its HAL, localization, own velocity, local
world model, observations to its ground station, the PID with scaling and the kicker rule (a
kick fires only when that kicker holds the ball, is charged and play runs).

Actions are flat vectors in [-1, 1] (:class:`ActionCodec`):

| index | meaning | scale |
|---|---|---|
| 0, 1 | target velocity ``vx, vy`` in the robot frame | times the preset's ``speed_max`` (m/s) |
| 2 | target turn rate ``omega`` | times ``turn_rate_max`` (rad/s) |
| 3 .. 3 + k | kick scores ``none, kicker 0, .., kicker k-1``: the largest wins | none |

With a ``kick_margin`` the largest kicker score fires only when it exceeds the ``none`` score
by more than the margin (0: the largest of all wins, as above).

With ``mode="voltages"`` the first ``n`` entries are the wheel voltages instead (times the
motor's ``voltage_max``, V) and the controller is bypassed; the kick scores follow.

A twist goes through the real :class:`~omnisoccer.robot.control.PoseController`: at each
decision the target is where the twist carries the estimated pose in half a decision period,
with the twist as feed-forward (field frame). With the PID's reference ``ff + kp e`` and the
error falling from ``v T / 2`` to ``-v T / 2`` over the period, the robot's speed settles at the
commanded one; braking, acceleration limits and scaling stay the controller's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from omnisoccer.agent.agent import RobotAgent
from omnisoccer.core.config import RobotConfig
from omnisoccer.robot.kinematics import twist_fcs_to_rcs
from omnisoccer.strategy.brain import MotionCommand

MODES = ("twist", "voltages")
_BOUND = 1.0 + 1e-6  # |entry| of an action may exceed 1 by this rounding (float32 actions)


class ActionError(ValueError):
    """An action the action space does not contain (wrong shape, not finite, out of bounds)."""


@dataclass(frozen=True)
class Command:
    """A decoded action: ``twist_rcs`` (3,) (m/s, m/s, rad/s, robot frame) or ``voltages``
    (n,) (V), and ``kicker`` to fire (-1: none) at ``kick_speed`` (m/s)."""

    twist_rcs: NDArray[np.float64] | None
    voltages: NDArray[np.float64] | None
    kicker: int
    kick_speed: float


class ActionCodec:
    """The flat action vector of one robot (module table) and its decoding.

    Args:
        robot: the robot's preset (limits, wheels, kickers).
        mode: ``"twist"`` (through the PoseController) or ``"voltages"`` (raw wheels).
        kick_speed: ball speed of a kick (m/s); default the kickers' maximum.
        space_name: how errors name the space (e.g. ``"Shoot-v0 action_space"``).
        kick_margin: how much a kicker's score must beat the ``none`` score to fire.
    """

    def __init__(
        self,
        robot: RobotConfig,
        mode: str = "twist",
        kick_speed: float | None = None,
        space_name: str = "action_space",
        kick_margin: float = 0.0,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"action mode {mode!r}: choose from {MODES}")
        self.mode = mode
        self.n_kickers = len(robot.kickers.angles_deg)
        ctl = robot.controller
        if mode == "twist":
            self.scale = np.array([ctl.speed_max, ctl.speed_max, ctl.turn_rate_max])
        else:
            self.scale = np.full(len(robot.wheels.angles_deg), robot.motor.voltage_max)
        self.n_motion = len(self.scale)
        self.size = self.n_motion + 1 + self.n_kickers
        self.kick_speed = robot.kickers.speed_max if kick_speed is None else float(kick_speed)
        self.space_name = space_name
        self.kick_margin = float(kick_margin)

    def check(self, action: object) -> NDArray[np.float64]:
        """``action`` as a (size,) float array.

        Raises:
            ActionError: wrong shape, a NaN or infinity, or an entry outside [-1, 1].
        """
        return self._checked(action)[0]

    def _checked(self, action: object) -> tuple[NDArray[np.float64], list[float]]:
        """:meth:`check`'s array and its entries as Python floats (one conversion: per step,
        a few scalar comparisons cost less than NumPy's reductions)."""
        a = np.asarray(action, dtype=float)
        if a.shape != (self.size,):
            raise ActionError(
                f"{self.space_name}: action of shape {a.shape}, expected ({self.size},) "
                f"in [-1, 1] (see omnisoccer.envs.pilot)"
            )
        values = a.tolist()
        if not all(-_BOUND <= v <= _BOUND for v in values):  # NaN fails every comparison
            if not all(math.isfinite(v) for v in values):
                raise ActionError(f"{self.space_name}: action {values} is not finite")
            raise ActionError(f"{self.space_name}: action {values} is outside [-1, 1]")
        return a, values

    def decode(self, action: object) -> Command:
        """The robot's command for a checked ``action`` (see :meth:`check`)."""
        a, values = self._checked(action)
        n = self.n_motion
        motion = a[:n] * self.scale
        scores = values[n:]
        kicker = scores.index(max(scores)) - 1  # the first of the largest, as np.argmax
        if self.kick_margin:
            best = max(scores[1:])
            kicker = scores.index(best, 1) - 1 if best - scores[0] > self.kick_margin else -1
        if self.mode == "twist":
            return Command(motion, None, kicker, self.kick_speed)
        return Command(None, motion, kicker, self.kick_speed)

    def encode(self, twist_rcs=(0.0, 0.0, 0.0), kicker: int = -1) -> NDArray[np.float32]:
        """The action of a twist (m/s, rad/s, robot frame; or voltages, V) and a kicker
        (-1 none), clipped to the space: for scripted policies and tests."""
        a = np.full(self.size, -1.0)
        a[: self.n_motion] = np.clip(np.asarray(twist_rcs, float) / self.scale, -1.0, 1.0)
        a[self.n_motion + 1 + kicker] = 1.0
        return a.astype(np.float32)


def motion_from(command: Command, pose: NDArray[np.float64], lead_s: float) -> MotionCommand:
    """The controller's target for ``command`` from the estimated ``pose`` (3,) (FCS): where
    its twist carries the pose in ``lead_s`` (s), the twist in the field frame as feed-forward
    (module docs), and its kick; with voltages, the pose itself (the target is not used)."""
    c = command
    kick = (c.kicker, c.kick_speed) if c.kicker >= 0 else None
    if c.twist_rcs is None:
        return MotionCommand(np.array(pose, float), np.zeros(3), kick)
    u, v, w = c.twist_rcs.tolist()
    x, y, th = np.asarray(pose, float).tolist()
    mid = th + 0.5 * w * lead_s  # the heading halfway along the lead
    cm, sm = math.cos(mid), math.sin(mid)
    vx, vy = cm * u - sm * v, sm * u + cm * v
    target = np.array([x + vx * lead_s, y + vy * lead_s, th + w * lead_s])
    return MotionCommand(target, np.array([vx, vy, w]), kick)


class PilotedAgent(RobotAgent):
    """A :class:`RobotAgent` driven by :meth:`pilot` instead of its Behaviour Engine.

    Build one from a match's agent with :meth:`adopt` (it takes over that agent's state:
    localization, streams, controller). ``plans`` counts its 30 Hz planning cycles.
    """

    command: Command | None  # None: the robot's own Behaviour Engine plays (a baseline)
    lead_s: float
    plans: int

    @classmethod
    def adopt(cls, agent: RobotAgent, lead_s: float) -> PilotedAgent:
        """``agent``'s state in a piloted agent that holds still until :meth:`pilot`.

        Args:
            agent: the match's agent for this robot (no longer used after this).
            lead_s: how far ahead (s) a twist's target lies: half a decision period.
        """
        new = cls.__new__(cls)
        new.__dict__.update(agent.__dict__)
        new.lead_s = lead_s
        new.plans = 0
        new.command = Command(np.zeros(3), None, -1, 0.0)
        new._apply_command()
        return new

    def pilot(self, command: Command | None) -> None:
        """Hold ``command`` from the next control tick on (None: from the next planning
        cycle on, the robot's own behaviours play it, as in a match)."""
        self.command = command
        if command is not None:
            self._apply_command()

    def plan(self, t: float) -> MotionCommand:
        """The planning cycle: the held command, anchored at the newest pose estimate."""
        self.plans += 1
        if self.command is None:
            return super().plan(t)
        self._apply_command()
        return self.motion

    def commanded(self, codec: ActionCodec) -> NDArray[np.float32]:
        """The action (``codec``'s, twist mode) that asks for what the robot's controller
        commands now: its reference velocity (field frame, after the speed, braking and slew
        limits) turned into the robot frame by the estimated heading, as :func:`motion_from`
        turns an action's twist the other way, and the planned kick's kicker (none when no
        kick is planned), clipped to the space. After a step played by the robot's own
        behaviours (``pilot(None)``), the label of that step for imitation: the twist a
        piloted robot's controller settles at is the one it is given (module docs).

        Raises:
            ValueError: ``codec`` drives the wheel voltages, not a twist.
        """
        if codec.mode != "twist":
            raise ValueError(f"commanded: an action of mode {codec.mode!r}, need 'twist'")
        st = self.controller.state
        field = (*st.command_xy[0].tolist(), float(st.command_omega[0]))
        twist = twist_fcs_to_rcs(field, float(self.localizer.estimate().pose[2]))
        kick = self.motion.kick
        return codec.encode(twist, -1 if kick is None else int(kick[0]))

    def _apply_command(self) -> None:
        self.motion = motion_from(self.command, self.localizer.estimate().pose, self.lead_s)

    def _command(self, voltages: NDArray[np.float64]):
        """The controller's voltages, or the pilot's own with ``mode="voltages"``."""
        if self.command is not None and self.command.voltages is not None:
            voltages = self.command.voltages
        return super()._command(voltages)
