"""The in-process simulator as every robot's HAL: one adaptor, one view per robot.

:class:`SimHal` wraps a :class:`~omnisoccer.sim.simulator.Simulator`; ``hal[i]`` is robot ``i``'s
:class:`~omnisoccer.hal.protocol.Hal` (:class:`SimRobotHal`). The owner of the simulator (the
in-process match, the simulator process) drives it once per control tick:

1. steps the simulator;
2. :meth:`SimHal.sample`: every robot's sensor frame now, in one
   :meth:`Simulator.sensor_batch <omnisoccer.sim.simulator.Simulator.sensor_batch>` pass;
3. :meth:`SimHal.deliver`: a camera frame's detections when they arrive (the owner runs the
   camera model and its latency), or :meth:`SimHal.deliver_image`: a rendered camera image
   (:class:`~omnisoccer.hal.camera.CameraFrame`) when it arrives, for the robot's own vision
   pipeline;
4. each robot's ``read()`` hands out its frame, detections and images since its previous read,
   and its ``write(command)`` is :meth:`Simulator.apply
   <omnisoccer.sim.simulator.Simulator.apply>`; its ``set_camera(settings)``
   (:class:`~omnisoccer.hal.protocol.CameraControl`) holds the camera settings the owner
   renders that robot's next images with (:attr:`SimHal.camera_settings`).

Nothing is copied: a read hands out the simulator's own frame and the delivered detection sets
and images.

The in-process fast path of an owner that runs every robot's software itself (the match):
:meth:`SimHal.take_frames` hands out every robot's unread frame of the last sample at once, as
arrays (:class:`~omnisoccer.hal.frames.SensorFrames`; the robots' next reads then bring only
their detections and images), and :meth:`SimHal.write_all` is every robot's write at once
(:meth:`Simulator.apply_all <omnisoccer.sim.simulator.Simulator.apply_all>`). The numbers are
those of the per-robot reads and writes.
"""

from __future__ import annotations

from collections.abc import Iterator

from numpy.typing import ArrayLike

from omnisoccer.hal.camera import DEFAULT_SETTINGS, CameraFrame, CameraSettings
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrames
from omnisoccer.hal.protocol import NOTHING, HalInput
from omnisoccer.sim.simulator import Simulator


class SimHal:
    """Every robot's HAL on one in-process simulator (see the module docs).

    Args:
        sim: the simulator.

    Attributes:
        robots: (n_robots,) the per-robot views, ``robots[i] is hal[i]``.
        camera_settings: (n_robots,) the camera settings each robot set last (the reference
            settings until it sets any).
    """

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        n = sim.n_robots
        self._sampled: SensorFrames | None = None  # the last sample
        self._unread = [False] * n  # whose frame of it no read has handed out yet
        self._detections: list[list[Detections]] = [[] for _ in range(n)]
        self._images: list[list[CameraFrame]] = [[] for _ in range(n)]
        self._delivered: set[int] = set()  # who has detections or images its read hands out
        self.camera_settings: list[CameraSettings] = [DEFAULT_SETTINGS] * n
        self.robots = tuple(SimRobotHal(self, i) for i in range(n))

    def __getitem__(self, robot: int) -> SimRobotHal:
        return self.robots[robot]

    def __len__(self) -> int:
        return len(self.robots)

    def __iter__(self) -> Iterator[SimRobotHal]:
        return iter(self.robots)

    def sample(self) -> None:
        """Latch every robot's sensor frame now (a frame not read yet is replaced)."""
        self._sampled = self.sim.sensor_batch()
        self._unread = [True] * len(self._unread)

    def take_frames(self) -> SensorFrames | None:
        """Every robot's frame of the last sample as arrays, if no robot has read its frame
        yet (None otherwise); the robots' reads then hand out no frame until the next sample."""
        if self._sampled is None or not all(self._unread):
            return None
        self._unread = [False] * len(self._unread)
        return self._sampled

    def waiting(self) -> list[int]:
        """The robots whose next read hands out something (a frame, detections or images),
        in robot order; usually none between the camera frames once :meth:`take_frames` took
        the frames."""
        if not any(self._unread):
            return sorted(self._delivered)
        unread, delivered = self._unread, self._delivered
        return [i for i, fresh in enumerate(unread) if fresh or i in delivered]

    def write_all(self, voltages: ArrayLike, kick: ArrayLike, kick_speed: ArrayLike) -> None:
        """Every robot's write at once: :meth:`Simulator.apply_all
        <omnisoccer.sim.simulator.Simulator.apply_all>` (voltages (N, W), V; kick (N,);
        kick_speed (N,), m/s).

        Raises:
            ValueError: wrong shapes, voltages not finite, or no such kicker.
        """
        self.sim.apply_all(voltages, kick, kick_speed)

    def deliver(self, robot: int, det: Detections) -> None:
        """Hand one camera frame's detections to ``robot``; its next read returns them."""
        self._detections[robot].append(det)
        self._delivered.add(robot)

    def deliver_image(self, robot: int, frame: CameraFrame) -> None:
        """Hand one camera image to ``robot``; its next read returns it (in ``images``).

        Raises:
            ValueError: ``frame`` is not a :class:`CameraFrame`, or it is another robot's.
        """
        if not isinstance(frame, CameraFrame):
            raise ValueError(f"deliver_image: need a CameraFrame, got {type(frame).__name__}")
        if frame.robot != robot:
            raise ValueError(f"deliver_image: frame of robot {frame.robot} sent to robot {robot}")
        self._images[robot].append(frame)
        self._delivered.add(robot)


class SimRobotHal:
    """Robot ``robot``'s :class:`~omnisoccer.hal.protocol.Hal` on a :class:`SimHal`.

    Args:
        hal: the adaptor.
        robot: the robot index.
    """

    __slots__ = ("_apply", "_hal", "robot")

    def __init__(self, hal: SimHal, robot: int) -> None:
        self._hal = hal
        self._apply = hal.sim.apply
        self.robot = robot

    def read(self) -> HalInput:
        """The frame sampled since the previous read (at most one) and the detections and
        images delivered since, oldest first."""
        hal, i = self._hal, self.robot
        fresh, pending, images = hal._unread[i], hal._detections[i], hal._images[i]
        if not fresh and not pending and not images:
            return NOTHING
        hal._delivered.discard(i)
        frame = None
        if fresh:
            hal._unread[i] = False
            frame = hal._sampled.frame(i)
        dets: tuple[Detections, ...] = ()
        if pending:
            dets = tuple(pending)
            pending.clear()
        if images:
            shots = tuple(images)
            images.clear()
            return HalInput(() if frame is None else (frame,), dets, shots)
        return HalInput(() if frame is None else (frame,), dets)

    def set_camera(self, settings: CameraSettings) -> None:
        """Hold ``settings`` for this robot's next rendered images.

        Raises:
            TypeError: ``settings`` is not a :class:`CameraSettings`.
        """
        if not isinstance(settings, CameraSettings):
            raise TypeError(f"set_camera: need CameraSettings, got {type(settings).__name__}")
        self._hal.camera_settings[self.robot] = settings

    def write(self, command: ActuatorCommand) -> None:
        """:meth:`Simulator.apply <omnisoccer.sim.simulator.Simulator.apply>`: hold
        ``command`` until the next; a kick fires at the next step.

        Raises:
            ValueError: wrong number of voltages, not finite, or no such kicker.
        """
        self._apply(self.robot, command)
