"""The robot agent: everything one robot runs, wired together.

    HAL read               -> on_hal_input: its sensor frames in order, then its detections,
                              then its camera images through its vision pipeline
    sensor frame (200 Hz)  -> localization predict, own velocity
    detections   (30 Hz)   -> localization correct -> Observation for the ground station
                              and the local world model
    plan         (30 Hz)   -> the assigned behaviour on the freshest world model
                              (fused when fresh, local when the station is silent)
                              -> potential-field target
    control      (200 Hz)  -> PID + scaling -> ActuatorCommand (voltages, kick)

It sees the robot only through the HAL messages (the caller reads a :class:`~omnisoccer.hal.Hal`
into :meth:`RobotAgent.on_hal_input` and writes :meth:`RobotAgent.control`'s command to it) and
the team only through the message types.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from omnisoccer.agent.half import HalfParams, HalfResolver, settle_half
from omnisoccer.agent.twist import TwistEstimator
from omnisoccer.agent.vision import RobotVision, VisionConfig
from omnisoccer.core.config import RobotConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.camera import CameraFrame
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.protocol import HalInput
from omnisoccer.localization.localizer import Localizer, LocalizerParams
from omnisoccer.localization.odometry import EncoderWheels
from omnisoccer.net.messages import Assignment, Assignments, GameState, Observation, WorldModel
from omnisoccer.robot.control import PoseController
from omnisoccer.strategy.behaviours import BehaviourParams
from omnisoccer.strategy.brain import BehaviourRunner, MotionCommand
from omnisoccer.vision.colour import TEAM_MARKERS
from omnisoccer.vision.filters import reject_outside_field
from omnisoccer.worldmodel.local import LocalParams, LocalWorldModel
from omnisoccer.worldmodel.sensor import SensorModel
from omnisoccer.worldmodel.sightings import observation_from_detections


@dataclass(frozen=True)
class AgentParams:
    """Agent settings.

    Attributes:
        control_dt: control period (s); every sensor frame drives the controller.
        odometry_every: every how many sensor frames localization predicts. The direct
            odometry method integrates total encoder angles, so 50 Hz loses next to nothing
            against 200 Hz and costs a quarter.
        localizer: localization settings (its wheel set and period are set from the robot).
        local: the local world model's settings (when the fused model counts as stale).
        behaviours: the Behaviour Engine's tuning (the ``[behaviours]`` table of the team
            preset the station plays).
        vision: where the robot's vision pipeline comes from (camera calibration, colour
            table); None: no pipeline, camera images are counted as unused.
        sensor: the robot's belief about its camera's sighting errors, sent with every
            sighting (``worldmodel.SensorModel``; default: its shipped calibration,
            ``SensorModel.load(path)`` reads another).
        half: on a symmetric field, how the team's cues settle which half the robot is in
            (``agent.half``).
    """

    control_dt: float = 0.005
    odometry_every: int = 4
    # The vision-only pose is a score for experiments, never used by the filter: skip it here.
    localizer: LocalizerParams = field(
        default_factory=lambda: LocalizerParams(refine_vision_pose=False)
    )
    local: LocalParams = field(default_factory=LocalParams)
    behaviours: BehaviourParams = field(default_factory=BehaviourParams)
    vision: VisionConfig | None = None
    sensor: SensorModel = field(default_factory=SensorModel.shipped)
    half: HalfParams = field(default_factory=HalfParams)


def _finite(ticks: np.ndarray) -> bool:
    """Whether encoder counts are all finite (integer counts always are: the simulator's)."""
    return ticks.dtype.kind in "iu" or bool(np.isfinite(ticks).all())


class RobotAgent:
    """One robot's software.

    Args:
        robot: match-wide robot id.
        team: 0 home, 1 away.
        config: the robot's preset.
        field: the field.
        start_pose: where the robot is put down (3,) FCS; localization starts there.
        attack_direction: +1 if its team attacks +x.
        rng: generator for localization's random restarts.
        params: settings.

    Raises:
        VisionConfigError: ``params.vision`` names a missing or malformed file.
    """

    def __init__(
        self,
        robot: int,
        team: int,
        config: RobotConfig,
        field: FieldGeometry,
        start_pose: np.ndarray,
        attack_direction: int,
        rng: np.random.Generator,
        params: AgentParams = AgentParams(),
    ) -> None:
        self.robot, self.team, self.config, self.field = robot, team, config, field
        wheels = "free" if config.free_wheels is not None else "drive"
        loc_params = params.localizer
        period = params.control_dt * params.odometry_every
        if loc_params.wheels != wheels or loc_params.period_s != period:
            loc_params = dataclasses.replace(loc_params, wheels=wheels, period_s=period)
        self.odometry_every = params.odometry_every
        self._frames = 0
        self.world_model_seconds = 0.0  # wall time spent on sightings and the local model
        self.localizer = Localizer(field, config, rng, pose=start_pose, params=loc_params)
        # Where a referee puts this robot down: its own half (x of the sign opposite to the
        # attack direction), the fall-back when the half is unknown on a symmetric field.
        self.localizer.own_half_sign = -int(attack_direction)
        self.half = HalfResolver(params.half)
        self.station_world: WorldModel | None = None  # the newest fused model received
        self.twist = TwistEstimator(EncoderWheels.from_robot(config, wheels))
        self.local = LocalWorldModel(robot, team, params.local)
        self.sensor = params.sensor
        self.runner = BehaviourRunner(
            field, config, robot, team, attack_direction, behaviour_params=params.behaviours
        )
        self.controller = PoseController(config, 1, params.control_dt)
        self.assignment = Assignment(
            robot=robot, t=0.0, role="", behaviour="hold", target_fcs=np.asarray(start_pose, float)
        )
        self.game = GameState(t=0.0)
        self.motion = MotionCommand(np.asarray(start_pose, float), np.zeros(3), None)
        self.ball_in_mouth = -1
        self.kicker_ready: tuple[bool, ...] = ()
        self._kicker_ready_of: object = None  # the frame array kicker_ready was read from
        # The robot's own vision pipeline on its camera images (None: images are not used).
        self.vision: RobotVision | None = None
        if params.vision is not None:
            self.vision = RobotVision(robot, field.config, params.vision)
        self.images_unused = 0  # camera images that came without a pipeline to run them
        # For the monitor: the newest image with what the pipeline made of it (None: refused),
        # and the newest detection set localization received (references, never copied).
        self.last_image: tuple[CameraFrame, Detections | None] | None = None
        self.last_detections: Detections | None = None

    # ------------------------------------------------------------ inputs
    def on_hal_input(
        self, inp: HalInput, now: float | None = None
    ) -> tuple[Observation | None, ...]:
        """What one HAL read handed out: every sensor frame in order
        (:meth:`on_sensor_frame`), then every detection set (:meth:`on_detections`, delivered
        at ``now``, s), then every camera image through the robot's vision pipeline
        (:meth:`on_image`) and on to :meth:`on_detections`.

        Returns:
            one entry per detection set, then one per image the pipeline accepted, in order:
            the observation for the station, or None if localization rejected the frame
            (empty when no detections and no usable images came).
        """
        for frame in inp.frames:
            self.on_sensor_frame(frame)
        if not inp.detections and not inp.images:
            return ()
        seen = [self.on_detections(det, now) for det in inp.detections]
        for image in inp.images:
            det = self.on_image(image)
            if det is not None:
                seen.append(self.on_detections(det, now))
        return tuple(seen)

    def on_image(self, frame: CameraFrame) -> Detections | None:
        """A camera image through the robot's vision pipeline: its detections, stamped with
        the capture time ``frame.t``; None if there is no pipeline (counted in
        ``images_unused``) or the pipeline refused the frame (counted in ``vision.stats``)."""
        if self.vision is None:
            self.images_unused += 1
            return None
        det = self.vision.process(frame)
        self.last_image = (frame, det)
        return det

    def on_sensor_frame(self, frame: SensorFrame) -> None:
        """Encoders: predict the pose, update the own velocity."""
        self._frames += 1
        if self._frames % self.odometry_every == 0 and not self.localizer.on_sensor_frame(
            frame, now=frame.t
        ):
            return  # malformed: rejected and counted by localization
        if _finite(frame.free_ticks) and _finite(frame.drive_ticks):
            self.twist.update(frame, float(self.localizer.estimate().pose[2]))
        self.ball_in_mouth = frame.ball_in_mouth
        ready = frame.kicker_ready
        if ready is not self._kicker_ready_of:
            self.kicker_ready = tuple(np.asarray(ready, bool).tolist())
            # The in-process simulator hands the same read-only array until readiness
            # changes: read it once. (A writable one could change in place: read each time.)
            frozen = isinstance(ready, np.ndarray) and not ready.flags.writeable
            self._kicker_ready_of = ready if frozen else None

    def on_detections(self, det: Detections, now: float | None = None) -> Observation | None:
        """A camera frame delivered at ``now`` (s, default: the last sensor frame's time):
        correct the pose, and report what was seen (None if the frame was rejected)."""
        self.last_detections = det
        report = self.localizer.on_detections(det, now=now)
        if report.rejected:
            return None
        if self.localizer.symmetric:
            marker = TEAM_MARKERS[self.team] if self.team < len(TEAM_MARKERS) else None
            settle_half(
                self.half, self.localizer, det, self.station_world, self.robot, marker, self.sensor
            )
        est = self.localizer.estimate()
        if not est.lost:
            # With the pose known, a "ball" outside the field is an orange shirt in the crowd.
            # (The observation reads the balls and obstacles only: the line points stay.)
            det = reject_outside_field(det, est.pose, self.field, lines=False)
        t1 = time.perf_counter()
        # The estimate is at est.t, the frame was captured earlier: sightings are placed with
        # the pose moved back to the capture time.
        obs = observation_from_detections(
            self.robot,
            self.team,
            det,
            est.pose,
            est.cov,
            est.confidence,
            self.twist.twist_fcs,
            self.ball_in_mouth,
            self.kicker_ready,
            TEAM_MARKERS,
            pose_t=est.t,
            sensor=self.sensor,
        )
        self.local.observe(obs)
        self.world_model_seconds += time.perf_counter() - t1
        return obs

    def on_world_model(self, world: WorldModel) -> None:
        """The station's (or a local) world model; the fused one also feeds the half test."""
        self.local.receive(world)
        if world.source == "fused":
            self.station_world = world

    def on_assignments(self, assignments: Assignments) -> None:
        """The station's assignments of one cycle: this robot's row, if it has one."""
        mine = assignments.of(self.robot)
        if mine is not None:
            self.assignment = mine

    def on_game_state(self, game: GameState) -> None:
        self.game = game

    # ------------------------------------------------------------ outputs
    def plan(self, t: float) -> MotionCommand:
        """Re-run the assigned behaviour on the freshest model (the 30 Hz cycle)."""
        world = self.local.current(t)
        est = self.localizer.estimate()
        if est.ambiguous:
            # Both halves stand: never drive off on a guess. Hold where it is (the omni camera
            # sees all round) until the team's cues or the rule positions settle it.
            self.motion = MotionCommand(np.array(est.pose), np.zeros(3), None)
            return self.motion
        self.motion = self.runner.step(
            self.assignment, est.pose, world, self.game, self.ball_in_mouth
        )
        return self.motion

    def control(self) -> ActuatorCommand:
        """Voltages (and a kick when the planned kicker holds the ball) for this control tick."""
        out = self.controller.step(*self._control_inputs())
        return self._command(out.voltages[0])

    def _control_inputs(self) -> tuple[NDArray, NDArray, NDArray, NDArray | None]:
        """The controller's inputs now: estimated pose and twist, target pose and twist (FCS)."""
        m = self.motion
        return self.localizer.estimate().pose, self.twist.twist_fcs, m.target, m.target_twist

    def _command(self, voltages: NDArray[np.float64]) -> ActuatorCommand:
        """The command for the controller's ``voltages`` (n,) (V), with the planned kick if
        its kicker holds the ball and is charged."""
        m = self.motion
        kick, speed = -1, 0.0
        if m.kick is not None and m.kick[0] == self.ball_in_mouth and self.game.running:
            kick, speed = m.kick
            ready = self.kicker_ready
            if kick < len(ready) and not ready[kick]:
                kick, speed = -1, 0.0
        return ActuatorCommand(voltages, kick=int(kick), kick_speed=float(speed))


_NO_FEED_FORWARD = np.zeros(3)  # (m/s, m/s, rad/s): a target that does not move
_NO_FEED_FORWARD.setflags(write=False)


class AgentControl:
    """The control tick of several agents in one process: one controller kernel call per
    group of robots with the same controller (gains, wheels, period) instead of one per robot.

    The commands are those of each agent's :meth:`RobotAgent.control`, to the bit: each
    agent's controller keeps its memory in its row of the group's (see
    :meth:`PoseController.sharing`), so an agent can still be controlled alone.

    Args:
        agents: the agents, in the order :meth:`commands` returns theirs.
    """

    def __init__(self, agents: Sequence[RobotAgent]) -> None:
        self.agents = list(agents)
        members: dict[bytes, list[int]] = {}
        for i, a in enumerate(self.agents):
            members.setdefault(a.controller.signature, []).append(i)
        self._groups = [
            (idx, PoseController.sharing([self.agents[i].controller for i in idx]))
            for idx in members.values()
        ]

    def commands(self) -> list[ActuatorCommand]:
        """Every agent's command for this control tick, in agent order."""
        out: list[ActuatorCommand | None] = [None] * len(self.agents)
        for idx, ctrl in self._groups:
            # Robot after robot, its pose, twist, target and feed-forward: joined, they are the
            # kernel's (r, 12) input rows (one NumPy call, not a conversion per input).
            parts = []
            for i in idx:
                pose, twist, target, ff = self.agents[i]._control_inputs()
                parts += (pose, twist, target, _NO_FEED_FORWARD if ff is None else ff)
            rows = np.concatenate(parts, dtype=float).reshape(len(idx), 12)
            volts = ctrl.step_rows(rows).voltages
            for k, i in enumerate(idx):
                out[i] = self.agents[i]._command(volts[k])
        return out  # type: ignore[return-value]
