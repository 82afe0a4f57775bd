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
from omnisoccer.agent.twist import TwistEstimator, TwistRow
from omnisoccer.agent.vision import RobotVision, VisionConfig
from omnisoccer.core.config import RobotConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.camera import CameraFrame
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame, SensorFrames
from omnisoccer.hal.protocol import HalInput
from omnisoccer.localization.localizer import Localizer, LocalizerParams
from omnisoccer.localization.odometry import EncoderWheels
from omnisoccer.net.messages import Assignment, Assignments, GameState, Observation, WorldModel
from omnisoccer.robot.control import PoseController
from omnisoccer.strategy.behaviours import BehaviourParams
from omnisoccer.strategy.brain import BehaviourRunner, MotionCommand
from omnisoccer.vision.colour import TEAM_MARKERS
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
        # Its own velocity (n = 1; a row of a shared estimator under AgentControl).
        self.twist: TwistEstimator | TwistRow = TwistEstimator(
            EncoderWheels.from_robot(config, wheels)
        )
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
        if not self._predict(frame):
            return  # malformed: rejected and counted by localization
        if _finite(frame.free_ticks) and _finite(frame.drive_ticks):
            self.twist.update(frame, float(self.localizer.estimate().pose[2]))
        self._take_kickers(frame.ball_in_mouth, frame.kicker_ready)

    def _predict(self, frame: SensorFrame) -> bool:
        """Count the frame and, every ``odometry_every``-th, predict the pose with it; False
        if localization rejected it as malformed."""
        self._frames += 1
        if self._frames % self.odometry_every:
            return True
        return self.localizer.on_sensor_frame(frame, now=frame.t)

    def _take_kickers(self, ball_in_mouth: int, ready: NDArray[np.bool_]) -> None:
        """A frame's kicker state: which mouth holds the ball, which kickers are charged."""
        self.ball_in_mouth = ball_in_mouth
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
        t1 = time.perf_counter()
        # The estimate is at est.t, the frame was captured earlier: sightings are placed with
        # the pose moved back to the capture time. With the pose known, a "ball" outside the
        # field is an orange shirt in the crowd: the observation leaves those out (``field``).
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
            field=None if est.lost else self.field,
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
        kick, speed = self._kick()
        return ActuatorCommand(voltages, kick=kick, kick_speed=speed)

    def _kick(self) -> tuple[int, float]:
        """The planned kick ``(kicker, speed m/s)`` if its kicker holds the ball, the game
        runs and the kicker is charged; ``(-1, 0.0)`` otherwise."""
        m = self.motion
        if m.kick is None or m.kick[0] != self.ball_in_mouth or not self.game.running:
            return -1, 0.0
        kick, speed = m.kick
        ready = self.kicker_ready
        if kick < len(ready) and not ready[kick]:
            return -1, 0.0
        return int(kick), float(speed)


_NO_FEED_FORWARD = np.zeros(3)  # (m/s, m/s, rad/s): a target that does not move
_NO_FEED_FORWARD.setflags(write=False)


class AgentControl:
    """The 200 Hz tick of several agents in one process, each stage one call for all of them:
    the sensor frames of one instant (:meth:`on_sensor_frames`: one twist update per group of
    robots with the same encoder set) and the control (one controller kernel call per group
    of robots with the same controller: gains, wheels, period; :meth:`commands` or
    :meth:`command_arrays`).

    The numbers are those of each agent's :meth:`RobotAgent.on_sensor_frame` and
    :meth:`RobotAgent.control`, to the bit: each agent's controller and twist estimator keep
    their memory in their rows of the group's (:meth:`PoseController.sharing`,
    :meth:`TwistEstimator.sharing`), so an agent can still be fed and controlled alone.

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
        self._n_volts = max(a.controller.wheels.n for a in self.agents)
        self._one_group = len(self._groups) == 1 and self._groups[0][0] == list(
            range(len(self.agents))
        )
        # Agents whose class makes its own command (a piloted robot): asked one by one.
        self._own_command = [type(a)._command is not RobotAgent._command for a in self.agents]
        self._own_rows = [k for k, own in enumerate(self._own_command) if own]
        self._plain_rows = [k for k, own in enumerate(self._own_command) if not own]
        self._wheel_counts = [a.controller.wheels.n for a in self.agents]
        # Whether every agent takes a frame's kicker state as RobotAgent does (on_sensor_frames
        # then sets only the mouth while the readiness array is the one already read).
        self._plain_kickers = all(
            type(a)._take_kickers is RobotAgent._take_kickers for a in self.agents
        )
        # command_arrays' kicks when nobody kicks: no kicker (-1), no speed (m/s); read-only.
        self._no_kick = np.full(len(self.agents), -1, np.int64)
        self._no_speed = np.zeros(len(self.agents))
        self._no_kick.setflags(write=False)
        self._no_speed.setflags(write=False)
        # The twist estimators, one shared per encoder set: (agents, whether free wheels,
        # wheel count, the shared estimator).
        sets: dict[tuple, list[int]] = {}
        for i, a in enumerate(self.agents):
            tw = a.twist
            b, k = (tw.batch, tw.row) if isinstance(tw, TwistRow) else (tw, 0)
            sets.setdefault((b.n_wheels, b.free[k], b.tau), []).append(i)
        self._twists = []
        for (_, free, _), idx in sets.items():
            shared = TwistEstimator.sharing([self.agents[i].twist for i in idx])
            for r, i in enumerate(idx):
                self.agents[i].twist = shared.row(r)
            robots = np.array([self.agents[i].robot for i in idx], np.int64)
            self._twists.append((idx, free, robots, shared))
        # The one group's kernel input rows, kept and refilled where an input changed
        # (_kept_rows), when every agent takes the plain inputs and all twists are the rows
        # of one shared estimator in agent order; None: joined anew every tick.
        self._rows: NDArray[np.float64] | None = None
        plain_inputs = all(
            type(a)._control_inputs is RobotAgent._control_inputs for a in self.agents
        )
        if (
            self._one_group
            and plain_inputs
            and len(self._twists) == 1
            and self._twists[0][0] == list(range(len(self.agents)))
        ):
            self._rows = np.zeros((len(self.agents), 12))
            self._row_twists = [a.twist for a in self.agents]
            # The pose array and the motion each agent's row was last filled from.
            self._row_poses: list[NDArray | None] = [None] * len(self.agents)
            self._row_motions: list[MotionCommand | None] = [None] * len(self.agents)

    def on_sensor_frames(self, frames: SensorFrames) -> None:
        """Every agent's sensor frame of one instant (``frames.frame(agent.robot)``): what
        each agent's :meth:`RobotAgent.on_sensor_frame` does with it, one twist update per
        encoder set."""
        agents = self.agents
        if not (_finite(frames.free_ticks) and _finite(frames.drive_ticks)):
            for a in agents:  # counts a robot alone may reject: the one-robot path
                a.on_sensor_frame(frames.frame(a.robot))
            return
        # Every odometry_every-th frame of an agent: its pose predicted, all such agents'
        # odometry in one call (Localizer.on_sensor_frames).
        due = []
        for k, a in enumerate(agents):
            a._frames += 1
            if a._frames % a.odometry_every == 0:
                due.append(k)
        took = [True] * len(agents)  # which agents' localization took the frame
        if due:
            locs = [agents[k].localizer for k in due]
            robots = [agents[k].robot for k in due]
            for k, ok in zip(
                due, Localizer.on_sensor_frames(locs, frames, robots, now=frames.t), strict=True
            ):
                took[k] = ok
        headings = [
            float(a.localizer.estimate().pose[2]) if ok else 0.0
            for a, ok in zip(agents, took, strict=True)
        ]
        all_took = all(took)
        for idx, free, robots, shared in self._twists:
            ticks = frames.free_ticks if free else frames.drive_ticks
            if all_took:  # every row, the robots' rows of the frames' arrays
                shared.update_rows(frames.t, ticks, [headings[i] for i in idx], None, robots)
                continue
            rows = [r for r, i in enumerate(idx) if took[i]]
            shared.update_rows(
                frames.t, ticks, [headings[idx[r]] for r in rows], rows, robots[rows]
            )
        mouths, ready = frames.ball_in_mouth, frames.kicker_ready
        plain = self._plain_kickers
        for a, ok in zip(agents, took, strict=True):
            if ok:
                r = a.robot
                if plain and ready[r] is a._kicker_ready_of:  # readiness as read: the mouth
                    a.ball_in_mouth = mouths[r]
                else:
                    a._take_kickers(mouths[r], ready[r])

    def _voltages(self) -> NDArray[np.float64]:
        """(n, W) every agent's controller voltages of this tick (V), in agent order; agent
        ``k``'s first ``n_k`` columns (its wheels)."""
        if self._one_group:  # every agent in one group, in order: the kernel's rows are ours
            rows = self._kept_rows() if self._rows is not None else None
            if rows is None:
                rows = self._joined_rows(range(len(self.agents)))
            return self._groups[0][1].voltages_rows(rows)
        out = np.zeros((len(self.agents), self._n_volts))
        for idx, ctrl in self._groups:
            volts = ctrl.voltages_rows(self._joined_rows(idx))
            out[idx, : volts.shape[1]] = volts
        return out

    def _joined_rows(self, idx: Sequence[int]) -> NDArray[np.float64]:
        """(len(idx), 12) the kernel input rows of the agents ``idx``: robot after robot, its
        pose, twist, target and feed-forward (:meth:`RobotAgent._control_inputs`), joined in
        one NumPy call, not a conversion per input."""
        parts = []
        for i in idx:
            pose, twist, target, ff = self.agents[i]._control_inputs()
            parts += (pose, twist, target, _NO_FEED_FORWARD if ff is None else ff)
        return np.concatenate(parts, dtype=float).reshape(len(idx), 12)

    def _kept_rows(self) -> NDArray[np.float64] | None:
        """The one group's kept (n, 12) kernel input rows, refilled with what
        :meth:`_joined_rows` would join now, only where an input changed: a read-only pose
        (the estimate's, made anew at every change of the filter) or a motion (a planning
        cycle makes a new one, with new arrays) not seen last tick; the twists every tick,
        from the shared estimator in one copy. None (and never kept again) once an agent's
        twist is no longer its row of that estimator."""
        rows, twists = self._rows, self._row_twists
        poses, motions = self._row_poses, self._row_motions
        for k, a in enumerate(self.agents):
            if a.twist is not twists[k]:
                self._rows = None
                return None
            pose, motion = a.localizer.estimate().pose, a.motion
            if pose is not poses[k] or pose.flags.writeable:
                rows[k, 0:3] = pose
                poses[k] = pose
            if motion is not motions[k]:
                ff = motion.target_twist
                rows[k, 6:9] = motion.target
                rows[k, 9:12] = _NO_FEED_FORWARD if ff is None else ff
                motions[k] = motion
        rows[:, 3:6] = self._twists[0][3].twists_fcs
        return rows

    def commands(self) -> list[ActuatorCommand]:
        """Every agent's command for this control tick, in agent order."""
        volts = self._voltages()
        return [a._command(volts[k, : a.controller.wheels.n]) for k, a in enumerate(self.agents)]

    def command_arrays(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
        """:meth:`commands` as arrays, agent ``k`` in row ``k``: voltages (n, W) (V; agent
        ``k``'s first ``n_k`` columns), kicker (n,) (-1: none) and kick speed (n,) (m/s). When
        nobody kicks, the kicker and speed arrays are the same read-only ones every tick."""
        volts = self._voltages()
        agents = self.agents
        kick: list[int] | None = None  # None: nobody kicks (the usual case)
        speed: list[float] = []
        for k in self._own_rows:
            view = volts[k, : self._wheel_counts[k]]
            cmd = agents[k]._command(view)
            if cmd.voltages is not view:
                view[:] = cmd.voltages
            if cmd.kick >= 0:
                if kick is None:
                    kick, speed = [-1] * len(agents), [0.0] * len(agents)
                kick[k], speed[k] = int(cmd.kick), float(cmd.kick_speed)
        for k in self._plain_rows:
            if agents[k].motion.kick is not None:  # (no planned kick: no kick)
                kk, sp = agents[k]._kick()
                if kk >= 0:
                    if kick is None:
                        kick, speed = [-1] * len(agents), [0.0] * len(agents)
                    kick[k], speed[k] = kk, sp
        if kick is None:
            return volts, self._no_kick, self._no_speed
        return volts, np.array(kick, np.int64), np.array(speed)
