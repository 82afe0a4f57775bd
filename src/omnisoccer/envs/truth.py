"""The cheaper fidelity option ``stack="truth"``: every robot's perception from the simulator.

With it no camera frames are taken, no robot localizes and no station fuses: each robot's
pose estimate is its true pose (:class:`TruthLocalizer`, confidence 1), and each station's
world model is the true one (:class:`TruthFusion`: the ball, every teammate and every
opponent, confidence 1). Everything downstream runs as in the default ``stack="full"``: the
stations' AI Core and Role Engine, the behaviours, the robots' own velocity from their
encoders, the controllers and the kicker rule, the physics and the referee. It is an
explicit ablation for fast experiments (a learner sees what a robot with perfect perception
would know), never the default: the deployed robots see through cameras.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.localization.localizer import LocalizationEstimate
from omnisoccer.net.messages import Observation, Opponents, Teammates, WorldModel
from omnisoccer.sim.simulator import Simulator
from omnisoccer.worldmodel.fusion import FusionParams, ball_owner

STACKS = ("full", "truth")
TRUTH_SIGMA_M = 0.01  # the 1-sigma error (m) the truth world model reports for every object
_TRUTH_COV = np.diag([TRUTH_SIGMA_M**2, TRUTH_SIGMA_M**2, 1e-4])  # (m^2, m^2, rad^2)
_TRUTH_COV.setflags(write=False)


class TruthCache:
    """The simulator's truth, taken once per simulated instant for every reader."""

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self._t = -1.0
        self._truth = None

    def now(self):
        """``sim.truth()`` at the simulator's current time."""
        if self._truth is None or self.sim.t != self._t:
            self._truth, self._t = self.sim.truth(), self.sim.t
        return self._truth


class TruthLocalizer:
    """A robot's localization that knows its true pose (``stack="truth"``).

    Offers what the agent reads of a :class:`~omnisoccer.localization.Localizer`:
    :meth:`estimate` (the true pose now, confidence 1, never lost or ambiguous) and
    :meth:`on_sensor_frame` (accepted, nothing to predict).

    Args:
        truth: the match's shared truth.
        robot: the robot's match-wide id.
    """

    symmetric = False
    lost = False
    ambiguous = False

    def __init__(self, truth: TruthCache, robot: int) -> None:
        self.truth, self.robot = truth, robot
        self._est: LocalizationEstimate | None = None

    def on_sensor_frame(self, frame: object, now: float | None = None) -> bool:
        """An encoder frame: nothing to do (the pose is read from the truth)."""
        return True

    def estimate(self) -> LocalizationEstimate:
        """The true pose now (FCS, m, rad), read-only; the same object within one instant."""
        tr = self.truth.now()
        if self._est is None or self._est.t != tr.t:
            pose = np.array(tr.robot_poses[self.robot], float)
            pose.setflags(write=False)
            self._est = LocalizationEstimate(tr.t, pose, _TRUTH_COV, 1.0, False, False)
        return self._est


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.array(a, float)
    a.setflags(write=False)
    return a


class TruthFusion:
    """A station's world model from the simulator (``stack="truth"``), in the place of its
    :class:`~omnisoccer.worldmodel.fusion.StationFusion` (``add``, ``step``).

    Args:
        truth: the match's shared truth.
        team: the station's team (0 home, 1 away).
        team_of: every robot's team.
        params: the fusion's parameters (the ball owner's distance).
    """

    def __init__(
        self, truth: TruthCache, team: int, team_of: list[int], params: FusionParams
    ) -> None:
        self.truth, self.team, self.params = truth, team, params
        self.sim = truth.sim
        self.mates = [i for i, t in enumerate(team_of) if t == team]
        self.opponents = [i for i, t in enumerate(team_of) if t != team]

    def add(self, obs: Observation) -> None:
        """A robot's observation: not needed (none are sent without cameras)."""

    def step(self, t: float, roles: dict[int, str] | None = None) -> WorldModel:
        """The true world at ``t`` (s): the ball, the team's robots (their kicker sensors and
        ``roles``), the opponents (track id = robot id); every confidence 1."""
        tr, roles = self.truth.now(), roles or {}
        mates = Teammates(
            robot=tuple(self.mates),
            pose_fcs=_frozen(tr.robot_poses[self.mates]),
            vel_fcs=_frozen(tr.robot_twists_fcs[self.mates]),
            confidence=_frozen(np.ones(len(self.mates))),
            ball_engaged=tuple(self.sim.ball_in_mouth(i) for i in self.mates),
            role=tuple(roles.get(i, "") for i in self.mates),
        )
        k = len(self.opponents)
        opps = Opponents(
            track=tuple(self.opponents),
            pos_fcs=_frozen(tr.robot_poses[self.opponents, :2]),
            vel_fcs=_frozen(tr.robot_twists_fcs[self.opponents, :2]),
            sigma=_frozen(np.full(k, TRUTH_SIGMA_M)),
            confidence=_frozen(np.ones(k)),
        )
        ball = _frozen(tr.ball_pos[:2])
        return WorldModel(
            team=self.team,
            t=t,
            ball_pos_fcs=ball,
            ball_vel_fcs=_frozen(tr.ball_vel[:2]),
            ball_sigma=TRUTH_SIGMA_M,
            ball_confidence=1.0,
            ball_owner=ball_owner(ball, mates, opps, self.team, self.params.owner_distance_m),
            teammates=mates,
            opponents=opps,
            source="fused",
        )


class NoCameras:
    """The match's camera rig without cameras (``stack="truth"``): no frame is ever due."""

    def due(self, t: float) -> bool:
        return False

    def capture(self, t: float, truth, settings=None) -> bool:
        return False

    def arrived(self, t: float) -> list:
        return []

    def take_render_seconds(self) -> float:
        return 0.0
